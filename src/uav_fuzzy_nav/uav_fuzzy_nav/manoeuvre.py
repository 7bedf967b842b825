"""The ``manoeuvre`` intruder resolution (issue 13): a turn-rate-aware feed for the PTFLC.

The paper's resolution heading (eq. 11-13) is the heading that makes the *straight-line* miss
d_m at the present speed: it ignores how long the turn to it takes (at 5 deg/s, 36 s for
180 deg) and the turn-rate lag, and it holds the speed (eq. 12-13 fix gamma). This stage flies
each candidate instead, with the vehicle's own rate limit and lags over the horizon, and hands
the cascade the heading of the candidate it takes; the PTFLC (Table 2) steers onto it, as in
the ``heading`` resolution, and eq. 14 blends as always. Batched over B vehicles; no ROS.

**Candidates.** Heading offsets j * ``manoeuvre_heading_step_deg`` from the present heading
over +-180 deg (+180 is -180, to the right), each the bands' manoeuvre (``bands.py``: a turn
at the rate limit through the lag with a deadbeat capture, then straight), flown at the
prediction step ``manoeuvre_step_s`` for ``manoeuvre_horizon_s`` (0: the look-ahead T) against
every intruder in view, straight at constant velocity. A candidate is *free* when no intruder
comes within d_m over the horizon (widened by SUM when it is on, as the bands widen it).

**Options** (GuidanceConfig, each a named choice; the study measures them added one after the
other, docs/evaluation.md "Beating ORCA"):

* ``resolution_speed``: ``hold`` flies the candidates at the present speed only (eq. 12-13's
  gamma held); ``when_needed`` adds the candidates at v_min, then at v_max, when no heading at
  the present speed is free (speed as a resolution dimension where heading alone cannot reach
  d_m in time), the speed command then the candidate's; ``always`` weighs the three speeds
  (present, v_min, v_max) at once, a speed change of 1 m/s costing ``manoeuvre_speed_cost`` rad
  of heading change.
* ``manoeuvre_sense``: ``rule`` keeps the candidates on the side of the latched direction
  (``resolution_sense``'s reciprocity rule) and straight on; ``least_cost`` allows either side.
* ``manoeuvre_prefer``: of the free candidates, the one whose heading is nearest the present
  heading (``current``: the smallest deviation) or nearest the waypoint's bearing (``waypoint``).
* ``release_rule`` (``clear_path``): the conflict is held until the manoeuvre back to the
  waypoint is free (``path_clear``), so the return does not re-enter it.

With none free: the candidate with the largest predicted minimum separation. *Free* is a
prediction: the candidates turn at the rate limit with a deadbeat capture, the PTFLC's turn onto
the heading handed over is the fuzzy one, and intruders are assumed straight and steady; the
choice is made again at every step. Ties go to the
earlier candidate: stage (present speed, v_min, v_max), then offset from -180 deg up.

``plan_reference`` is the numpy original; ``compiled.manoeuvre`` runs it inside the cascade
kernel (the same choices; tested).
"""
from __future__ import annotations

import math

import numpy as np

from . import conflict as cf
from .bands import Manoeuvre, first_loss, propagate
from .profile import RESOLUTION_SPEEDS, Profile


def speed_cost(profile: Profile) -> float:
    """rad of heading change a speed change of 1 m/s costs: ``manoeuvre_speed_cost`` under
    ``always``; under ``when_needed`` a tie-break only (speeds are tried only if no heading is free)."""
    g = profile.guidance
    return g.manoeuvre_speed_cost if g.resolution_speed == "always" else 1e-3


def horizon_s(profile: Profile) -> float:
    g = profile.guidance
    return g.manoeuvre_horizon_s or g.lookahead_s


def model(profile: Profile) -> Manoeuvre:
    """The bands' manoeuvre model at the resolution's prediction step and horizon."""
    lim, g = profile.vehicle, profile.guidance
    h, T = g.manoeuvre_step_s, horizon_s(profile)
    return Manoeuvre(h, max(1, math.ceil(T / h - 1e-9)), T, g.d_m_m, lim.tau_theta_s, lim.omega_max_rad_s,
                     lim.v_min_m_s, lim.v_max_m_s, 1.0 - math.exp(-h / lim.tau_theta_s),
                     1.0 - math.exp(-h / lim.tau_v_s), lim.a_max_m_s2 * h, *g.sum_widening)


def offsets(profile: Profile) -> np.ndarray:
    """(C,) the candidate heading offsets, -180 deg up to (not including) +180 deg."""
    step = math.radians(profile.guidance.manoeuvre_heading_step_deg)
    K = int(math.floor(math.pi / step + 1e-9))
    off = np.arange(-K, K + 1) * step
    return off[off < math.pi - 1e-9]


def plan_vector(profile: Profile) -> np.ndarray:
    """The parameters of ``compiled.manoeuvre`` (the fly_row vector, then the Q_* entries)."""
    from .compiled import manoeuvre as k
    g = profile.guidance
    q = np.zeros(k.N_PLAN)
    q[:k.N_FLY] = model(profile).vector()
    step = math.radians(g.manoeuvre_heading_step_deg)
    q[[k.Q_STEPS, k.Q_HSTEP, k.Q_NOFF, k.Q_SPEED, k.Q_SENSE, k.Q_PREFER, k.Q_CRUISE, k.Q_SPEED_COST]] = (
        model(profile).steps, step, math.floor(math.pi / step + 1e-9), RESOLUTION_SPEEDS.index(g.resolution_speed),
        g.manoeuvre_sense == "least_cost", g.manoeuvre_prefer == "waypoint", g.cruise_speed_m_s,
        speed_cost(profile))
    return q


def intruder_states(position, psi, v, valid, range_m, rel_bearing_rad, v_r):
    """(B, N, 2) intruder positions and velocities (map) from a Detection's range, bearing
    relative to the heading and v_r = v_u - v_a (eq. 3); out-of-view rows at the vehicle."""
    b = psi[:, None] + rel_bearing_rad
    r = np.where(valid, range_m, 0.0)
    ip = position[:, None, :] + r[..., None] * np.stack([np.cos(b), np.sin(b)], -1)
    own = v[:, None] * np.stack([np.cos(psi), np.sin(psi)], -1)
    return ip, own[:, None, :] - v_r


def plan_reference(position, psi, v, omega, waypoint, valid, ip, iv, side, profile: Profile):
    """Per vehicle (B,): the heading offset from psi (rad), the speed command and whether it is
    free (module docstring), in numpy."""
    g, lim = profile.guidance, profile.vehicle
    m = model(profile)
    off = offsets(profile)
    B, H = len(psi), len(off)
    v_hold = np.clip(v, lim.v_min_m_s, lim.v_max_m_s)
    stages = [v_hold] + ([np.full(B, lim.v_min_m_s), np.full(B, lim.v_max_m_s)]
                         if g.resolution_speed != "hold" else [])
    target = np.concatenate([psi[:, None] + off[None, :]] * len(stages), axis=1)        # (B, S H)
    v_cmd = np.concatenate([np.repeat(s[:, None], H, axis=1) for s in stages], axis=1)
    path = propagate(position, psi, v, omega, target, v_cmd, m)
    t_los, d_min = first_loss(path, ip, iv, valid, m)
    offs = np.tile(off, len(stages))
    allowed = np.ones((B, len(offs)), dtype=bool)
    if g.manoeuvre_sense == "rule":
        allowed = (side[:, None] == 0) | (offs[None, :] * side[:, None] >= 0)
    wp = waypoint - position
    ref = (cf.wrap_angle(np.arctan2(wp[:, 1], wp[:, 0]) - psi) if g.manoeuvre_prefer == "waypoint"
           else np.zeros(B))
    cost = np.abs(cf.wrap_angle(offs[None, :] - ref[:, None]))
    cost[:, H:] += speed_cost(profile) * np.abs(v_cmd[:, H:] - v_hold[:, None])
    free = allowed & (t_los == np.inf)
    cost = np.where(free, cost, np.inf)
    out_off, out_v, out_free = np.zeros(B), v_hold.copy(), np.zeros(B, dtype=bool)
    rows = np.arange(B)
    spans = (slice(0, H), slice(H, len(offs))) if g.resolution_speed != "always" else (slice(0, len(offs)),)
    for span in spans:  # the present speed; then v_min and v_max together (always: all at once)
        c = cost[:, span]
        if not c.shape[1]:
            break
        i = np.argmin(c, axis=1)
        take = ~out_free & np.isfinite(c[rows, i])
        out_off = np.where(take, offs[span][i], out_off)
        out_v = np.where(take, v_cmd[:, span][rows, i], out_v)
        out_free |= take
    sep = np.where(allowed, d_min, -np.inf)
    j = np.argmax(sep, axis=1)
    out_off = np.where(out_free, out_off, offs[j])
    out_v = np.where(out_free, out_v, v_cmd[rows, j])
    return out_off, out_v, out_free


def path_clear_reference(position, psi, v, omega, waypoint, valid, ip, iv, profile: Profile) -> np.ndarray:
    """(B,) whether the manoeuvre back to the waypoint at the cruise speed is free (``clear_path``)."""
    m = model(profile)
    wp = waypoint - position
    target = (psi + cf.wrap_angle(np.arctan2(wp[:, 1], wp[:, 0]) - psi))[:, None]
    path = propagate(position, psi, v, omega, target, np.full((len(psi), 1), profile.guidance.cruise_speed_m_s), m)
    t_los, _ = first_loss(path, ip, iv, valid, m)
    return t_los[:, 0] == np.inf

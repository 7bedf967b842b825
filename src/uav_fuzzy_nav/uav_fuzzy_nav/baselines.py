"""Baseline resolution stages, swappable with the fuzzy cascade (BlueSky's split of detection,
resolution and control): each has the ``CascadeController.step`` interface, sees the same
``Detection`` (same field of regard, same range) and commands the same vehicle.

* ``fuzzy``: the paper's cascade (``guidance.CascadeController``); ``fuzzy_tuned``: the same
  cascade with ``intruder_resolution: heading`` (the PTFLC steers onto the eq. 11-13 heading,
  its theta_w input scaled by ``TUNED_HEADING_GAIN``).
* ``none``: the inverse-dynamics cruise controller U_I only (the unequipped reference).
* ``geometric``: the eq. 11-13 resolution heading of the engaged intruder commanded directly;
  static obstacles inside the safety boundary: turn toward the free side.
* ``potential_field``: attraction to the waypoint plus repulsion from every scan return and
  every intruder in view (Khatib's force field, the method the paper discusses).
* ``velocity_obstacle``: the heading nearest to the waypoint whose straight-line CPA with every
  intruder in view and every scan return is at least the separation within the look-ahead.
* ``orca``: RVO2's ORCA (``pyrvo``), own-ship and intruders in view as agents, scan returns as
  static agents; its new velocity is flown as speed and heading commands.
* ``fuzzy_manoeuvre``: the cascade with the turn-rate-aware ``manoeuvre`` resolution
  (``manoeuvre.py``) and the parameters the study chose on its training set
  (``<profile>_manoeuvre.yaml``, issue 13).
* ``fuzzy_bands``: the tuned cascade (heading mode, the same theta_w gain) steering onto a heading
  read off the kinematic bands (``bands.py``) instead of the eq. 11-13 one (``BandsResolution``).

A desired heading and speed become commands through the same heading law as U_I (a virtual
waypoint ahead on the desired heading), so every baseline respects the Table 3 limits.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from . import compiled
from . import conflict as cf
from .compiled.velocity_obstacle import worst_cpa as vo_worst_cpa
from .guidance import AVOID, CRUISE, INTRUDER, NONE, STATIC, CascadeController, Command, GuidanceState, \
    inverse_dynamics_cruise, resolution_or_turn_away
from .bands import choose, compute_bands, compute_bands_reference
from .perception import Detection, scan_angles, take_rows
from .profile import Profile, with_cruise_speed, with_guidance


def heading_command(position: np.ndarray, psi: np.ndarray, v: np.ndarray, omega: np.ndarray, psi_d: np.ndarray,
                    speed_d: np.ndarray, profile: Profile) -> tuple[np.ndarray, np.ndarray]:
    """Speed and turn-rate commands that fly heading ``psi_d`` at ``speed_d`` (B,), via U_I's law."""
    ahead = position + 10.0 * np.stack([np.cos(psi_d), np.sin(psi_d)], axis=-1)
    prof = profile
    _, w_c = inverse_dynamics_cruise(position, psi, v, omega, ahead, np.zeros(len(psi), dtype=bool), prof)
    lim = prof.vehicle
    v_c = v + (lim.tau_v_s / 1.0) * (speed_d - v)
    return np.clip(v_c, lim.v_min_m_s, lim.v_max_m_s), np.clip(w_c, -lim.omega_max_rad_s, lim.omega_max_rad_s)


def _xy(a) -> tuple[float, float]:
    return float(a[0]), float(a[1])


def _command(v_c, w_c, active, kind=None, index=None, direction=None) -> Command:
    B = len(v_c)
    zeros = np.zeros(B, dtype=int)
    return Command(v_m_s=v_c, omega_rad_s=w_c, mode=np.where(active, AVOID, CRUISE), eta=np.where(active, 0.0, 1.0),
                   critical_kind=zeros if kind is None else kind, critical_index=np.full(B, -1) if index is None else index,
                   direction=zeros if direction is None else direction)


def _scan_world(det_ranges: np.ndarray, angles: np.ndarray, position: np.ndarray, psi: np.ndarray):
    """World-frame scan returns (B, K, 2) and a mask of valid returns (B, K); invalid beams sit
    at the vehicle. Only rows with a return are computed (the others are the position)."""
    valid = np.isfinite(det_ranges)
    pts = np.repeat(position[:, None, :], len(angles), axis=1)
    rows = np.flatnonzero(valid.any(axis=1))
    if rows.size:
        a = psi[rows, None] + angles[None, :]
        r = np.where(valid[rows], det_ranges[rows], 0.0)
        pts[rows] = position[rows, None, :] + r[..., None] * np.stack([np.cos(a), np.sin(a)], axis=-1)
    return pts, valid


class Baseline:
    """Common part: the profile, the cruise controller, and the ranges of the last scan.

    The loop hands the scan to ``detect``; the baselines that need every return (not only the
    critical one) get it through ``observe_scan`` (the in-process loop calls it before ``step``)."""

    name = "baseline"

    def __init__(self, profile: Profile):
        self.profile = profile
        self.angles = scan_angles(profile.sensing)
        self.ranges: np.ndarray | None = None

    def observe_scan(self, ranges: np.ndarray) -> None:
        self.ranges = ranges

    def warm_up(self) -> None:
        pass

    def _cruise(self, position, psi, v, omega, waypoint, final):
        return inverse_dynamics_cruise(position, psi, v, omega, waypoint, final, self.profile)

    def _or_cruise(self, active, v_h, w_h, position, psi, v, omega, waypoint, final):
        """The avoidance command (v_h, w_h) where ``active``, U_I toward the waypoint elsewhere;
        both within the vehicle limits."""
        lim = self.profile.vehicle
        v_c, w_c = self._cruise(position, psi, v, omega, waypoint, final)
        return (np.clip(np.where(active, v_h, v_c), lim.v_min_m_s, lim.v_max_m_s),
                np.clip(np.where(active, w_h, w_c), -lim.omega_max_rad_s, lim.omega_max_rad_s))

    def _ranges(self, B: int) -> np.ndarray:
        if self.ranges is None or self.ranges.shape[0] != B:
            return np.full((B, len(self.angles)), np.inf)
        return self.ranges


class CruiseOnly(Baseline):
    """``none``: U_I to the waypoint, no avoidance."""

    name = "none"

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        idle = np.zeros(len(psi), dtype=bool)
        v_c, w_c = self._or_cruise(idle, v, omega, position, psi, v, omega, waypoint, final)
        return _command(v_c, w_c, idle), state


def engaged_intruders(det: Detection, state: GuidanceState, d_m: float, lookahead_s: float,
                      release_factor: float = 1.2):
    """The engagement rule of the cascade: an intruder in view in conflict (eq. 10), held until
    d_c >= release_factor d_m; the resolution direction latched. Returns (engaged (B, N), direction (B, N))."""
    m, res = det.intruder_metrics, det.intruder_resolution
    latched = state.direction != 0
    holding = latched & (m.d_c_m < release_factor * d_m) & (m.tau_s >= 0) & (m.tau_s < lookahead_s)
    engaged = det.intruder_valid & (m.conflict | holding)
    fallback = np.where(det.intruder_rel_bearing_rad > 0, cf.CW, cf.ACW)
    fresh = np.where(res.direction != 0, res.direction, fallback)
    return engaged, np.where(engaged, np.where(latched, state.direction, fresh), 0)


class GeometricResolution(Baseline):
    """``geometric``: fly the eq. 11-13 heading of the nearest engaged intruder, hold speed."""

    name = "geometric"

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        g = self.profile.guidance
        B = len(psi)
        engaged, direction = engaged_intruders(det, state, g.d_m_m, g.lookahead_s, g.release_factor)
        m, res = det.intruder_metrics, det.intruder_resolution
        rng = np.where(engaged, m.range_m, np.inf)
        psi_d = psi.copy()
        speed_d = v.copy()
        has = np.zeros(B, dtype=bool)
        kind, index, dirn = np.zeros(B, dtype=int), np.full(B, -1), np.zeros(B, dtype=int)
        if rng.shape[1]:
            k = np.argmin(rng, axis=1)
            rows = np.arange(B)
            has = np.isfinite(rng[rows, k])
            d = direction[rows, k]
            # infeasible (intruder faster, no solution): turn to that side at the limit
            psi_d = np.where(has, resolution_or_turn_away(res.heading_cw_rad[rows, k], res.heading_acw_rad[rows, k],
                                                          res.feasible_cw[rows, k], res.feasible_acw[rows, k], d, psi),
                             psi_d)
            kind, index, dirn = np.where(has, INTRUDER, NONE), np.where(has, k, -1), np.where(has, d, 0)
        # static: inside the safety boundary, turn toward the free side (90 deg off the obstacle)
        d_s, th_s = det.static_range_m, det.static_bearing_rad
        static = ~has & (d_s <= g.safety_boundary_m) & (np.abs(th_s) <= np.pi / 2)
        side = np.where(det.static_side != 0, det.static_side, np.where(th_s > 0, cf.CW, cf.ACW))
        psi_d = np.where(static, psi + th_s + side * (np.pi / 2), psi_d)
        kind = np.where(static, STATIC, kind)
        active = has | static
        v_h, w_h = heading_command(position, psi, v, omega, psi_d, speed_d, self.profile)
        v_out, w_out = self._or_cruise(active, v_h, w_h, position, psi, v, omega, waypoint, final)
        new_state = GuidanceState(mode=np.where(active, AVOID, CRUISE), direction=direction,
                                  static_direction=np.where(static, side, 0))
        return _command(v_out, w_out, active, kind, index, np.where(static, side, dirn)), new_state


class PotentialField(Baseline):
    """``potential_field``: unit attraction to the waypoint plus repulsion
    k (1/d - 1/d0) / d^2 from every scan return and intruder in view within d0."""

    name = "potential_field"

    def __init__(self, profile: Profile, gain: float = 4.0, influence_m: float | None = None):
        super().__init__(profile)
        self.gain = gain
        self.d0 = influence_m if influence_m is not None else profile.guidance.safety_boundary_m

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        B = len(psi)
        wp = waypoint - position
        force = wp / np.maximum(np.linalg.norm(wp, axis=-1, keepdims=True), 1e-9)
        pts, valid = _scan_world(self._ranges(B), self.angles, position, psi)
        m = det.intruder_metrics
        intr = position[:, None, :] + m.range_m[..., None] * np.stack([np.cos(m.bearing_rad), np.sin(m.bearing_rad)], -1)
        sources = np.concatenate([pts, intr], axis=1)
        ok = np.concatenate([valid, det.intruder_valid], axis=1)
        # only rows with a source in view feel a repulsion (elsewhere it is exactly zero)
        # (and only the sources in view in one of those rows: the others add exact zeros)
        rows = np.flatnonzero(ok.any(axis=1))
        rep = np.zeros((B, 2))
        if rows.size:
            cols = np.flatnonzero(ok[rows].any(axis=0))
            ok_rc = ok[np.ix_(rows, cols)]
            delta = position[rows, None, :] - sources[np.ix_(rows, cols)]
            d = np.maximum(np.linalg.norm(delta, axis=-1), 0.05)
            mag = np.where(ok_rc & (d < self.d0), self.gain * (1.0 / d - 1.0 / self.d0) / d ** 2, 0.0)
            # scan returns are many points of one surface: weight them so an obstacle counts once-ish
            n_scan = np.maximum(valid[rows].sum(axis=1, keepdims=True), 1)
            weight = np.where(cols < valid.shape[1], 1.0 / np.sqrt(n_scan), 1.0)
            rep[rows] = np.sum((mag * weight)[..., None] * delta / d[..., None], axis=1)
        total = force + rep
        active = np.linalg.norm(rep, axis=-1) > 1e-3
        psi_d = np.arctan2(total[:, 1], total[:, 0])
        v_h, w_h = heading_command(position, psi, v, omega, psi_d, np.full(B, self.profile.guidance.cruise_speed_m_s),
                                   self.profile)
        v_out, w_out = self._or_cruise(active, v_h, w_h, position, psi, v, omega, waypoint, final)
        return _command(v_out, w_out, active), GuidanceState(np.where(active, AVOID, CRUISE), state.direction,
                                                              state.static_direction)


class VelocityObstacle(Baseline):
    """``velocity_obstacle``: among ``n_headings`` candidate headings at the current speed, the
    one nearest the waypoint heading whose CPA (eq. 7-9) with every intruder in view and every
    scan return stays >= the separation within the look-ahead; if none, the one with the largest
    worst-case CPA."""

    name = "velocity_obstacle"

    def __init__(self, profile: Profile, n_headings: int = 72, static_stride: int = 5):
        super().__init__(profile)
        self.cand = np.linspace(-np.pi, np.pi, n_headings, endpoint=False)
        self.stride = static_stride

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        g = self.profile.guidance
        B = len(psi)
        pts_all, valid_all = _scan_world(self._ranges(B)[:, ::self.stride], self.angles[::self.stride], position, psi)
        # with nothing in view every candidate is free: not active, the cruise command
        rows = np.flatnonzero(det.intruder_valid.any(axis=1) | valid_all.any(axis=1))
        active = np.zeros(B, dtype=bool)
        v_h, w_h = np.zeros(B), np.zeros(B)
        if rows.size:
            sub = take_rows(det, rows)
            active[rows], v_h[rows], w_h[rows] = self._resolve(sub, pts_all[rows], valid_all[rows], position[rows],
                                                               psi[rows], v[rows], omega[rows], waypoint[rows])
        v_out, w_out = self._or_cruise(active, v_h, w_h, position, psi, v, omega, waypoint, final)
        return _command(v_out, w_out, active), GuidanceState(np.where(active, AVOID, CRUISE), state.direction,
                                                              state.static_direction)

    def _resolve(self, det, pts, valid, position, psi, v, omega, waypoint):
        """The candidate search for the rows given: (active, v_h, w_h)."""
        g = self.profile.guidance
        B = len(psi)
        wp = waypoint - position
        psi_w = np.arctan2(wp[:, 1], wp[:, 0])
        m = det.intruder_metrics
        rel_i = m.range_m[..., None] * np.stack([np.cos(m.bearing_rad), np.sin(m.bearing_rad)], -1)  # (B, N, 2)
        beams = valid.any(axis=0)  # only beams with a return somewhere in the batch
        rel_s, valid = pts[:, beams] - position[:, None, :], valid[:, beams]
        speed = np.maximum(v, self.profile.vehicle.v_min_m_s)
        heading_vec = np.stack([np.cos(psi), np.sin(psi)], -1)
        v_a = (v[:, None] * heading_vec)[:, None, :] - m.v_r  # eq. 3: v_r = v_u - v_a
        cand = psi_w[:, None] + self.cand[None, :]  # (B, C)
        v_c = speed[:, None, None] * np.stack([np.cos(cand), np.sin(cand)], -1)  # (B, C, 2)

        def worst_cpa(rel, v_obj, ok, sep):
            if not compiled.AVAILABLE:  # pragma: no cover
                return self.worst_cpa_reference(v_c, rel, v_obj, ok, sep)
            out = np.empty(v_c.shape[:2])
            f64 = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
            vo_worst_cpa(f64(v_c), f64(rel), f64(v_obj), np.ascontiguousarray(ok, dtype=bool), float(sep),
                         float(g.lookahead_s), out)
            return out

        margin_i = worst_cpa(rel_i, v_a, det.intruder_valid, g.d_m_m)
        margin_s = worst_cpa(rel_s, np.zeros_like(rel_s), valid, g.r_a_m + 0.3)
        margin = np.minimum(margin_i, margin_s)  # (B, C)
        free = margin >= 0
        cost = np.abs(cf.wrap_angle(cand - psi_w[:, None])) + 0.1 * np.abs(cf.wrap_angle(cand - psi[:, None]))
        choice = np.where(free.any(axis=1), np.argmin(np.where(free, cost, np.inf), axis=1), np.argmax(margin, axis=1))
        psi_d = cand[np.arange(B), choice]
        straight = np.argmin(np.abs(self.cand))  # the waypoint heading itself
        active = ~free[:, straight]
        v_h, w_h = heading_command(position, psi, v, omega, psi_d, speed, self.profile)
        return active, v_h, w_h


    def worst_cpa_reference(self, v_c, rel, v_obj, ok, sep):
        """Per candidate (B, C): min over objects in view of the CPA distance within the
        look-ahead, minus ``sep`` (numpy; ``compiled.velocity_obstacle`` runs it)."""
        # relative position obstacle - own, relative velocity own - obstacle, CPA within lookahead
        vr = v_c[:, :, None, :] - v_obj[:, None, :, :]
        r = rel[:, None, :, :]
        vv = np.sum(vr * vr, -1)
        t = np.clip(np.sum(r * vr, -1) / np.maximum(vv, 1e-12), 0.0, self.profile.guidance.lookahead_s)
        dist = np.linalg.norm(r - vr * t[..., None], axis=-1)
        dist = np.where(ok[:, None, :], dist, np.inf)
        return np.min(dist - sep, axis=-1) if dist.shape[-1] else np.full(dist.shape[:2], np.inf)


class Orca(Baseline):
    """``orca``: RVO2's ORCA through ``pyrvo``, as a user would set it up for this UAV: own-ship
    and intruders of radius r_a each (ORCA shares the avoidance between two agents; an intruder
    that does not cooperate leaves half undone, so the combined radius 2 r_a asks for r_a from
    own-ship alone), neighbours within the sensing range, time horizon = the look-ahead, intruders
    in view as agents with their velocities, scan returns (every ``static_stride``-th) as
    stationary agents of radius 0.05 m. ORCA's new velocity is flown as heading and speed
    commands."""

    name = "orca"

    def __init__(self, profile: Profile, static_stride: int = 5, radius_m: float | None = None):
        super().__init__(profile)
        import pyrvo  # optional dependency (requirements.txt); imported only when used
        self._rvo = pyrvo
        self.stride = static_stride
        self.radius = radius_m if radius_m is not None else profile.guidance.r_a_m

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        g, lim = self.profile.guidance, self.profile.vehicle
        B = len(psi)
        m = det.intruder_metrics
        pts, valid = _scan_world(self._ranges(B)[:, ::self.stride], self.angles[::self.stride], position, psi)
        psi_d, speed_d, active = psi.copy(), v.copy(), np.zeros(B, dtype=bool)
        # With no neighbour ORCA returns the preferred velocity (when within the agent's max
        # speed): not active, and the command is the cruise command; skip the simulator there.
        alone = ~(det.intruder_valid.any(axis=1) | valid.any(axis=1)) & (g.cruise_speed_m_s <= lim.v_max_m_s)
        for b in np.flatnonzero(~alone):
            sim = self._rvo.RVOSimulator()
            sim.set_time_step(lim.dt_s)
            sim.set_agent_defaults(self.profile.sensing.range_m, 16, g.lookahead_s, 2.0, self.radius, lim.v_max_m_s,
                                   (0.0, 0.0))
            own_v = v[b] * np.array([np.cos(psi[b]), np.sin(psi[b])])
            me = sim.add_agent(_xy(position[b]))
            sim.set_agent_velocity(me, _xy(own_v))
            wp = waypoint[b] - position[b]
            pref = g.cruise_speed_m_s * wp / max(np.linalg.norm(wp), 1e-9)
            sim.set_agent_pref_velocity(me, _xy(pref))
            for j in np.flatnonzero(det.intruder_valid[b]):
                p_a = position[b] + m.range_m[b, j] * np.array([np.cos(m.bearing_rad[b, j]), np.sin(m.bearing_rad[b, j])])
                v_a = own_v - m.v_r[b, j]
                a = sim.add_agent(_xy(p_a))
                sim.set_agent_velocity(a, _xy(v_a))
                sim.set_agent_pref_velocity(a, _xy(v_a))
                sim.set_agent_radius(a, self.radius)
            for k in np.flatnonzero(valid[b]):
                a = sim.add_agent(_xy(pts[b, k]))
                sim.set_agent_max_speed(a, 0.0)
                sim.set_agent_radius(a, 0.05)
                sim.set_agent_pref_velocity(a, (0.0, 0.0))
            sim.do_step()
            out = sim.get_agent_velocity(me)
            ov = np.array([out.x, out.y])
            speed_d[b] = np.linalg.norm(ov)
            psi_d[b] = np.arctan2(ov[1], ov[0]) if speed_d[b] > 1e-6 else psi[b]
            active[b] = np.linalg.norm(ov - pref) > 0.05
        v_h, w_h = heading_command(position, psi, v, omega, psi_d, speed_d, self.profile)
        v_out, w_out = self._or_cruise(active, v_h, w_h, position, psi, v, omega, waypoint, final)
        return _command(v_out, w_out, active), GuidanceState(np.where(active, AVOID, CRUISE), state.direction,
                                                              state.static_direction)


#: the tuned variant's theta_w scaling, chosen on a 500-encounter set (seed 1) from {1, 2, 3, 5}:
#: 1 -> p_los 0.130, 2 -> 0.100, 3 -> 0.098, 5 -> 0.100 (docs/evaluation.md "Safety")
TUNED_HEADING_GAIN = 3.0


def _tuned(profile: Profile) -> CascadeController:
    return CascadeController.from_config(with_guidance(profile, intruder_resolution="heading",
                                                       intruder_heading_gain=TUNED_HEADING_GAIN))


class BandsResolution:
    """``fuzzy_bands``: the cascade with a bands resolution stage.

    While an intruder is engaged (``engaged_intruders``: the cascade's own rule, eq. 10 with the
    latch), the heading and speed bands of the own-ship against every intruder in view
    (``bands.compute_bands``: the lag- and rate-limited manoeuvre of each candidate over the
    look-ahead, against d_m) are computed and ``bands.choose`` reads off them the conflict-free
    heading nearest the present heading (``prefer="current"``, the default: the smallest
    deviation that is free; ``prefer="waypoint"``: the free heading nearest the waypoint's
    bearing). That heading replaces the eq. 11-13 resolution heading (both directions, feasible)
    in the Detection handed to a heading-mode cascade (``fuzzy_tuned``'s: the PTFLC steers onto it,
    theta_w scaled by ``TUNED_HEADING_GAIN``); the reported direction is the side of that heading.
    The engagement, the choice of critical object and the static-obstacle handling stay the
    cascade's. If no heading is free (``fallback="max_separation"``, the default), the heading
    whose predicted minimum separation is largest is handed over instead and, while the cascade
    serves the intruder, the speed command is the speed band's choice (a free speed nearest the
    present one, else the speed with the largest minimum separation), commanded directly as the
    speed band's manoeuvre does. ``fallback="latest_loss"`` takes the candidates whose loss comes
    latest instead; on a separate 300-encounter set (seed 1) it gave p_los / p_nmac 0.147 / 0.053
    (agile) and 0.540 / 0.153 (paper) against 0.077 / 0.020 and 0.403 / 0.040 with
    ``max_separation``; ``prefer="waypoint"`` gave the same rates as ``current`` there.

    Intruder positions and velocities are taken from the Detection (range, bearing and v_r, as
    ``velocity_obstacle`` and ``orca`` do), so this stage needs the in-process Detection."""

    name = "fuzzy_bands"
    compiled = False  # not the fused cascade kernel: the Monte Carlo flies it stage by stage

    def __init__(self, profile: Profile, prefer: str = "current", fallback: str = "max_separation"):
        if prefer not in ("current", "waypoint"):
            raise ValueError(f"prefer must be current or waypoint, got {prefer!r}")
        self.profile, self.prefer, self.fallback = profile, prefer, fallback
        self.cascade = _tuned(profile)

    def warm_up(self) -> None:
        self.cascade.warm_up()
        compute_bands(np.zeros((1, 2)), np.zeros(1), np.ones(1), np.zeros(1), np.array([[[5.0, 0.0]]]),
                      np.array([[[-1.0, 0.0]]]), np.ones((1, 1), bool), self.profile)

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        return self._step(det, position, psi, v, omega, waypoint, final, state, reference=False)

    def step_reference(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        """``step`` with the numpy references of the bands and the cascade."""
        return self._step(det, position, psi, v, omega, waypoint, final, state, reference=True)

    def _step(self, det, position, psi, v, omega, waypoint, final, state, reference: bool):
        g = self.profile.guidance
        cascade = self.cascade.step_reference if reference else self.cascade.step
        engaged, _ = engaged_intruders(det, state, g.d_m_m, g.lookahead_s, g.release_factor)
        rows = np.flatnonzero(engaged.any(axis=1)) if engaged.shape[1] else np.zeros(0, dtype=int)
        if not rows.size:
            return cascade(det, position, psi, v, omega, waypoint, final, state)
        m = take_rows(det.intruder_metrics, rows)
        ip = position[rows, None, :] + m.range_m[..., None] * np.stack([np.cos(m.bearing_rad),
                                                                        np.sin(m.bearing_rad)], -1)
        own_v = v[rows, None] * np.stack([np.cos(psi[rows]), np.sin(psi[rows])], -1)
        iv = own_v[:, None, :] - m.v_r  # eq. 3: v_r = v_u - v_a
        bands_of = compute_bands_reference if reference else compute_bands
        b = bands_of(position[rows], psi[rows], v[rows], omega[rows], ip, iv, det.intruder_valid[rows], self.profile)
        wp = waypoint[rows] - position[rows]
        ref = psi[rows] if self.prefer == "current" else np.arctan2(wp[:, 1], wp[:, 0])
        ch = choose(b, ref, v[rows], self.fallback)
        # the band heading for every intruder of those rows, both directions, feasible
        res = det.intruder_resolution
        arrays = [a.copy() for a in (res.heading_cw_rad, res.heading_acw_rad, res.feasible_cw, res.feasible_acw,
                                     res.direction, res.heading_rad)]
        side = np.where(cf.wrap_angle(ch.heading_rad - psi[rows]) >= 0, cf.ACW, cf.CW)
        for a, value in zip(arrays, (ch.heading_rad, ch.heading_rad, True, True, side, ch.heading_rad)):
            a[rows] = np.asarray(value)[..., None] if np.ndim(value) else value
        bands_det = replace(det, intruder_resolution=cf.Resolution(*arrays))
        cmd, new_state = cascade(bands_det, position, psi, v, omega, waypoint, final, state)
        # no free heading: the speed band's choice, where the cascade serves the intruder
        blocked = ~ch.heading_free & (cmd.critical_kind[rows] == INTRUDER)
        if blocked.any():
            lim = self.profile.vehicle
            v_c = cmd.v_m_s.copy()
            v_c[rows[blocked]] = np.clip(ch.speed_m_s[blocked], lim.v_min_m_s, lim.v_max_m_s)
            cmd = replace(cmd, v_m_s=v_c)
        return cmd, new_state


#: ``fuzzy_manoeuvre``'s profiles: ``<profile>_manoeuvre`` (config/profiles), the guidance chosen by
#: ``python -m uav_fuzzy_sim.study`` for that profile (docs/evaluation.md "Beating ORCA")
MANOEUVRE_SUFFIX = "_manoeuvre"


def _manoeuvre(profile: Profile) -> CascadeController:
    """``fuzzy_manoeuvre``: the cascade with the ``manoeuvre`` resolution and the guidance the study
    chose for this profile (``<name>_manoeuvre.yaml``); a profile that already selects the
    ``manoeuvre`` resolution (or is a ``*_manoeuvre`` profile) is flown as it is. The cruise speed stays the given profile's (the
    Monte Carlo sets it to the encounter set's)."""
    if profile.guidance.intruder_resolution == "manoeuvre" or profile.name.endswith(MANOEUVRE_SUFFIX):
        return CascadeController.from_config(profile)
    from .profile import load_profile
    tuned = load_profile(profile.name + MANOEUVRE_SUFFIX)
    # the turn and lag limits and the sensor the guidance was tuned for (the speed range may differ:
    # an equipped intruder's stack has its own, encounters.intruder_stack)
    keys = ("omega_max_deg_s", "tau_v_s", "tau_theta_s", "a_max_m_s2", "dt_s")
    if any(getattr(tuned.vehicle, k) != getattr(profile.vehicle, k) for k in keys) or tuned.sensing != profile.sensing:
        raise ValueError(f"fuzzy_manoeuvre: {profile.name}{MANOEUVRE_SUFFIX} has another turn rate, lag or sensor "
                         f"than {profile.name}: its guidance was tuned for those")
    own = with_cruise_speed(replace(profile, guidance=tuned.guidance, alerts=tuned.alerts), profile.guidance.cruise_speed_m_s)
    return CascadeController.from_config(own)


CONTROLLERS: dict[str, Callable[[Profile], object]] = {
    "fuzzy": lambda p: CascadeController.from_config(p),
    "fuzzy_tuned": _tuned,
    "none": CruiseOnly,
    "geometric": GeometricResolution,
    "potential_field": PotentialField,
    "velocity_obstacle": VelocityObstacle,
    "orca": Orca,
    "fuzzy_bands": BandsResolution,
    "fuzzy_manoeuvre": _manoeuvre,
}


def make_controller(name: str, profile: Profile):
    """A resolution stage by name (``CONTROLLERS``); ValueError naming the choices otherwise."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    return CONTROLLERS[name](profile)

"""The ``manoeuvre`` resolution (``manoeuvre.plan_reference``) for one vehicle, compiled: every
candidate flown by ``compiled.bands.fly_row`` (the rate limit, the lags, the deadbeat capture),
the selection in the same order and with the same ties as the numpy reference."""
from __future__ import annotations

import math

import numpy as np

from . import kernel
from .bands import N_PARAMS as N_FLY, P_V_MAX, P_V_MIN, fly_row
from .detection import wrap

# indices into ``manoeuvre.plan_vector``: the fly_row vector (compiled.bands) first, then these
(Q_STEPS, Q_HSTEP, Q_NOFF, Q_SPEED, Q_SENSE, Q_PREFER, Q_CRUISE, Q_SPEED_COST, N_PLAN) = range(N_FLY, N_FLY + 9)


@kernel
def intruder_states(px, py, psi, v, valid, rng, rel_bearing, v_r, ip, iv):
    """Intruder positions and velocities (map) from the detection: range and bearing relative to
    the heading, v_r = v_u - v_a (eq. 3)."""
    vx, vy = v * math.cos(psi), v * math.sin(psi)
    for n in range(rng.shape[0]):
        b = psi + rel_bearing[n]
        r = rng[n] if valid[n] else 0.0
        ip[n, 0], ip[n, 1] = px + r * math.cos(b), py + r * math.sin(b)
        iv[n, 0], iv[n, 1] = vx - v_r[n, 0], vy - v_r[n, 1]


@kernel
def plan_row(px, py, psi, v, omega, wx, wy, valid, ip, iv, side, q):
    """(heading offset from psi (rad), speed command (m/s), free): the candidate the
    ``manoeuvre`` resolution takes (``manoeuvre.plan_reference``'s rule)."""
    steps, hstep, K = int(q[Q_STEPS]), q[Q_HSTEP], int(q[Q_NOFF])
    v_min, v_max = q[P_V_MIN], q[P_V_MAX]
    ref = wrap(math.atan2(wy - py, wx - px) - psi) if q[Q_PREFER] > 0 else 0.0
    v_hold = min(max(v, v_min), v_max)
    best_cost, best_off, best_v = np.inf, 0.0, v_hold
    sep, sep_off, sep_v = -np.inf, 0.0, v_hold
    stages = 2 if q[Q_SPEED] > 0 else 1
    for stage in range(stages):
        n_speeds = 1 if stage == 0 else 2
        for s in range(n_speeds):
            v_cmd = v_hold if stage == 0 else (v_min if s == 0 else v_max)
            for j in range(-K, K + 1):
                off = j * hstep
                if off >= math.pi - 1e-9:  # +180 is -180 (taken, to the right)
                    continue
                if q[Q_SENSE] == 0 and side != 0 and off * side < 0:
                    continue
                t_los, d_min, _, _ = fly_row(px, py, psi, v, omega, psi + off, v_cmd, ip, iv, valid, steps, q)
                if t_los == np.inf:
                    cost = abs(wrap(off - ref)) + (0.0 if stage == 0 else q[Q_SPEED_COST] * abs(v_cmd - v_hold))
                    if cost < best_cost:
                        best_cost, best_off, best_v = cost, off, v_cmd
                if d_min > sep:
                    sep, sep_off, sep_v = d_min, off, v_cmd
        if best_cost < np.inf and q[Q_SPEED] < 2:  # when_needed: speeds only if no heading is free
            break
    if best_cost < np.inf:
        return best_off, best_v, True
    return sep_off, sep_v, False


@kernel
def path_clear(px, py, psi, v, omega, wx, wy, valid, ip, iv, q):
    """Whether the manoeuvre back to the waypoint (its bearing, the cruise speed) keeps d_m from
    every intruder in view over the horizon (the ``clear_path`` release rule)."""
    target = psi + wrap(math.atan2(wy - py, wx - px) - psi)
    t_los, _, _, _ = fly_row(px, py, psi, v, omega, target, q[Q_CRUISE], ip, iv, valid, int(q[Q_STEPS]), q)
    return t_los == np.inf

"""``geometric``: the eq. 11-13 resolution heading of the engaged intruder commanded directly."""
from __future__ import annotations

import numpy as np

from .. import conflict as cf
from ..guidance import AVOID, CRUISE, INTRUDER, NONE, STATIC, GuidanceState, resolution_or_turn_away
from ..perception import Detection
from .base import Baseline, _command, heading_command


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

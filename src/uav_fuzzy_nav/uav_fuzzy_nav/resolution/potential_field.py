"""``potential_field``: attraction to the waypoint, repulsion from every return and intruder in view (Khatib)."""
from __future__ import annotations

import numpy as np

from ..guidance import AVOID, CRUISE, GuidanceState
from ..perception import Detection
from ..profile import Profile
from .base import Baseline, _command, _scan_world, heading_command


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

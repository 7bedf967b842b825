"""``velocity_obstacle``: the heading nearest the waypoint whose straight-line CPA with everything
in view keeps the separation."""
from __future__ import annotations

import numpy as np

from .. import compiled
from .. import conflict as cf
from ..compiled.velocity_obstacle import worst_cpa as vo_worst_cpa
from ..guidance import AVOID, CRUISE, GuidanceState
from ..perception import Detection, take_rows
from ..profile import Profile
from .base import Baseline, _command, _scan_world, heading_command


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

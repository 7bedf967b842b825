"""``fuzzy_bands``: the tuned cascade steering onto a heading read off the kinematic bands."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import conflict as cf
from ..guidance import INTRUDER, GuidanceState
from ..bands import OPPOSITE_TOL_RAD, choose, compute_bands, compute_bands_reference
from ..perception import Detection, take_rows
from ..profile import Profile
from .cascade import _tuned
from .geometric import engaged_intruders


#: how far short of the opposite heading, on the left, the heading handed over is when only the left turn clears
LEFT_OF_OPPOSITE_RAD = 1e-6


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
    kernel = None

    def __init__(self, profile: Profile, prefer: str = "current", fallback: str = "max_separation"):
        if prefer not in ("current", "waypoint"):
            raise ValueError(f"prefer must be current or waypoint, got {prefer!r}")
        self.profile, self.prefer, self.fallback = profile, prefer, fallback
        self.cascade = _tuned(profile)

    def observe_scan(self, ranges: np.ndarray) -> None:
        """The cascade's ``detect`` has what it needs: nothing to keep."""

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
        # the opposite heading reached clear only by the left turn: hand over a heading just short
        # of it on the left, so that the PTFLC (which turns the shorter way, right at exactly pi) turns left
        opposite = np.abs(np.abs(cf.wrap_angle(ch.heading_rad - psi[rows])) - np.pi) <= OPPOSITE_TOL_RAD
        ch = replace(ch, heading_rad=np.where(opposite & b.opposite_left, psi[rows] + np.pi - LEFT_OF_OPPOSITE_RAD,
                                              ch.heading_rad))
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

"""The baselines' common part: U_I's heading law for a desired heading and speed, the scan in
world coordinates, ``Baseline``."""
from __future__ import annotations

import numpy as np

from ..guidance import AVOID, CRUISE, Command, GuidanceState, inverse_dynamics_cruise
from ..perception import Detection, scan_angles
from ..profile import Profile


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
    compiled = False  # no fused kernel: the loops and the Monte Carlo fly it stage by stage
    kernel = None

    def __init__(self, profile: Profile):
        self.profile = profile
        self.angles = scan_angles(profile.sensing)
        self.ranges: np.ndarray | None = None

    def observe_scan(self, ranges: np.ndarray) -> None:
        self.ranges = ranges

    def warm_up(self) -> None:
        pass

    def step_reference(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        """No compiled part of its own: ``step``."""
        return self.step(det, position, psi, v, omega, waypoint, final, state)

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

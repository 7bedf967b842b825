"""Waypoint sequencing with abort of hazardous waypoints, batched over B vehicles.

A waypoint is *reached* when the UAV is within ``waypoint_radius_m`` of it. It is *aborted*
(the paper's scenario 3, "aborting certain flight submissions if the waypoint lies at a
hazardous [position]") when any sensed obstacle point lies within ``abort_radius_m`` of
it: the waypoint is inside an obstacle's safety boundary and cannot be reached with
separation. The next waypoint then becomes active.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import compiled
from .compiled.mission import advance_batch

PENDING, REACHED, ABORTED = 0, 1, 2


@dataclass(frozen=True)
class MissionState:
    """status (B, W): PENDING/REACHED/ABORTED per waypoint; active (B,) index (W when done)."""

    waypoints: np.ndarray  # (B, W, 2)
    status: np.ndarray
    active: np.ndarray

    @classmethod
    def start(cls, waypoints: np.ndarray, batch: int = 1) -> "MissionState":
        wps = np.asarray(waypoints, dtype=float)
        if wps.ndim == 2:
            wps = np.broadcast_to(wps, (batch,) + wps.shape).copy()
        if wps.shape[1] == 0:
            raise ValueError("a mission needs at least one waypoint")
        return cls(wps, np.zeros(wps.shape[:2], dtype=int), np.zeros(wps.shape[0], dtype=int))

    @property
    def done(self) -> np.ndarray:
        return self.active >= self.waypoints.shape[1]

    def active_waypoint(self) -> np.ndarray:
        """(B, 2): the active waypoint (the last one once done)."""
        idx = np.minimum(self.active, self.waypoints.shape[1] - 1)
        return self.waypoints[np.arange(len(idx)), idx]

    def is_final(self) -> np.ndarray:
        return self.active >= self.waypoints.shape[1] - 1


def advance_scan(mission: MissionState, position: np.ndarray, psi: np.ndarray, angles: np.ndarray,
                 ranges: np.ndarray, waypoint_radius_m: float,
                 abort_radius_m: float) -> tuple[MissionState, np.ndarray, np.ndarray]:
    """``advance`` with the obstacle points given as the scan itself (B, K) at (position, psi),
    compiled (``compiled.mission``); the same result as ``advance(..., scan_points(...))``."""
    if not compiled.AVAILABLE:  # pragma: no cover
        from .perception import scan_points
        return advance(mission, position, scan_points(position, psi, angles, ranges), waypoint_radius_m,
                       abort_radius_m)
    status = np.array(mission.status, dtype=np.int64, order="C")
    active = np.array(mission.active, dtype=np.int64, order="C")
    B = len(active)
    reached, aborted = np.empty(B, dtype=bool), np.empty(B, dtype=bool)
    advance_batch(np.ascontiguousarray(mission.waypoints, dtype=float), status, active,
                  np.ascontiguousarray(position, dtype=float), np.ascontiguousarray(psi, dtype=float),
                  np.ascontiguousarray(angles, dtype=float), np.ascontiguousarray(ranges, dtype=float),
                  float(waypoint_radius_m), float(abort_radius_m), reached, aborted)
    return MissionState(mission.waypoints, status, active), reached, aborted


def advance(mission: MissionState, position: np.ndarray, obstacle_points: np.ndarray,
            waypoint_radius_m: float, abort_radius_m: float) -> tuple[MissionState, np.ndarray, np.ndarray]:
    """Mark the active waypoint reached or aborted and move on (at most one per call).

    Parameters
    ----------
    position : ndarray (B, 2)
    obstacle_points : ndarray (B, K, 2)
        Sensed obstacle points (NaN for beams without return).

    Returns
    -------
    mission, reached, aborted : the new state and (B,) masks of this call's events.
    """
    wp = mission.active_waypoint()
    live = ~mission.done
    reached = live & (np.linalg.norm(position - wp, axis=-1) <= waypoint_radius_m)
    if obstacle_points.shape[1]:
        d = np.linalg.norm(obstacle_points - wp[:, None, :], axis=-1)
        near = np.nanmin(np.where(np.isnan(d), np.inf, d), axis=1)
    else:
        near = np.full(len(wp), np.inf)
    aborted = live & ~reached & (near <= abort_radius_m)
    status = mission.status.copy()
    rows = np.flatnonzero(reached | aborted)
    status[rows, mission.active[rows]] = np.where(reached[rows], REACHED, ABORTED)
    active = mission.active + (reached | aborted)
    return MissionState(mission.waypoints, status, active), reached, aborted

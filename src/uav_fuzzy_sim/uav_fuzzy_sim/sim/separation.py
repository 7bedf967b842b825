"""Separation and collision: the one rule every evaluation applies to the simulator's truth.

Separation to a static obstacle is the signed distance to its boundary (negative inside; an
obstacle is a prism of every height); to an intruder or another vehicle, the distance between
centres, in 3-D where altitudes are known (equal altitudes: the horizontal distance, bit for bit). A loss of separation is a separation
below r_a; a **collision** is a static separation <= 0, or a centre distance below the other
object's collision radius (docs/architecture.md "Conventions"). The metrics of both runners, the
sim's truth file and the multi-UAV metrics call these; the Monte Carlo kernel mirrors them.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from uav_fuzzy_nav.profile import Profile


def well_clear_m(profile: "Profile") -> float:
    """The well-clear volume (loss of well clear: the LoWC ratio, alerting performance): a
    horizontal distance, the detector's own protected separation ``d_m`` (eq. 10; 3 m in both
    profiles), beside NMAC (0.5 m) and LoS (r_a, 1.7 m). Planar, with no time (tau_mod) term: a
    cylinder, not DO-365's volume scaled down."""
    return profile.guidance.d_m_m


def min_separation(static_m: np.ndarray, centre_m: np.ndarray) -> np.ndarray:
    """The smallest separation over the last axis of both (inf with no object)."""
    return np.minimum(static_m.min(axis=-1, initial=np.inf), centre_m.min(axis=-1, initial=np.inf))


def inside_static(static_m: np.ndarray) -> np.ndarray:
    """Inside (or on) a static obstacle, over the last axis."""
    return (static_m <= 0).any(axis=-1)


def within_radius(centre_m: np.ndarray, radius_m: np.ndarray) -> np.ndarray:
    """Closer to an object's centre than its collision radius (``radius_m`` broadcast against
    ``centre_m``), over the last axis."""
    return (centre_m < radius_m).any(axis=-1)


def collided(static_m: np.ndarray, centre_m: np.ndarray, radius_m: np.ndarray) -> np.ndarray:
    """The collision rule: ``inside_static`` or ``within_radius``."""
    return inside_static(static_m) | within_radius(centre_m, radius_m)


def centre_separation(own_xy: np.ndarray, others_xy: np.ndarray) -> np.ndarray:
    """Centre distances from ``own_xy`` (..., 2) to ``others_xy`` (..., N, 2): (..., N)."""
    return np.linalg.norm(others_xy - own_xy[..., None, :], axis=-1)


def centre_separation_3d(horizontal_m: np.ndarray, dz_m: np.ndarray) -> np.ndarray:
    """The centre distance from the horizontal one and the altitude difference: hypot, so that
    dz = 0 returns the horizontal distance exactly."""
    return np.hypot(horizontal_m, dz_m)

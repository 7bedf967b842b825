"""The local frame: metres about a stated geodetic origin (WGS84, pymap3d).

* **East, north** come from ``geodetic2enu`` (through ECEF, so the antimeridian is no edge).
* **z is height above the origin's altitude** (``alt - origin.alt``), along each aircraft's own
  vertical, not ENU's "up" of the tangent plane: two aircraft at one altitude are at one z at
  any distance (ENU's up would put a co-altitude aircraft 10 km away 7.8 m lower, by the
  earth's curvature), which is what a vertical separation test needs.
* **Velocities** are given in each aircraft's own axes (course over ground, ground speed,
  vertical rate). The horizontal part is rotated into the origin's east-north axes through
  ECEF (``enu2uvw`` at the aircraft, ``uvw2enu`` at the origin): far from the origin, and near
  a pole where "north" turns quickly, the two sets of axes differ. The vertical rate is z's
  rate as it is. At a pole itself the course is taken against the meridian of the reported
  longitude (pymap3d's local frame there).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d


@dataclass(frozen=True)
class LocalOrigin:
    """The origin of the local ENU frame. ``alt_m`` is in the datum of the traffic altitudes
    (above mean sea level for ADS-B): a GPS fix gives height above the WGS84 ellipsoid, so
    :meth:`from_fix` subtracts the geoid separation there (a parameter; 0 says "the same")."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def __post_init__(self) -> None:
        for name in ("lat_deg", "lon_deg", "alt_m"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"LocalOrigin.{name}: must be finite, got {getattr(self, name)}")
        if not -90.0 <= self.lat_deg <= 90.0:
            raise ValueError(f"LocalOrigin.lat_deg: must be within [-90, 90], got {self.lat_deg}")

    @staticmethod
    def from_fix(lat_deg: float, lon_deg: float, ellipsoid_height_m: float,
                 geoid_separation_m: float = 0.0) -> "LocalOrigin":
        """From a GPS fix (``sensor_msgs/NavSatFix``: height above the ellipsoid)."""
        return LocalOrigin(lat_deg, lon_deg, ellipsoid_height_m - geoid_separation_m)

    def enu_position(self, lat_deg, lon_deg, alt_m) -> np.ndarray:
        """(n, 3): east and north metres, and height above the origin's altitude."""
        lat, lon, alt = (np.atleast_1d(np.asarray(a, float)) for a in (lat_deg, lon_deg, alt_m))
        e, n, _ = pymap3d.geodetic2enu(lat, lon, alt, self.lat_deg, self.lon_deg, self.alt_m)
        return np.stack([np.atleast_1d(e), np.atleast_1d(n), alt - self.alt_m], axis=1)

    def geodetic_of(self, east_m, north_m, z_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The inverse of ``enu_position`` (what a simulated transponder reports): latitude and
        longitude of the tangent-plane point (east, north), altitude the origin's plus z. Read back
        by ``enu_position`` to within east x z / R (under a millimetre for 100 m at 100 m)."""
        e, n, z = (np.atleast_1d(np.asarray(a, float)) for a in (east_m, north_m, z_m))
        lat, lon, _ = pymap3d.enu2geodetic(e, n, np.zeros_like(e), self.lat_deg, self.lon_deg, self.alt_m)
        return np.atleast_1d(lat), np.atleast_1d(lon), self.alt_m + z

    def enu_velocity(self, lat_deg, lon_deg, course_rad, ground_speed_m_s, vertical_rate_m_s) -> np.ndarray:
        """(n, 3) velocity: east and north in the origin's axes, from each aircraft's course over
        ground (clockwise from its north) and ground speed; z's rate, the vertical rate (up)."""
        lat, lon, course, gs, vz = (np.atleast_1d(np.asarray(a, float))
                                    for a in (lat_deg, lon_deg, course_rad, ground_speed_m_s, vertical_rate_m_s))
        u, v, w = pymap3d.enu2uvw(gs * np.sin(course), gs * np.cos(course), np.zeros_like(gs), lat, lon)
        e, n, _ = pymap3d.uvw2enu(u, v, w, self.lat_deg, self.lon_deg)
        return np.stack([np.atleast_1d(e), np.atleast_1d(n), vz], axis=1)

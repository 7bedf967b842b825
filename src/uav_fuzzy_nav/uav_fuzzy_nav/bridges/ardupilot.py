"""ArduPilot's native ROS 2 (DDS) interface, as ``libraries/AP_DDS`` publishes it
(ArduPilot/ardupilot, ``AP_DDS_Topic_Table.h`` and ``AP_DDS_Client.cpp``; read at commit 003e46bb):

* ``/ap/pose/filtered`` (``geometry_msgs/PoseStamped``, best effort, keep last 5): position in
  ENU metres relative to **home** (``get_relative_position_NED_home`` with x and y swapped and z
  negated), orientation ENU/FLU; ``header.frame_id`` is ``base_link`` although the pose is in
  the local world frame.
* ``/ap/twist/filtered`` (``geometry_msgs/TwistStamped``, best effort, keep last 5): **linear
  velocity in ENU** (the earth frame: ``get_velocity_NED`` swapped and negated), angular
  velocity in the **body** frame FLU (the gyro with y and z negated); ``frame_id`` ``base_link``.
* ``/ap/navsat`` (``sensor_msgs/NavSatFix``, best effort, keep last 5): ``altitude`` is
  ArduPilot's ``Location`` in the ABSOLUTE frame, i.e. **above mean sea level** (not the
  ellipsoid height NavSatFix's definition asks for); ``status`` -1 without a fix, 0 with.
* ``/ap/cmd_vel`` (``geometry_msgs/TwistStamped``, read best effort, keep last 5;
  ``AP_DDS_ExternalControl.cpp``): with ``frame_id`` ``base_link`` the linear velocity is in the
  body frame FLU (ArduPilot rotates it to the earth frame with its attitude) and ``angular.z``
  is the yaw rate, counter-clockwise positive; with ``map`` the linear velocity is ENU. Any
  other frame is ignored by ArduPilot.

Our nodes take ``nav_msgs/Odometry`` (pose in the world frame, twist in the body frame) and
publish a body-frame ``Twist`` (``linear.x`` speed, ``angular.z`` turn rate, left positive).
"""
from __future__ import annotations

import math

import pymap3d

from ..traffic import LocalOrigin

BASE_LINK = "base_link"  # AP_DDS_Frames.h BASE_LINK_FRAME_ID
MAP = "map"  # AP_DDS_Frames.h MAP_FRAME


def yaw_of(qx: float, qy: float, qz: float, qw: float) -> float:
    """Heading (rad, ENU: 0 east, counter-clockwise) of an ENU/FLU orientation."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def body_velocity(v_east: float, v_north: float, v_up: float, yaw_rad: float) -> tuple[float, float, float]:
    """ArduPilot's earth-frame (ENU) velocity in the level body axes (forward, left, up) at
    heading ``yaw_rad``: what an Odometry twist holds."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * v_east + s * v_north, -s * v_east + c * v_north, v_up


def command_twist(v_m_s: float, omega_rad_s: float, climb_m_s: float = 0.0) -> tuple[tuple[float, float, float],
                                                                                    tuple[float, float, float], str]:
    """Our command (speed along the heading, turn rate left positive, climb rate) as ArduPilot's
    ``cmd_vel`` reads it: (linear, angular, frame_id) in ``base_link``, FLU."""
    return (float(v_m_s), 0.0, float(climb_m_s)), (0.0, 0.0, float(omega_rad_s)), BASE_LINK


def home_origin(lat_deg: float, lon_deg: float, alt_amsl_m: float, east_m: float, north_m: float,
                up_m: float) -> LocalOrigin:
    """The geodetic position of the pose frame's origin (home), from a fix and the pose at the
    same time: the point whose local frame (as :class:`LocalOrigin` defines it: WGS84 east and
    north, height above it) puts the fix at the pose. Altitude above mean sea level, as
    ArduPilot's NavSatFix gives it (the traffic's datum too). Solved by fixed-point iteration
    (a first guess in the vehicle's own tangent frame is off by d^2 / R: 3 mm at 130 m)."""
    for name, v in (("lat_deg", lat_deg), ("lon_deg", lon_deg), ("alt_amsl_m", alt_amsl_m), ("east_m", east_m),
                    ("north_m", north_m), ("up_m", up_m)):
        if not math.isfinite(v):
            raise ValueError(f"{name} {v} is not finite")
    lat, lon, _ = pymap3d.enu2geodetic(-east_m, -north_m, 0.0, lat_deg, lon_deg, alt_amsl_m)
    origin = LocalOrigin(float(lat), float(lon), alt_amsl_m - up_m)
    for _ in range(5):
        p = origin.enu_position(lat_deg, lon_deg, alt_amsl_m)[0]
        de, dn = float(p[0]) - east_m, float(p[1]) - north_m
        if math.hypot(de, dn) < 1e-6:
            break
        lat, lon, _ = pymap3d.enu2geodetic(de, dn, 0.0, origin.lat_deg, origin.lon_deg, origin.alt_m)
        origin = LocalOrigin(float(lat), float(lon), origin.alt_m)
    return origin


def origin_moved_m(a: LocalOrigin, b: LocalOrigin) -> float:
    """Distance between two origins (m)."""
    e, n, u = pymap3d.geodetic2enu(b.lat_deg, b.lon_deg, b.alt_m, a.lat_deg, a.lon_deg, a.alt_m)
    return float(math.sqrt(float(e) ** 2 + float(n) ** 2 + float(u) ** 2))

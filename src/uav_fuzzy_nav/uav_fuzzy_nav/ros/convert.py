"""Message <-> core conversions. Pure functions; every decoder validates and raises
``MessageError`` (with what is wrong) instead of letting a malformed message reach the core.

Wire formats (docs/ros-interface.md "Topics"): the two point clouds' layout and row bounds live in
``uav_fuzzy_nav.wire`` (one contract for encoders and decoders).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import LaserScan, PointCloud2, PointField

from ..wire import (BANDS_BOUNDS, BANDS_FIELDS, CONFLICT_BOUNDS, CONFLICT_FIELDS, INTRUDER_BOUNDS,  # noqa: F401
                    INTRUDER_FIELDS, MAX_POSITION_M, MAX_SPEED_M_S, MAX_TURN_RATE_RAD_S, Layout, WireError, decode,
                    TRAFFIC_FIELDS, encode, valid_rows)


class MessageError(ValueError):
    """A message that cannot be used (malformed, non-finite, wrong frame...)."""


@dataclass(frozen=True)
class Frames:
    """The frames a node accepts: its ``map_frame``, ``odom_frame`` and ``base_frame`` parameters.

    Positions (odometry pose, intruders, conflicts, mission) may be in ``map`` or ``odom``
    (REP 105), but all in the one frame the odometry is in: there is no tf here to transform
    between them. The scan and the odometry's twist are in ``base``. An empty frame_id means
    "the expected one"."""

    map: str = "map"
    odom: str = "odom"
    base: str = "base_link"
    #: the scan's frame when it is not ``base`` (a ``laser`` frame): taken as coincident with
    #: ``base`` (mounted at its origin, aligned with it); "" = ``base`` only
    scan: str = ""

    def world(self, kind: str, frame: str, current: str | None = None) -> str:
        """The position frame of a message of ``kind``, checked (``current``: the odometry's)."""
        if not frame:
            return current or self.map
        if frame not in (self.map, self.odom):
            raise MessageError(f"{kind} must be in frame {self.map!r} or {self.odom!r}, got {frame!r}")
        if current is not None and frame != current:
            raise MessageError(f"{kind} is in frame {frame!r} but the odometry in {current!r}: no transform "
                               f"between them here (publish both in one frame)")
        return frame

    def body(self, kind: str, frame: str) -> None:
        if frame not in (self.base, ""):
            raise MessageError(f"{kind} must be in frame {self.base!r}, got {frame!r}")

    def sensor(self, kind: str, frame: str) -> None:
        """The scan: in ``scan`` (when set) or ``base``."""
        if frame not in (self.base, self.scan or self.base, ""):
            raise MessageError(f"{kind} must be in frame {self.scan or self.base!r}, got {frame!r} (set scan_frame)")


FRAMES = Frames()


def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int) -> Time:
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation about +z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def odometry(stamp: Time, x: float, y: float, psi: float, v: float, omega: float,
             frame: str = "map", child: str = "base_link") -> Odometry:
    """Own-ship state: pose in ``map``, twist in ``base_link`` (linear.x = v, angular.z = omega)."""
    msg = Odometry()
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, frame, child
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(float(psi))
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(v), float(omega)
    return msg


def odometry_state(msg: Odometry, frames: Frames = FRAMES) -> tuple[float, float, float, float, float]:
    """(x, y, psi, v, omega) from an Odometry (pose in map or odom, twist in base); speed from
    the twist's planar norm."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    t = msg.twist.twist
    vals = (p.x, p.y, q.x, q.y, q.z, q.w, t.linear.x, t.linear.y, t.angular.z)
    frames.world("odometry", msg.header.frame_id)
    frames.body("odometry child", msg.child_frame_id)
    if not all(math.isfinite(v) for v in vals):
        raise MessageError("odometry has non-finite values")
    if max(abs(p.x), abs(p.y)) > MAX_POSITION_M or math.hypot(t.linear.x, t.linear.y) > MAX_SPEED_M_S \
            or abs(t.angular.z) > MAX_TURN_RATE_RAD_S:
        raise MessageError("odometry is implausible (position, speed or turn rate beyond the sanity bounds)")
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if not 0.5 < norm < 1.5:
        raise MessageError(f"odometry orientation is not a unit quaternion (norm {norm:.3g})")
    psi = quaternion_to_yaw(q.x / norm, q.y / norm, q.z / norm, q.w / norm)
    return p.x, p.y, psi, math.hypot(t.linear.x, t.linear.y), t.angular.z


def odometry_vertical(msg: Odometry) -> tuple[float, float]:
    """(z, vz): the own-ship's altitude (m, the pose's frame, z up) and climb rate (m/s): the
    twist's linear velocity (in the child frame, REP 105) rotated into the pose's frame by the
    orientation, its z. For the vehicles that do not say (a planar stack: z 0, linear.z 0) both 0."""
    p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear
    if not all(math.isfinite(v) for v in (p.z, t.x, t.y, t.z, q.x, q.y, q.z, q.w)):
        raise MessageError("odometry has a non-finite z or twist")
    if abs(p.z) > MAX_POSITION_M or abs(t.z) > MAX_SPEED_M_S:
        raise MessageError("odometry is implausible (altitude or climb rate beyond the sanity bounds)")
    n2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w
    if not 0.25 < n2 < 2.25:
        raise MessageError("odometry orientation is not a unit quaternion")
    x, y, z, w = q.x, q.y, q.z, q.w
    # the third row of the rotation matrix of q (normalised by n2)
    vz = (2.0 * (x * z - w * y) * t.x + 2.0 * (y * z + w * x) * t.y + (w * w - x * x - y * y + z * z) * t.z) / n2
    return float(p.z), float(vz)


def laser_scan(stamp: Time, angles: np.ndarray, ranges: np.ndarray, range_max: float,
               frame: str = "base_link") -> LaserScan:
    msg = LaserScan()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.angle_min, msg.angle_max = float(angles[0]), float(angles[-1])
    msg.angle_increment = float((angles[-1] - angles[0]) / (len(angles) - 1))
    msg.range_min, msg.range_max = 0.0, float(range_max)
    msg.ranges = np.asarray(ranges, dtype=np.float32).tolist()
    return msg


def scan_ranges(msg: LaserScan, expected_angles: np.ndarray, frames: Frames = FRAMES) -> np.ndarray:
    """Ranges as float64 with inf for no return (REP 117: NaN, inf or > range_max).

    The scan's geometry is validated: finite angles, a positive finite ``angle_increment``
    that spans ``angle_min..angle_max`` in ``len(ranges) - 1`` steps, ``0 <= range_min <
    range_max`` (finite), and the beams of the configured field of regard.
    """
    frames.sensor("scan", msg.header.frame_id)
    a0, a1, inc = msg.angle_min, msg.angle_max, msg.angle_increment
    if not all(math.isfinite(v) for v in (a0, a1, inc, msg.range_min, msg.range_max)):
        raise MessageError("scan geometry (angles, increment, range limits) has non-finite values")
    if not inc > 0.0:
        raise MessageError(f"scan angle_increment must be > 0, got {inc!r}")
    if not 0.0 <= msg.range_min < msg.range_max:
        raise MessageError(f"scan needs 0 <= range_min < range_max, got {msg.range_min!r}, {msg.range_max!r}")
    r = np.asarray(msg.ranges, dtype=np.float64)
    if len(r) != len(expected_angles):
        raise MessageError(f"scan has {len(r)} ranges, expected {len(expected_angles)} for the field of regard")
    if abs(a0 + inc * (len(r) - 1) - a1) > 1e-4:
        raise MessageError("scan angle_min + angle_increment x (n - 1) does not reach angle_max")
    if abs(a0 - expected_angles[0]) > 1e-4 or abs(a1 - expected_angles[-1]) > 1e-4:
        raise MessageError("scan angles do not match the 270 deg field of regard")
    bad = ~np.isfinite(r) | (r > msg.range_max) | (r < msg.range_min)
    return np.where(bad, np.inf, r)


def _cloud(stamp: Time, frame: str, names: tuple[str, ...], rows: np.ndarray) -> PointCloud2:
    fields, step, data = encode(rows, names)
    msg = PointCloud2()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.height, msg.width = 1, len(data) // step
    msg.fields = [PointField(name=n, offset=o, datatype=d, count=c) for n, o, d, c in fields]
    msg.is_bigendian, msg.point_step = False, step
    msg.row_step, msg.is_dense = step * msg.width, True
    msg.data = data
    return msg


def layout_of(msg: PointCloud2) -> Layout:
    return Layout(tuple((f.name, int(f.offset), int(f.datatype), int(f.count)) for f in msg.fields),
                  int(msg.point_step), int(msg.row_step), int(msg.width), int(msg.height), bool(msg.is_bigendian),
                  len(msg.data))


def _uncloud(msg: PointCloud2, names: tuple[str, ...]) -> np.ndarray:
    """(N, len(names)) float64; a layout that does not match the contract raises MessageError."""
    try:
        return decode(layout_of(msg), bytes(msg.data), names)
    except WireError as exc:
        raise MessageError(f"point cloud rejected: {exc}") from exc


def intruder_cloud(stamp: Time, positions: np.ndarray, velocities: np.ndarray, radii: np.ndarray,
                   ids: np.ndarray, frame: str = "map") -> PointCloud2:
    """The ``intruders`` cloud. positions (N, 2 or 3) m and velocities (N, 2 or 3) m/s in
    ``frame``; with two columns the intruder is level at z = 0 (the planar world); z NaN: unknown."""
    n = len(ids)
    if not n:
        return _cloud(stamp, frame, INTRUDER_FIELDS, np.zeros((0, len(INTRUDER_FIELDS))))
    p = np.asarray(positions, dtype=float).reshape(n, -1)
    v = np.asarray(velocities, dtype=float).reshape(n, -1)
    z = p[:, 2] if p.shape[1] > 2 else np.zeros(n)
    vz = v[:, 2] if v.shape[1] > 2 else np.zeros(n)
    rows = np.column_stack([p[:, :2], v[:, :2], radii, ids, z, vz])
    return _cloud(stamp, frame, INTRUDER_FIELDS, rows)


def intruders_from_cloud(msg: PointCloud2, frames: Frames = FRAMES, world: str | None = None
                         ) -> tuple[np.ndarray, int]:
    """(rows (N, 8) x y vx vy radius id z vz within the wire bounds, rows dropped); ``world``: the
    odometry's frame, which the cloud must share. A cloud without z reads z NaN (unknown)."""
    frames.world("intruders", msg.header.frame_id, world)
    return valid_rows(_uncloud(msg, INTRUDER_FIELDS), INTRUDER_BOUNDS)


def traffic_cloud(stamp: Time, rows: np.ndarray, frame: str = "") -> PointCloud2:
    """A geodetic ``traffic`` cloud of (N, 8) rows (``wire.TRAFFIC_FIELDS``; NaN = unknown)."""
    return _cloud(stamp, frame, TRAFFIC_FIELDS, np.asarray(rows, dtype=float).reshape(-1, len(TRAFFIC_FIELDS)))


def traffic_from_cloud(msg: PointCloud2) -> np.ndarray:
    """(N, 8) rows of a geodetic ``traffic`` cloud (``wire.TRAFFIC_FIELDS``; NaN = unknown),
    checked by the traffic core rather than by bounds here."""
    return _uncloud(msg, TRAFFIC_FIELDS)


def conflict_cloud(stamp: Time, rows: np.ndarray, frame: str = "map") -> PointCloud2:
    return _cloud(stamp, frame, CONFLICT_FIELDS, rows)


def conflicts_from_cloud(msg: PointCloud2, frames: Frames = FRAMES, world: str | None = None
                         ) -> tuple[np.ndarray, int]:
    """(rows (N, len(CONFLICT_FIELDS)) within the wire bounds, rows dropped)."""
    frames.world("conflicts", msg.header.frame_id, world)
    return valid_rows(_uncloud(msg, CONFLICT_FIELDS), CONFLICT_BOUNDS)


def bands_cloud(stamp: Time, rows: np.ndarray, frame: str = "map") -> PointCloud2:
    return _cloud(stamp, frame, BANDS_FIELDS, rows)


def bands_from_cloud(msg: PointCloud2, frames: Frames = FRAMES, world: str | None = None
                     ) -> tuple[np.ndarray, int]:
    """(rows (N, len(BANDS_FIELDS)) within the wire bounds, rows dropped)."""
    frames.world("bands", msg.header.frame_id, world)
    return valid_rows(_uncloud(msg, BANDS_FIELDS), BANDS_BOUNDS)


def path(stamp: Time, waypoints: np.ndarray, frame: str = "map") -> Path:
    msg = Path()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    for x, y in waypoints:
        ps = PoseStamped()
        ps.header = msg.header
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        ps.pose.orientation.w = 1.0
        msg.poses.append(ps)
    return msg


def waypoints_from_path(msg: Path, frames: Frames = FRAMES, world: str | None = None) -> np.ndarray:
    frames.world("mission", msg.header.frame_id, world)
    wps = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses], dtype=float).reshape(-1, 2)
    if not len(wps):
        raise MessageError("mission has no waypoints")
    if not np.isfinite(wps).all():
        raise MessageError("mission has non-finite waypoints")
    return wps

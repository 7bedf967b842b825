"""Message <-> core conversions. Pure functions; every decoder validates and raises
``MessageError`` (with what is wrong) instead of letting a malformed message reach the core.

Wire formats (README "Topics"):

* intruders: ``sensor_msgs/PointCloud2`` in ``map``, one point per intruder, float64 fields
  ``x y vx vy radius id`` (m, m/s, m, integer id as float64). One message carries any number.
* conflicts: ``sensor_msgs/PointCloud2`` in ``map``, one point per object in view, float64
  fields ``CONFLICT_FIELDS``.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import LaserScan, PointCloud2, PointField

INTRUDER_FIELDS = ("x", "y", "vx", "vy", "radius", "id")
#: kind: 0 static obstacle (nearest point of a scan run), 1 intruder. critical: 1 for the
#: static point the cascade serves. x, y: the object's point in map. bearing is relative to
#: the heading (rad). direction: -1 cw, +1 acw, 0 none (static rows: the shorter way around).
#: heading: resolution heading (rad, map; eq. 11-13). intercept_*: eq. 4-6 (bearing relative
#: to the heading, distance s_u in m, inf if none).
CONFLICT_FIELDS = ("kind", "id", "critical", "x", "y", "vx", "vy", "range", "bearing", "d_c", "d_p", "tau",
                   "conflict", "direction", "heading", "intercept_bearing", "intercept_distance")


#: sanity bounds: a value beyond them is a corrupted message, not a state to fly on
MAX_POSITION_M = 1.0e7
MAX_SPEED_M_S = 1.0e3
MAX_TURN_RATE_RAD_S = 1.0e2
#: conflict fields that may be infinite (no closest approach ahead, no intercept point)
_CONFLICT_MAY_BE_INF = ("d_p", "tau", "intercept_distance")


class MessageError(ValueError):
    """A message that cannot be used (malformed, non-finite, wrong frame...)."""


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


def odometry_state(msg: Odometry) -> tuple[float, float, float, float, float]:
    """(x, y, psi, v, omega) from an Odometry; speed from the twist's planar norm."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    t = msg.twist.twist
    vals = (p.x, p.y, q.x, q.y, q.z, q.w, t.linear.x, t.linear.y, t.angular.z)
    if msg.header.frame_id not in ("map", "") or msg.child_frame_id not in ("base_link", ""):
        raise MessageError(f"odometry must be map -> base_link, got {msg.header.frame_id!r} -> {msg.child_frame_id!r}")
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


def laser_scan(stamp: Time, angles: np.ndarray, ranges: np.ndarray, range_max: float,
               frame: str = "base_link") -> LaserScan:
    msg = LaserScan()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.angle_min, msg.angle_max = float(angles[0]), float(angles[-1])
    msg.angle_increment = float((angles[-1] - angles[0]) / (len(angles) - 1))
    msg.range_min, msg.range_max = 0.0, float(range_max)
    msg.ranges = np.asarray(ranges, dtype=np.float32).tolist()
    return msg


def scan_ranges(msg: LaserScan, expected_angles: np.ndarray) -> np.ndarray:
    """Ranges as float64 with inf for no return (REP 117: NaN, inf or > range_max)."""
    if msg.header.frame_id not in ("base_link", ""):
        raise MessageError(f"scan must be in frame 'base_link', got {msg.header.frame_id!r}")
    r = np.asarray(msg.ranges, dtype=np.float64)
    if len(r) != len(expected_angles):
        raise MessageError(f"scan has {len(r)} ranges, expected {len(expected_angles)} for the field of regard")
    if abs(msg.angle_min - expected_angles[0]) > 1e-4 or abs(msg.angle_max - expected_angles[-1]) > 1e-4:
        raise MessageError("scan angles do not match the 270 deg field of regard")
    bad = ~np.isfinite(r) | (r > msg.range_max) | (r < msg.range_min)
    return np.where(bad, np.inf, r)


def _cloud(stamp: Time, frame: str, fields: tuple[str, ...], rows: np.ndarray) -> PointCloud2:
    rows = np.ascontiguousarray(np.asarray(rows, dtype="<f8").reshape(-1, len(fields)))
    msg = PointCloud2()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.height, msg.width = 1, len(rows)
    msg.fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1) for i, n in enumerate(fields)]
    msg.is_bigendian, msg.point_step = False, 8 * len(fields)
    msg.row_step, msg.is_dense = msg.point_step * len(rows), True
    msg.data = rows.tobytes()
    return msg


def _uncloud(msg: PointCloud2, fields: tuple[str, ...]) -> np.ndarray:
    """(N, len(fields)) float64 from a cloud that has at least these float fields."""
    by_name = {f.name: f for f in msg.fields}
    missing = [n for n in fields if n not in by_name]
    if missing:
        raise MessageError(f"point cloud lacks field {missing[0]!r}")
    n = msg.width * msg.height
    if msg.is_bigendian or msg.point_step <= 0 or len(msg.data) < n * msg.point_step:
        raise MessageError("point cloud data is shorter than width x height x point_step (or big-endian)")
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8)[: n * msg.point_step].reshape(n, msg.point_step)
    cols = []
    for name in fields:
        f = by_name[name]
        if f.datatype not in (PointField.FLOAT64, PointField.FLOAT32):
            raise MessageError(f"point cloud field {name!r} must be FLOAT32 or FLOAT64")
        dt, size = ("<f8", 8) if f.datatype == PointField.FLOAT64 else ("<f4", 4)
        if f.offset + size > msg.point_step:
            raise MessageError(f"point cloud field {name!r} lies outside point_step")
        cols.append(raw[:, f.offset:f.offset + size].copy().view(dt).reshape(n).astype(np.float64))
    return np.stack(cols, axis=1) if cols else np.zeros((n, 0))


def intruder_cloud(stamp: Time, positions: np.ndarray, velocities: np.ndarray, radii: np.ndarray,
                   ids: np.ndarray, frame: str = "map") -> PointCloud2:
    rows = np.column_stack([positions, velocities, radii, ids]) if len(ids) else np.zeros((0, 6))
    return _cloud(stamp, frame, INTRUDER_FIELDS, rows)


def intruders_from_cloud(msg: PointCloud2) -> np.ndarray:
    """(N, 6) rows x y vx vy radius id; rows with non-finite values are dropped by the caller."""
    if msg.header.frame_id not in ("map", ""):
        raise MessageError(f"intruders must be in frame 'map', got {msg.header.frame_id!r}")
    return _uncloud(msg, INTRUDER_FIELDS)


def conflict_cloud(stamp: Time, rows: np.ndarray, frame: str = "map") -> PointCloud2:
    return _cloud(stamp, frame, CONFLICT_FIELDS, rows)


def conflicts_from_cloud(msg: PointCloud2) -> np.ndarray:
    """(N, len(CONFLICT_FIELDS)); NaN anywhere, or inf outside d_p / tau / intercept_distance, rejects it."""
    if msg.header.frame_id not in ("map", ""):
        raise MessageError(f"conflicts must be in frame 'map', got {msg.header.frame_id!r}")
    rows = _uncloud(msg, CONFLICT_FIELDS)
    finite_cols = [i for i, n in enumerate(CONFLICT_FIELDS) if n not in _CONFLICT_MAY_BE_INF]
    if np.isnan(rows).any() or not np.isfinite(rows[:, finite_cols]).all():
        raise MessageError("conflicts have NaN or infinite values where they must be finite")
    if len(rows) and (np.abs(rows[:, finite_cols]) > MAX_POSITION_M).any():
        raise MessageError("conflicts have values beyond the sanity bounds")
    return rows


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


def waypoints_from_path(msg: Path) -> np.ndarray:
    if msg.header.frame_id not in ("map", ""):
        raise MessageError(f"mission must be in frame 'map', got {msg.header.frame_id!r}")
    wps = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses], dtype=float).reshape(-1, 2)
    if not len(wps):
        raise MessageError("mission has no waypoints")
    if not np.isfinite(wps).all():
        raise MessageError("mission has non-finite waypoints")
    return wps

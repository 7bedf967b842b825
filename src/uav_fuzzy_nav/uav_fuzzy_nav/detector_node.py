"""``conflict_detector``: odometry + scan + intruders -> conflict metrics and resolution geometry.

Adapter only: messages -> core arrays -> ``perception.detect`` / ``describe_static`` -> the
``conflicts`` point cloud (README "Topics"). Computes once per own-ship stamp, when the inputs
named in ``sync_inputs`` with that stamp have arrived (deterministic in lockstep), or after
``sync_timeout_s`` with what it has.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .perception import scan_angles
from .profile import Profile, load_profile
from .ros import convert, qos
from .ros.detection_wire import F, conflict_table
from .ros.params import ParamSpec, declare, on_set
from .ros.spin import run

PARAMS = [
    ParamSpec("profile", "agile", "vehicle/sensing/guidance profile (config/profiles)", read_only=True),
    ParamSpec("d_m_m", 3.0, "minimum separation of the conflict test, eq. 10 (m)", 0.1, 50.0),
    ParamSpec("lookahead_s", 10.0, "look-ahead time T of eq. 10 (s)", 0.1, 120.0),
    ParamSpec("sync_inputs", ["scan", "intruders"], "inputs that must carry the odometry stamp before computing "
              "([none]: compute on odometry alone, e.g. a foreign vehicle without scan)",
              choices=("scan", "intruders", "none")),
    ParamSpec("sync_timeout_s", 0.25, "wall time to wait for sync_inputs before computing anyway (s)", 0.0, 10.0),
    ParamSpec("intruder_timeout_s", 1.0, "an intruder not heard of for this long is dropped (s, node clock)", 0.05, 60.0),
    ParamSpec("publish_markers", True, "publish conflict_markers for RViz / Foxglove"),
    ParamSpec("markers_period_s", 0.1, "least wall time between two conflict_markers messages (s; 0 = every cycle)",
              0.0, 10.0),
]


@dataclasses.dataclass(frozen=True)
class DetectorConfig:
    profile: Profile
    sync_inputs: tuple[str, ...]
    sync_timeout_s: float
    intruder_timeout_s: float
    publish_markers: bool
    markers_period_s: float


def make_config(values: dict) -> DetectorConfig:
    prof = load_profile(values["profile"])
    g = dataclasses.replace(prof.guidance, d_m_m=values["d_m_m"], lookahead_s=values["lookahead_s"])
    return DetectorConfig(dataclasses.replace(prof, guidance=g), tuple(values["sync_inputs"]),
                          values["sync_timeout_s"], values["intruder_timeout_s"], values["publish_markers"],
                          values["markers_period_s"])


class ConflictDetector(Node):
    def __init__(self, **kwargs):
        super().__init__("conflict_detector", **kwargs)
        self._values = declare(self, PARAMS)
        self.config = make_config(self._values)
        self.add_on_set_parameters_callback(on_set(PARAMS, self._update))
        self.angles = scan_angles(self.config.profile.sensing)
        self.rejected = 0
        self._odom = None  # (stamp_ns, Odometry, wall time received)
        self._scan = {}  # stamp_ns -> ranges
        self._intruder_stamps: list[int] = []  # recent stamps of intruder messages (sync on equality)
        self._tracks = {}  # id -> (row x y vx vy radius id, received node-clock ns)
        self._done_ns = -1
        self._markers_at = -float("inf")
        # one synthetic cycle (a wall ahead, an intruder head-on) so that compiled code is loaded now
        wall = np.where(np.abs(self.angles) < 0.5, 5.0, np.inf)
        conflict_table(np.zeros(2), np.array([1.0, 0.0]), 0.0, wall, self.angles, np.zeros(1),
                       np.array([[5.0, 0.0, -1.0, 0.0, 0.5, 0.0]]), self.config.profile)
        self.pub = self.create_publisher(PointCloud2, "conflicts", qos.STREAM)
        self.pub_markers = self.create_publisher(MarkerArray, "conflict_markers", qos.DISPLAY)
        self.create_subscription(Odometry, "odom", self._on_odom, qos.STREAM)
        self.create_subscription(LaserScan, "scan", self._on_scan, qos.STREAM)
        self.create_subscription(PointCloud2, "intruders", self._on_intruders, qos.STREAM)
        # wall (steady) time: the timeouts must fire when /clock stops too (use_sim_time and a dead sim)
        self.create_timer(0.02, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _update(self, updates: dict) -> None:
        values = {**self._values, **updates}
        self.config = make_config(values)
        self._values = values

    def _reject(self, what: str, exc: Exception) -> None:
        self.rejected += 1
        self.get_logger().warn(f"rejected {what}: {exc} ({self.rejected} so far)", throttle_duration_sec=2.0)

    def _on_odom(self, msg: Odometry) -> None:
        try:
            convert.odometry_state(msg)
        except convert.MessageError as exc:
            return self._reject("odom", exc)
        self._odom = (convert.stamp_to_ns(msg.header.stamp), msg, time.monotonic())
        self._try()

    def _on_scan(self, msg: LaserScan) -> None:
        try:
            ranges = convert.scan_ranges(msg, self.angles)
        except convert.MessageError as exc:
            return self._reject("scan", exc)
        self._scan = {convert.stamp_to_ns(msg.header.stamp): ranges}
        self._try()

    def _on_intruders(self, msg: PointCloud2) -> None:
        try:
            rows = convert.intruders_from_cloud(msg)
        except convert.MessageError as exc:
            return self._reject("intruders", exc)
        ok = (np.isfinite(rows).all(axis=1) & (rows[:, 4] >= 0) & (np.abs(rows[:, 0:2]) <= convert.MAX_POSITION_M).all(axis=1)
              & (np.hypot(rows[:, 2], rows[:, 3]) <= convert.MAX_SPEED_M_S) & (rows[:, 4] <= 1e3))
        if not ok.all():
            self._reject("intruders", ValueError(f"{int((~ok).sum())} rows with non-finite or implausible values"))
        now = self.get_clock().now().nanoseconds
        for row in rows[ok]:
            self._tracks[int(row[5])] = (row, now)
        self._intruder_stamps = (self._intruder_stamps + [convert.stamp_to_ns(msg.header.stamp)])[-64:]
        self._try()

    def _on_timer(self) -> None:
        if self._odom is not None and self._odom[0] != self._done_ns:
            if time.monotonic() - self._odom[2] >= self.config.sync_timeout_s:
                self._compute(force=True)

    def _try(self) -> None:
        if self._odom is not None and self._odom[0] != self._done_ns:
            self._compute(force=False)

    def _compute(self, force: bool) -> None:
        try:
            self._compute_step(force)
        except Exception as exc:  # noqa: BLE001 - a bug must not take the node down
            self._done_ns = self._odom[0]
            self.get_logger().error(f"detection failed: {exc!r}", throttle_duration_sec=2.0)

    def _compute_step(self, force: bool) -> None:
        stamp_ns, odom, _ = self._odom
        cfg = self.config
        have_scan = stamp_ns in self._scan
        if not force:
            if "scan" in cfg.sync_inputs and not have_scan:
                return
            if "intruders" in cfg.sync_inputs and stamp_ns not in self._intruder_stamps:
                return
        self._done_ns = stamp_ns
        x, y, psi, v, _ = convert.odometry_state(odom)
        pos = np.array([x, y])
        vel = np.array([v * np.cos(psi), v * np.sin(psi)])
        ranges = self._scan[stamp_ns] if have_scan else np.full(len(self.angles), np.inf)
        now = self.get_clock().now().nanoseconds
        timeout = cfg.intruder_timeout_s * 1e9
        self._tracks = {k: t for k, t in self._tracks.items() if now - t[1] <= timeout}
        ids = np.array(sorted(self._tracks), dtype=float)
        tr = np.array([self._tracks[int(i)][0] for i in ids]).reshape(-1, 6)
        _, table = conflict_table(pos, vel, psi, ranges, self.angles, ids, tr, cfg.profile)
        self.pub.publish(convert.conflict_cloud(odom.header.stamp, table))
        wall = time.monotonic()
        if cfg.publish_markers and wall - self._markers_at >= cfg.markers_period_s:
            self._markers_at = wall
            self.pub_markers.publish(self._markers(odom.header.stamp, pos, vel, psi, table))

    def _markers(self, stamp, pos, vel, psi, table) -> MarkerArray:
        """Field of regard (line), objects (spheres, red in conflict), CPA points (cubes: where the
        UAV will be at the closest point of approach of each object approaching within T)."""
        sens, lookahead = self.config.profile.sensing, self.config.profile.guidance.lookahead_s
        arc = np.linspace(-sens.half_for_rad, sens.half_for_rad, 28)
        outline = [pos] + [pos + sens.range_m * np.array([np.cos(psi + a), np.sin(psi + a)]) for a in arc] + [pos]
        taus = table[:, F["tau"]]
        cpa = [pos + vel * tau for tau in taus if 0.0 <= tau < lookahead]
        objects = _marker(stamp, "objects", 1, Marker.SPHERE_LIST, 0.3, table[:, [F["x"], F["y"]]], (1.0, 0.7, 0.0))
        objects.colors = [ColorRGBA(r=1.0, g=0.0 if c else 0.7, b=0.0, a=0.9) for c in table[:, F["conflict"]]]
        return MarkerArray(markers=[
            _marker(stamp, "field_of_regard", 0, Marker.LINE_STRIP, 0.05, outline, (0.0, 0.8, 0.0)),
            objects,
            _marker(stamp, "cpa_points", 2, Marker.CUBE_LIST, 0.2, cpa, (0.0, 0.0, 1.0)),
        ])


def _marker(stamp, ns: str, mid: int, kind: int, scale: float, points, rgb) -> Marker:
    m = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.header.stamp, m.header.frame_id = stamp, "map"
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = scale
    m.color = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=0.9)
    m.points = [Point(x=float(p[0]), y=float(p[1])) for p in points]
    return m


def main(args: list[str] | None = None) -> int:
    return run(ConflictDetector, args)


if __name__ == "__main__":
    raise SystemExit(main())

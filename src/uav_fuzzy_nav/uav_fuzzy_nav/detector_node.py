"""``conflict_detector``: odometry + scan + intruders -> conflict metrics and resolution geometry.

Adapter only: messages -> ``freshness.StepSync`` (one step per odometry stamp, each waiting
for its inputs) and ``tracks.TrackTable`` (intruder identity per source) -> ``conflict_table``
-> the ``conflicts`` point cloud (docs/ros-interface.md "Topics").

A conflicts message vouches for every required input (``sync_inputs``): when one has nothing
usable for a stamp (none within ``input_deadline_periods``, or every message rejected) the
detector publishes nothing for it and says why on ``/diagnostics``, so that the controller
falls back to its own scan instead of flying on a table that silently lacks obstacles. In real
time a step waits ``sync_wait_periods`` for inputs carrying its own stamp; in ``lockstep`` it
waits for them (no wall clock decides), and a wait longer than ``liveness_s`` is reported as a
fault. A re-sent odometry stamp that was already handled re-publishes its conflicts message.

Each intruder row carries its alert level (``alerting.py``: thresholds on d_c, tau and range,
hysteresis by track on the step's stamp); ``/diagnostics`` reports the most severe one and goes
WARN while it is CORRECTIVE or WARNING (a fault's ERROR or WARN stays as it is).
"""
from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from . import alerting, stamps
from .bands import compute_bands, vertical_windows
from .freshness import READY, InputSpec, StepSync
from .perception import relative_altitude, scan_angles
from .ros import convert, qos
from .bands_rows import F as BF
from .bands_rows import bands_table
from .detection_rows import F, TrackMemory, conflict_table, remembered, top_alert, with_alerts
from .ros.diagnostics import Diagnostics, Readiness
from .ros.managed import ManagedNode
from .ros.params import frames_of
from .ros.spin import run
from .tracks import TrackTable
from .wire import BANDS_BOUNDS, CONFLICT_BOUNDS, valid_rows

from .ros.detector_params import PARAMS, make_config  # the node's parameters (ros/detector_params.py)

class ConflictDetector(ManagedNode):
    def __init__(self, **kwargs):
        super().__init__("conflict_detector", **kwargs)

    def configure(self) -> None:
        """Parameters, core state, publishers (lifecycle configure)."""
        self.declare_config(PARAMS, make_config)
        cfg = self.config
        self.angles = scan_angles(cfg.profile.sensing)
        self.frames = frames_of(self._values)
        self.world_frame: str | None = None  # the frame of the newest accepted odometry
        self.sync = StepSync([InputSpec(n, cfg.input_deadline_periods, n in cfg.sync_inputs)
                              for n in ("scan", "intruders")],
                             cfg.period_s, cfg.sync_wait_periods * cfg.period_s, cfg.lockstep)
        self.odom_check = stamps.OdometryCheck(cfg.profile.vehicle.v_max_m_s)
        # a track stays for the blind-sector memory too, if that is longer (TrackMemory)
        self.tracks = TrackTable(max(cfg.intruder_timeout_s, cfg.profile.guidance.intruder_memory_s), cfg.track_gate_m)
        self.memory = TrackMemory()
        self.rows_dropped = {"intruders": 0, "conflicts_out": 0}
        self.rejected_by_topic = {t: 0 for t in cfg.intruder_topics}  # whole intruder messages
        self.withheld = 0            # steps for which no conflicts message could be vouched for
        self.published = 0
        self._last_msg: tuple[int, PointCloud2] | None = None
        self._state = ("OK", "starting", ())
        self._markers_at = -float("inf")
        self.alert_volumes = alerting.AlertVolumes.of_profile(cfg.profile)
        self.alert_state = alerting.AlertState()
        self.alert_top = (alerting.NONE, -1)  # (level, track) of the last conflicts message published
        # one synthetic cycle (a wall ahead, an intruder head-on) so that compiled code is loaded now
        wall = np.where(np.abs(self.angles) < 0.5, 5.0, np.inf)
        _, table = conflict_table(np.zeros(2), np.array([1.0, 0.0]), 0.0, wall, self.angles, np.zeros((1, 3)),
                                  np.array([[5.0, 0.0, -1.0, 0.0, 0.5, 0.0]]), cfg.profile)
        stamp0 = convert.ns_to_stamp(0)  # and the output path (encoding, markers), not published
        convert.conflict_cloud(stamp0, valid_rows(table, CONFLICT_BOUNDS)[0])
        self._markers(stamp0, np.zeros(2), np.array([1.0, 0.0]), 0.0, table)
        self.pub = self.create_publisher(PointCloud2, "conflicts", qos.stream_out(cfg.lockstep))
        self.pub_markers = self.create_publisher(MarkerArray, "conflict_markers", qos.DISPLAY)
        self._configure_bands()
        self.diagnostics = Diagnostics(self)
        self.readiness = Readiness(self, ("odom",) + tuple(
            {"scan": "scan", "intruders": cfg.intruder_topics[0]}[n] for n in cfg.sync_inputs if n != "none"))

    def activate(self) -> None:
        """Subscriptions and the deadline timer (lifecycle activate; destroyed on deactivate)."""
        cfg = self.config
        self.create_subscription(Odometry, "odom", self._on_odom, qos.SENSOR_IN)
        self.create_subscription(LaserScan, "scan", self._on_scan, qos.SENSOR_IN)
        for source, topic in enumerate(cfg.intruder_topics):
            self.create_subscription(PointCloud2, topic, lambda m, s=source: self._on_intruders(m, s), qos.SENSOR_IN)
        # wall (steady) time: deadlines must run when /clock stops too (use_sim_time and a dead sim)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(cfg.period_s / 5 if not cfg.lockstep else 0.1, self._on_timer, clock=steady)

    def config_changed(self) -> None:
        self.alert_volumes = alerting.AlertVolumes.of_profile(self.config.profile)  # d_m_m, lookahead_s
        self.tracks.timeout_ns = int(max(self.config.intruder_timeout_s, self.config.profile.guidance.intruder_memory_s) * 1e9)

    @property
    def rejected(self) -> int:
        """Whole messages rejected, every input."""
        c = self.sync.counts()
        return c["trigger"][1] + c["scan"][1] + sum(self.rejected_by_topic.values())

    def _warn(self, text: str) -> None:
        self.get_logger().warn(text, throttle_duration_sec=2.0)

    def _clock_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    # --- inputs ---------------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        try:
            state = convert.odometry_state(msg, self.frames)
            vertical = convert.odometry_vertical(msg)
        except convert.MessageError as exc:
            self.sync.reject("trigger")
            return self._warn(f"rejected odom: {exc} ({self.sync.trigger.rejected} so far)")
        self.world_frame = msg.header.frame_id or self.frames.map
        ns = convert.stamp_to_ns(msg.header.stamp)
        last = self.odom_check.last_ns
        verdict = self.odom_check.check(ns, state[0], state[1], self._clock_ns())
        if verdict == stamps.DUPLICATE:
            if self.config.lockstep and self._last_msg is not None and self._last_msg[0] == ns:
                self.pub.publish(self._last_msg[1])  # a re-sent step: answer it again
            return
        if verdict in stamps.REJECTED or verdict == stamps.JUMP:
            self.sync.reject("trigger")
            return self._warn(f"rejected odom: stamp {ns} ns is {verdict} (last {last} ns)")
        if verdict == stamps.RESET:
            self.get_logger().warn(f"time went backward ({last} -> {ns} ns): tracks and steps reset")
            self.sync.reset()
            self.tracks.clear()
        self.sync.accept_trigger(ns, time.monotonic(), (msg, state, vertical))
        self._try()

    def _on_scan(self, msg: LaserScan) -> None:
        try:
            ranges = convert.scan_ranges(msg, self.angles, self.frames)
        except convert.MessageError as exc:
            self.sync.reject("scan")
            return self._warn(f"rejected scan: {exc} ({self.sync.sources['scan'].rejected} so far)")
        ns = convert.stamp_to_ns(msg.header.stamp)
        if stamps.is_future(ns, self._clock_ns()):
            self.sync.reject("scan")
            return self._warn(f"rejected scan: stamp {ns} ns is ahead of the clock")
        self.sync.accept("scan", ns, time.monotonic(), ranges)
        self._try()

    def _on_intruders(self, msg: PointCloud2, source: int = 0) -> None:
        try:
            rows, dropped = convert.intruders_from_cloud(msg, self.frames, self.world_frame)
        except convert.MessageError as exc:
            topic = self.config.intruder_topics[source]
            if source == 0:
                self.sync.reject("intruders")
            self.rejected_by_topic[topic] += 1
            return self._warn(f"rejected intruders on {topic}: {exc} ({self.rejected_by_topic[topic]} so far)")
        if dropped:
            self.rows_dropped["intruders"] += dropped
            self._warn(f"dropped {dropped} intruder rows out of bounds ({self.rows_dropped['intruders']} so far)")
        stamp = convert.stamp_to_ns(msg.header.stamp)
        if self.tracks.update(source, stamp, self._clock_ns(), rows):
            self._warn(f"intruder id reused inconsistently on {self.config.intruder_topics[source]}: kept as a "
                       f"separate track ({self.tracks.id_conflicts} id conflicts so far)")
        if source == 0 and not stamps.is_future(stamp, self._clock_ns()):
            self.sync.accept("intruders", stamp, time.monotonic(), True)
        self._try()

    def _on_timer(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        self._try(now)
        if not self.readiness.ready and self.readiness.check() and self._state[1] == "starting":
            self._state = ("OK", "inputs matched: ready", ())
        waiting = self.sync.waiting_since(now)
        if self.config.lockstep and waiting and waiting[1] > self.config.liveness_s:
            missing = self.sync.stale_inputs(waiting[0])
            self._state = ("ERROR", f"lockstep: step {waiting[0]} ns has waited {waiting[1]:.1f} s for "
                           f"{', '.join(missing) or 'its inputs'}", missing)
            self.get_logger().error(self._state[1], throttle_duration_sec=2.0)
        elif self.sync.trigger_stale(now) and self.sync.trigger.accepted:
            self._state = ("WARN", "odometry stale: nothing to detect for", ("odom",))
        self._diagnose()

    def _diagnose(self) -> None:
        level, message, stale = self._state
        alert, track = self.alert_top
        if alert >= alerting.CORRECTIVE:  # traffic the vehicle must act on: WARN; a fault's level and reason stay
            level = "WARN" if level == "OK" else level
            message = f"{message}; alert {alerting.LEVEL_NAMES[alert]} on track {track}"
        self.diagnostics.update(level, message, lambda: self._diagnostic_values(stale))

    def _alert_values(self) -> dict[str, object]:
        """The most severe alert of the last conflicts message, and how often each level was raised."""
        alert, track = self.alert_top
        return {"alert": alerting.LEVEL_NAMES[alert], "alert_level": alert, "alert_track": track,
                **{f"alerts_{name.lower()}": n for name, n in zip(alerting.LEVEL_NAMES[1:], self.alert_state.raised)}}

    def _diagnostic_values(self, stale: tuple[str, ...]) -> dict[str, object]:
        counts = self.sync.counts()
        return {"ready": int(self.readiness.ready), "stale": ",".join(stale), "published": self.published, "withheld": self.withheld,
                  "tracks": len(self.tracks), "id_conflicts": self.tracks.id_conflicts,
                  "skipped_steps": self.sync.skipped,
                  "rejected_odom": counts["trigger"][1], "rejected_scan": counts["scan"][1],
                  **{f"rejected_{t}": n for t, n in self.rejected_by_topic.items()},
                  **{f"rows_dropped_{k}": v for k, v in self.rows_dropped.items()},
                  **{f"odom_{k}": v for k, v in self.odom_check.rejected_counts().items()},
                  **self._alert_values()}

    # --- one detector cycle ---------------------------------------------------------------------
    def _try(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        while (d := self.sync.next_step(now)) is not None:
            self.sync.mark_done(d.stamp_ns)
            try:
                self._cycle(d)
            except Exception as exc:  # noqa: BLE001 - a bug must not take the node down
                self.withheld += 1
                self._state = ("ERROR", f"detection failed: {exc!r}", ())
                self.get_logger().error(self._state[1], throttle_duration_sec=2.0)

    def _cycle(self, d) -> None:
        msg, (x, y, psi, v, omega), (z, vz) = self.sync.trigger.messages[d.stamp_ns]
        cfg = self.config
        if d.verdict != READY:
            self.withheld += 1
            self.alert_top = (alerting.NONE, -1)  # no conflicts message vouches for an alert now
            self._state = ("WARN", f"no conflicts published: {', '.join(d.missing)} stale", d.missing)
            self._warn(f"step {d.stamp_ns} ns: {', '.join(d.missing)} has nothing within "
                       f"{cfg.input_deadline_periods} periods: no conflicts message ({self.withheld} so far)")
            self._diagnose()
            return
        pos = np.array([x, y])
        vel = np.array([v * np.cos(psi), v * np.sin(psi)])
        ranges = d.value(self.sync, "scan")
        if ranges is None:
            ranges = np.full(len(self.angles), np.inf)
        self.tracks.expire(self._clock_ns())
        meta, rows = self.tracks.current()
        rows, coasting = remembered(self.memory, pos, vel, psi, ranges, self.angles, meta, rows, self.tracks.stamps(),
                                    d.stamp_ns, cfg.profile)  # the blind-sector memory (none by default)
        det, table = conflict_table(pos, vel, psi, ranges, self.angles, meta, rows, cfg.profile, z, vz, coasting)
        table = self._alerts(table, d.stamp_ns, vel)
        table, bad = valid_rows(table, CONFLICT_BOUNDS)  # the controller's own bounds: it refuses nothing we send
        if bad:
            self.rows_dropped["conflicts_out"] += bad
            self._warn(f"{bad} conflict rows outside the wire bounds not sent")
        world = msg.header.frame_id or self.frames.map  # outputs in the odometry's frame
        out = convert.conflict_cloud(msg.header.stamp, table, world)
        self.pub.publish(out)
        self.published += 1
        self._last_msg = (d.stamp_ns, out)
        if cfg.publish_bands and self._bands_read():
            dz, dvz, _ = relative_altitude(rows, z, vz)
            self._publish_bands(msg.header.stamp, world, (x, y, psi, v, omega), rows, det.intruder_valid[0],
                                vertical_windows(dz, dvz, cfg.profile))
        late = [n for n in d.late if n in cfg.sync_inputs]
        self._state = ("WARN", f"late input: {', '.join(late)}", tuple(late)) if late else ("OK", "detecting", ())
        self.alert_top = top_alert(table)
        self._diagnose()  # an alert that changes goes out at once
        wall = time.monotonic()
        if cfg.publish_markers and wall - self._markers_at >= cfg.markers_period_s and \
                self.pub_markers.get_subscription_count():  # built only for a reader (about 10 ms each)
            self._markers_at = wall
            self.pub_markers.publish(self._markers(msg.header.stamp, pos, vel, psi, table, world))

    def _alerts(self, table: np.ndarray, stamp_ns: int, velocity: np.ndarray) -> np.ndarray:
        """The intruder rows' alert levels (hysteresis by track, on the step's stamp)."""
        table, self.alert_state = with_alerts(table, self.alert_state, stamp_ns / 1e9, self.alert_volumes, velocity)
        return table

    def _markers(self, stamp, pos, vel, psi, table, frame: str = "map") -> MarkerArray:
        """Field of regard (line), objects (spheres, red in conflict), CPA points (cubes: where the
        UAV will be at the closest point of approach of each object approaching within T)."""
        sens, lookahead = self.config.profile.sensing, self.config.profile.guidance.lookahead_s
        arc = np.linspace(-sens.half_for_rad, sens.half_for_rad, 28)
        outline = [pos] + [pos + sens.range_m * np.array([np.cos(psi + a), np.sin(psi + a)]) for a in arc] + [pos]
        taus = table[:, F["tau"]]
        cpa = [pos + vel * tau for tau in taus if 0.0 <= tau < lookahead]
        objects = _marker(stamp, frame, "objects", 1, Marker.SPHERE_LIST, 0.3, table[:, [F["x"], F["y"]]],
                          (1.0, 0.7, 0.0))
        objects.colors = [ColorRGBA(r=1.0, g=0.0 if c else 0.7, b=0.0, a=0.9) for c in table[:, F["conflict"]]]
        return MarkerArray(markers=[
            _marker(stamp, frame, "field_of_regard", 0, Marker.LINE_STRIP, 0.05, outline, (0.0, 0.8, 0.0)),
            objects,
            _marker(stamp, frame, "cpa_points", 2, Marker.CUBE_LIST, 0.2, cpa, (0.0, 0.0, 1.0)),
        ])


    # --- kinematic bands (bands.py): the same inputs as the conflicts, published beside them ------
    def _configure_bands(self) -> None:
        """The bands publishers; one synthetic computation so that the compiled kernel is loaded now."""
        self.rows_dropped["bands_out"] = 0
        self._bands_markers_at = -float("inf")
        self._bands((0.0, 0.0, 0.0, 1.0, 0.0), np.array([[5.0, 0.0, -1.0, 0.0]]), np.ones(1, bool))
        self.pub_bands = self.create_publisher(PointCloud2, "bands", qos.stream_out(self.config.lockstep))
        self.pub_bands_markers = self.create_publisher(MarkerArray, "bands_markers", qos.DISPLAY)

    def _bands_read(self) -> bool:
        """Whether a reader subscribes to ``bands`` or ``bands_markers``: the bands (a third of a
        detection cycle) are computed only for one, as an image pipeline renders only for a viewer."""
        return bool(self.pub_bands.get_subscription_count()
                    or (self.config.publish_markers and self.pub_bands_markers.get_subscription_count()))

    def _bands(self, state, intruders: np.ndarray, valid: np.ndarray, vertical=None) -> np.ndarray:
        """The bands table (rows of wire.BANDS_FIELDS) of own state (x, y, psi, v, omega) against
        the intruder rows (x, y, vx, vy, ...) in view (``valid``), each with its vertical window."""
        x, y, psi, v, omega = state
        prof = self.config.profile
        n = len(intruders)
        b = compute_bands(np.array([[x, y]]), np.array([psi]), np.array([v]), np.array([omega]),
                          intruders[None, :, 0:2].reshape(1, n, 2), intruders[None, :, 2:4].reshape(1, n, 2),
                          valid.reshape(1, n), prof,
                          None if vertical is None else tuple(np.reshape(a, (1, n)) for a in vertical))
        return bands_table(b, 0, psi, float(np.clip(v, prof.vehicle.v_min_m_s, prof.vehicle.v_max_m_s)))

    def _publish_bands(self, stamp, world: str, state, intruders: np.ndarray, valid: np.ndarray,
                       vertical=None) -> None:
        """Publish ``bands`` (and, throttled, ``bands_markers``); a failure is logged, never raised
        (the conflicts message of the step is already out)."""
        try:
            table, bad = valid_rows(self._bands(state, intruders, valid, vertical), BANDS_BOUNDS)
        except Exception as exc:  # noqa: BLE001 - the bands are an extra: they must not stop detection
            self.get_logger().error(f"bands failed: {exc!r}", throttle_duration_sec=2.0)
            return
        if bad:
            self.rows_dropped["bands_out"] += bad
            self._warn(f"{bad} bands rows outside the wire bounds not sent")
        self.pub_bands.publish(convert.bands_cloud(stamp, table, world))
        wall = time.monotonic()
        if self.config.publish_markers and wall - self._bands_markers_at >= self.config.markers_period_s and \
                self.pub_bands_markers.get_subscription_count():
            self._bands_markers_at = wall
            self.pub_bands_markers.publish(self._bands_markers(stamp, world, state[0], state[1], table))

    def _bands_markers(self, stamp, frame: str, x: float, y: float, table: np.ndarray) -> MarkerArray:
        """The heading bands as an arc of radius d_m around the UAV, one piece per candidate: red in
        conflict, green free (a LINE_LIST with a colour per vertex)."""
        head = table[table[:, BF["kind"]] == 0]
        half = np.pi / max(len(head), 1)
        r = self.config.profile.guidance.d_m_m
        points, colors = [], []
        for h, c in zip(head[:, BF["heading"]], head[:, BF["conflict"]]):
            a = np.linspace(h - half, h + half, 3)
            p = np.stack([x + r * np.cos(a), y + r * np.sin(a)], -1)
            rgba = ColorRGBA(r=1.0, g=0.0, b=0.0, a=0.9) if c else ColorRGBA(r=0.0, g=0.8, b=0.0, a=0.9)
            points += [p[0], p[1], p[1], p[2]]
            colors += [rgba] * 4
        arcs = _marker(stamp, frame, "heading_bands", 0, Marker.LINE_LIST, 0.08, points, (0.0, 0.8, 0.0))
        arcs.colors = colors
        return MarkerArray(markers=[arcs])


def _marker(stamp, frame: str, ns: str, mid: int, kind: int, scale: float, points, rgb) -> Marker:
    m = Marker(ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.header.stamp, m.header.frame_id = stamp, frame
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = scale
    m.color = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=0.9)
    m.points = [Point(x=float(p[0]), y=float(p[1])) for p in points]
    return m


#: the node this module runs (``python -m`` it alone, or compose it: ``uav_fuzzy_nav.container``)
NODE = ConflictDetector


def main(args: list[str] | None = None) -> int:
    return run(ConflictDetector, args)


if __name__ == "__main__":
    raise SystemExit(main())

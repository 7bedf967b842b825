"""``fuzzy_controller``: odometry + conflicts + scan + mission -> ``cmd_vel`` and the navigation mode.

Adapter only: messages -> ``Detection`` / mission -> ``mission.advance`` and
``CascadeController.step`` (the same calls, in the same order, as the in-process loop) ->
Twist (or TwistStamped). Publishes ``nav_mode`` (std_msgs/String, latched, on change, each switch
logged with its reason) and ``nav_status`` (diagnostic_msgs/DiagnosticStatus, every step:
mode, eta, critical object, direction, waypoint progress).

Stale data (wall time, checked every 20 ms) puts the controller in ``FAILSAFE``:

* odometry older than ``odom_timeout_s``: the loiter command (v_min, a turn at
  ``failsafe_turn_fraction`` of omega_max: the vehicle cannot stop, and a circle keeps it near
  where it was) is published every dt until odometry returns;
* conflicts missing for an odometry stamp for ``conflicts_timeout_s`` (detector dead or late):
  that step is computed from the controller's own scan (static avoidance only, no intruder
  knowledge) at v_min, or loiters when there is no scan either.

Normal control resumes with the first step whose inputs arrive in time (the switch is logged).
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import String

from . import conflict as cf
from . import mission as ms
from .guidance import INTRUDER, MODE_NAMES, STATIC, CascadeController, GuidanceState
from .perception import detect, scan_angles, scan_points
from .profile import Profile, load_profile
from .ros import convert, qos
from .ros.detection_wire import detection_from_rows
from .ros.params import ParamSpec, declare, on_set
from .ros.spin import run

PARAMS = [
    ParamSpec("profile", "agile", "vehicle/sensing/guidance profile (config/profiles)", read_only=True),
    ParamSpec("oaflc", "oaflc", "obstacle-avoidance FLC definition (config/fuzzy)", read_only=True),
    ParamSpec("ptflc", "ptflc", "path-tracking FLC definition (config/fuzzy)", read_only=True),
    ParamSpec("cmd_vel_stamped", False, "publish geometry_msgs/TwistStamped instead of Twist", read_only=True),
    ParamSpec("sync_inputs", ["scan"], "inputs that must carry the odometry stamp besides conflicts "
              "([none]: no scan expected)", choices=("scan", "none")),
    ParamSpec("sync_timeout_s", 0.25, "wall time to wait for sync_inputs before computing anyway (s)", 0.0, 10.0),
    ParamSpec("odom_timeout_s", 0.1, "FAILSAFE (loiter) when no odometry for this wall time (s)", 0.01, 60.0),
    ParamSpec("conflicts_timeout_s", 0.1, "FAILSAFE step from the own scan when the conflicts of an odometry "
              "stamp are this late (s, wall time)", 0.01, 60.0),
    ParamSpec("failsafe_turn_fraction", 0.5, "loiter turn rate as a fraction of omega_max (left turn)", 0.0, 1.0),
]


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Everything the node hands to the core or uses itself, from its parameters."""

    profile: Profile
    oaflc: str
    ptflc: str
    cmd_vel_stamped: bool
    sync_inputs: tuple[str, ...]
    sync_timeout_s: float
    odom_timeout_s: float
    conflicts_timeout_s: float
    failsafe_turn_fraction: float


def make_config(values: dict) -> ControllerConfig:
    return ControllerConfig(load_profile(values["profile"]), values["oaflc"], values["ptflc"],
                            values["cmd_vel_stamped"], tuple(values["sync_inputs"]), values["sync_timeout_s"],
                            values["odom_timeout_s"], values["conflicts_timeout_s"],
                            values["failsafe_turn_fraction"])


class FuzzyController(Node):
    def __init__(self, **kwargs):
        super().__init__("fuzzy_controller", **kwargs)
        self._values = declare(self, PARAMS)
        self.config = make_config(self._values)
        self.add_on_set_parameters_callback(on_set(PARAMS, self._update))
        profile = self.config.profile
        self.core = CascadeController.from_config(profile, self.config.oaflc, self.config.ptflc)
        self.core.warm_up()  # compiled code loaded now, not in the first control period
        self.angles = scan_angles(profile.sensing)
        self.rejected = 0
        self.mission: ms.MissionState | None = None
        self.gstate = GuidanceState.start(1, 0)
        self.latched: dict[int, int] = {}  # intruder id -> latched resolution direction
        self.mode = "WAITING"
        self._odom: dict[int, Odometry] = {}
        self._scan: dict[int, np.ndarray] = {}
        self._conflicts: dict[int, tuple[np.ndarray, float]] = {}
        self._done_ns = -1
        self._odom_wall: dict[int, float] = {}  # stamp -> wall time received
        self._last_odom_wall: float | None = None
        self._last_cmd_wall = -float("inf")
        self.failsafe_steps = 0
        stamped = self.config.cmd_vel_stamped
        self.pub_cmd = self.create_publisher(TwistStamped if stamped else Twist, "cmd_vel", qos.STREAM)
        self.pub_mode = self.create_publisher(String, "nav_mode", qos.LATCHED)
        self.pub_status = self.create_publisher(DiagnosticStatus, "nav_status", qos.STREAM)
        self.create_subscription(Odometry, "odom", self._on_odom, qos.STREAM)
        self.create_subscription(PointCloud2, "conflicts", self._on_conflicts, qos.STREAM)
        self.create_subscription(LaserScan, "scan", self._on_scan, qos.STREAM)
        self.create_subscription(Path, "mission", self._on_mission, qos.LATCHED)
        # wall (steady) time: the timeouts must fire when /clock stops too (use_sim_time and a dead sim)
        self.create_timer(0.02, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._set_mode("WAITING", "no mission yet")

    def _update(self, updates: dict) -> None:
        values = {**self._values, **updates}
        self.config = dataclasses.replace(self.config, sync_inputs=tuple(values["sync_inputs"]),
                                          sync_timeout_s=values["sync_timeout_s"],
                                          odom_timeout_s=values["odom_timeout_s"],
                                          conflicts_timeout_s=values["conflicts_timeout_s"],
                                          failsafe_turn_fraction=values["failsafe_turn_fraction"])
        self._values = values

    def _reject(self, what: str, exc: Exception) -> None:
        self.rejected += 1
        self.get_logger().warn(f"rejected {what}: {exc} ({self.rejected} so far)", throttle_duration_sec=2.0)

    def _set_mode(self, mode: str, reason: str) -> None:
        if mode != self.mode:
            self.get_logger().info(f"mode {self.mode} -> {mode}: {reason}")
            self.mode = mode
            self.pub_mode.publish(String(data=mode))

    # --- inputs ---------------------------------------------------------------------------
    def _on_mission(self, msg: Path) -> None:
        try:
            wps = convert.waypoints_from_path(msg)
        except convert.MessageError as exc:
            return self._reject("mission", exc)
        self.mission = ms.MissionState.start(wps, 1)
        self.get_logger().info(f"mission of {len(wps)} waypoints")
        self._try()

    def _on_odom(self, msg: Odometry) -> None:
        try:
            convert.odometry_state(msg)
        except convert.MessageError as exc:
            return self._reject("odom", exc)
        ns = convert.stamp_to_ns(msg.header.stamp)
        if ns < self._done_ns:  # time went backwards (a restarted sim or bag): start over from here
            self.get_logger().warn(f"odometry time went backwards ({self._done_ns} -> {ns} ns): state reset")
            keep = lambda d: {k: v for k, v in d.items() if k == ns}  # noqa: E731 - inputs of this stamp only
            self._odom, self._odom_wall, self._scan, self._conflicts = {}, {}, keep(self._scan), keep(self._conflicts)
            self._done_ns = -1
            self.gstate, self.latched = GuidanceState.start(1, 0), {}
        self._odom = {k: v for k, v in self._odom.items() if k >= ns - 2_000_000_000}
        self._odom_wall = {k: v for k, v in self._odom_wall.items() if k in self._odom}
        self._odom[ns] = msg
        self._odom_wall[ns] = self._last_odom_wall = time.monotonic()
        self._try()

    def _on_scan(self, msg: LaserScan) -> None:
        try:
            self._scan = {convert.stamp_to_ns(msg.header.stamp): convert.scan_ranges(msg, self.angles)}
        except convert.MessageError as exc:
            return self._reject("scan", exc)
        self._try()

    def _on_conflicts(self, msg: PointCloud2) -> None:
        try:
            rows = convert.conflicts_from_cloud(msg)
        except convert.MessageError as exc:
            return self._reject("conflicts", exc)
        self._conflicts = {convert.stamp_to_ns(msg.header.stamp): (rows, time.monotonic())}
        self._try()

    def _on_timer(self) -> None:
        now = time.monotonic()
        for ns, (_, t0) in list(self._conflicts.items()):
            if ns > self._done_ns and now - t0 >= self.config.sync_timeout_s:
                self._compute(ns, force=True)
        self._watchdog(now)

    # --- stale data ---------------------------------------------------------------------------
    def _watchdog(self, now: float) -> None:
        cfg, lim = self.config, self.core.profile.vehicle
        if self._odom and self.mission is not None:
            ns = max(self._odom)
            if ns > self._done_ns and ns not in self._conflicts and now - self._odom_wall[ns] > cfg.conflicts_timeout_s:
                try:
                    self._degraded_step(ns)
                except Exception as exc:  # noqa: BLE001 - the fallback itself must not take the node down
                    self._done_ns = ns
                    self.get_logger().error(f"degraded step failed: {exc!r}", throttle_duration_sec=2.0)
                    self._loiter(self._odom[ns].header.stamp)
                return
        if self._last_odom_wall is not None and now - self._last_odom_wall > cfg.odom_timeout_s:
            if now - self._last_cmd_wall >= lim.dt_s:
                self._set_mode("FAILSAFE", f"odometry stale for {now - self._last_odom_wall:.2f} s: loitering")
                self._loiter(self.get_clock().now().to_msg())

    def _loiter(self, stamp) -> None:
        lim = self.core.profile.vehicle
        self.failsafe_steps += 1
        self._publish_cmd(stamp, lim.v_min_m_s, self.config.failsafe_turn_fraction * lim.omega_max_rad_s)

    def _degraded_step(self, ns: int) -> None:
        """One step without conflicts: static avoidance from the own scan at v_min, or loiter."""
        self._done_ns = ns
        odom = self._odom[ns]
        if ns not in self._scan:
            self._set_mode("FAILSAFE", "conflicts and scan stale: loitering")
            return self._loiter(odom.header.stamp)
        x, y, psi, v, omega = convert.odometry_state(odom)
        pos = np.array([[x, y]])
        prof = self.core.profile
        det = detect(pos, np.array([[v * np.cos(psi), v * np.sin(psi)]]), np.array([psi]), self._scan[ns][None],
                     self.angles, np.zeros((1, 0, 2)), np.zeros((1, 0, 2)), prof.sensing, prof.guidance)
        self.mission, _, _ = ms.advance(self.mission, pos, scan_points(pos, np.array([psi]), self.angles,
                                                                       self._scan[ns][None]),
                                        prof.guidance.waypoint_radius_m, prof.guidance.abort_radius_m)
        if self.mission.done[0]:
            v_c, w_c = prof.vehicle.v_min_m_s, 0.0
        else:
            state = dataclasses.replace(self.gstate, direction=np.zeros((1, 0), dtype=int))
            cmd, _ = self.core.step(det, pos, np.array([psi]), np.array([v]), np.array([omega]),
                                    self.mission.active_waypoint(), self.mission.is_final(), state)
            v_c, w_c = prof.vehicle.v_min_m_s, float(cmd.omega_rad_s[0])
        if not np.isfinite(w_c):
            w_c = 0.0
        w_c = float(np.clip(w_c, -prof.vehicle.omega_max_rad_s, prof.vehicle.omega_max_rad_s))
        self.failsafe_steps += 1
        self._set_mode("FAILSAFE", f"conflicts stale for {time.monotonic() - self._odom_wall[ns]:.2f} s: "
                       "static avoidance from the own scan at v_min, intruders unknown")
        self._publish_status(odom.header.stamp, "FAILSAFE", 0.0, STATIC if np.isfinite(det.static_range_m[0]) else 0,
                             -1, np.zeros(0), 0, v_c, w_c, None)
        self._publish_cmd(odom.header.stamp, v_c, w_c)

    def _try(self) -> None:
        for ns in list(self._conflicts):
            if ns > self._done_ns:
                self._compute(ns, force=False)

    # --- one control step -------------------------------------------------------------------
    def _compute(self, ns: int, force: bool) -> None:
        try:
            self._compute_step(ns, force)
        except Exception as exc:  # noqa: BLE001 - a bug must not take the node down: hold safely
            self._done_ns = ns
            self.get_logger().error(f"control step failed: {exc!r}; holding v_min, straight", throttle_duration_sec=2.0)
            if ns in self._odom:
                self._publish_cmd(self._odom[ns].header.stamp, self.core.profile.vehicle.v_min_m_s, 0.0)
            self._set_mode("FAILSAFE", f"internal error: {exc!r}")

    def _compute_step(self, ns: int, force: bool) -> None:
        if ns not in self._odom or self.mission is None:
            return
        if not force and "scan" in self.config.sync_inputs and ns not in self._scan:
            return
        self._done_ns = ns
        odom = self._odom[ns]
        rows, _ = self._conflicts[ns]
        x, y, psi, v, omega = convert.odometry_state(odom)
        pos = np.array([[x, y]])
        det, ids = detection_from_rows(rows, psi)
        ranges = self._scan.get(ns, np.full(len(self.angles), np.inf))[None]
        points = scan_points(pos, np.array([psi]), self.angles, ranges)
        g = self.core.profile.guidance
        self.mission, reached, aborted = ms.advance(self.mission, pos, points, g.waypoint_radius_m, g.abort_radius_m)
        for flag, word in ((reached, "reached"), (aborted, "aborted (inside an obstacle's safety boundary)")):
            if flag[0]:
                self.get_logger().info(f"waypoint {int(self.mission.active[0]) - 1} {word}")
        state = dataclasses.replace(self.gstate, direction=np.array([[self.latched.get(int(i), 0) for i in ids]], dtype=int))
        lim = self.core.profile.vehicle
        if self.mission.done[0]:
            v_c, w_c, mode, reason = lim.v_min_m_s, 0.0, "DONE", "last waypoint handled"
            eta, kind, crit, direction = 1.0, 0, -1, 0
        else:
            cmd, self.gstate = self.core.step(det, pos, np.array([psi]), np.array([v]), np.array([omega]),
                                              self.mission.active_waypoint(), self.mission.is_final(), state)
            self.latched = {int(i): int(d) for i, d in zip(ids, self.gstate.direction[0]) if d != 0}
            v_c, w_c = float(cmd.v_m_s[0]), float(cmd.omega_rad_s[0])
            mode = MODE_NAMES[int(cmd.mode[0])]
            eta, kind = float(cmd.eta[0]), int(cmd.critical_kind[0])
            crit, direction = int(cmd.critical_index[0]), int(cmd.direction[0])
            reason = self._reason(mode, kind, crit, det, ids, direction)
        if not (np.isfinite(v_c) and np.isfinite(w_c)):  # never publish a non-finite command
            v_c, w_c = lim.v_min_m_s, 0.0
        v_c = float(np.clip(v_c, lim.v_min_m_s, lim.v_max_m_s))
        w_c = float(np.clip(w_c, -lim.omega_max_rad_s, lim.omega_max_rad_s))
        point = (x + det.static_range_m[0] * np.cos(psi + det.static_bearing_rad[0]),
                 y + det.static_range_m[0] * np.sin(psi + det.static_bearing_rad[0])) if kind == STATIC else None
        self._publish_status(odom.header.stamp, mode, eta, kind, crit, ids, direction, v_c, w_c, point)
        self._set_mode(mode, reason)
        self._publish_cmd(odom.header.stamp, v_c, w_c)

    def _reason(self, mode, kind, crit, det, ids, direction) -> str:
        if kind == STATIC:
            return (f"static obstacle at {det.static_range_m[0]:.2f} m, bearing "
                    f"{np.degrees(det.static_bearing_rad[0]):.0f} deg, passing {cf.direction_name(direction)}")
        if kind == INTRUDER:
            return (f"intruder {int(ids[crit])} in conflict (d_c {det.intruder_metrics.d_c_m[0, crit]:.2f} m, "
                    f"tau {det.intruder_metrics.tau_s[0, crit]:.1f} s), resolving {cf.direction_name(direction)}")
        return "no obstacle inside the safety boundary and no conflict"

    def _publish_cmd(self, stamp, v_c: float, w_c: float) -> None:
        self._last_cmd_wall = time.monotonic()
        if self.config.cmd_vel_stamped:
            msg = TwistStamped()
            msg.header.stamp, msg.header.frame_id = stamp, "base_link"
            msg.twist.linear.x, msg.twist.angular.z = v_c, w_c
        else:
            msg = Twist()
            msg.linear.x, msg.angular.z = v_c, w_c
        self.pub_cmd.publish(msg)

    def _publish_status(self, stamp, mode, eta, kind, crit, ids, direction, v_c, w_c, point) -> None:
        m = self.mission
        obj = "static" if kind == STATIC else (f"intruder:{int(ids[crit])}" if kind == INTRUDER else "none")
        values = {
            "stamp_ns": str(convert.stamp_to_ns(stamp)), "mode": mode, "eta": f"{eta:.6f}", "critical": obj,
            "direction": cf.direction_name(direction), "active_waypoint": str(int(m.active[0])),
            "reached": ",".join(str(i) for i in np.flatnonzero(m.status[0] == ms.REACHED)),
            "aborted": ",".join(str(i) for i in np.flatnonzero(m.status[0] == ms.ABORTED)),
            "rejected_messages": str(self.rejected), "failsafe_steps": str(self.failsafe_steps),
            "cmd_v": repr(v_c), "cmd_omega": repr(w_c),
            "critical_x": repr(float(point[0])) if point else "", "critical_y": repr(float(point[1])) if point else "",
        }
        self.pub_status.publish(DiagnosticStatus(level=DiagnosticStatus.OK, name="fuzzy_controller", message=mode,
                                                 hardware_id="uav", values=[KeyValue(key=k, value=v)
                                                                            for k, v in values.items()]))


def main(args: list[str] | None = None) -> int:
    return run(FuzzyController, args)


if __name__ == "__main__":
    raise SystemExit(main())

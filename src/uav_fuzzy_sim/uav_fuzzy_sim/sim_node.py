"""``uav_sim``: the scenario's world and the point-mass UAV behind standard topics.

Adapter only: ``loop.sense`` and ``dynamics.step`` from the core; publishes /clock, odom,
scan, intruders (PointCloud2), mission (Path, latched) and world_markers (latched); subscribes
to cmd_vel. Clock modes: ``lockstep`` (the next step once the command for the last state has
arrived, or after ``lockstep_timeout_s``) and ``realtime`` (one step per dt of wall time).
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
from geometry_msgs.msg import Point, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan, PointCloud2
from visualization_msgs.msg import Marker, MarkerArray

from uav_fuzzy_nav.ros import convert, qos
from uav_fuzzy_nav.ros.params import ParamSpec, declare, on_set
from uav_fuzzy_nav.ros.spin import run

from .dynamics import UAVState, clamp_command, step
from .faults import FaultInjector, SensorFaults
from .loop import sense
from .scenario import Scenario, load_scenario

PARAMS = [
    ParamSpec("scenario", "s1_straight", "scenario name in config/scenarios or a YAML path", read_only=True),
    ParamSpec("profile", "", "override the scenario's profile ('' = the scenario's)", read_only=True),
    ParamSpec("clock_mode", "lockstep", "lockstep or realtime", read_only=True, choices=("lockstep", "realtime")),
    ParamSpec("lockstep_timeout_s", 2.0, "lockstep: step anyway if no command arrives within this wall time (s)",
              0.001, 60.0),
    ParamSpec("wait_for_subscribers", 2, "odom subscribers to wait for before the first step", 0, 100),
    ParamSpec("start_delay_s", 0.5, "wall time between graph connected and the first step (s)", 0.0, 60.0),
    ParamSpec("cmd_vel_stamped", False, "subscribe to geometry_msgs/TwistStamped instead of Twist", read_only=True),
    # sensor faults (faults.SensorFaults): on what is published, never on the truth the sim flies
    ParamSpec("fault_intruder_pos_sigma_m", 0.0, "Gaussian noise on published intruder positions (m)", 0.0, 100.0,
              read_only=True),
    ParamSpec("fault_intruder_vel_sigma_m_s", 0.0, "Gaussian noise on published intruder velocities (m/s)", 0.0, 100.0,
              read_only=True),
    ParamSpec("fault_range_sigma_m", 0.0, "Gaussian noise on published scan ranges (m)", 0.0, 100.0, read_only=True),
    ParamSpec("fault_drop_rate", 0.0, "probability that a step's scan and intruder messages are not published",
              0.0, 1.0, read_only=True),
    ParamSpec("fault_delay_steps", 0, "scan and intruders published this many steps late", 0, 100, read_only=True),
    ParamSpec("fault_seed", 0, "seed of the fault random numbers", 0, 2**31 - 1, read_only=True),
]


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """The sim node's parameters, gathered once (and replaced on a valid update)."""

    scenario: Scenario
    clock_mode: str
    lockstep_timeout_s: float
    wait_for_subscribers: int
    start_delay_s: float
    cmd_vel_stamped: bool
    faults: SensorFaults
    fault_seed: int


def make_config(values: dict) -> SimConfig:
    # drops are real here (the message is not sent), so the injector itself gets drop_rate 0
    faults = SensorFaults(values["fault_intruder_pos_sigma_m"], values["fault_intruder_vel_sigma_m_s"],
                          values["fault_range_sigma_m"], 0.0, values["fault_delay_steps"])
    return SimConfig(load_scenario(values["scenario"], values["profile"] or None), values["clock_mode"],
                     values["lockstep_timeout_s"], values["wait_for_subscribers"], values["start_delay_s"],
                     values["cmd_vel_stamped"], faults, values["fault_seed"])


class UavSim(Node):
    def __init__(self, **kwargs):
        super().__init__("uav_sim", **kwargs)
        values = declare(self, PARAMS)
        self.config = make_config(values)
        self.drop_rate = values["fault_drop_rate"]
        self.dropped = 0
        self.add_on_set_parameters_callback(on_set(PARAMS, self._update))
        self.scenario = self.config.scenario
        self.profile = self.scenario.profile
        self.dt = self.profile.vehicle.dt_s
        self.n_max = int(round(self.scenario.duration_s / self.dt))
        s = self.scenario.start
        self.uav = UAVState.make(s.x_m, s.y_m, np.radians(s.psi_deg), s.v_m_s)
        self.cmd = (float(s.v_m_s), 0.0)
        self.k = 0
        self.waiting_since: float | None = None
        self.started = False
        self.finished = False
        self.timeouts = 0
        self.rejected = 0
        self._connected_at: float | None = None
        w = self.scenario.world
        self.inject = FaultInjector(self.config.faults, self.config.fault_seed, self.profile.sensing.range_m)
        self.drop_rng = np.random.default_rng(self.config.fault_seed + 1)
        self.ids = np.arange(len(w.intruders), dtype=float)
        self.radii = np.array([i.radius_m for i in w.intruders])
        self.pub_clock = self.create_publisher(Clock, "/clock", qos.CLOCK)
        self.pub_odom = self.create_publisher(Odometry, "odom", qos.STREAM)
        self.pub_scan = self.create_publisher(LaserScan, "scan", qos.STREAM)
        self.pub_intruders = self.create_publisher(PointCloud2, "intruders", qos.STREAM)
        self.pub_mission = self.create_publisher(Path, "mission", qos.LATCHED)
        self.pub_world = self.create_publisher(MarkerArray, "world_markers", qos.LATCHED)
        stamped = self.config.cmd_vel_stamped
        self.create_subscription(TwistStamped if stamped else Twist, "cmd_vel", self._on_cmd, qos.STREAM)
        self.pub_mission.publish(convert.path(convert.ns_to_stamp(0), self.scenario.waypoints))
        self.pub_world.publish(self._world_markers())
        if self.config.clock_mode == "lockstep":
            self.create_timer(0.01, self._lockstep_timer)
        else:
            self.create_timer(self.dt, self._realtime_timer)
        self.get_logger().info(f"scenario {self.scenario.name}, profile {self.profile.name}, "
                               f"{self.config.clock_mode}, {self.n_max} steps")

    def _update(self, updates: dict) -> None:
        keep = ("lockstep_timeout_s", "wait_for_subscribers", "start_delay_s")
        self.config = dataclasses.replace(self.config, **{k: v for k, v in updates.items() if k in keep})

    # --- commands -----------------------------------------------------------------------------
    def _on_cmd(self, msg) -> None:
        t = msg.twist if isinstance(msg, TwistStamped) else msg
        v, w = t.linear.x, t.angular.z
        if not (np.isfinite(v) and np.isfinite(w)):
            self.rejected += 1
            self.get_logger().warn(f"rejected non-finite cmd_vel ({self.rejected} so far)", throttle_duration_sec=2.0)
            return
        self.cmd = (float(v), float(w))
        if self.config.clock_mode == "lockstep" and self.waiting_since is not None:
            self._advance()

    # --- clocking ------------------------------------------------------------------------------
    def _ready(self) -> bool:
        if self.started:
            return True
        need = self.config.wait_for_subscribers
        if self.pub_odom.get_subscription_count() >= need and (need == 0 or self.count_publishers("cmd_vel") >= 1):
            if self._connected_at is None:
                self._connected_at = time.monotonic()
            if time.monotonic() - self._connected_at >= self.config.start_delay_s:
                self.started = True
                self.get_logger().info("graph connected: starting")
                self._publish_state()
        return self.started

    def _lockstep_timer(self) -> None:
        if not self._ready() or self.finished:
            return
        if self.waiting_since is not None and time.monotonic() - self.waiting_since > self.config.lockstep_timeout_s:
            self.timeouts += 1
            self.get_logger().warn(f"no command for step {self.k} within the timeout; stepping with the last one "
                                   f"({self.timeouts} timeouts)", throttle_duration_sec=2.0)
            self._advance()

    def _realtime_timer(self) -> None:
        if not self._ready() or self.finished:
            return
        self._advance()

    def _advance(self) -> None:
        self.waiting_since = None
        v_c, w_c = clamp_command(np.array([self.cmd[0]]), np.array([self.cmd[1]]), self.profile.vehicle)
        self.uav = step(self.uav, v_c, w_c, self.profile.vehicle)
        self.k += 1
        if self.k >= self.n_max:
            self.finished = True
            self.get_logger().info(f"scenario duration reached at step {self.k}")
        self._publish_state()

    def _publish_state(self) -> None:
        ns = int(round(self.k * self.dt * 1e9))
        stamp = convert.ns_to_stamp(ns)
        self.pub_clock.publish(Clock(clock=stamp))
        p, v = self.scenario.world.intruder_states(self.k * self.dt)
        ranges, rel = sense(self.scenario.world, self.uav, self.profile)
        ranges, p, v = self.inject(ranges, p[None], v[None])  # identity unless faults are configured
        if self.drop_rate and self.drop_rng.random() < self.drop_rate:
            self.dropped += 1
        else:
            self.pub_intruders.publish(convert.intruder_cloud(stamp, p[0], v[0], self.radii, self.ids))
            self.pub_scan.publish(convert.laser_scan(stamp, rel, ranges[0], self.profile.sensing.range_m))
        u = self.uav
        self.pub_odom.publish(convert.odometry(stamp, u.x_m[0], u.y_m[0], u.psi_rad[0], u.v_m_s[0], u.omega_rad_s[0]))
        if not self.finished:
            self.waiting_since = time.monotonic()

    def _world_markers(self) -> MarkerArray:
        arr = MarkerArray()
        w = self.scenario.world
        for i, poly in enumerate(w.polygons):
            m = Marker(ns="obstacles", id=i, type=Marker.LINE_STRIP, action=Marker.ADD)
            m.header.frame_id = "map"
            m.pose.orientation.w, m.scale.x, m.color.a = 1.0, 0.1, 1.0
            m.points = [Point(x=float(x), y=float(y)) for x, y in np.vstack([poly.vertices, poly.vertices[:1]])]
            arr.markers.append(m)
        for j, c in enumerate(w.circles):
            m = Marker(ns="obstacles", id=len(w.polygons) + j, type=Marker.CYLINDER, action=Marker.ADD)
            m.header.frame_id = "map"
            m.pose.position.x, m.pose.position.y = float(c.center[0]), float(c.center[1])
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = 2 * c.radius_m
            m.scale.z, m.color.a = 0.5, 1.0
            arr.markers.append(m)
        return arr


def main(args: list[str] | None = None) -> int:
    return run(UavSim, args)


if __name__ == "__main__":
    raise SystemExit(main())

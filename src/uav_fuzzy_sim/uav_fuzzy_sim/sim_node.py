"""``uav_sim``: the scenario's world and the point-mass UAV behind standard topics.

Adapter only: ``loop.sense`` and ``dynamics.step`` from the core; publishes /clock, odom,
scan, intruders (PointCloud2), mission (Path, latched) and world_markers (latched); subscribes
to cmd_vel; writes the ground truth of every step (``truth.TruthLog``) when ``truth_file`` is
set. Clock modes:

* ``lockstep``: the next step once the command *for the current state* has arrived (with
  ``cmd_vel_stamped`` its stamp must be the state's; an unstamped Twist is taken as the
  answer to whatever state is current). No wall clock decides what a step computes: a command
  that does not come within ``lockstep_resend_s`` is a stall, reported (log, /diagnostics) and
  answered by re-sending the same state, which every node recognises by its stamp.
* ``realtime``: one step per dt of wall time with the newest command; a vehicle that has had
  no command for ``cmd_timeout_s`` flies its own failsafe (loiter), as an autopilot does
  when its offboard setpoints stop.

The first step waits until every node named in ``wait_for_nodes`` subscribes to odom (and a
cmd_vel publisher exists), then ``start_delay_s``.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock as RclClock, ClockType
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan, PointCloud2
from visualization_msgs.msg import Marker, MarkerArray

from uav_fuzzy_nav.ros import convert, qos
from uav_fuzzy_nav.ros.diagnostics import Diagnostics
from uav_fuzzy_nav.ros.managed import ManagedNode
from uav_fuzzy_nav.ros.params import ParameterError, ParamSpec, declare, frame_specs, frames_of, on_set
from uav_fuzzy_nav.ros.spin import executor_spec, run

from .dynamics import UAVState, clamp_command, step
from .faults import FaultInjector, SensorFaults
from .loop import sense
from .scenario import Scenario, load_scenario
from .truth import TruthLog

_HANDSHAKE_S = 0.25  # lockstep: the first state is sent again this often until the first command arrives
_READY_WAIT_S = 10.0  # longest wait for the awaited nodes to report their inputs matched

PARAMS = [
    executor_spec(),
    ParamSpec("scenario", "s1_straight", "scenario name in config/scenarios or a YAML path", read_only=True),
    ParamSpec("profile", "", "override the scenario's profile ('' = the scenario's)", read_only=True),
    ParamSpec("clock_mode", "lockstep", "lockstep or realtime", read_only=True, choices=("lockstep", "realtime")),
    ParamSpec("lockstep_resend_s", 2.0, "lockstep: no command within this wall time is a stall: report it and "
              "re-send the same state (s)", 0.01, 600.0),
    ParamSpec("wait_for_nodes", ["conflict_detector", "fuzzy_controller"], "nodes (names in this namespace) that "
              "must subscribe to odom before the first step ([none]: start at once)", read_only=True),
    ParamSpec("start_delay_s", 0.5, "wall time between graph connected and the first step (s)", 0.0, 60.0),
    ParamSpec("cmd_vel_stamped", False, "subscribe to geometry_msgs/TwistStamped instead of Twist", read_only=True),
    ParamSpec("cmd_timeout_s", 0.5, "realtime: the vehicle loiters on its own after this long without a command (s)",
              0.01, 600.0),
    ParamSpec("truth_file", "", "write the ground truth of every step to this CSV file ('' = none)", read_only=True),
    ParamSpec("stop_on_collision", True, "end the run at the first step with a collision", read_only=True),
    # the one world frame everything is published in (set it to odom to feed a REP 105 odom stack)
    *frame_specs(odom=False),
    # sensor faults (faults.SensorFaults): on what is published, never on the truth the sim flies
    ParamSpec("fault_intruder_pos_sigma_m", 0.0, "Gaussian noise on published intruder positions (m)", 0.0, 100.0,
              read_only=True),
    ParamSpec("fault_intruder_vel_sigma_m_s", 0.0, "Gaussian noise on published intruder velocities (m/s)", 0.0, 100.0,
              read_only=True),
    ParamSpec("fault_range_sigma_m", 0.0, "Gaussian noise on published scan ranges (m)", 0.0, 100.0, read_only=True),
    ParamSpec("fault_drop_rate", 0.0, "probability that a step's scan and intruder update is lost (realtime: not "
              "sent; lockstep: the last one sent again, as in-process)", 0.0, 1.0, read_only=True),
    ParamSpec("fault_delay_steps", 0, "scan and intruders published this many steps late", 0, 100, read_only=True),
    ParamSpec("fault_seed", 0, "seed of the fault random numbers", 0, 2**31 - 1, read_only=True),
    ParamSpec("fault_odom_every_steps", 1, "realtime: publish odometry only every n-th step (a slow odometry)", 1, 100,
              read_only=True),
    ParamSpec("fault_scan_best_effort", False, "publish the scan best-effort (sensor-data QoS)", read_only=True),
]


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """The sim node's parameters, gathered once (and replaced on a valid update)."""

    scenario: Scenario
    clock_mode: str
    lockstep_resend_s: float
    wait_for_nodes: tuple[str, ...]
    start_delay_s: float
    cmd_vel_stamped: bool
    cmd_timeout_s: float
    truth_file: str
    stop_on_collision: bool
    faults: SensorFaults
    fault_drop_rate: float
    fault_seed: int
    fault_odom_every_steps: int
    fault_scan_best_effort: bool


def make_config(values: dict) -> SimConfig:
    lockstep = values["clock_mode"] == "lockstep"
    if lockstep and values["fault_odom_every_steps"] != 1:
        raise ParameterError("parameter fault_odom_every_steps: must be 1 in lockstep (each step needs a command, "
                             "and commands answer odometry)")
    # lockstep: a lost update is the last one again (the in-process model, deterministic);
    # realtime: the message is really not sent
    faults = SensorFaults(values["fault_intruder_pos_sigma_m"], values["fault_intruder_vel_sigma_m_s"],
                          values["fault_range_sigma_m"], values["fault_drop_rate"] if lockstep else 0.0,
                          values["fault_delay_steps"])
    nodes = tuple(n for n in values["wait_for_nodes"] if n and n != "none")
    return SimConfig(load_scenario(values["scenario"], values["profile"] or None), values["clock_mode"],
                     values["lockstep_resend_s"], nodes, values["start_delay_s"], values["cmd_vel_stamped"],
                     values["cmd_timeout_s"], values["truth_file"], values["stop_on_collision"], faults,
                     values["fault_drop_rate"], values["fault_seed"], values["fault_odom_every_steps"],
                     values["fault_scan_best_effort"])


class UavSim(ManagedNode):
    def __init__(self, **kwargs):
        self.truth = None
        super().__init__("uav_sim", **kwargs)

    def configure(self) -> None:
        """Parameters, scenario, vehicle state, truth log, publishers (lifecycle configure)."""
        values = declare(self, PARAMS)
        self.config = cfg = make_config(values)
        self.frames = frames_of(values)
        self.add_on_set_parameters_callback(on_set(PARAMS, self._update))
        self.lockstep = cfg.clock_mode == "lockstep"
        self.scenario = cfg.scenario
        self.profile = self.scenario.profile
        self.dt = self.profile.vehicle.dt_s
        self.n_max = int(round(self.scenario.duration_s / self.dt))
        s = self.scenario.start
        self.uav = UAVState.make(s.x_m, s.y_m, np.radians(s.psi_deg), s.v_m_s)
        self.cmd = (float(s.v_m_s), 0.0)
        self.cmd_source = "initial"
        self.cmd_k = 0                  # step at which the applied command arrived
        self.cmd_wall = None            # wall time of the newest command
        self.k = 0
        self.waiting_since: float | None = None
        self.started = False
        self.finished = False
        self.end_reason = ""
        self.stalls = 0
        self.rejected = 0
        self.stale_cmds = 0
        self.dropped = 0
        self.vehicle_failsafe_steps = 0
        self._sent: list = []
        self._connected_at: float | None = None
        self._ready_warned = False
        self._ready_at: float | None = None
        w = self.scenario.world
        self.inject = FaultInjector(cfg.faults, cfg.fault_seed, self.profile.sensing.range_m)
        self.drop_rng = np.random.default_rng(cfg.fault_seed + 1)
        self.ids = np.arange(len(w.intruders), dtype=float)
        self.radii = np.array([i.radius_m for i in w.intruders])
        self.truth = TruthLog(cfg.truth_file, self.scenario) if cfg.truth_file else None
        self.pub_clock = self.create_publisher(Clock, "/clock", qos.CLOCK_OUT)
        self.pub_odom = self.create_publisher(Odometry, "odom", qos.STREAM_OUT)
        self.pub_scan = self.create_publisher(LaserScan, "scan", qos.SENSOR_IN if cfg.fault_scan_best_effort
                                              else qos.STREAM_OUT)
        self.pub_intruders = self.create_publisher(PointCloud2, "intruders", qos.STREAM_OUT)
        self.pub_mission = self.create_publisher(Path, "mission", qos.LATCHED)
        self.pub_world = self.create_publisher(MarkerArray, "world_markers", qos.LATCHED)
        self.diagnostics = Diagnostics(self)
        self._node_ready: dict[str, str] = {}  # node full name -> its 'ready' on /diagnostics

    def activate(self) -> None:
        """Command and diagnostics subscriptions, the latched mission and world, the step timers
        (lifecycle activate; the timers are destroyed on deactivate, which pauses the vehicle)."""
        cfg = self.config
        self._diag_sub = self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics,
                                                  qos.DIAGNOSTICS)
        stamped = cfg.cmd_vel_stamped
        self.sub_cmd = self.create_subscription(TwistStamped if stamped else Twist, "cmd_vel", self._on_cmd, qos.STREAM)
        self.pub_mission.publish(convert.path(convert.ns_to_stamp(0), self.scenario.waypoints, self.frames.map))
        self.pub_world.publish(self._world_markers())
        steady = RclClock(clock_type=ClockType.STEADY_TIME)
        if self.lockstep:
            self.create_timer(0.01, self._lockstep_timer, clock=steady)
            if not stamped:
                self.get_logger().warn("lockstep with unstamped cmd_vel: any Twist answers the current state "
                                       "(set cmd_vel_stamped for commands matched by stamp)")
        else:
            self.create_timer(self.dt, self._realtime_timer, clock=steady)
        self.create_timer(1.0, self._diagnose, clock=steady)
        self.get_logger().info(f"scenario {self.scenario.name}, profile {self.profile.name}, "
                               f"{cfg.clock_mode}, {self.n_max} steps")

    def _update(self, updates: dict) -> None:
        keep = ("lockstep_resend_s", "start_delay_s", "cmd_timeout_s")
        self.config = dataclasses.replace(self.config, **{k: v for k, v in updates.items() if k in keep})

    def on_cleanup(self, state):
        self._close_truth()
        return super().on_cleanup(state)

    def on_shutdown(self, state):
        self._close_truth()
        return super().on_shutdown(state)

    def _close_truth(self) -> None:
        if self.truth is not None:
            self.truth.close()
            self.truth = None

    def destroy_node(self):
        self._close_truth()
        return super().destroy_node()

    def _stamp_ns(self, k: int) -> int:
        return int(round(k * self.dt * 1e9))

    # --- commands -----------------------------------------------------------------------------
    def _on_cmd(self, msg) -> None:
        t = msg.twist if isinstance(msg, TwistStamped) else msg
        v, w = t.linear.x, t.angular.z
        if not (np.isfinite(v) and np.isfinite(w)):
            self.rejected += 1
            self.get_logger().warn(f"rejected non-finite cmd_vel ({self.rejected} so far)", throttle_duration_sec=2.0)
            return
        if self.lockstep:
            if self.waiting_since is None:
                self.stale_cmds += 1  # not waiting for one (before the start, or a duplicate answer)
                return
            if isinstance(msg, TwistStamped) and convert.stamp_to_ns(msg.header.stamp) != self._stamp_ns(self.k):
                self.stale_cmds += 1  # the answer to another state
                return
        self.cmd, self.cmd_source, self.cmd_k, self.cmd_wall = (float(v), float(w)), "controller", self.k, \
            time.monotonic()
        if self.lockstep:
            self._advance()

    def _on_diagnostics(self, msg) -> None:
        if self.started:
            return
        for st in msg.status:
            for kv in st.values:
                if kv.key == "ready":
                    self._node_ready[st.name] = kv.value

    # --- clocking ------------------------------------------------------------------------------
    def _ready(self) -> bool:
        if self.started:
            return True
        names = self.config.wait_for_nodes
        ns = self.get_namespace()
        subs = {(i.node_name, i.node_namespace) for i in self.get_subscriptions_info_by_topic(self.pub_odom.topic_name)}
        # every subscription the graph knows of on our streams is matched (none would miss step 0)
        matched = all(pub.get_subscription_count() >= len(self.get_subscriptions_info_by_topic(pub.topic_name))
                      for pub in (self.pub_odom, self.pub_scan, self.pub_intruders, self.pub_clock))
        # an awaited node that reports on /diagnostics must say its own inputs are matched
        reporting = {(i.node_name, i.node_namespace) for i in self.get_publishers_info_by_topic("/diagnostics")}
        prefix = ns.strip("/")
        said_ready = all(self._node_ready.get(f"{prefix}/{n}" if prefix else n) in ("1", "True")
                         for n in names if (n, ns) in reporting)
        connected = (all((n, ns) in subs for n in names) and matched
                     and (not names or self.sub_cmd.get_publisher_count() >= 1))
        now = time.monotonic()
        if not connected:
            self._connected_at = self._ready_at = None
            return False
        if self._connected_at is None:
            self._connected_at = now
        if not said_ready:
            if now - self._connected_at < _READY_WAIT_S:
                return False
            if not self._ready_warned:  # e.g. a QoS-incompatible publisher that can never match
                self._ready_warned = True
                self.get_logger().warn(f"awaited nodes did not report their inputs matched within {_READY_WAIT_S} s "
                                       f"({self._node_ready}); starting anyway")
        if self._ready_at is None:
            self._ready_at = now
        if now - self._ready_at >= self.config.start_delay_s:
            self.started = True
            self.get_logger().info(f"graph connected ({', '.join(names) or 'no nodes awaited'}): starting")
            self._publish_state()
        return self.started

    def _lockstep_timer(self) -> None:
        if not self._ready() or self.finished or self.waiting_since is None:
            return
        waited = time.monotonic() - self.waiting_since
        if self.cmd_source == "initial" and waited > _HANDSHAKE_S:
            # the first state may reach a node before all its links are matched (discovery under
            # load): send it again until the first command comes; the same state, so nothing changes
            for pub, m in self._sent:
                pub.publish(m)
            self.waiting_since = time.monotonic()
        elif waited > self.config.lockstep_resend_s:
            self.stalls += 1
            self.get_logger().error(f"lockstep stall: no command for step {self.k} within {waited:.1f} s; "
                                    f"re-sending its state ({self.stalls} stalls)", throttle_duration_sec=2.0)
            for pub, m in self._sent:
                pub.publish(m)
            self.waiting_since = time.monotonic()

    def _realtime_timer(self) -> None:
        if not self._ready() or self.finished:
            return
        if self.cmd_wall is not None and time.monotonic() - self.cmd_wall > self.config.cmd_timeout_s:
            if self.cmd_source != "vehicle_failsafe":
                self.get_logger().warn(f"no command for {self.config.cmd_timeout_s} s: vehicle failsafe (loiter)")
            lim = self.profile.vehicle
            self.cmd, self.cmd_source = (lim.v_min_m_s, 0.5 * lim.omega_max_rad_s), "vehicle_failsafe"
            self.vehicle_failsafe_steps += 1
        self._advance()

    def _advance(self) -> None:
        self.waiting_since = None
        v_c, w_c = clamp_command(np.array([self.cmd[0]]), np.array([self.cmd[1]]), self.profile.vehicle)
        u = self.uav
        collided = False
        if self.truth is not None:
            state = (float(u.x_m[0]), float(u.y_m[0]), float(u.psi_rad[0]), float(u.v_m_s[0]),
                     float(u.omega_rad_s[0]))
            collided = self.truth.write(self.k, self.k * self.dt, state, (float(v_c[0]), float(w_c[0])),
                                        self.k - self.cmd_k, self.cmd_source)
        self.uav = step(self.uav, v_c, w_c, self.profile.vehicle)
        self.k += 1
        if collided and self.config.stop_on_collision:
            self._finish(f"collision at step {self.k - 1}")
        elif self.k >= self.n_max:
            self._finish(f"scenario duration reached at step {self.k}")
        else:
            self._publish_state()

    def _finish(self, reason: str) -> None:
        self.finished, self.end_reason = True, reason
        self.get_logger().info(reason)
        self._diagnose()

    def _publish_state(self) -> None:
        stamp = convert.ns_to_stamp(self._stamp_ns(self.k))
        p, v = self.scenario.world.intruder_states(self.k * self.dt)
        ranges, rel = sense(self.scenario.world, self.uav, self.profile)
        ranges, p, v = self.inject(ranges, p[None], v[None])  # identity unless faults are configured
        u = self.uav
        sent = [(self.pub_clock, Clock(clock=stamp))]
        if not self.lockstep and self.config.fault_drop_rate and self.drop_rng.random() < self.config.fault_drop_rate:
            self.dropped += 1
        else:
            sent += [(self.pub_intruders, convert.intruder_cloud(stamp, p[0], v[0], self.radii, self.ids,
                                                                      self.frames.map)),
                     (self.pub_scan, convert.laser_scan(stamp, rel, ranges[0], self.profile.sensing.range_m,
                                                           self.frames.base))]
        if self.lockstep or self.k % self.config.fault_odom_every_steps == 0:
            sent.append((self.pub_odom, convert.odometry(stamp, u.x_m[0], u.y_m[0], u.psi_rad[0], u.v_m_s[0],
                                                         u.omega_rad_s[0], self.frames.map, self.frames.base)))
        for pub, m in sent:
            pub.publish(m)
        self._sent = sent
        if self.lockstep:
            self.waiting_since = time.monotonic()

    def _diagnose(self) -> None:
        if self.finished:
            level, message = "OK", f"finished: {self.end_reason}"
        elif self.lockstep and self.waiting_since is not None and \
                time.monotonic() - self.waiting_since > self.config.lockstep_resend_s:
            level, message = "ERROR", f"lockstep stall at step {self.k}"
        elif self.cmd_source == "vehicle_failsafe":
            level, message = "ERROR", "no command: vehicle failsafe"
        else:
            level, message = ("OK", f"step {self.k}") if self.started else ("OK", "waiting for the graph")
        self.diagnostics.update(level, message, lambda: {
            "step": self.k, "clock_mode": self.config.clock_mode, "stalls": self.stalls,
            "rejected_cmd_vel": self.rejected, "stale_cmd_vel": self.stale_cmds, "dropped_updates": self.dropped,
            "vehicle_failsafe_steps": self.vehicle_failsafe_steps, "finished": int(self.finished)})

    def _world_markers(self) -> MarkerArray:
        arr = MarkerArray()
        w = self.scenario.world
        for i, poly in enumerate(w.polygons):
            m = Marker(ns="obstacles", id=i, type=Marker.LINE_STRIP, action=Marker.ADD)
            m.header.frame_id = self.frames.map
            m.pose.orientation.w, m.scale.x, m.color.a = 1.0, 0.1, 1.0
            m.points = [Point(x=float(x), y=float(y)) for x, y in np.vstack([poly.vertices, poly.vertices[:1]])]
            arr.markers.append(m)
        for j, c in enumerate(w.circles):
            m = Marker(ns="obstacles", id=len(w.polygons) + j, type=Marker.CYLINDER, action=Marker.ADD)
            m.header.frame_id = self.frames.map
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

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
cmd_vel publisher exists), then ``start_delay_s``. With ``vehicle_interface`` ardupilot the state
is ArduPilot's DDS topics (``ardupilot_vehicle``: the awaited node subscribes to the pose), with
mavlink a PX4-like MAVLink vehicle (``mavlink_vehicle``: the awaited node subscribes to the scan,
and the bridge's heartbeat must have come); ``adsb_url`` also sends the intruders as ADS-B.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock as RclClock, ClockType
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan, PointCloud2
from visualization_msgs.msg import MarkerArray

from uav_fuzzy_nav.bridges import mavlink as mv
from uav_fuzzy_nav.command_policy import loiter_command
from uav_fuzzy_nav.ros import convert, qos
from uav_fuzzy_nav.ros.diagnostics import Diagnostics
from uav_fuzzy_nav.ros.managed import ManagedNode
from uav_fuzzy_nav.ros.params import declare, frames_of, on_set
from uav_fuzzy_nav.ros.spin import run
from uav_fuzzy_nav.traffic.geodetic import LocalOrigin

from ..sim.dynamics import UAVState, clamp_command, step, vertical_step
from ..sim.faults import FaultInjector
from ..sim.loop import sense
from . import ardupilot_vehicle as apv
from . import mavlink_vehicle as mlv
from .sim_params import PARAMS, make_config  # the node's parameters
from .sim_vehicle import SimVehicle, traffic_for, traffic_of, world_markers
from .start_gate import READY_WAIT_S, Gate, StartGate
from .truth import TruthLog, truth_path_of

_HANDSHAKE_S = 0.25  # lockstep: the first state is sent again this often until the first command arrives


class UavSim(ManagedNode):
    def __init__(self, **kwargs):
        self.crafts: list[SimVehicle] = []
        super().__init__("uav_sim", **kwargs)

    # the single-UAV view (a paper scenario has one craft; tests and tools read these)
    pub_odom = property(lambda self: self.crafts[0].pub_odom)
    pub_scan = property(lambda self: self.crafts[0].pub_scan)
    pub_intruders = property(lambda self: self.crafts[0].pub_intruders)
    uav = property(lambda self: self.crafts[0].uav)
    cmd_source = property(lambda self: self.crafts[0].cmd_source)

    def configure(self) -> None:
        """Parameters, scenario, vehicle states, truth logs, publishers (lifecycle configure)."""
        values = declare(self, PARAMS)
        self.config = cfg = make_config(values)
        self.frames = frames_of(values)
        self.add_on_set_parameters_callback(on_set(PARAMS, self._update))
        self.lockstep = cfg.clock_mode == "lockstep"
        self.scenario = sc = cfg.scenario
        self.profile = sc.profile
        self.dt = self.profile.vehicle.dt_s
        self.n_max = int(round(sc.duration_s / self.dt))
        self.k = 0
        self.waiting_since: float | None = None
        self.started = False
        self.finished = False
        self.end_reason = ""
        self.stalls = 0
        self.rejected = 0
        self.stale_cmds = 0
        self.dropped = 0
        self._sent: list = []
        self.gate = StartGate(cfg.wait_for_nodes)
        self.drop_rng = np.random.default_rng(cfg.fault_seed + 1)
        names = [v.name for v in sc.vehicles]
        stream = qos.SENSOR_IN if cfg.fault_scan_best_effort else qos.STREAM_OUT
        self.crafts = []
        for i, v in enumerate(sc.vehicles):
            prefix = f"{v.name}/" if v.name else ""
            others = tuple(n for j, n in enumerate(names) if j != i)
            c = SimVehicle(v, prefix, UAVState.make(v.start.x_m, v.start.y_m, np.radians(v.start.psi_deg), v.start.v_m_s),
                      (float(v.start.v_m_s), 0.0), FaultInjector(cfg.faults, cfg.fault_seed + 7919 * i,
                                                                  v.profile.sensing.range_m), z_m=float(v.start.z_m))
            c.truth = TruthLog(truth_path_of(cfg.truth_file, v.name), sc, others) if cfg.truth_file else None
            c.pub_scan = self.create_publisher(LaserScan, f"{prefix}scan", stream)
            if cfg.vehicle_interface == "ardupilot":  # the state as ArduPilot's DDS topics (ardupilot_vehicle)
                c.ap = apv.ApTopics(self, cfg.ap_prefix, LocalOrigin(*cfg.home))
                c.pub_odom = c.ap.pose  # the state's publisher, whose subscribers the start waits for
            elif cfg.vehicle_interface == "mavlink":  # the state over MAVLink (mavlink_vehicle)
                c.mav = mlv.MavlinkEndpoint(cfg.mavlink_url, LocalOrigin(*cfg.home), cfg.mavlink_mode)
                c.pub_odom = c.pub_scan  # the one ROS stream the awaited nodes read from the sim itself
            else:
                c.pub_odom = self.create_publisher(Odometry, f"{prefix}odom", qos.STREAM_OUT)
            c.pub_intruders = self.create_publisher(PointCloud2, f"{prefix}intruders", qos.STREAM_OUT)
            c.pub_mission = self.create_publisher(Path, f"{prefix}mission", qos.LATCHED)
            self.crafts.append(c)
        self.adsb = mlv.AdsbReceiver(cfg.adsb_url, LocalOrigin(*cfg.home)) if cfg.adsb_url else None
        self.pub_clock = self.create_publisher(Clock, "/clock", qos.CLOCK_OUT)
        self.pub_world = self.create_publisher(MarkerArray, "world_markers", qos.LATCHED)
        self.diagnostics = Diagnostics(self)
        self._warm_up()

    def _warm_up(self) -> None:
        """The sensing kernels and the message builders once, unpublished: loading the compiled
        code in the first step took 0.3 s, a stall at the start of a real-time run."""
        stamp = convert.ns_to_stamp(0)
        traffic = traffic_of(self.scenario.world, self.crafts, 0.0)
        for i, c in enumerate(self.crafts):
            ranges, rel = sense(self.scenario.world, c.uav, c.profile)
            convert.laser_scan(stamp, rel, ranges[0], c.profile.sensing.range_m, c.frame(self.frames.base))
            p, v, radii, ids = traffic_for(traffic, i)
            convert.intruder_cloud(stamp, p, v, radii, ids, self.frames.map)

    def activate(self) -> None:
        """Command and diagnostics subscriptions, the latched missions and world, the step timers
        (lifecycle activate; the timers are destroyed on deactivate, which pauses the vehicles)."""
        cfg = self.config
        self._diag_sub = self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics,
                                                  qos.DIAGNOSTICS)
        stamped = cfg.cmd_vel_stamped
        for i, c in enumerate(self.crafts):
            if c.ap is not None:
                c.sub_cmd = self.create_subscription(TwistStamped, c.ap.cmd_topic, lambda m, i=i: self._on_ap_cmd(m, i),
                                                     apv.AP_QOS)
            elif c.mav is not None:
                c.sub_cmd = None  # setpoints come over MAVLink (_poll_mavlink)
            else:
                c.sub_cmd = self.create_subscription(TwistStamped if stamped else Twist, f"{c.prefix}cmd_vel",
                                                     lambda m, i=i: self._on_cmd(m, i), qos.STREAM)
            c.pub_mission.publish(convert.path(convert.ns_to_stamp(0), c.vehicle.waypoints, self.frames.map))
        self.pub_world.publish(world_markers(self.scenario.world, self.frames.map))
        steady = RclClock(clock_type=ClockType.STEADY_TIME)
        if self.lockstep:
            self.create_timer(0.01, self._lockstep_timer, clock=steady)
            if not stamped:
                self.get_logger().warn("lockstep with unstamped cmd_vel: any Twist answers the current state "
                                       "(set cmd_vel_stamped for commands matched by stamp)")
        else:
            self.create_timer(self.dt, self._realtime_timer, clock=steady)
        self.create_timer(1.0, self._diagnose, clock=steady)
        vehicles = f", vehicles {', '.join(c.vehicle.name for c in self.crafts)}" if self.scenario.multi else ""
        self.get_logger().info(f"scenario {self.scenario.name}, profile {self.profile.name}, "
                               f"{cfg.clock_mode}, {self.n_max} steps{vehicles}")

    def _update(self, updates: dict) -> None:
        keep = ("lockstep_resend_s", "start_delay_s", "cmd_timeout_s")
        self.config = dataclasses.replace(self.config, **{k: v for k, v in updates.items() if k in keep})

    def on_cleanup(self, state):
        self._close_outputs()
        return super().on_cleanup(state)

    def on_shutdown(self, state):
        self._close_outputs()
        return super().on_shutdown(state)

    def _close_outputs(self) -> None:
        """The truth files and the MAVLink links (cleanup, shutdown, destroy)."""
        for c in self.crafts:
            if c.truth is not None:
                c.truth.close()
                c.truth = None
            if c.mav is not None:
                c.mav.close()
                c.mav = None
        if getattr(self, "adsb", None) is not None:
            self.adsb.close()
            self.adsb = None

    def destroy_node(self):
        self._close_outputs()
        return super().destroy_node()

    @property
    def _bridged(self) -> bool:
        return any(c.ap is not None or c.mav is not None for c in self.crafts)

    def _stamp_ns(self, k: int) -> int:
        return int(round(k * self.dt * 1e9))

    # --- commands -----------------------------------------------------------------------------
    def _on_cmd(self, msg, i: int = 0) -> None:
        c = self.crafts[i]
        t = msg.twist if isinstance(msg, TwistStamped) else msg
        v, w, vz = t.linear.x, t.angular.z, t.linear.z
        if not (np.isfinite(v) and np.isfinite(w) and np.isfinite(vz)):
            self.rejected += 1
            self.get_logger().warn(f"rejected non-finite {c.prefix}cmd_vel ({self.rejected} so far)",
                                   throttle_duration_sec=2.0)
            return
        if self.lockstep:
            if self.waiting_since is None or c.answered:
                self.stale_cmds += 1  # not waiting for one (before the start, or a duplicate answer)
                return
            if isinstance(msg, TwistStamped) and convert.stamp_to_ns(msg.header.stamp) != self._stamp_ns(self.k):
                self.stale_cmds += 1  # the answer to another state
                return
        c.take(v, w, vz, self.k, time.monotonic())
        if self.lockstep:
            c.answered = True
            if all(x.answered for x in self.crafts):  # every vehicle has answered this state
                self._advance()

    def _poll_mavlink(self) -> None:
        """vehicle_interface mavlink: the setpoints received (the newest flown, as ``_on_cmd``
        flies a cmd_vel) and, until the start, the heartbeat that lets the bridge connect."""
        now = time.monotonic()
        for c in self.crafts:
            if c.mav is None:
                continue
            sp = c.mav.poll()
            if sp is not None:
                c.take(*mv.command_of(sp, float(c.uav.psi_rad[0])), self.k, now)
            if not self.started:
                c.mav.heartbeat(now)

    def _on_ap_cmd(self, msg: TwistStamped, i: int = 0) -> None:
        """ArduPilot's ``cmd_vel`` (base_link): flown as our command (linear.x, angular.z, linear.z)."""
        try:
            apv.command_of(msg)
        except ValueError as exc:
            self.rejected += 1
            self.get_logger().warn(f"rejected ap cmd_vel: {exc} ({self.rejected} so far)", throttle_duration_sec=2.0)
            return
        self._on_cmd(msg, i)

    def _on_diagnostics(self, msg) -> None:
        if not self.started:
            self.gate.on_diagnostics(msg)

    # --- clocking ------------------------------------------------------------------------------
    def _ready(self) -> bool:
        """Whether the run has started (``start_gate``); starts it when the gate opens."""
        if self.started:
            return True
        streams = [self.pub_clock] + [p for c in self.crafts for p in (c.pub_odom, c.pub_scan, c.pub_intruders)]
        gate, gave_up = self.gate.check(*self.gate.connected(self, self.crafts, streams), time.monotonic(),
                                        self.config.start_delay_s)
        if gave_up:
            self.get_logger().warn(f"awaited nodes did not report their inputs matched within {READY_WAIT_S} s "
                                   f"({self.gate.node_ready}); starting anyway")
        if gate is Gate.SETTLE and not self.lockstep and self._bridged:
            # behind an autopilot's interface: stream the start state (stamp 0) while settling, as an
            # autopilot streams before a flight, so that the bridge's origin, the traffic tracks and
            # our nodes are running when the first step comes (a re-sent stamp, as lockstep re-sends)
            self._publish_state()
        if gate is Gate.START:
            self.started = True
            names = self.config.wait_for_nodes
            self.get_logger().info(f"graph connected ({', '.join(names) or 'no nodes awaited'}): starting")
            self._publish_state()
        return self.started

    def _lockstep_timer(self) -> None:
        if not self._ready() or self.finished or self.waiting_since is None:
            return
        waited = time.monotonic() - self.waiting_since
        if any(c.cmd_source == "initial" for c in self.crafts) and waited > _HANDSHAKE_S:
            # the first state may reach a node before all its links are matched (discovery under
            # load): send it again until the first command comes; the same state, so nothing changes
            for pub, m in self._sent:
                pub.publish(m)
            self.waiting_since = time.monotonic()
        elif waited > self.config.lockstep_resend_s:
            self.stalls += 1
            late = [c.prefix.rstrip("/") or "cmd_vel" for c in self.crafts if not c.answered]
            self.get_logger().error(f"lockstep stall: no command for step {self.k} within {waited:.1f} s "
                                    f"({', '.join(late)}); re-sending its state ({self.stalls} stalls)",
                                    throttle_duration_sec=2.0)
            for pub, m in self._sent:
                pub.publish(m)
            self.waiting_since = time.monotonic()

    def _realtime_timer(self) -> None:
        self._poll_mavlink()
        if not self._ready() or self.finished:
            return
        for c in self.crafts:
            if c.cmd_wall is not None and time.monotonic() - c.cmd_wall > self.config.cmd_timeout_s:
                if c.cmd_source != "vehicle_failsafe":
                    self.get_logger().warn(f"no {c.prefix}cmd_vel for {self.config.cmd_timeout_s} s: vehicle "
                                           f"failsafe (loiter)")
                c.cmd, c.cmd_source = loiter_command(c.profile.vehicle), "vehicle_failsafe"  # the controller's loiter
                c.cmd_vz_m_s = 0.0  # level
                c.failsafe_steps += 1
        self._advance()

    def _advance(self) -> None:
        self.waiting_since = None
        xy = np.array([[float(c.uav.x_m[0]), float(c.uav.y_m[0])] for c in self.crafts])
        zs = np.array([c.z_m for c in self.crafts])
        radius = np.array([c.vehicle.radius_m for c in self.crafts])
        collided = False
        for i, c in enumerate(self.crafts):
            v_c, w_c = clamp_command(np.array([c.cmd[0]]), np.array([c.cmd[1]]), c.profile.vehicle)
            vz_c = float(np.clip(c.cmd_vz_m_s, -c.profile.vehicle.vz_max_m_s, c.profile.vehicle.vz_max_m_s))
            u = c.uav
            if c.truth is not None:
                state = (float(u.x_m[0]), float(u.y_m[0]), float(u.psi_rad[0]), float(u.v_m_s[0]),
                         float(u.omega_rad_s[0]))
                others = np.arange(len(self.crafts)) != i
                collided |= c.truth.write(self.k, self.k * self.dt, state, (float(v_c[0]), float(w_c[0])),
                                          self.k - c.cmd_k, c.cmd_source, xy[others], radius[others],
                                          (c.z_m, c.vz_m_s, vz_c), zs[others])
            c.uav = step(c.uav, v_c, w_c, c.profile.vehicle)
            z, vz = vertical_step(np.array([c.z_m]), np.array([c.vz_m_s]), np.array([vz_c]), c.profile.vehicle)
            c.z_m, c.vz_m_s = float(z[0]), float(vz[0])
            c.answered = False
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
        t = self.k * self.dt
        sent = [(self.pub_clock, Clock(clock=stamp))]
        drop = (not self.lockstep and self.config.fault_drop_rate
                and self.drop_rng.random() < self.config.fault_drop_rate)
        if drop:
            self.dropped += 1
        traffic = traffic_of(self.scenario.world, self.crafts, t)  # once per step, every vehicle's view of it
        for i, c in enumerate(self.crafts):
            p, v, radii, ids = traffic_for(traffic, i)
            ranges, rel = sense(self.scenario.world, c.uav, c.profile)
            # faults (identity unless configured) act on the horizontal state, as before the altitude
            ranges, p_h, v_h = c.inject(ranges, p[None, :, :2].copy(), v[None, :, :2].copy())
            p, v = np.column_stack([p_h[0], p[:, 2]]), np.column_stack([v_h[0], v[:, 2]])
            u = c.uav
            if not drop:
                sent += [(c.pub_intruders, convert.intruder_cloud(stamp, p, v, radii, ids, self.frames.map)),
                         (c.pub_scan, convert.laser_scan(stamp, rel, ranges[0], c.profile.sensing.range_m,
                                                         c.frame(self.frames.base)))]
            now = time.monotonic()
            if self.adsb is not None and not drop:
                self.adsb.update(now, p, v)
            if c.ap is not None:
                sent += c.ap.messages(stamp, float(u.x_m[0]), float(u.y_m[0]), c.z_m, float(u.psi_rad[0]),
                                      float(u.v_m_s[0]), c.vz_m_s, float(u.omega_rad_s[0]))
            elif c.mav is not None:  # the autopilot's stream: every step, whatever the faults do to the sensors
                c.mav.send_state(now, int(round(t * 1000)), float(u.x_m[0]), float(u.y_m[0]), c.z_m,
                                 float(u.psi_rad[0]), float(u.v_m_s[0]), c.vz_m_s, float(u.omega_rad_s[0]))
                if c.mav.traffic_due(now) and not drop:
                    c.mav.send_traffic(p, v)
            elif self.lockstep or self.k % self.config.fault_odom_every_steps == 0:
                odom = convert.odometry(stamp, u.x_m[0], u.y_m[0], u.psi_rad[0], u.v_m_s[0], u.omega_rad_s[0],
                                        self.frames.map, c.frame(self.frames.base))
                odom.pose.pose.position.z, odom.twist.twist.linear.z = c.z_m, c.vz_m_s  # level: body z is up
                sent.append((c.pub_odom, odom))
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
        elif any(c.cmd_source == "vehicle_failsafe" for c in self.crafts):
            level, message = "ERROR", "no command: vehicle failsafe"
        else:
            level, message = ("OK", f"step {self.k}") if self.started else ("OK", "waiting for the graph")
        self.diagnostics.update(level, message, lambda: {
            "step": self.k, "clock_mode": self.config.clock_mode, "stalls": self.stalls,
            "rejected_cmd_vel": self.rejected, "stale_cmd_vel": self.stale_cmds, "dropped_updates": self.dropped,
            "vehicle_failsafe_steps": sum(c.failsafe_steps for c in self.crafts), "finished": int(self.finished),
            **({"vehicles": len(self.crafts)} if len(self.crafts) > 1 else {})})


#: the node this module runs (``python -m`` it alone, or compose it: ``uav_fuzzy_nav.container``)
NODE = UavSim


def main(args: list[str] | None = None) -> int:
    return run(UavSim, args)


if __name__ == "__main__":
    raise SystemExit(main())

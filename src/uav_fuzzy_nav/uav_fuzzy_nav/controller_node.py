"""``fuzzy_controller``: odometry + conflicts + scan + mission -> ``cmd_vel`` and the navigation mode.

Adapter only: messages -> ``freshness.StepSync`` (one step per odometry stamp, each waiting
for its conflicts and scan) -> ``mission.advance`` and the profile's cascade
(``resolution.registry.cascade_for``; the same calls, in the same order, as the in-process
loop) -> Twist (or TwistStamped).

In real time a command leaves every control period while the process lives (the policy is
``command_policy``, pure and tested on its own; this node gathers the facts and calls it):

* **normal**: conflicts usable for the step (its own stamp, or at most
  ``input_deadline_periods`` older): the cascade;
* **degraded** (``FAILSAFE``): no usable conflicts (detector dead, late, or every message
  rejected): the same detection core run on the controller's own scan and its own intruder
  tracks (it subscribes to ``intruder_topics`` too), at v_min unless an intruder is being
  resolved;
* **loiter** (``FAILSAFE``): no odometry for ``odom_deadline_periods``, or neither conflicts
  nor scan: v_min and a turn at ``failsafe_turn_fraction`` of omega_max (the vehicle cannot
  stop; a circle keeps it near where it was), from a steady-clock timer;
* **hold**: odometry slower than the control rate but not stale: the last command again;
* **waiting** (``WAITING``, before the first step): the loiter command.

**Hot standby** (``standby: true``; ``bringup --standby`` starts one as ``fuzzy_controller_standby``
in its own process): the same node on the same inputs, computing every step, publishing
``cmd_vel`` only while the primary's ``nav_status`` (read on ``primary_status``) is older than
``takeover_periods`` (``command_policy.standby_publishes``) or shows it not yet in control of
every reader the standby reaches (``command_policy.primary_answers``: ``WAITING``, or fewer
``cmd_readers``, the matched subscriptions of its ``cmd_vel``, which real-time statuses carry);
its own status and mode go on the topics its remappings give (``nav_status_standby``,
``nav_mode_standby``), with ``standby`` = ``idle`` or ``active``. A standby is for real time: in
lockstep both answer every step (the same command).

Each switch of mode is logged with its reason and published on ``nav_mode`` (latched;
``WAITING`` at start). ``nav_status`` (diagnostic_msgs/DiagnosticStatus) goes with every
command; ``/diagnostics`` once per second and on every change. In ``lockstep`` (a simulation
whose sim waits for each command) no wall clock decides anything: a step waits for its
inputs, only step commands are published (stamped with the step's stamp), and a wait longer
than ``liveness_s`` is reported as a fault.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import String

from . import command_policy as policy
from . import conflict as cf
from . import mission as ms
from . import stamps
from .freshness import InputSpec, StepSync
from .guidance import INTRUDER, MODE_NAMES, STATIC, GuidanceState
from .perception import detect, relative_altitude, scan_angles, scan_points, with_vertical
from .resolution.registry import cascade_for
from .ros import convert, qos
from .detection_rows import detection_from_rows, top_alert
from .ros import nav_status
from .ros.diagnostics import STAMP_KEY, Diagnostics, Readiness
from .ros.managed import ManagedNode
from .ros.params import declare, frames_of, on_set
from .ros.spin import run
from .tracks import TrackTable

from .ros.controller_params import PARAMS, make_config  # the node's parameters (ros/controller_params.py)

Outcome = policy.Outcome  # kept importable here
#: nav_status key: how many subscriptions this controller's cmd_vel is matched to (a standby reads it)
CMD_READERS_KEY = "cmd_readers"


class FuzzyController(ManagedNode):
    def __init__(self, **kwargs):
        super().__init__("fuzzy_controller", **kwargs)
        self._status = nav_status.ReusedStatus(self.get_name())  # nav_status, one message reused

    def configure(self) -> None:
        """Parameters, the cascade, state, publishers (lifecycle configure)."""
        self._values = declare(self, PARAMS)
        self.config = cfg = make_config(self._values)
        self.add_on_set_parameters_callback(on_set(PARAMS, self._update))
        profile = cfg.profile
        self.lim = profile.vehicle
        self.core = cascade_for(profile, cfg.oaflc, cfg.ptflc)  # the profile's static_resolution chooses
        self.core.warm_up()  # compiled code loaded now, not in the first control period
        self.angles = scan_angles(profile.sensing)
        self.frames = frames_of(self._values)
        self.world_frame: str | None = None    # the frame of the newest accepted odometry
        self.mission_frame: str | None = None  # ... and of the mission, which must be the same
        self.sync = StepSync([InputSpec("conflicts", cfg.input_deadline_periods),
                              InputSpec("scan", cfg.input_deadline_periods, "scan" in cfg.sync_inputs)],
                             cfg.period_s, cfg.sync_wait_periods * cfg.period_s, cfg.lockstep,
                             cfg.odom_deadline_periods)
        self.odom_check = stamps.OdometryCheck(profile.vehicle.v_max_m_s)
        self.rows_dropped = 0
        self.rejected_mission = 0
        self.mission: ms.MissionState | None = None
        self.gstate = GuidanceState.start(1, 0)
        self.latched = policy.DirectionLatch()  # per conflicts track
        self.tracks = TrackTable(cfg.intruder_timeout_s, cfg.track_gate_m)  # own tracks, for the degraded mode
        self.latched_own = policy.DirectionLatch()  # per own track
        self.rejected_intruders = 0
        self.mode = "WAITING"
        self.stepped = False                # a step has been computed (WAITING until then)
        self.counts = {k: 0 for k in policy.KINDS}
        self._last_cmd: tuple[int, float, float, float] | None = None  # (stamp, v, omega, vz) of the last step
        self.z_ref_m: float | None = None  # the altitude held: the own-ship's at the mission's first step
        self._last_cmd_wall = -float("inf")
        self._outcome = Outcome("waiting", "WAITING", "OK", "no mission yet")
        self._primary_wall = -float("inf")  # standby: steady time of the primary's last status
        self._standby_active = False
        stamped = cfg.cmd_vel_stamped
        self.pub_cmd = self.create_publisher(TwistStamped if stamped else Twist, "cmd_vel", qos.stream_out(cfg.lockstep))
        self.pub_mode = self.create_publisher(String, "nav_mode", qos.LATCHED)
        self.pub_status = self.create_publisher(DiagnosticStatus, "nav_status", qos.stream_out(cfg.lockstep))
        self.diagnostics = Diagnostics(self)
        self.readiness = Readiness(self, ("odom", "conflicts", "mission") + (("scan",) if "scan" in cfg.sync_inputs
                                                                            else ()))

    def activate(self) -> None:
        """Subscriptions and the steady command timer (lifecycle activate; destroyed on deactivate)."""
        cfg = self.config
        self.create_subscription(Odometry, "odom", self._on_odom, qos.SENSOR_IN)
        self.create_subscription(PointCloud2, "conflicts", self._on_conflicts, qos.STREAM_IN)
        self.create_subscription(LaserScan, "scan", self._on_scan, qos.SENSOR_IN)
        self.create_subscription(Path, "mission", self._on_mission, qos.LATCHED)
        for source, topic in enumerate(cfg.intruder_topics):
            self.create_subscription(PointCloud2, topic, lambda m, s=source: self._on_intruders(m, s), qos.SENSOR_IN)
        if cfg.standby:
            self.create_subscription(DiagnosticStatus, "primary_status", self._on_primary, qos.STREAM_IN)
        # steady time: the deadlines must fire when /clock stops too (use_sim_time and a dead sim)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(cfg.period_s / 5 if not cfg.lockstep else 0.1, self._on_timer, clock=steady)
        self.get_logger().info(f"mode {self.mode}: active")
        self.pub_mode.publish(String(data=self.mode))

    def _update(self, updates: dict) -> None:
        values = {**self._values, **updates}
        self.config = dataclasses.replace(self.config, liveness_s=values["liveness_s"],
                                          failsafe_turn_fraction=values["failsafe_turn_fraction"],
                                          intruder_timeout_s=values["intruder_timeout_s"])
        self.tracks.timeout_ns = int(self.config.intruder_timeout_s * 1e9)
        self._values = values

    @property
    def rejected(self) -> int:
        """Whole messages rejected, every input."""
        return sum(r for _, r in self.sync.counts().values()) + self.rejected_mission + self.rejected_intruders

    def _warn(self, text: str) -> None:
        self.get_logger().warn(text, throttle_duration_sec=2.0)

    def _set_mode(self, mode: str, reason: str) -> None:
        if mode != self.mode:
            self.get_logger().info(f"mode {self.mode} -> {mode}: {reason}")
            self.mode = mode
            self.pub_mode.publish(String(data=mode))

    # --- inputs ---------------------------------------------------------------------------
    def _on_mission(self, msg: Path) -> None:
        try:
            wps = convert.waypoints_from_path(msg, self.frames, self.world_frame)
        except convert.MessageError as exc:
            self.rejected_mission += 1
            return self._warn(f"rejected mission: {exc} ({self.rejected_mission} so far)")
        frame = msg.header.frame_id or self.world_frame or self.frames.map
        if self.mission is not None and frame == self.mission_frame and np.array_equal(self.mission.waypoints[0], wps):
            return  # the same mission again (re-activated: the latched Path is delivered anew): progress kept
        self.mission_frame = frame
        self.mission = ms.MissionState.start(wps, 1)
        self.z_ref_m = None  # a new mission holds the altitude it starts at
        self.get_logger().info(f"mission of {len(wps)} waypoints")
        self._try()

    def _on_odom(self, msg: Odometry) -> None:
        try:
            state = convert.odometry_state(msg, self.frames)
            vertical = convert.odometry_vertical(msg)
            if self.mission_frame is not None:
                self.frames.world("odometry", msg.header.frame_id, self.mission_frame)
        except convert.MessageError as exc:
            self.sync.reject("trigger")
            return self._warn(f"rejected odom: {exc} ({self.sync.trigger.rejected} so far)")
        self.world_frame = msg.header.frame_id or self.frames.map
        ns = convert.stamp_to_ns(msg.header.stamp)
        last = self.odom_check.last_ns
        verdict = self.odom_check.check(ns, state[0], state[1], self.get_clock().now().nanoseconds)
        if verdict == stamps.DUPLICATE:
            # lockstep: a re-sent step is answered again; in real time a repeated stamp is no new
            # state (a frozen odometry must go stale, not keep the last command alive)
            if self.config.lockstep and self._last_cmd is not None and self._last_cmd[0] == ns:
                self._publish_cmd(msg.header.stamp, *self._last_cmd[1:])
            return
        if verdict == stamps.JUMP:
            self.sync.reject("trigger")
            return self._warn(f"rejected odom: position ({state[0]:.1f}, {state[1]:.1f}) m is out of reach of the "
                              f"last accepted one (a second odometry source?); {self.count_publishers('odom')} "
                              "publishers on odom")
        if verdict in stamps.REJECTED:
            self.sync.reject("trigger")
            return self._warn(f"rejected odom: stamp {ns} ns is {verdict} (last {last} ns); guidance state kept")
        if verdict == stamps.RESET:
            self.get_logger().warn(f"time went backward ({last} -> {ns} ns): guidance state reset")
            self.sync.reset()
            self.gstate = GuidanceState.start(1, 0)
            self.latched.clear()
            self.tracks.clear()
            self.latched_own.clear()
            self.z_ref_m = None
        self.sync.accept_trigger(ns, time.monotonic(), (msg, state, vertical))
        self._try()

    def _on_scan(self, msg: LaserScan) -> None:
        try:
            ranges = convert.scan_ranges(msg, self.angles, self.frames)
        except convert.MessageError as exc:
            self.sync.reject("scan")
            return self._warn(f"rejected scan: {exc} ({self.sync.sources['scan'].rejected} so far)")
        ns = convert.stamp_to_ns(msg.header.stamp)
        if stamps.is_future(ns, self.get_clock().now().nanoseconds):
            self.sync.reject("scan")
            return self._warn(f"rejected scan: stamp {ns} ns is ahead of the clock")
        self.sync.accept("scan", ns, time.monotonic(), ranges)
        self._try()

    def _on_intruders(self, msg: PointCloud2, source: int = 0) -> None:
        """Own intruder tracks (the same core as the detector's), used only when conflicts are stale."""
        try:
            rows, _ = convert.intruders_from_cloud(msg, self.frames, self.world_frame)
        except convert.MessageError:
            self.rejected_intruders += 1
            return
        self.tracks.update(source, convert.stamp_to_ns(msg.header.stamp), self.get_clock().now().nanoseconds, rows)

    def _on_conflicts(self, msg: PointCloud2) -> None:
        try:
            rows, dropped = convert.conflicts_from_cloud(msg, self.frames, self.world_frame)
        except convert.MessageError as exc:
            self.sync.reject("conflicts")
            return self._warn(f"rejected conflicts: {exc} ({self.sync.sources['conflicts'].rejected} so far)")
        if dropped:
            self.rows_dropped += dropped
            self._warn(f"dropped {dropped} conflict rows out of bounds ({self.rows_dropped} so far)")
        ns = convert.stamp_to_ns(msg.header.stamp)
        if stamps.is_future(ns, self.get_clock().now().nanoseconds):
            self.sync.reject("conflicts")
            return self._warn(f"rejected conflicts: stamp {ns} ns is ahead of the clock")
        self.sync.accept("conflicts", ns, time.monotonic(), rows)
        self._try()

    def _on_primary(self, msg: DiagnosticStatus) -> None:
        """Standby: the primary is alive and in control (it sends a status with every command;
        ``message`` is its mode, ``cmd_readers`` its command's matched subscriptions;
        ``command_policy.primary_answers``)."""
        readers = next((kv.value for kv in msg.values if kv.key == CMD_READERS_KEY), "")
        if policy.primary_answers(msg.message, int(readers) if readers.isdigit() else 0,
                                  self.pub_cmd.get_subscription_count()):
            self._primary_wall = time.monotonic()

    # --- the clock of last resort ------------------------------------------------------------
    def _on_timer(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        self._try(now)
        cfg = self.config
        if not self.readiness.ready and self.readiness.check():
            self.diagnostics.update(self._outcome.level, "inputs matched: ready",
                                    lambda: self._values_for(self._outcome))
        if cfg.lockstep:
            waiting = self.sync.waiting_since(now)
            if waiting and waiting[1] > cfg.liveness_s:
                what = ", ".join(self.sync.stale_inputs(waiting[0])) or "the mission"
                text = f"lockstep: step {waiting[0]} ns has waited {waiting[1]:.1f} s for {what}"
                self.get_logger().error(text, throttle_duration_sec=2.0)
                self.diagnostics.update("ERROR", text, lambda: self._values_for(self._outcome))
            else:
                self.diagnostics.update(self._outcome.level, self._outcome.reason,
                                        lambda: self._values_for(self._outcome))
            return
        out = policy.timer_outcome(stepped=self.stepped, has_mission=self.mission is not None,
                                   odom_stale=self.stepped and self.sync.trigger_stale(now),
                                   odom_age_s=self.sync.trigger.wall_age_s(now),
                                   odom_rejected=self.sync.trigger.rejected, since_command_s=now - self._last_cmd_wall,
                                   period_s=cfg.period_s, last=self._outcome,
                                   has_last_command=self._last_cmd is not None)
        if out is not None:
            self.counts[out.kind] += 1
            v_c, w_c = (self._last_cmd[1:3] if out.kind == "hold"
                        else policy.loiter_command(self.lim, cfg.failsafe_turn_fraction))  # level: vz 0
            self._publish(self.get_clock().now().to_msg(), v_c, w_c, out)
        self.diagnostics.update(self._outcome.level, self._outcome.reason, lambda: self._values_for(self._outcome))

    # --- one control step -------------------------------------------------------------------
    def _try(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        if self.mission is None:
            if not self.config.lockstep and self.sync.pending():
                self.sync.mark_done(self.sync.pending()[-1])  # nothing to fly yet: WAITING
            return
        while (d := self.sync.next_step(now)) is not None:
            self.sync.mark_done(d.stamp_ns)
            vz_c = 0.0
            try:
                msg, state, (z, vz) = self.sync.trigger.messages[d.stamp_ns]
                v_c, w_c, out = self._step(d, state, z, vz)
                if out.kind == "step" and out.mode != "DONE":  # holding the mission's altitude
                    if self.z_ref_m is None:
                        self.z_ref_m = z
                    vz_c = policy.altitude_hold(z, self.z_ref_m, self.lim, self.core.profile.guidance.altitude_gain_1_s)
            except Exception as exc:  # noqa: BLE001 - a bug must not take the node down: hold safely
                self.get_logger().error(f"control step failed: {exc!r}; holding v_min, straight",
                                        throttle_duration_sec=2.0)
                msg = self.sync.trigger.messages.get(d.stamp_ns)
                if msg is None:
                    continue
                msg, vz_c = msg[0], 0.0
                v_c, w_c, out = self.lim.v_min_m_s, 0.0, Outcome("degraded", "FAILSAFE", "ERROR",
                                                                 f"internal error: {exc!r}")
            v_c, w_c = policy.safe_command(v_c, w_c, self.lim)  # never non-finite, never out of limits
            vz_c = policy.safe_climb(vz_c, self.lim)
            self.stepped = True
            self.counts[out.kind] += 1
            self._last_cmd = (d.stamp_ns, v_c, w_c, vz_c)
            self._publish(msg.header.stamp, v_c, w_c, out, vz_c)

    def _step(self, d, state, z: float = 0.0, vz: float = 0.0) -> tuple[float, float, Outcome]:
        x, y, psi, v, omega = state
        rows, ranges = d.value(self.sync, "conflicts"), d.value(self.sync, "scan")
        stale = self.sync.stale_inputs(d.stamp_ns)
        pos = np.array([[x, y]])
        if rows is None and ranges is None:
            return (*policy.loiter_command(self.lim, self.config.failsafe_turn_fraction), policy.blind_outcome(stale))
        scan = None if ranges is None else ranges[None]  # (1, beams), or None: no scan this step
        if ranges is None:
            ranges = np.full(len(self.angles), np.inf)
        points = scan_points(pos, np.array([psi]), self.angles, ranges[None])
        g = self.core.profile.guidance
        self.mission, reached, aborted = ms.advance(self.mission, pos, points, g.waypoint_radius_m, g.abort_radius_m)
        for flag, word in ((reached, "reached"), (aborted, "aborted (inside an obstacle's safety boundary)")):
            if flag[0]:
                self.get_logger().info(f"waypoint {int(self.mission.active[0]) - 1} {word}")
        if self.mission.done[0]:
            return self.lim.v_min_m_s, 0.0, Outcome("step", "DONE", "OK", "last waypoint handled", stale)
        if rows is None:
            return self._degraded(d, pos, psi, v, omega, ranges, stale, z, vz)
        det, ids, tracks = detection_from_rows(rows, psi, v)
        state0 = dataclasses.replace(self.gstate, direction=self.latched.directions(tracks))
        self.core.observe_scan(scan)  # static_resolution: manoeuvre flies against every return (None: the OAFLC's)
        cmd, self.gstate = self.core.step(det, pos, np.array([psi]), np.array([v]), np.array([omega]),
                                          self.mission.active_waypoint(), self.mission.is_final(), state0)
        self.latched.update(tracks, self.gstate.direction[0])
        mode = MODE_NAMES[int(cmd.mode[0])]
        kind, crit, direction = int(cmd.critical_kind[0]), int(cmd.critical_index[0]), int(cmd.direction[0])
        late = tuple(n for n in d.late if n == "conflicts" or n in self.config.sync_inputs)
        scan_missing = "scan" in self.config.sync_inputs and d.use.get("scan") is None
        point = None
        if kind == STATIC:
            point = (x + det.static_range_m[0] * np.cos(psi + det.static_bearing_rad[0]),
                     y + det.static_range_m[0] * np.sin(psi + det.static_bearing_rad[0]))
        critical = "static" if kind == STATIC else (f"intruder:{int(ids[crit])}" if kind == INTRUDER else "none")
        return (float(cmd.v_m_s[0]), float(cmd.omega_rad_s[0]),
                policy.step_outcome(mode, self._reason(kind, crit, det, ids, direction), late, scan_missing, stale,
                                    eta=float(cmd.eta[0]), critical=critical,
                                    track=int(tracks[crit]) if kind == INTRUDER else -1, direction=direction,
                                    point=point, alert=top_alert(rows)))

    def _degraded(self, d, pos, psi, v, omega, ranges, stale, z: float = 0.0, vz: float = 0.0
                  ) -> tuple[float, float, Outcome]:
        """No usable conflicts: the detection core on the own scan and the own intruder tracks
        (with the vertical test, as the detector's); v_min unless an intruder is being resolved
        (its resolution heading assumes the speed)."""
        prof = self.core.profile
        self.tracks.expire(self.get_clock().now().nanoseconds)
        meta, tr = self.tracks.current()
        det = detect(pos, np.array([[v * np.cos(psi), v * np.sin(psi)]]), np.array([psi]), ranges[None],
                     self.angles, tr[None, :, 0:2], tr[None, :, 2:4], prof.sensing, prof.guidance)
        dz, dvz, _ = relative_altitude(tr, z, vz)
        det = with_vertical(det, dz[None], dvz[None], prof.guidance)
        tracks = meta[:, 2].astype(np.int64)
        state = dataclasses.replace(self.gstate, direction=self.latched_own.directions(tracks))
        self.core.observe_scan(ranges[None])
        cmd, self.gstate = self.core.step(det, pos, np.array([psi]), np.array([v]), np.array([omega]),
                                          self.mission.active_waypoint(), self.mission.is_final(), state)
        self.latched_own.update(tracks, self.gstate.direction[0])
        kind, crit, direction = int(cmd.critical_kind[0]), int(cmd.critical_index[0]), int(cmd.direction[0])
        v_c, w_c = policy.degraded_command(float(cmd.v_m_s[0]), float(cmd.omega_rad_s[0]), kind == INTRUDER,
                                           prof.vehicle)
        return v_c, w_c, policy.degraded_outcome(
            self.sync.sources["conflicts"].rejected_in_a_row, stale,
            intruder=int(meta[crit, 0]) if kind == INTRUDER else None, direction=direction,
            direction_name=cf.direction_name(direction), n_tracks=len(tracks), static=kind == STATIC)

    def _reason(self, kind, crit, det, ids, direction) -> str:
        m = det.intruder_metrics
        return policy.step_reason(
            "static" if kind == STATIC else "intruder" if kind == INTRUDER else "none", cf.direction_name(direction),
            static_range_m=float(det.static_range_m[0]), static_bearing_deg=float(np.degrees(det.static_bearing_rad[0])),
            **({"track": int(ids[crit]), "d_c_m": float(m.d_c_m[0, crit]), "tau_s": float(m.tau_s[0, crit])}
               if kind == INTRUDER else {}))

    # --- output ---------------------------------------------------------------------------------
    def _publish(self, stamp, v_c: float, w_c: float, out: Outcome, vz_c: float = 0.0) -> None:
        """Command first (the critical path), then mode, status and diagnostics."""
        self._publish_cmd(stamp, v_c, w_c, vz_c)
        self._outcome = out
        self._set_mode(out.mode, out.reason)
        self._publish_status(stamp, v_c, w_c, out)
        self.diagnostics.update(out.level, out.reason, lambda: self._values_for(out))

    def _publish_cmd(self, stamp, v_c: float, w_c: float, vz_c: float = 0.0) -> None:
        """linear.x the speed, angular.z the turn rate, linear.z the climb rate (altitude hold).
        A standby withholds it while the primary answers."""
        self._last_cmd_wall = now = time.monotonic()
        if self.config.standby:
            active = policy.standby_publishes(now - self._primary_wall, self.config.period_s,
                                              self.config.takeover_periods)
            if active != self._standby_active:
                self._standby_active = active
                age = now - self._primary_wall
                self.get_logger().warn(f"standby: the primary's last status is {age:.3f} s old: taking over cmd_vel"
                                       if active else "standby: the primary answers again: standing by")
            if not active:
                return
        if self.config.cmd_vel_stamped:
            msg = TwistStamped()
            msg.header.stamp, msg.header.frame_id = stamp, self.frames.base
            msg.twist.linear.x, msg.twist.linear.z, msg.twist.angular.z = v_c, vz_c, w_c
        else:
            msg = Twist()
            msg.linear.x, msg.linear.z, msg.angular.z = v_c, vz_c, w_c
        self.pub_cmd.publish(msg)

    def _values_for(self, out: Outcome) -> dict[str, str]:
        counters = {"rejected_messages": self.rejected, "rejected_mission": self.rejected_mission,
                    "rejected_intruders": self.rejected_intruders, "rows_dropped_conflicts": self.rows_dropped}
        return nav_status.step_values(out, self.mission, self.readiness.ready, self.sync.counts(), counters,
                                      self.counts, self.sync.skipped, self.odom_check.rejected_counts())

    def _publish_status(self, stamp, v_c: float, w_c: float, out: Outcome) -> None:
        values = {STAMP_KEY: str(convert.stamp_to_ns(stamp)) if out.answers_step else "", **self._values_for(out),
                  "cmd_v": repr(v_c), "cmd_omega": repr(w_c)}
        if not self.config.lockstep:  # who listens is no output of a lockstep step (replay compares them)
            values[CMD_READERS_KEY] = str(self.pub_cmd.get_subscription_count())
        if self.config.standby:
            values["standby"] = "active" if self._standby_active else "idle"
        self.pub_status.publish(self._status.fill(out.level, out.mode, values))


#: the node this module runs (``python -m`` it alone, or compose it: ``uav_fuzzy_nav.container``)
NODE = FuzzyController


def main(args: list[str] | None = None) -> int:
    return run(FuzzyController, args)


if __name__ == "__main__":
    raise SystemExit(main())

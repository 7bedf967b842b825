"""``mavlink_bridge``: our graph on a MAVLink autopilot (PX4 or ArduPilot), through pymavlink.

Adapter only (frames, masks and modes live in ``bridges/mavlink.py``, from MAVLink's common.xml
and the autopilots' sources; the connection in ``mavlink_link.py``):

* ``HEARTBEAT`` both ways: ours at 1 Hz as an onboard controller; the autopilot's gives its
  mode (``/diagnostics``: ``mode``, ``accepts_setpoints``, ``armed``) and the link's liveness.
* ``LOCAL_POSITION_NED`` + ``ATTITUDE`` -> ``odom`` (ENU about the EKF origin, FLU level body
  axes), one per LOCAL_POSITION_NED with the newest ATTITUDE within ``max_pair_dt_s``, stamped
  on arrival with the node's clock. Requested at 20 Hz with ``MAV_CMD_SET_MESSAGE_INTERVAL``.
* ``GPS_GLOBAL_ORIGIN`` (else ``HOME_POSITION``) -> ``origin`` (``NavSatFix``, latched): the
  geodetic origin of the odometry frame, for the traffic node (``origin_source:=topic``).
* ``ADSB_VEHICLE`` -> ``traffic`` (the geodetic rows the traffic node reads).
* ``cmd_vel`` -> ``SET_POSITION_TARGET_LOCAL_NED`` (velocity along the heading and yaw rate,
  ``type_mask`` 1479) at ``setpoint_rate_hz``, only while the autopilot is in the mode that flies
  them (PX4 OFFBOARD, ArduPilot GUIDED), the link is up and the command is fresher than
  ``cmd_timeout_s``; otherwise nothing is sent and the autopilot's own failsafe decides. With
  ``px4_prestream`` a PX4 gets them in any mode (it enters OFFBOARD only while they arrive).
  Link loss (no HEARTBEAT for ``link_timeout_s``): no odometry, so our controller goes FAILSAFE
  (its loiter is not sent), and ERROR on ``/diagnostics``.
* MAVLink 2 signing with ``signing_key_file``: outgoing messages signed, unsigned or wrongly
  signed ones rejected (unless ``allow_unsigned``) and counted.
"""
from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import NavSatFix, NavSatStatus, PointCloud2

from .bridges import mavlink as mv
from .mavlink_link import MavlinkLink
from .ros import convert, qos
from .ros.diagnostics import Diagnostics
from .ros.managed import ManagedNode
from .ros.mavlink_params import PARAMS, make_config
from .ros.spin import run
from .traffic.adsb_vehicle import adsb_vehicle_reports
from .traffic.reports import rows_from_reports

MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER = 6, 18
MAV_AUTOPILOT_INVALID, MAV_STATE_ACTIVE = 8, 4
MAV_CMD_SET_MESSAGE_INTERVAL, MAV_CMD_REQUEST_MESSAGE = 511, 512
STREAMS_US = {32: 50_000, 30: 50_000}  # LOCAL_POSITION_NED, ATTITUDE at 20 Hz
GPS_GLOBAL_ORIGIN_ID, HOME_POSITION_ID = 49, 242


class MavlinkBridge(ManagedNode):
    def __init__(self, **kwargs):
        super().__init__("mavlink_bridge", **kwargs)

    def configure(self) -> None:
        self.declare_config(PARAMS, make_config)
        self.link: MavlinkLink | None = None
        self.target: tuple[int, int] | None = None      # the autopilot's (system, component)
        self.mode: mv.Mode | None = None
        self.heartbeat_s = -math.inf
        self.attitude: tuple[float, tuple] | None = None
        self.state: mv.VehicleState | None = None
        self.origin: tuple[float, float, float] | None = None
        self.origin_from = ""
        self.cmd: tuple[float, float, float, float] | None = None  # (received_s, v, omega, climb)
        self.t0 = time.monotonic()
        self.counts = {"odometry": 0, "setpoints_sent": 0, "withheld_mode": 0, "withheld_stale_cmd": 0,
                       "withheld_link": 0, "prestreamed": 0, "traffic_reports": 0,
                       "unpaired_positions": 0}
        self.pub_odom = self.create_publisher(Odometry, "odom", qos.STREAM)
        self.pub_origin = self.create_publisher(NavSatFix, "origin", qos.LATCHED)
        self.pub_traffic = self.create_publisher(PointCloud2, "traffic", qos.STREAM)
        self.diagnostics = Diagnostics(self)

    def activate(self) -> None:
        """The link (its thread), the command subscription, the timers (lifecycle activate)."""
        cfg = self.config
        self.link = MavlinkLink(cfg.url, time.monotonic, cfg.source_system, cfg.source_component, cfg.signing_key,
                                cfg.allow_unsigned)
        self.create_subscription(Twist, "cmd_vel", self.guard("cmd", self._on_cmd), qos.SENSOR_IN)
        # the link lives in wall time (heartbeats, PX4's 2 Hz setpoint floor), also under use_sim_time,
        # whose clock may not move before the vehicle does
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.005, self._drain, clock=steady)
        self.create_timer(1.0 / cfg.setpoint_rate_hz, self._send_setpoint, clock=steady)
        self.create_timer(1.0, self._on_second, clock=steady)
        if self.origin is not None:
            self.pub_origin.publish(self._origin_msg())

    def _close_link(self) -> None:
        if getattr(self, "link", None) is not None:
            self.link.close()
            self.link = None

    def on_deactivate(self, state):
        self._close_link()
        return super().on_deactivate(state)

    def on_shutdown(self, state):
        self._close_link()
        return super().on_shutdown(state)

    def destroy_node(self):
        self._close_link()
        return super().destroy_node()

    # --- the autopilot -> our graph ---------------------------------------------------------
    def link_up(self, now_s: float | None = None) -> bool:
        now_s = time.monotonic() if now_s is None else now_s
        return now_s - self.heartbeat_s <= self.config.link_timeout_s

    def _drain(self) -> None:
        if self.link is None:
            return
        adsb, adsb_t = [], []
        for t, msg in self.link.drain():
            kind = msg.get_type()
            try:
                if kind == "ADSB_VEHICLE":
                    adsb.append(msg)
                    adsb_t.append(t)
                elif kind == "HEARTBEAT":
                    self._on_heartbeat(t, msg)
                elif self.target is None or msg.get_srcSystem() != self.target[0]:
                    continue
                elif kind == "ATTITUDE":
                    self.attitude = (t, (msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed, msg.yawspeed))
                elif kind == "LOCAL_POSITION_NED":
                    self._on_local_position(t, msg)
                elif kind in ("GPS_GLOBAL_ORIGIN", "HOME_POSITION"):
                    self._on_origin(kind, msg)
            except (ValueError, TypeError, AttributeError, OverflowError) as exc:  # a message we cannot use
                self._reject(kind, exc)
        if adsb:
            try:
                self._on_adsb(adsb, adsb_t)
            except (ValueError, TypeError, AttributeError, OverflowError) as exc:
                self._reject("ADSB_VEHICLE", exc)

    def _reject(self, kind: str, exc: Exception) -> None:
        self.rejected_by_input[kind] = self.rejected_by_input.get(kind, 0) + 1
        self.get_logger().warn(f"{kind} rejected: {exc}", throttle_duration_sec=2.0)

    def _on_heartbeat(self, t: float, msg) -> None:
        if msg.autopilot == MAV_AUTOPILOT_INVALID or msg.type in (MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER):
            return  # a ground station, a companion, a gimbal: not the autopilot
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if self.target is None:
            if self.config.target_system and src[0] != self.config.target_system:
                return
            self.target = src
            self.get_logger().info(f"autopilot: system {src[0]}, component {src[1]}")
        if src != self.target:
            return
        was_up = self.link_up(t)
        self.heartbeat_s = t
        self.mode = mv.mode_of(msg.autopilot, msg.type, msg.base_mode, msg.custom_mode)
        if not was_up:
            self._request_streams()

    def _request_streams(self) -> None:
        """Position and attitude at 20 Hz and the EKF origin (both autopilots honour these)."""
        sys_id, comp = self.target
        for msg_id, interval_us in STREAMS_US.items():
            self.link.send(self.link.mav.command_long_encode(sys_id, comp, MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                             msg_id, interval_us, 0, 0, 0, 0, 0))
        for msg_id in (GPS_GLOBAL_ORIGIN_ID, HOME_POSITION_ID):
            self.link.send(self.link.mav.command_long_encode(sys_id, comp, MAV_CMD_REQUEST_MESSAGE, 0,
                                                             msg_id, 0, 0, 0, 0, 0, 0))

    def _on_local_position(self, t: float, msg) -> None:
        local = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)
        if not all(math.isfinite(v) for v in local):
            self.rejected_by_input["local_position"] = self.rejected_by_input.get("local_position", 0) + 1
            return
        if self.attitude is None or t - self.attitude[0] > self.config.max_pair_dt_s:
            self.counts["unpaired_positions"] += 1
            return
        if not all(math.isfinite(v) for v in self.attitude[1]):
            self.rejected_by_input["attitude"] = self.rejected_by_input.get("attitude", 0) + 1
            return
        s = self.state = mv.vehicle_state(local, self.attitude[1])
        out = Odometry()
        if self.config.stamp_source == "time_boot_ms":  # a simulator's boot clock is the sim time
            out.header.stamp = convert.ns_to_stamp(int(msg.time_boot_ms) * 1_000_000)
        else:
            out.header.stamp = self.get_clock().now().to_msg()
        out.header.frame_id, out.child_frame_id = self.config.map_frame, self.config.base_frame
        p = out.pose.pose.position
        p.x, p.y, p.z = s.x_m, s.y_m, s.z_m
        q = out.pose.pose.orientation
        q.x, q.y, q.z, q.w = convert.yaw_to_quaternion(s.yaw_rad)
        lin = out.twist.twist.linear
        lin.x, lin.y, lin.z = s.v_forward_m_s, s.v_left_m_s, s.v_up_m_s
        out.twist.twist.angular.z = s.yaw_rate_rad_s
        self.pub_odom.publish(out)
        self.counts["odometry"] += 1

    def _on_origin(self, kind: str, msg) -> None:
        if kind == "HOME_POSITION" and self.origin_from == "GPS_GLOBAL_ORIGIN":
            return  # the EKF origin is the frame's; home is only the fallback
        origin = mv.geodetic_origin(msg.latitude, msg.longitude, msg.altitude)
        if not all(math.isfinite(v) for v in origin) or abs(origin[0]) > 90 or abs(origin[1]) > 180:
            self.rejected_by_input["origin"] = self.rejected_by_input.get("origin", 0) + 1
            return
        if origin != self.origin:
            self.origin, self.origin_from = origin, kind
            self.pub_origin.publish(self._origin_msg())
            self.get_logger().info(f"origin ({kind}): lat {origin[0]:.7f} deg, lon {origin[1]:.7f} deg, "
                                   f"{origin[2]:.1f} m above mean sea level")

    def _origin_msg(self) -> NavSatFix:
        out = NavSatFix()
        out.header.stamp, out.header.frame_id = self.get_clock().now().to_msg(), self.config.map_frame
        out.status.status, out.status.service = NavSatStatus.STATUS_FIX, NavSatStatus.SERVICE_GPS
        out.latitude, out.longitude, out.altitude = self.origin
        return out

    def _on_adsb(self, msgs: list, times: list[float]) -> None:
        rows = rows_from_reports(adsb_vehicle_reports(msgs, np.array(times)))
        self.pub_traffic.publish(convert.traffic_cloud(self.get_clock().now().to_msg(), rows))
        self.counts["traffic_reports"] += len(rows)

    # --- our graph -> the autopilot ---------------------------------------------------------
    def _on_cmd(self, msg: Twist) -> None:
        values = (msg.linear.x, msg.angular.z, msg.linear.z)
        if not all(math.isfinite(v) for v in values):
            raise ValueError("command with non-finite values")
        self.cmd = (time.monotonic(), *values)

    def _send_setpoint(self) -> None:
        if self.link is None:
            return
        now = time.monotonic()
        if not self.link_up(now) or self.state is None:
            self.counts["withheld_link"] += self.cmd is not None
            return
        if self.cmd is None or now - self.cmd[0] > self.config.cmd_timeout_s:
            self.counts["withheld_stale_cmd"] += self.cmd is not None
            return
        if not self.mode.accepts_setpoints:
            if not (self.config.px4_prestream and self.mode.autopilot == "px4"):
                self.counts["withheld_mode"] += 1
                return
            self.counts["prestreamed"] += 1  # PX4 ignores it outside OFFBOARD; it lets the pilot switch
        sp = mv.setpoint(self.cmd[1], self.cmd[2], self.cmd[3], self.state.yaw_rad)
        boot_ms = int((now - self.t0) * 1000) & 0xFFFFFFFF
        self.link.send(self.link.mav.set_position_target_local_ned_encode(
            boot_ms, self.target[0], self.target[1], sp.coordinate_frame, sp.type_mask, 0.0, 0.0, 0.0,
            sp.vx_m_s, sp.vy_m_s, sp.vz_m_s, 0.0, 0.0, 0.0, 0.0, sp.yaw_rate_rad_s))
        self.counts["setpoints_sent"] += 1

    def _on_second(self) -> None:
        if self.link is None:
            return
        self.link.send(self.link.mav.heartbeat_encode(MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0,
                                                      MAV_STATE_ACTIVE))
        if self.target is None:
            level, text = "WARN", f"no autopilot heard on {self.config.url}"
        elif not self.link_up():
            level, text = "ERROR", (f"link lost: no HEARTBEAT for {time.monotonic() - self.heartbeat_s:.1f} s; "
                                    "no odometry, no setpoints (the autopilot's failsafe decides)")
        elif not self.mode.accepts_setpoints:
            what = ("streamed for the switch to OFFBOARD (px4_prestream), not flown"
                    if self.config.px4_prestream and self.mode.autopilot == "px4" else "withheld until OFFBOARD / GUIDED")
            level, text = "WARN", f"autopilot in {self.mode.name}: setpoints {what}"
        else:
            level, text = "OK", f"bridging ({self.mode.autopilot} in {self.mode.name})"
        self.diagnostics.update(level, text, self._diagnostic_values)

    def _diagnostic_values(self) -> dict:
        m = self.mode
        return {"autopilot": m.autopilot if m else "", "mode": m.name if m else "",
                "accepts_setpoints": int(bool(m and m.accepts_setpoints)), "armed": int(bool(m and m.armed)),
                "link_up": int(self.link_up()), "received": self.link.received, "bad_data": self.link.bad_data,
                **self.counts, **self.link.signing_counts(),
                **{f"rejected_{k}": v for k, v in self.rejected_by_input.items()},
                "link_error": self.link.errors[-1] if self.link.errors else ""}


#: the node this module runs (``python -m`` it alone, or compose it: ``uav_fuzzy_nav.container``)
NODE = MavlinkBridge


def main(args: list[str] | None = None) -> int:
    return run(MavlinkBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())

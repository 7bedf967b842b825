"""``ardupilot_bridge``: our graph on ArduPilot's native ROS 2 topics (AP_DDS).

Adapter only (the frames and units live in ``bridges/ardupilot.py``, from ArduPilot's sources):

* ``/ap/pose/filtered`` + ``/ap/twist/filtered`` -> ``odom`` (``nav_msgs/Odometry``): the pose as
  it is (ENU about home) in ``map_frame``; the twist's earth-frame linear velocity turned into
  the body frame at the pose's heading, its body angular velocity as it is. One odometry per
  pose, stamped with the pose's stamp, with the newest twist within ``max_pair_dt_s``.
* ``/ap/navsat`` + the pose -> ``origin`` (``sensor_msgs/NavSatFix``, latched): home, the
  geodetic origin of the odometry frame, for the traffic node (``origin_source:=topic``);
  published again when it moves by more than ``origin_jump_m``.
* ``cmd_vel`` (our ``geometry_msgs/Twist``) -> ``/ap/cmd_vel`` (``TwistStamped`` in
  ``base_link``, best effort as ArduPilot reads it), stamped with the node's clock.

What needs ArduPilot's own message package (arming, the GUIDED mode switch: ``ardupilot_msgs``
services) is the user's step (docs/ardupilot.md). When our controller falls silent, nothing
is sent, and ArduPilot's own guided-mode timeout takes over.
"""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import NavSatFix, NavSatStatus

from .bridges import ardupilot as ap
from .ros import convert, qos
from .ros.ardupilot_params import PARAMS, make_config
from .ros.diagnostics import Diagnostics, Readiness
from .ros.managed import ManagedNode
from .ros.spin import run

#: ArduPilot's QoS on every topic the bridge uses (AP_DDS_Topic_Table.h): best effort, keep last 5
AP_QOS = QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)


class ArduPilotBridge(ManagedNode):
    def __init__(self, **kwargs):
        super().__init__("ardupilot_bridge", **kwargs)

    def configure(self) -> None:
        self.declare_config(PARAMS, make_config)
        self.twist: tuple[int, TwistStamped] | None = None
        self.pose: tuple[int, PoseStamped] | None = None
        self.origin = None
        self.counts = {"odometry": 0, "commands": 0, "unpaired_poses": 0, "origins": 0}
        self.rejected_by_input = {}
        self.pub_odom = self.create_publisher(Odometry, "odom", qos.STREAM)
        self.pub_origin = self.create_publisher(NavSatFix, "origin", qos.LATCHED)
        self.pub_cmd = self.create_publisher(TwistStamped, self.config.ap("cmd_vel"), AP_QOS)
        self.diagnostics = Diagnostics(self)

    def activate(self) -> None:
        cfg = self.config
        self.create_subscription(PoseStamped, cfg.ap("pose/filtered"), self.guard("pose", self._on_pose), AP_QOS)
        self.create_subscription(TwistStamped, cfg.ap("twist/filtered"), self.guard("twist", self._on_twist), AP_QOS)
        self.create_subscription(NavSatFix, cfg.ap("navsat"), self.guard("navsat", self._on_navsat), AP_QOS)
        self.create_subscription(Twist, "cmd_vel", self.guard("cmd", self._on_cmd), qos.SENSOR_IN)
        self.readiness = Readiness(self, (cfg.ap("pose/filtered"), cfg.ap("twist/filtered")))
        self.create_timer(1.0, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))  # also before /clock
        if self.origin is not None:  # the latched origin again after a deactivate
            self.pub_origin.publish(self._origin_msg())

    # --- ArduPilot -> our graph -----------------------------------------------------------
    def _on_twist(self, msg: TwistStamped) -> None:
        values = (msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z, msg.twist.angular.z)
        if not all(math.isfinite(v) for v in values):
            raise ValueError("twist with non-finite values")
        self.twist = (convert.stamp_to_ns(msg.header.stamp), msg)

    def _on_pose(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        if not all(math.isfinite(v) for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w)):
            raise ValueError("pose with non-finite values")
        norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
        if not 0.5 < norm < 1.5:
            raise ValueError(f"pose orientation is not a unit quaternion (norm {norm:.3g})")
        stamp_ns = convert.stamp_to_ns(msg.header.stamp)
        self.pose = (stamp_ns, msg)
        if self.twist is None or abs(self.twist[0] - stamp_ns) > self.config.max_pair_dt_s * 1e9:
            self.counts["unpaired_poses"] += 1
            return
        t = self.twist[1].twist
        yaw = ap.yaw_of(q.x / norm, q.y / norm, q.z / norm, q.w / norm)
        fwd, left, up = ap.body_velocity(t.linear.x, t.linear.y, t.linear.z, yaw)
        out = Odometry()
        out.header.stamp, out.header.frame_id = msg.header.stamp, self.config.map_frame
        out.child_frame_id = self.config.base_frame
        out.pose.pose = msg.pose
        out.twist.twist.linear.x, out.twist.twist.linear.y, out.twist.twist.linear.z = fwd, left, up
        out.twist.twist.angular = t.angular
        self.pub_odom.publish(out)
        self.counts["odometry"] += 1

    def _on_navsat(self, msg: NavSatFix) -> None:
        if msg.status.status < NavSatStatus.STATUS_FIX or self.pose is None:
            return
        if abs(convert.stamp_to_ns(msg.header.stamp) - self.pose[0]) > self.config.max_pair_dt_s * 1e9:
            return  # the pose of another time would move the origin by the distance flown since
        p = self.pose[1].pose.position
        origin = ap.home_origin(msg.latitude, msg.longitude, msg.altitude, p.x, p.y, p.z)
        if self.origin is None or ap.origin_moved_m(self.origin, origin) > self.config.origin_jump_m:
            self.origin = origin
            self.counts["origins"] += 1
            self.pub_origin.publish(self._origin_msg())
            self.get_logger().info(f"origin (home): lat {origin.lat_deg:.7f} deg, lon {origin.lon_deg:.7f} deg, "
                                   f"{origin.alt_m:.1f} m above mean sea level")

    def _origin_msg(self) -> NavSatFix:
        out = NavSatFix()
        out.header.stamp = self.get_clock().now().to_msg()
        out.header.frame_id = self.config.map_frame
        out.status.status, out.status.service = NavSatStatus.STATUS_FIX, NavSatStatus.SERVICE_GPS
        out.latitude, out.longitude, out.altitude = self.origin.lat_deg, self.origin.lon_deg, self.origin.alt_m
        return out

    # --- our graph -> ArduPilot -----------------------------------------------------------
    def _on_cmd(self, msg: Twist) -> None:
        values = (msg.linear.x, msg.linear.z, msg.angular.z)
        if not all(math.isfinite(v) for v in values):
            raise ValueError("command with non-finite values")
        linear, angular, frame = ap.command_twist(msg.linear.x, msg.angular.z, msg.linear.z)
        out = TwistStamped()
        out.header.stamp, out.header.frame_id = self.get_clock().now().to_msg(), frame
        out.twist.linear.x, out.twist.linear.y, out.twist.linear.z = linear
        out.twist.angular.x, out.twist.angular.y, out.twist.angular.z = angular
        self.pub_cmd.publish(out)
        self.counts["commands"] += 1

    def _on_timer(self) -> None:
        level, text = ("OK", "bridging") if self.counts["odometry"] else ("WARN", "no odometry yet from ArduPilot")
        ready = self.readiness.check()  # ArduPilot's pose and twist matched (the sim waits for it)
        self.diagnostics.update(level, text, lambda: {"ready": int(ready), **self.counts,
                                                      **{f"rejected_{k}": v for k, v in self.rejected_by_input.items()}})


#: the node this module runs (``python -m`` it alone, or compose it: ``uav_fuzzy_nav.container``)
NODE = ArduPilotBridge


def main(args: list[str] | None = None) -> int:
    return run(ArduPilotBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())

"""The sim's own-ship as ArduPilot's native ROS 2 (AP_DDS) topics: what an ArduPilot vehicle
publishes and reads, so that the graph flies through the ``ardupilot_bridge`` exactly as on a
real one. Frames and units as ``uav_fuzzy_nav.bridges.ardupilot`` reads them from ArduPilot's
sources (AP_DDS_Topic_Table.h, AP_DDS_Client.cpp, AP_DDS_ExternalControl.cpp):

* ``pose/filtered`` (``PoseStamped``): position ENU about home (m), orientation the heading
  (level flight), frame_id ``base_link`` as AP_DDS writes it;
* ``twist/filtered`` (``TwistStamped``): linear velocity in the earth frame ENU (m/s), angular in
  the body frame FLU (rad/s);
* ``navsat`` (``NavSatFix``): the position in WGS84, altitude above mean sea level, frame_id "0";
* ``cmd_vel`` (``TwistStamped`` in ``base_link``, read): linear.x the speed along the nose,
  linear.z the climb rate, angular.z the turn rate.

All best effort, keep last 5 (AP_DDS's QoS: the bridge's ``AP_QOS``).
"""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped, TwistStamped
from sensor_msgs.msg import NavSatFix, NavSatStatus

from uav_fuzzy_nav.ardupilot_node import AP_QOS
from uav_fuzzy_nav.bridges.ardupilot import BASE_LINK
from uav_fuzzy_nav.ros import convert
from uav_fuzzy_nav.traffic.geodetic import LocalOrigin

__all__ = ["AP_QOS", "ApTopics", "command_of", "navsat", "pose", "twist"]


class ApTopics:
    """One vehicle's ArduPilot topics under ``prefix`` on ``node``: the state publishers and the
    messages of one step."""

    def __init__(self, node, prefix: str, home: LocalOrigin):
        base = f"{prefix.rstrip('/')}/"
        self.home = home
        self.pose = node.create_publisher(PoseStamped, f"{base}pose/filtered", AP_QOS)
        self.twist = node.create_publisher(TwistStamped, f"{base}twist/filtered", AP_QOS)
        self.navsat = node.create_publisher(NavSatFix, f"{base}navsat", AP_QOS)
        self.cmd_topic = f"{base}cmd_vel"

    def messages(self, stamp, x_m: float, y_m: float, z_m: float, psi_rad: float, v_m_s: float, vz_m_s: float,
                 omega_rad_s: float) -> list:
        """(publisher, message) of pose, twist and navsat for one state."""
        return [(self.pose, pose(stamp, x_m, y_m, z_m, psi_rad)),
                (self.twist, twist(stamp, v_m_s, psi_rad, vz_m_s, omega_rad_s)),
                (self.navsat, navsat(stamp, self.home, x_m, y_m, z_m))]


def pose(stamp, x_m: float, y_m: float, z_m: float, psi_rad: float) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = stamp, BASE_LINK
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = float(x_m), float(y_m), float(z_m)
    q.x, q.y, q.z, q.w = convert.yaw_to_quaternion(float(psi_rad))
    return msg


def twist(stamp, v_m_s: float, psi_rad: float, vz_m_s: float, omega_rad_s: float) -> TwistStamped:
    msg = TwistStamped()
    msg.header.stamp, msg.header.frame_id = stamp, BASE_LINK
    lin = msg.twist.linear
    lin.x, lin.y, lin.z = float(v_m_s * math.cos(psi_rad)), float(v_m_s * math.sin(psi_rad)), float(vz_m_s)
    msg.twist.angular.z = float(omega_rad_s)
    return msg


def navsat(stamp, home: LocalOrigin, x_m: float, y_m: float, z_m: float) -> NavSatFix:
    msg = NavSatFix()
    msg.header.stamp, msg.header.frame_id = stamp, "0"
    msg.status.status, msg.status.service = NavSatStatus.STATUS_FIX, NavSatStatus.SERVICE_GPS
    lat, lon, alt = home.geodetic_of(x_m, y_m, z_m)
    msg.latitude, msg.longitude, msg.altitude = float(lat[0]), float(lon[0]), float(alt[0])
    return msg


def command_of(msg: TwistStamped) -> tuple[float, float, float]:
    """(v, omega, climb) of an ArduPilot ``cmd_vel`` in ``base_link``; ValueError for another frame."""
    if msg.header.frame_id not in (BASE_LINK, ""):
        raise ValueError(f"cmd_vel in frame {msg.header.frame_id!r}: only {BASE_LINK!r} is flown here")
    t = msg.twist
    return t.linear.x, t.angular.z, t.linear.z

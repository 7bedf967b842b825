"""The ArduPilot bridge as a separate process, in real time, against a stand-in for ArduPilot
that publishes and reads exactly what ``libraries/AP_DDS`` does (topic names, best-effort keep
last 5, ``base_link`` frame ids, ENU pose about home, ENU linear and body angular twist, an
AMSL NavSatFix): the odometry our nodes read, home as the origin, and our command as
ArduPilot's ``cmd_vel`` reader takes it."""
import math
import os
import time

import pymap3d
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import NavSatFix, NavSatStatus

from uav_fuzzy_nav.testing import node_process

AP_QOS = QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
HOME = (47.3977, 8.5456, 488.0)  # lat, lon, m above mean sea level (as ArduPilot's NavSatFix)
POSE = (30.0, 40.0, 10.0)  # ENU about home
YAW = math.radians(45.0)


@pytest.fixture
def bridge():
    prefix, ns = f"/ap_{os.getpid()}", f"/uav_{os.getpid()}"
    with node_process("uav_fuzzy_nav.ardupilot_node", "-r", f"__ns:={ns}", "-p", f"ap_prefix:={prefix}") as proc:
        yield prefix, ns, proc


def test_arducopter_topics_become_our_odometry_origin_and_commands(bridge):
    prefix, ns, proc = bridge
    rclpy.init()
    node = rclpy.create_node(f"ardupilot_{os.getpid()}")
    try:
        odoms, origins, ap_cmds = [], [], []
        node.create_subscription(Odometry, f"{ns}/odom", odoms.append, 10)
        node.create_subscription(NavSatFix, f"{ns}/origin", origins.append, LATCHED)
        node.create_subscription(TwistStamped, f"{prefix}/cmd_vel", ap_cmds.append, AP_QOS)  # ArduPilot's reader
        pose_pub = node.create_publisher(PoseStamped, f"{prefix}/pose/filtered", AP_QOS)
        twist_pub = node.create_publisher(TwistStamped, f"{prefix}/twist/filtered", AP_QOS)
        navsat_pub = node.create_publisher(NavSatFix, f"{prefix}/navsat", AP_QOS)
        cmd_pub = node.create_publisher(Twist, f"{ns}/cmd_vel", 10)
        lat, lon, alt = pymap3d.enu2geodetic(*POSE, *HOME)

        def publish_ardupilot(bad_pose=False):
            stamp = node.get_clock().now().to_msg()
            pose = PoseStamped()
            pose.header.stamp, pose.header.frame_id = stamp, "base_link"  # as AP_DDS writes it
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = POSE
            pose.pose.orientation.z, pose.pose.orientation.w = math.sin(YAW / 2), math.cos(YAW / 2)
            if bad_pose:
                pose.pose.orientation.w = 7.0
            twist = TwistStamped()
            twist.header.stamp, twist.header.frame_id = stamp, "base_link"
            twist.twist.linear.x, twist.twist.linear.y, twist.twist.linear.z = 2 * math.cos(YAW), 2 * math.sin(YAW), 0.5
            twist.twist.angular.z = 0.1  # body FLU: turning left
            fix = NavSatFix()
            fix.header.stamp, fix.header.frame_id = stamp, "0"
            fix.status.status, fix.status.service = NavSatStatus.STATUS_FIX, NavSatStatus.SERVICE_GPS
            fix.latitude, fix.longitude, fix.altitude = float(lat), float(lon), float(alt)
            twist_pub.publish(twist)
            pose_pub.publish(pose)
            navsat_pub.publish(fix)

        def spin_for(seconds, **kw):
            end, nxt = time.monotonic() + seconds, time.monotonic()
            while time.monotonic() < end:
                if time.monotonic() >= nxt:  # ArduPilot's pose and twist at about 30 Hz
                    publish_ardupilot(**kw)
                    cmd_pub.publish(Twist(linear=type(Twist().linear)(x=1.5), angular=type(Twist().angular)(z=0.2)))
                    nxt += 1 / 30
                rclpy.spin_once(node, timeout_sec=0.005)
                assert proc.poll() is None, proc.stdout.read()

        deadline = time.monotonic() + 30.0
        while not (odoms and origins and ap_cmds) and time.monotonic() < deadline:
            spin_for(0.5)
        assert odoms and origins and ap_cmds, (len(odoms), len(origins), len(ap_cmds))
        o = odoms[-1]
        assert (o.header.frame_id, o.child_frame_id) == ("map", "base_link")
        assert (o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z) == POSE
        # ArduPilot's ENU velocity in the body frame: 2 m/s forward at the 45 deg heading, climbing 0.5 m/s
        assert o.twist.twist.linear.x == pytest.approx(2.0) and abs(o.twist.twist.linear.y) < 1e-9
        assert o.twist.twist.linear.z == pytest.approx(0.5) and o.twist.twist.angular.z == pytest.approx(0.1)
        home = origins[-1]
        e, n, u = pymap3d.geodetic2enu(home.latitude, home.longitude, home.altitude, *HOME)
        assert math.sqrt(e * e + n * n + u * u) < 0.01, (e, n, u)  # home, to a centimetre
        c = ap_cmds[-1]
        assert c.header.frame_id == "base_link"  # body FLU: ArduPilot rotates it with its attitude
        assert (c.twist.linear.x, c.twist.linear.y, c.twist.linear.z, c.twist.angular.z) == (1.5, 0.0, 0.0, 0.2)
        n_odom = len(odoms)
        bad_from_ns = node.get_clock().now().nanoseconds
        spin_for(1.0, bad_pose=True)  # a broken pose: no odometry from it, the node lives on
        # (an odometry of a good pose still in flight may arrive now: none stamped with a broken one)
        stamp_ns = lambda o: o.header.stamp.sec * 10**9 + o.header.stamp.nanosec  # noqa: E731
        assert not [o for o in odoms[n_odom:] if stamp_ns(o) >= bad_from_ns], len(odoms) - n_odom
        n_odom = len(odoms)
        spin_for(0.5)
        assert len(odoms) > n_odom
    finally:
        node.destroy_node()
        rclpy.try_shutdown()

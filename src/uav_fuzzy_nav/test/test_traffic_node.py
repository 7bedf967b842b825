"""The traffic node as a separate process, in real time: a foreign client (plain rclpy, standard
messages) gives the GPS fix and the odometry; one aircraft's ADS-B reports come from pymavlink
over UDP (MAVLink's own encoder), another's as a hand-built geodetic cloud. The intruders cloud
carries both where they are, in the odometry's frame and stamp, and drops each when its own age
says it is stale; nothing is published before the origin is known, and bad input is counted."""
import math
import os
import time

import numpy as np
import pymap3d
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import NavSatFix, NavSatStatus, PointCloud2, PointField

from uav_fuzzy_nav.mavlink_link import free_udp_port
from uav_fuzzy_nav.ros import convert
from uav_fuzzy_nav.testing import node_process

ORIGIN = (47.0, 8.0, 448.0)  # the fix (ellipsoid height; geoid separation 0 here)
ALL_VALID = (mavlink2.ADSB_FLAGS_VALID_COORDS | mavlink2.ADSB_FLAGS_VALID_ALTITUDE | mavlink2.ADSB_FLAGS_VALID_HEADING
             | mavlink2.ADSB_FLAGS_VALID_VELOCITY | mavlink2.ADSB_FLAGS_VERTICAL_VELOCITY_VALID)
MAV_ADDR, TOPIC_ADDR = 0xABC123, 0x00BEEF




def geodetic_cloud(rows) -> PointCloud2:
    """What another stack's decoder publishes: float64 fields named as docs/traffic.md says."""
    names = ["address", "lat_deg", "lon_deg", "alt_m", "course_deg", "ground_speed_m_s", "vertical_rate_m_s", "tslc_s"]
    data = np.asarray(rows, dtype="<f8").reshape(-1, len(names))
    msg = PointCloud2()
    msg.height, msg.width = 1, len(data)
    msg.fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1) for i, n in enumerate(names)]
    msg.point_step, msg.row_step, msg.is_dense = 8 * len(names), 8 * len(names) * len(data), True
    msg.data = data.tobytes()
    return msg


@pytest.fixture
def traffic_node():
    port = free_udp_port()
    ns = f"/traffic_{os.getpid()}"
    with node_process("uav_fuzzy_nav.traffic_node", "-r", f"__ns:={ns}", "-p", f"mavlink_url:=udpin:127.0.0.1:{port}",
                      "-p", "stale_after_s:=1.5") as proc:
        yield ns, port, proc


def test_adsb_over_mavlink_and_a_geodetic_topic_become_intruders_in_the_local_frame(traffic_node):
    ns, port, proc = traffic_node
    rclpy.init()
    node = rclpy.create_node(f"foreign_{os.getpid()}")
    try:
        clouds, diags = [], []
        node.create_subscription(PointCloud2, f"{ns}/traffic/intruders", clouds.append, 50)
        node.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: diags.extend(s for s in m.status if s.name.endswith("traffic")), 50)
        be = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        odom_pub = node.create_publisher(Odometry, f"{ns}/odom", be)
        fix_pub = node.create_publisher(NavSatFix, f"{ns}/fix", be)
        traffic_pub = node.create_publisher(PointCloud2, f"{ns}/traffic", 10)
        mav = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=42)
        # ready: active (its first diagnostics: the MAVLink socket is open, or UDP sent before is
        # lost, 13 of 35 reports heard once on a loaded fresh clone) and reading our three topics
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (diags and all(
                p.get_subscription_count() for p in (odom_pub, fix_pub, traffic_pub))):
            rclpy.spin_once(node, timeout_sec=0.05)
            assert proc.poll() is None, proc.stdout.read()
        assert diags, "the traffic node sent no diagnostics within 30 s"
        t0 = time.monotonic()

        def spin_for(seconds, fix=False, mavlink=True, topic=True, bad=False):
            end = time.monotonic() + seconds
            next_odom = next_report = time.monotonic()
            while time.monotonic() < end:
                now = time.monotonic()
                if now >= next_odom:  # odometry at 20 Hz on the node's clock (wall time here), z 10 m
                    odom_pub.publish(_odom(node))
                    next_odom += 0.05
                if now >= next_report:  # reports at 5 Hz
                    if fix:
                        f = NavSatFix()
                        f.header.stamp = node.get_clock().now().to_msg()
                        f.status.status = NavSatStatus.STATUS_FIX
                        f.latitude, f.longitude, f.altitude = ORIGIN
                        fix_pub.publish(f)
                    if mavlink:  # 100 m north, flying east at 10 m/s, co-altitude with the own-ship
                        lat, lon, _ = pymap3d.enu2geodetic(10.0 * (now - t0), 100.0, 10.0, *ORIGIN)
                        mav.mav.adsb_vehicle_send(MAV_ADDR, int(round(lat * 1e7)), int(round(lon * 1e7)), 1,
                                                  int(round((ORIGIN[2] + 10.0) * 1000)), 9000, 1000, 0, b"TEST1",
                                                  1, 0, ALL_VALID, 1200)
                    if topic:  # 200 m east, 100 m above, no velocity known, heard 0.5 s before
                        lat, lon, _ = pymap3d.enu2geodetic(200.0, 0.0, 110.0, *ORIGIN)
                        traffic_pub.publish(geodetic_cloud([TOPIC_ADDR, lat, lon, ORIGIN[2] + 110.0,
                                                            math.nan, math.nan, math.nan, 0.5]))
                    if bad:
                        broken = geodetic_cloud([1, 2, 3, 4, 5, 6, 7, 8])
                        broken.fields = broken.fields[:3]
                        traffic_pub.publish(broken)
                    next_report += 0.2
                rclpy.spin_once(node, timeout_sec=0.005)
                assert proc.poll() is None, proc.stdout.read()

        spin_for(3.0)  # no fix yet: the node cannot place anything, so it says nothing
        assert clouds == [], "intruders published before the origin was known"
        spin_for(4.0, fix=True, bad=True)
        rows = [convert.intruders_from_cloud(m)[0] for m in clouds]
        assert all(m.header.frame_id == "map" for m in clouds)
        last = rows[-1]
        ids = sorted(int(i) for i in last[:, 5])
        assert ids == [TOPIC_ADDR, MAV_ADDR], ids
        mav_row = last[last[:, 5] == MAV_ADDR][0]
        top_row = last[last[:, 5] == TOPIC_ADDR][0]
        stamp_s = convert.stamp_to_ns(clouds[-1].header.stamp) * 1e-9
        # where the MAVLink aircraft is at the cloud's stamp (dead-reckoned): within 3 m (UDP and a busy machine)
        elapsed = stamp_s - (time.time() - (time.monotonic() - t0))
        assert abs(mav_row[1] - 100.0) < 1.0 and abs(mav_row[0] - 10.0 * elapsed) < 3.0, (mav_row, elapsed)
        np.testing.assert_allclose(mav_row[2:4], [10.0, 0.0], atol=0.05)
        np.testing.assert_allclose(top_row[:4], [200.0, 0.0, 0.0, 0.0], atol=0.5)  # no velocity: stationary
        assert abs(top_row[6] - 110.0) < 0.5 and top_row[7] == 0.0, top_row  # its height above the origin, z
        # the reports stop: each track goes once its own age passes stale_after_s (1.5 s)
        n = len(clouds)
        spin_for(2.5, fix=True, mavlink=False, topic=False)
        after = [convert.intruders_from_cloud(m)[0] for m in clouds[n:]]
        assert after and len(after[-1]) == 0, [len(r) for r in after]
        spin_for(1.5, fix=True, mavlink=False, topic=False)  # a diagnostics period
        values = {kv.key: kv.value for kv in diags[-1].values}
        assert int(values["rejected_traffic"]) >= 5 and int(values["mavlink_received"]) >= 15, values
        assert float(values["origin_lat_deg"]) == ORIGIN[0] and diags[-1].level == DiagnosticStatus.OK, values
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _odom(node) -> Odometry:
    msg = convert.odometry(node.get_clock().now().to_msg(), 5.0, 0.0, 0.0, 1.5, 0.0)
    msg.pose.pose.position.z = 10.0
    return msg

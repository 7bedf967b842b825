"""The MAVLink bridge: its arithmetic against messages pymavlink packs and parses, and the bridge
as a separate process in real time against an autopilot stand-in speaking MAVLink through
pymavlink (PX4's heartbeat and modes, LOCAL_POSITION_NED / ATTITUDE at 20 Hz, the EKF origin,
ADS-B traffic), flying the setpoints it is sent. A foreign rclpy client publishes cmd_vel and
reads odom, origin, traffic and /diagnostics."""
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy

os.environ["MAVLINK20"] = "1"  # the stand-in speaks MAVLink 2, as PX4 and ArduPilot do (signing needs it)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import NavSatFix, PointCloud2

from uav_fuzzy_nav.bridges import mavlink as mv
from uav_fuzzy_nav.mavlink_link import free_udp_port
from uav_fuzzy_nav.ros import convert
from uav_fuzzy_nav.testing import node_process
from uav_fuzzy_nav.wire import TRAFFIC_FIELDS

ORIGIN = (47.3977419, 8.5455938, 488.0)  # PX4 SITL's default home (lat, lon deg; m above mean sea level)
OFFBOARD, POSCTL = 6 << 16, 3 << 16       # PX4 custom_mode: main mode in bits 16..23
MAV = mavlink2.MAVLink(None)


def _decode(msg):
    """``msg`` packed by pymavlink and parsed back (the bytes another system would send)."""
    return MAV.decode(bytearray(msg.pack(MAV)))


def test_the_mask_frames_and_modes_are_mavlinks():
    m = mavlink2
    assert mv.VELOCITY_YAW_RATE_MASK == 1479 == (
        m.POSITION_TARGET_TYPEMASK_X_IGNORE | m.POSITION_TARGET_TYPEMASK_Y_IGNORE | m.POSITION_TARGET_TYPEMASK_Z_IGNORE
        | m.POSITION_TARGET_TYPEMASK_AX_IGNORE | m.POSITION_TARGET_TYPEMASK_AY_IGNORE
        | m.POSITION_TARGET_TYPEMASK_AZ_IGNORE | m.POSITION_TARGET_TYPEMASK_YAW_IGNORE)
    assert (mv.MAV_FRAME_LOCAL_NED, mv.MAV_AUTOPILOT_PX4, mv.MAV_AUTOPILOT_ARDUPILOTMEGA) == (
        m.MAV_FRAME_LOCAL_NED, m.MAV_AUTOPILOT_PX4, m.MAV_AUTOPILOT_ARDUPILOTMEGA)
    assert mv.MAV_MODE_FLAG_SAFETY_ARMED == m.MAV_MODE_FLAG_SAFETY_ARMED
    assert {m.MAV_TYPE_QUADROTOR, m.MAV_TYPE_HEXAROTOR, m.MAV_TYPE_OCTOROTOR, m.MAV_TYPE_HELICOPTER} <= mv._COPTER_TYPES
    assert {m.MAV_TYPE_FIXED_WING, m.MAV_TYPE_VTOL_TILTROTOR} <= mv._PLANE_TYPES
    assert {m.MAV_TYPE_GROUND_ROVER, m.MAV_TYPE_SURFACE_BOAT} == mv._ROVER_TYPES
    assert mv.mode_of(12, m.MAV_TYPE_QUADROTOR, 128, OFFBOARD) == mv.Mode("px4", "OFFBOARD", True, True)
    assert not mv.mode_of(12, m.MAV_TYPE_QUADROTOR, 0, POSCTL).accepts_setpoints
    assert mv.mode_of(3, m.MAV_TYPE_QUADROTOR, 0, 4).name == "GUIDED"       # ArduCopter GUIDED = 4
    assert not mv.mode_of(3, m.MAV_TYPE_QUADROTOR, 0, 5).accepts_setpoints  # LOITER
    assert mv.mode_of(3, m.MAV_TYPE_FIXED_WING, 0, 15).accepts_setpoints    # ArduPlane GUIDED = 15
    assert not mv.mode_of(3, m.MAV_TYPE_FIXED_WING, 0, 4).accepts_setpoints  # 4 is Plane's ACRO... not GUIDED
    assert not mv.mode_of(8, m.MAV_TYPE_QUADROTOR, 0, 4).accepts_setpoints  # no known autopilot: never


def test_ned_frd_to_enu_flu_from_packed_messages():
    """Flying north-east at 45 deg (NED yaw pi/4), 2 m/s along the nose, climbing 1 m/s, turning
    right at 0.1 rad/s, at 10 m north, 5 m east, 20 m up."""
    pos = _decode(MAV.local_position_ned_encode(0, 10.0, 5.0, -20.0, math.sqrt(2), math.sqrt(2), -1.0))
    att = _decode(MAV.attitude_encode(0, 0.0, 0.0, math.pi / 4, 0.0, 0.0, 0.1))
    s = mv.vehicle_state((pos.x, pos.y, pos.z, pos.vx, pos.vy, pos.vz),
                         (att.roll, att.pitch, att.yaw, att.rollspeed, att.pitchspeed, att.yawspeed))
    assert (s.x_m, s.y_m, s.z_m) == pytest.approx((5.0, 10.0, 20.0))
    assert s.yaw_rad == pytest.approx(math.pi / 4)  # north-east is 45 deg from east too
    assert (s.v_forward_m_s, s.v_left_m_s, s.v_up_m_s) == pytest.approx((2.0, 0.0, 1.0), abs=1e-6)
    assert s.yaw_rate_rad_s == pytest.approx(-0.1)  # a right turn is negative about FLU's up
    # our command back: 2 m/s, 0.1 rad/s left, 0.5 m/s up, flying east (ENU yaw 0)
    sp = mv.setpoint(2.0, 0.1, 0.5, 0.0)
    got = _decode(MAV.set_position_target_local_ned_encode(0, 1, 1, sp.coordinate_frame, sp.type_mask, 0, 0, 0,
                                                           sp.vx_m_s, sp.vy_m_s, sp.vz_m_s, 0, 0, 0, 0,
                                                           sp.yaw_rate_rad_s))
    assert (got.vx, got.vy, got.vz, got.yaw_rate) == pytest.approx((0.0, 2.0, -0.5, -0.1), abs=1e-6)
    assert got.type_mask == 1479 and got.coordinate_frame == 1
    assert mv.command_of(mv.Setpoint(got.vx, got.vy, got.vz, got.yaw_rate), 0.0) == pytest.approx((2.0, 0.1, 0.5),
                                                                                                 abs=1e-6)




class Autopilot:
    """A PX4-like vehicle on MAVLink (pymavlink), at 20 Hz: it flies the velocity and yaw-rate
    setpoints it receives (first order, 0.2 s), reports LOCAL_POSITION_NED and ATTITUDE, its
    HEARTBEAT with its mode at 1 Hz, the origin when asked, and one ADS-B aircraft."""

    def __init__(self, port: int, key: bytes | None = None):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)
        self.mode = POSCTL
        self.heartbeats = True
        self.n, self.e, self.d, self.yaw = 10.0, 5.0, -20.0, 0.0  # yaw north (NED)
        self.vn = self.ve = self.vd = self.yaw_rate = 0.0
        self.got: dict[str, list] = {}
        self.t0 = time.monotonic()
        self.next_state = self.next_beat = self.t0

    def step(self) -> None:
        now = time.monotonic()
        while (m := self.conn.recv_match(blocking=False)) is not None:
            self.got.setdefault(m.get_type(), []).append((now, m))
            if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                self.target = (m.vx, m.vy, m.vz, m.yaw_rate)
            if m.get_type() == "COMMAND_LONG" and m.command == 512 and int(m.param1) == 49:
                self.conn.mav.gps_global_origin_send(int(ORIGIN[0] * 1e7), int(ORIGIN[1] * 1e7), int(ORIGIN[2] * 1e3),
                                                     int(time.time() * 1e6))
        if now >= self.next_beat:
            self.next_beat += 1.0
            if self.heartbeats:
                self.conn.mav.heartbeat_send(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4,
                                             mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, self.mode,
                                             mavlink2.MAV_STATE_ACTIVE)
        if now >= self.next_state:
            self.next_state += 0.05
            tn, te, td, tr = getattr(self, "target", (0.0, 0.0, 0.0, 0.0)) if self.mode == OFFBOARD else (0, 0, 0, 0)
            a = 0.05 / 0.2
            self.vn += a * (tn - self.vn)
            self.ve += a * (te - self.ve)
            self.vd += a * (td - self.vd)
            self.yaw_rate += a * (tr - self.yaw_rate)
            self.n, self.e, self.d = self.n + 0.05 * self.vn, self.e + 0.05 * self.ve, self.d + 0.05 * self.vd
            self.yaw = mv.wrap(self.yaw + 0.05 * self.yaw_rate)
            ms = int((now - self.t0) * 1000)
            if self.heartbeats:  # a lost link: nothing at all
                self.conn.mav.attitude_send(ms, 0.0, 0.0, self.yaw, 0.0, 0.0, self.yaw_rate)
                self.conn.mav.local_position_ned_send(ms, self.n, self.e, self.d, self.vn, self.ve, self.vd)
                flags = (mavlink2.ADSB_FLAGS_VALID_COORDS | mavlink2.ADSB_FLAGS_VALID_ALTITUDE
                         | mavlink2.ADSB_FLAGS_VALID_HEADING | mavlink2.ADSB_FLAGS_VALID_VELOCITY)
                self.conn.mav.adsb_vehicle_send(0xABCDEF, int(47.4 * 1e7), int(8.55 * 1e7), 0, 600_000, 9000, 1500, 0,
                                                b"TEST1234", 0, 1, flags, 0)

    def setpoints(self, since: float = 0.0) -> list:
        return [m for t, m in self.got.get("SET_POSITION_TARGET_LOCAL_NED", []) if t >= since]


@pytest.fixture
def ros_client():
    rclpy.init()
    node = rclpy.create_node(f"mavlink_client_{os.getpid()}")
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def _spin(node, vehicle, seconds, until=None, cmd=None, pub=None):
    end = time.monotonic() + seconds
    next_cmd = time.monotonic()
    while time.monotonic() < end:
        vehicle.step()
        if cmd is not None and time.monotonic() >= next_cmd:
            next_cmd += 0.05
            pub.publish(cmd)
        rclpy.spin_once(node, timeout_sec=0.005)
        if until is not None and until():
            return True
    return until is None


def test_the_bridge_flies_setpoints_only_in_offboard_and_fails_safe_on_link_loss(ros_client):
    node = ros_client
    port = free_udp_port()
    ns = f"/mav_{os.getpid()}"
    odom, origins, traffic, diags = [], [], [], []
    be = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    node.create_subscription(Odometry, f"{ns}/odom", odom.append, be)
    node.create_subscription(NavSatFix, f"{ns}/origin", origins.append,
                             QoSProfile(depth=1, durability=1, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(PointCloud2, f"{ns}/traffic", traffic.append, be)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.extend(
        s for s in m.status if s.name.endswith(f"{ns[1:]}/mavlink_bridge")), 50)
    pub = node.create_publisher(Twist, f"{ns}/cmd_vel", 10)
    cmd = Twist()
    cmd.linear.x, cmd.angular.z, cmd.linear.z = 2.0, 0.1, 0.5
    vehicle = Autopilot(port)
    with node_process("uav_fuzzy_nav.mavlink_node", "-r", f"__ns:={ns}", "-p", f"url:=udpin:127.0.0.1:{port}",
                      "-p", "link_timeout_s:=1.5") as proc:
        assert _spin(node, vehicle, 30.0, lambda: len(odom) > 20 and origins and traffic), "no odometry / origin"
        # the odometry: NED (10 N, 5 E, 20 up, nose north) -> ENU about the EKF origin, FLU
        o = odom[-1]
        assert o.header.frame_id == "map" and o.child_frame_id == "base_link"
        assert (o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z) == pytest.approx((5, 10, 20))
        assert convert.odometry_state(o)[2] == pytest.approx(math.pi / 2)  # north is +90 deg from east
        assert (origins[-1].latitude, origins[-1].longitude, origins[-1].altitude) == pytest.approx(ORIGIN, abs=1e-6)
        rows = convert.traffic_from_cloud(traffic[-1])
        want = [0xABCDEF, 47.4, 8.55, 600.0, 90.0, 15.0, math.nan, 1.0]  # no vertical-rate flag: unknown
        np.testing.assert_allclose(rows[0], want, atol=1e-6)
        assert [f.name for f in traffic[-1].fields] == list(TRAFFIC_FIELDS)
        # the autopilot asked for 20 Hz of both streams, and hears our heartbeat
        intervals = {int(m.param1): m.param2 for _, m in vehicle.got.get("COMMAND_LONG", []) if m.command == 511}
        assert intervals == {32: 50_000, 30: 50_000}
        assert any(m.type == mavlink2.MAV_TYPE_ONBOARD_CONTROLLER for _, m in vehicle.got.get("HEARTBEAT", []))
        # POSCTL: our commands are withheld
        _spin(node, vehicle, 2.0, cmd=cmd, pub=pub)
        assert vehicle.setpoints() == []
        assert diags[-1].level == DiagnosticStatus.WARN and "withheld" in diags[-1].message
        # OFFBOARD: velocity along the nose and the yaw rate, at setpoint_rate_hz (10 Hz; PX4 needs 2)
        vehicle.mode = OFFBOARD
        _spin(node, vehicle, 1.5, lambda: vehicle.setpoints(), cmd=cmd, pub=pub)
        t_on = time.monotonic()
        _spin(node, vehicle, 3.0, cmd=cmd, pub=pub)
        sent = vehicle.setpoints(t_on)
        rate = len(sent) / 3.0
        assert 7.0 <= rate <= 13.0, rate
        sp = sent[-1]
        assert sp.type_mask == 1479 and sp.coordinate_frame == mavlink2.MAV_FRAME_LOCAL_NED
        psi = convert.odometry_state(odom[-1])[2]
        assert (sp.vx, sp.vy) == pytest.approx((2.0 * math.sin(psi), 2.0 * math.cos(psi)), abs=0.05)
        assert (sp.vz, sp.yaw_rate) == pytest.approx((-0.5, -0.1))
        assert odom[-1].twist.twist.linear.z > 0.3 and odom[-1].twist.twist.angular.z > 0.05  # it flies them
        assert diags[-1].level == DiagnosticStatus.OK, diags[-1].message
        # our command stops: the setpoints stop after cmd_timeout_s (0.5 s)
        _spin(node, vehicle, 1.0)
        t_off = time.monotonic()
        _spin(node, vehicle, 1.5)
        assert vehicle.setpoints(t_off) == []
        # the link goes silent: ERROR, no odometry, nothing sent
        vehicle.heartbeats = False
        n_odom = len(odom)
        assert _spin(node, vehicle, 5.0, lambda: diags[-1].level == DiagnosticStatus.ERROR, cmd=cmd, pub=pub), \
            diags[-1].message
        t_lost = time.monotonic()
        _spin(node, vehicle, 1.0, cmd=cmd, pub=pub)
        assert "link lost" in diags[-1].message and vehicle.setpoints(t_lost) == []
        assert len(odom) - n_odom <= 2
        assert proc.poll() is None


def test_px4_prestream_streams_outside_offboard_so_that_the_pilot_can_switch(ros_client):
    """PX4 enters OFFBOARD only while setpoints already arrive: with px4_prestream they go out in
    POSCTL too (the stand-in, like PX4, does not fly them there), and WARN says so."""
    node = ros_client
    port = free_udp_port()
    ns = f"/mavpre_{os.getpid()}"
    odom, diags = [], []
    node.create_subscription(Odometry, f"{ns}/odom", odom.append, QoSProfile(depth=10,
                                                                             reliability=ReliabilityPolicy.BEST_EFFORT))
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.extend(
        s for s in m.status if s.name.endswith(f"{ns[1:]}/mavlink_bridge")), 50)
    pub = node.create_publisher(Twist, f"{ns}/cmd_vel", 10)
    cmd = Twist()
    cmd.linear.x = 2.0
    vehicle = Autopilot(port)
    with node_process("uav_fuzzy_nav.mavlink_node", "-r", f"__ns:={ns}", "-p", f"url:=udpin:127.0.0.1:{port}",
                      "-p", "px4_prestream:=true"):
        assert _spin(node, vehicle, 30.0, lambda: len(odom) > 10), "no odometry"
        t0 = time.monotonic()
        _spin(node, vehicle, 3.0, cmd=cmd, pub=pub)
        assert len(vehicle.setpoints(t0)) >= 20  # 10 Hz, in POSCTL
        assert abs(vehicle.vn) < 1e-9  # not flown outside OFFBOARD
        assert diags[-1].level == DiagnosticStatus.WARN and "px4_prestream" in diags[-1].message


def test_signing_rejects_unsigned_and_wrongly_signed_messages_and_counts_them(ros_client, tmp_path):
    node = ros_client
    key = bytes(range(32))
    key_file = tmp_path / "mavlink.key"
    key_file.write_text(key.hex())
    key_file.chmod(0o600)
    ns = f"/mavsig_{os.getpid()}"
    for i, (label, vehicle_key, flows) in enumerate((("signed", key, True), ("unsigned", None, False),
                                                     ("wrong key", bytes(32), False))):
        # a namespace per phase: an odometry message of the previous phase's node, received but
        # not yet taken when that node stopped, must not count in this one (seen on a fresh clone)
        pns = f"{ns}_{i}"
        odom, diags = [], []
        node.create_subscription(Odometry, f"{pns}/odom", odom.append,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        node.create_subscription(DiagnosticArray, "/diagnostics", lambda m, diags=diags, pns=pns: diags.extend(
            s for s in m.status if s.name.endswith(f"{pns[1:]}/mavlink_bridge")), 50)
        port = free_udp_port()
        vehicle = Autopilot(port, vehicle_key)
        with node_process("uav_fuzzy_nav.mavlink_node", "-r", f"__ns:={pns}", "-p", f"url:=udpin:127.0.0.1:{port}",
                          "-p", f"signing_key_file:={key_file}") as proc:
            _spin(node, vehicle, 25.0, lambda: len(diags) >= 3 and (len(odom) > 10 or not flows))
            values = {kv.key: kv.value for kv in diags[-1].values} if diags else {}
            if flows:
                assert len(odom) > 10 and int(values.get("signed_good", 0)) > 10, (label, values)
            else:
                assert odom == [] and int(values["rejected_signing"]) > 10, (label, values)
                assert diags[-1].level == DiagnosticStatus.WARN  # no autopilot heard: it was never accepted
            assert proc.poll() is None
    # a key that is not 64 hex digits: the node refuses to start, naming the file
    key_file.write_text("not a key")
    proc = subprocess.run([sys.executable, "-m", "uav_fuzzy_nav.mavlink_node", "--ros-args", "-r", f"__ns:={ns}",
                           "-p", f"signing_key_file:={key_file}"], capture_output=True, text=True, timeout=60)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0 and "signing_key_file" in out and str(key_file) in out, out


def test_free_udp_ports_are_drawn_outside_the_ephemeral_range_and_are_bindable():
    """A port the kernel could hand to any sender socket (the ephemeral range) can be taken
    between the draw and the listener's bind; ours are drawn below it."""
    from uav_fuzzy_nav.mavlink_link import FREE_PORT_RANGE
    lo, hi = (int(x) for x in open("/proc/sys/net/ipv4/ip_local_port_range").read().split())
    assert FREE_PORT_RANGE[1] < lo and FREE_PORT_RANGE[1] < 7400  # below the ephemeral range and DDS's ports
    import socket
    for _ in range(20):
        port = free_udp_port()
        assert FREE_PORT_RANGE[0] <= port <= FREE_PORT_RANGE[1]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", port))

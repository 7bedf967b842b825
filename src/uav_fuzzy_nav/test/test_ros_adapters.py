"""Message conversions and the nodes' handlers, in-process (no DDS traffic needed)."""
import os
import subprocess
import sys

import math  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import PointField  # noqa: E402

from uav_fuzzy_nav.perception import scan_angles  # noqa: E402
from uav_fuzzy_nav.profile import SensingConfig  # noqa: E402
from uav_fuzzy_nav.ros import convert  # noqa: E402
from uav_fuzzy_nav.detection_rows import F  # noqa: E402

ANGLES = scan_angles(SensingConfig())
STAMP = convert.ns_to_stamp(5_000_000_000)


def test_odometry_round_trip_and_rejections():
    msg = convert.odometry(STAMP, 1.5, -2.0, 2.5, 1.2, -0.1)
    assert msg.header.frame_id == "map" and msg.child_frame_id == "base_link"
    x, y, psi, v, w = convert.odometry_state(msg)
    assert (x, y, v, w) == (1.5, -2.0, 1.2, -0.1) and psi == pytest.approx(2.5, abs=1e-15)
    msg.pose.pose.position.x = float("nan")
    with pytest.raises(convert.MessageError, match="non-finite"):
        convert.odometry_state(msg)
    msg = convert.odometry(STAMP, 0, 0, 0, 1, 0)
    msg.pose.pose.orientation.w = 0.0
    with pytest.raises(convert.MessageError, match="quaternion"):
        convert.odometry_state(msg)


def test_scan_round_trip_is_float32_and_validated():
    ranges = np.full(len(ANGLES), np.inf)
    ranges[100] = 3.3
    msg = convert.laser_scan(STAMP, ANGLES, ranges, 10.0)
    out = convert.scan_ranges(msg, ANGLES)
    assert out[100] == np.float64(np.float32(3.3)) and np.isinf(out[0])
    msg.ranges = msg.ranges[:-1]
    with pytest.raises(convert.MessageError, match="270 ranges, expected 271"):
        convert.scan_ranges(msg, ANGLES)
    msg = convert.laser_scan(STAMP, ANGLES, ranges, 10.0)
    msg.ranges[5] = float("nan")
    msg.ranges[6] = 99.0  # beyond range_max: no return (REP 117)
    out = convert.scan_ranges(msg, ANGLES)
    assert np.isinf(out[5]) and np.isinf(out[6])
    msg.header.frame_id = "laser"  # a scan in its own frame: refused unless scan_frame names it
    with pytest.raises(convert.MessageError, match="set scan_frame"):
        convert.scan_ranges(msg, ANGLES)
    assert np.isinf(convert.scan_ranges(msg, ANGLES, convert.Frames(scan="laser"))[5])
    msg.header.frame_id = "uav1/base_link"  # a namespaced body frame
    assert np.isinf(convert.scan_ranges(msg, ANGLES, convert.Frames(base="uav1/base_link"))[5])


def test_point_clouds_carry_float32_xyz_for_viewers_and_named_float64_fields():
    p = np.array([[1.0, 2.0], [3.0, 4.0]])
    v = np.array([[0.5, 0.0], [0.0, -1.0]])
    msg = convert.intruder_cloud(STAMP, p, v, np.array([0.5, 0.7]), np.array([7.0, 9.0]))
    names = [f.name for f in msg.fields]
    assert names == ["x", "y", "z", "x_f64", "y_f64"] + list(convert.INTRUDER_FIELDS[2:6]) + ["z_f64", "vz"]
    # what RViz2's PointCloud2 display and Foxglove need: float32 x, y, z at offsets 0, 4, 8
    assert [(f.offset, f.datatype) for f in msg.fields[:3]] == [(0, PointField.FLOAT32), (4, PointField.FLOAT32),
                                                                (8, PointField.FLOAT32)]
    assert all(f.datatype == PointField.FLOAT64 and f.offset % 8 == 0 for f in msg.fields[3:]) and msg.width == 2
    xyz = np.frombuffer(bytes(msg.data), dtype=np.float32).reshape(2, -1)[:, :3]
    assert xyz.tolist() == [[1.0, 2.0, 0.0], [3.0, 4.0, 0.0]]
    rows, dropped = convert.intruders_from_cloud(msg)
    assert rows.tolist() == [[1.0, 2.0, 0.5, 0.0, 0.5, 7.0, 0.0, 0.0], [3.0, 4.0, 0.0, -1.0, 0.7, 9.0, 0.0, 0.0]]
    assert dropped == 0  # two-column positions are level at z = 0 (the planar world)
    up = convert.intruder_cloud(STAMP, np.column_stack([p, [100.0, -2.5]]), np.column_stack([v, [1.5, 0.0]]),
                                np.array([0.5, 0.7]), np.array([7.0, 9.0]))
    assert np.frombuffer(bytes(up.data), dtype=np.float32).reshape(2, -1)[:, 2].tolist() == [100.0, -2.5]
    assert convert.intruders_from_cloud(up)[0][:, 6:].tolist() == [[100.0, 1.5], [-2.5, 0.0]]
    assert convert.intruders_from_cloud(convert.intruder_cloud(STAMP, np.zeros((0, 2)), np.zeros((0, 2)),
                                                               np.zeros(0), np.zeros(0)))[0].shape == (0, 8)
    msg.data = msg.data[:10]
    with pytest.raises(convert.MessageError, match="data has 10 bytes"):
        convert.intruders_from_cloud(msg)
    bad = convert.intruder_cloud(STAMP, p, v, np.array([0.5, 0.7]), np.array([7.0, 9.0]))
    bad.header.frame_id = "uav1/map"
    with pytest.raises(convert.MessageError, match="frame 'map' or 'odom'"):
        convert.intruders_from_cloud(bad)
    assert convert.intruders_from_cloud(bad, convert.Frames(map="uav1/map"))[0].shape == (2, 8)  # namespaced
    bad.header.frame_id = "odom"
    assert convert.intruders_from_cloud(bad)[0].shape == (2, 8)  # REP 105 odom ...
    with pytest.raises(convert.MessageError, match="but the odometry in 'map'"):
        convert.intruders_from_cloud(bad, world="map")  # ... but only with the odometry in odom too
    bad.header.frame_id = "map"
    bad.fields = bad.fields[:6]
    with pytest.raises(convert.MessageError, match="field 'vy' is missing"):
        convert.intruders_from_cloud(bad)


def test_path_round_trip_and_empty_mission():
    wps = np.array([[1.0, 2.0], [3.0, -4.0]])
    assert convert.waypoints_from_path(convert.path(STAMP, wps)).tolist() == wps.tolist()
    with pytest.raises(convert.MessageError, match="no waypoints"):
        convert.waypoints_from_path(convert.path(STAMP, np.zeros((0, 2))))


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_detector_node_publishes_metrics_and_rejects_garbage(ros):
    from uav_fuzzy_nav.detector_node import ConflictDetector
    node = ConflictDetector().started()
    out = []
    node.pub.publish = lambda m: out.append((convert.stamp_to_ns(m.header.stamp), convert.conflicts_from_cloud(m)[0]))
    try:
        ranges = np.full(len(ANGLES), np.inf)
        ranges[130:141] = 4.0  # a wall ahead
        node._on_intruders(convert.intruder_cloud(STAMP, np.array([[6.0, 0.0]]), np.array([[-1.0, 0.0]]),
                                                  np.array([0.5]), np.array([42.0])))
        node._on_scan(convert.laser_scan(STAMP, ANGLES, ranges, 10.0))
        node._on_odom(convert.odometry(STAMP, 0.0, 0.0, 0.0, 2.0, 0.0))
        assert len(out) == 1 and out[0][0] == 5_000_000_000
        rows = out[0][1]
        crit = rows[(rows[:, F["kind"]] == 0) & (rows[:, F["critical"]] == 1)]
        assert len(crit) == 1 and crit[0, F["range"]] == pytest.approx(4.0, abs=1e-6)
        intr = rows[rows[:, F["kind"]] == 1]
        assert intr[0, F["id"]] == 42 and intr[0, F["conflict"]] == 1.0  # head-on at 6 m closing 3 m/s
        assert intr[0, F["tau"]] == pytest.approx(2.0) and intr[0, F["d_c"]] == pytest.approx(0.0)
        # garbage is counted and dropped; the node keeps working
        bad = convert.odometry(convert.ns_to_stamp(6_000_000_000), float("inf"), 0.0, 0.0, 1.0, 0.0)
        node._on_odom(bad)
        short = convert.laser_scan(STAMP, ANGLES, ranges, 10.0)
        short.ranges = short.ranges[:10]
        node._on_scan(short)
        assert node.rejected == 2 and len(out) == 1
    finally:
        node.destroy_node()


def test_controller_node_commands_within_limits_from_crafted_inputs(ros):
    from uav_fuzzy_nav.controller_node import FuzzyController
    from uav_fuzzy_nav.detector_node import ConflictDetector
    det, ctl = ConflictDetector().started(), FuzzyController().started()
    cmds = []
    ctl._publish_cmd = lambda stamp, v, w, vz=0.0: cmds.append((v, w))
    det.pub.publish = lambda m: ctl._on_conflicts(m)
    try:
        ctl._on_mission(convert.path(STAMP, np.array([[30.0, 0.0]])))
        ranges = np.full(len(ANGLES), np.inf)
        ranges[130:141] = 3.0
        scan = convert.laser_scan(STAMP, ANGLES, ranges, 10.0)
        odom = convert.odometry(STAMP, 0.0, 0.0, 0.0, 2.0, 0.0)
        det._on_intruders(convert.intruder_cloud(STAMP, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0)))
        for handler in (det._on_scan, ctl._on_scan):
            handler(scan)
        ctl._on_odom(odom)
        det._on_odom(odom)
        assert len(cmds) == 1
        v, w = cmds[0]
        lim = ctl.core.profile.vehicle
        assert lim.v_min_m_s <= v <= lim.v_max_m_s and abs(w) <= lim.omega_max_rad_s
        assert abs(w) > 0.3 and ctl.mode == "AVOID"  # a wall 3 m dead ahead: turn hard
    finally:
        det.destroy_node()
        ctl.destroy_node()


def test_runtime_parameter_updates_are_checked(ros):
    from uav_fuzzy_nav.detector_node import ConflictDetector
    node = ConflictDetector().started()
    try:
        bad = node.set_parameters([Parameter("d_m_m", value=-1.0)])[0]
        assert not bad.successful
        ok = node.set_parameters([Parameter("d_m_m", value=4.0)])[0]
        assert ok.successful and node.config.profile.guidance.d_m_m == 4.0
        ro = node.set_parameters([Parameter("profile", value="paper")])[0]
        assert not ro.successful  # read-only
        choice = node.set_parameters([Parameter("markers_period_s", value=-2.0)])[0]
        assert not choice.successful and "markers_period_s" in choice.reason
    finally:
        node.destroy_node()


@pytest.mark.parametrize("module,args,message", [
    ("uav_fuzzy_nav.detector_node", ["-p", "d_m_m:=-1.0"], "d_m_m"),
    ("uav_fuzzy_nav.detector_node", ["-p", "lookahead_s:=fast"], "lookahead_s"),
    ("uav_fuzzy_nav.controller_node", ["-p", "profile:=nope"], "no profiles named 'nope'"),
    ("uav_fuzzy_nav.controller_node", ["-p", "sync_inputs:=[odom]"], "sync_inputs"),
    ("uav_fuzzy_nav.controller_node", ["-p", "executor:=multi"], "executor"),
])
def test_bad_parameters_at_start_exit_2_naming_them(module, args, message):
    proc = subprocess.run([sys.executable, "-m", module, "--ros-args", *args], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-500:])
    assert message in proc.stderr


@pytest.mark.parametrize("field,value,what", [
    ("angle_increment", 0.0, "angle_increment must be > 0"), ("angle_increment", -0.01, "angle_increment must be > 0"),
    ("angle_increment", float("nan"), "non-finite"), ("range_max", -1.0, "range_min < range_max"),
    ("angle_increment", 0.02, "does not reach angle_max"), ("angle_min", float("inf"), "non-finite"),
])
def test_laser_scan_geometry_is_validated(field, value, what):
    msg = convert.laser_scan(STAMP, ANGLES, np.full(len(ANGLES), 5.0), 10.0)
    setattr(msg, field, value)
    with pytest.raises(convert.MessageError, match=what):
        convert.scan_ranges(msg, ANGLES)


@pytest.mark.parametrize("executor", ["events", "single_threaded"])
def test_each_executor_runs_the_node_and_stops_it_cleanly_on_sigint(ros, executor):
    """The shared spin loop with either executor: the controller (a separate process) comes up
    and publishes WAITING on nav_mode, and SIGINT stops it with exit 0 within 3 s."""
    import signal
    import time

    import rclpy
    from std_msgs.msg import String

    from uav_fuzzy_nav.ros import qos
    ns = f"/executor_{executor}_{os.getpid()}"
    proc = subprocess.Popen([sys.executable, "-m", "uav_fuzzy_nav.controller_node", "--ros-args", "-r", f"__ns:={ns}",
                             "-p", f"executor:={executor}"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node = rclpy.create_node(f"probe_{executor}")
    modes = []
    node.create_subscription(String, f"{ns}/nav_mode", lambda m: modes.append(m.data), qos.LATCHED)
    try:
        deadline = time.monotonic() + 30
        while "WAITING" not in modes and time.monotonic() < deadline and proc.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.1)
        assert "WAITING" in modes, (modes, proc.poll())
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=10)
        assert rc == 0 and time.monotonic() - t0 < 3.0, (rc, time.monotonic() - t0, proc.stdout.read()[-500:])
    finally:
        node.destroy_node()
        if proc.poll() is None:
            proc.kill()
            proc.wait()

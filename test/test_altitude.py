"""Altitude through the graph, in real time, as a foreign vehicle meets it (issue 21's reproduction).

The detector and the controller run as processes; this test is the vehicle (odometry at 20 Hz
flying the commands through the Table 3 model and the vertical channel, at 50 m) and the
traffic source (an intruder cloud in the odometry's frame). Two intruders come head-on, one
100 m above the own-ship and, later, one at its altitude: the first must raise no conflict, no
alert and no manoeuvre; the second is resolved with the separation at or above r_a. The climb
commands hold the altitude the mission started at.
"""
import os
import time

import numpy as np
import pytest
import yaml

DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # leased for this pytest process (uav_fuzzy_nav.testing)

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry, Path as PathMsg  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from uav_fuzzy_nav.detection_rows import F  # noqa: E402
from uav_fuzzy_nav.profile import load_profile, profile_to_mapping  # noqa: E402
from uav_fuzzy_nav.ros import convert, qos  # noqa: E402
from uav_fuzzy_sim.graph.supervisor import Graph  # noqa: E402
from uav_fuzzy_sim.sim.dynamics import UAVState, step, vertical_step  # noqa: E402

from procs import check_stopped, stop_graph  # noqa: E402

AGILE = load_profile("agile")
R_A = AGILE.guidance.r_a_m
Z0 = 50.0                                   # the own-ship's altitude
ABOVE, LEVEL = 1, 2                          # intruder ids
# (id, position at t = 0, velocity, altitude): both head-on along the own-ship's track
TRAFFIC = ((ABOVE, np.array([14.0, 0.2]), np.array([-1.5, 0.0]), Z0 + 100.0),
           (LEVEL, np.array([42.0, 0.3]), np.array([-1.5, 0.0]), Z0))


@pytest.mark.realtime
def test_an_intruder_100_m_above_is_ignored_and_one_at_our_level_is_resolved(tmp_path):
    rclpy.init()
    node = rclpy.create_node("altitude_vehicle")
    cmds, modes, conflicts, status = [], [], [], []
    node.create_subscription(Twist, "cmd_vel", lambda m: cmds.append((m.linear.x, m.angular.z, m.linear.z)),
                             qos.STREAM)
    node.create_subscription(String, "nav_mode", lambda m: modes.append((time.monotonic(), m.data)), qos.LATCHED)
    node.create_subscription(PointCloud2, "conflicts", lambda m: conflicts.append(
        convert.conflicts_from_cloud(m)[0]), qos.STREAM)
    node.create_subscription(DiagnosticStatus, "nav_status", lambda m: status.append(
        {kv.key: kv.value for kv in m.values}), qos.STREAM)
    odom_pub = node.create_publisher(Odometry, "odom", qos.STREAM)
    traffic_pub = node.create_publisher(PointCloud2, "intruders", qos.STREAM)
    mission_pub = node.create_publisher(PathMsg, "mission", qos.LATCHED)
    mission_pub.publish(convert.path(convert.ns_to_stamp(0), np.array([[60.0, 0.0]])))
    prof = tmp_path / "profile.yaml"
    prof.write_text(yaml.safe_dump(profile_to_mapping(AGILE)))
    (tmp_path / "logs").mkdir()
    # real time on the wall clock; no scan (a vehicle with traffic only)
    wall = ["-p", "use_sim_time:=false"]
    graph = Graph("unused", prof, "realtime", "", tmp_path / "logs", only=("conflict_detector", "fuzzy_controller"),
                  extra={"conflict_detector": wall + ["-p", "sync_inputs:=[intruders]"],
                         "fuzzy_controller": wall + ["-p", "sync_inputs:=[none]"]})
    lim = AGILE.vehicle
    uav = UAVState.make(0.0, 0.0, 0.0, 1.5)
    z, vz = np.array([Z0]), np.zeros(1)
    track = []  # (t, x, y, z) flown
    try:
        deadline = time.monotonic() + 30.0
        while node.count_subscribers("odom") < 2 or traffic_pub.get_subscription_count() < 2:
            assert time.monotonic() < deadline, "detector and controller did not come up"
            rclpy.spin_once(node, timeout_sec=0.05)
        t0 = time.monotonic()
        k, next_pub = 0, t0
        while k < 360:  # 18 s of flight at 20 Hz, on the wall clock
            now = time.monotonic()
            if now >= next_pub:
                next_pub += lim.dt_s
                if cmds:  # fly the latest command through the Table 3 model and the vertical channel
                    v_c, w_c, vz_c = cmds[-1]
                    uav = step(uav, np.array([v_c]), np.array([w_c]), lim)
                    z, vz = vertical_step(z, vz, np.array([vz_c]), lim)
                if k == 200:
                    z = z - 2.0  # a gust drops the vehicle 2 m: the hold must climb back
                t = k * lim.dt_s
                stamp = convert.ns_to_stamp(time.time_ns())  # the nodes run on the wall clock
                odom = convert.odometry(stamp, float(uav.x_m[0]), float(uav.y_m[0]), float(uav.psi_rad[0]),
                                        float(uav.v_m_s[0]), float(uav.omega_rad_s[0]))
                odom.pose.pose.position.z, odom.twist.twist.linear.z = float(z[0]), float(vz[0])
                p = np.array([p0 + v * t for _, p0, v, _ in TRAFFIC])
                traffic_pub.publish(convert.intruder_cloud(
                    stamp, np.column_stack([p, [alt for *_, alt in TRAFFIC]]),
                    np.array([[*v, 0.0] for _, _, v, _ in TRAFFIC]), np.full(2, 0.5),
                    np.array([float(i) for i, *_ in TRAFFIC])))
                odom_pub.publish(odom)
                track.append((t, float(uav.x_m[0]), float(uav.y_m[0]), float(z[0])))
                k += 1
            rclpy.spin_once(node, timeout_sec=0.005)
            assert graph.dead() is None, graph.dead()
    finally:
        codes, pids = stop_graph(graph)
        node.destroy_node()
        rclpy.try_shutdown()
    check_stopped(codes, pids)

    rows = np.concatenate([c for c in conflicts if len(c)])
    above, level = rows[rows[:, F["id"]] == ABOVE], rows[rows[:, F["id"]] == LEVEL]
    # the intruder 100 m above crossed right over us (d_c 0.2 m): seen, never a conflict, never an alert
    assert len(above) > 20 and (above[:, F["d_c"]] < 1.0).any()
    assert (above[:, F["conflict"]] == 0).all() and (above[:, F["alert"]] == 0).all()
    assert np.allclose(above[:, F["dz"]], 100.0, atol=3.0)
    # ... and no manoeuvre until the one at our altitude came into range (10 m: after about 9 s)
    track = np.array(track)
    t_level = (42.0 - 10.0 - 1.5) / 3.0  # closing at 3 m/s: inside the sensing range from about then
    avoid = [t for t, m in modes if m == "AVOID"]
    assert avoid, modes
    assert min(avoid) - t0 > t_level - 1.0, (min(avoid) - t0, modes)
    assert (level[:, F["conflict"]] == 1).any()
    # the one at our level is resolved: truth separation (3-D, the vehicle this test flew) >= r_a
    t = track[:, 0]
    p_level = TRAFFIC[1][1] + np.outer(t, TRAFFIC[1][2])
    sep = np.sqrt(((track[:, 1:3] - p_level) ** 2).sum(axis=1) + (track[:, 3] - Z0) ** 2)
    assert sep.min() >= R_A, sep.min()
    # altitude hold: every climb command within the limit, and the 2 m drop recovered
    cmd = np.array(cmds)
    assert np.isfinite(cmd).all() and (np.abs(cmd[:, 2]) <= lim.vz_max_m_s + 1e-12).all()
    assert (cmd[:, 2] > 0.5).any()  # it climbed after the drop
    assert abs(track[-1, 3] - Z0) < 0.5, track[-1, 3]


@pytest.mark.timeout(600)
def test_everything_at_100_m_flies_exactly_the_planar_scenario(tmp_path):
    """With every altitude equal (own-ship and intruder at 100 m, through the sim's vertical
    channel, the wire's z and the detector's vertical test), scenario 6 through the lockstep graph
    equals the planar in-process runner within the parity test's 1e-6 m; the altitude stays 100 m
    and no climb is commanded."""
    import subprocess
    import sys

    from uav_fuzzy_nav.configio import resolve
    from uav_fuzzy_sim.graph.truth import read_truth

    from procs import bringup, read_csv

    name = "s6_fast_uav_intruder"
    spec = yaml.safe_load(open(resolve("scenarios", name)))
    spec["start"]["z_m"] = 100.0
    for intruder in spec["intruders"]:
        intruder["altitude_m"] = 100.0
    shifted = tmp_path / f"{name}.yaml"
    shifted.write_text(yaml.safe_dump(spec))
    proc = bringup("--scenario", str(shifted), "--out", str(tmp_path / "graph"))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    inproc = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", "--scenario", name, "--out",
                             str(tmp_path / "inproc"), "--no-plot"], capture_output=True, text=True)
    assert inproc.returncode == 0, inproc.stderr
    g = read_csv(tmp_path / "graph" / name / "trajectory.csv")
    i = read_csv(tmp_path / "inproc" / name / "trajectory.csv")
    assert len(g) == len(i) > 400
    dev = max(np.hypot(float(a["x_m"]) - float(b["x_m"]), float(a["y_m"]) - float(b["y_m"])) for a, b in zip(g, i))
    assert dev <= 1e-6, dev
    truth = read_truth(tmp_path / "graph" / name / "truth.csv")
    assert all(t.z_m == 100.0 and t.vz_m_s == 0.0 and t.cmd_vz_m_s == 0.0 for t in truth)


def test_the_vertical_scenarios_through_the_lockstep_graph_equal_the_in_process_runner(tmp_path):
    """``config/vertical`` (an overflight 100 m up; an intruder climbing into the CPA and one
    descending through our altitude far from it) through the graph in lockstep, composed into one
    process (``--layout single``; the determinism test shows the layouts fly the same truth):
    each meets its expectations (only the intruder that is a conflict in both dimensions is
    resolved) and flies the in-process runner's path, which applies the same vertical test, within
    the parity test's 1e-6 m; the own-ship holds its altitude."""
    import json

    from uav_fuzzy_sim.evaluation.metrics import check_expected
    from uav_fuzzy_sim.graph.truth import read_truth
    from uav_fuzzy_sim.sim.scenario import load_scenario, vertical_names

    from procs import fly_graph_and_inproc, path_deviation_m

    assert vertical_names() == ["v1_overflight", "v2_climbing_intruder"]
    fly_graph_and_inproc("vertical", tmp_path, "--layout", "single")
    for name, resolved in (("v1_overflight", "intruder_1"), ("v2_climbing_intruder", "climbing")):
        m = json.loads((tmp_path / "graph" / name / "metrics.json").read_text())
        assert check_expected(m) == [], (name, check_expected(m))
        assert {r["obstacle"] for r in m["resolutions"]} == {resolved}
        n_g, n_i, dev = path_deviation_m(*(tmp_path / run / name / "trajectory.csv" for run in ("graph", "inproc")))
        assert n_g == n_i > 400 and dev <= 1e-6, (name, n_g, n_i, dev)
        z0 = load_scenario(name).start.z_m
        truth = read_truth(tmp_path / "graph" / name / "truth.csv")
        assert all(t.z_m == z0 and t.cmd_vz_m_s == 0.0 for t in truth), name


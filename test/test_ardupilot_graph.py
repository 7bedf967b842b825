"""Paper scenarios end to end through ArduPilot's native ROS 2 topics, in real time: the sim
speaks as an ArduPilot vehicle (``vehicle_interface:=ardupilot``: pose/filtered, twist/filtered,
navsat under /ap, best effort; it flies /ap/cmd_vel), and our detector and controller meet it
only through the ``ardupilot_bridge`` (odometry from pose and twist; our command to /ap/cmd_vel).
Scenario 3 (static obstacles: the scan stays a ROS topic, as a lidar beside the autopilot) and
scenario 5 (an intruder) must meet their expectations on the sim's truth, and the path must
stay near the in-process run of the same scenario (the stated tolerance: the real-time graph
steers on whichever step's inputs arrive, so it differs from the lockstep path by centimetres
to decimetres, never by a different manoeuvre)."""
import csv
import os
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # leased for this pytest process (uav_fuzzy_nav.testing)

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from uav_fuzzy_nav.profile import profile_to_mapping  # noqa: E402
from uav_fuzzy_nav.ros import qos  # noqa: E402
from uav_fuzzy_nav.testing import node_process  # noqa: E402
from uav_fuzzy_sim.graph.supervisor import Graph  # noqa: E402
from uav_fuzzy_sim.graph.truth import read_truth  # noqa: E402
from uav_fuzzy_sim.sim.scenario import load_scenario  # noqa: E402

from procs import check_stopped, stop_graph  # noqa: E402

pytestmark = pytest.mark.realtime
#: the real-time path against the in-process one, at the same time step (m); measured 0.04 m (s5) and
#: 0.68 m (s3, both cores busy) at most
PATH_TOLERANCE_M = 2.0


@pytest.mark.timeout(600)
@pytest.mark.parametrize("name", ["s3_aligned_hazard", "s5_slow_uav_intruder"])
def test_a_paper_scenario_through_the_ardupilot_bridge(tmp_path, name):
    sc = load_scenario(name)
    prof = tmp_path / "profile.yaml"
    prof.write_text(yaml.safe_dump(profile_to_mapping(sc.profile)))
    (tmp_path / "logs").mkdir()
    truth_file = tmp_path / "truth.csv"
    rclpy.init()
    node = rclpy.create_node("ardupilot_graph_probe")
    modes, status = [], []
    node.create_subscription(String, "nav_mode", lambda m: modes.append(m.data), qos.LATCHED)
    node.create_subscription(DiagnosticStatus, "nav_status", lambda m: status.append(
        {kv.key: kv.value for kv in m.values}), qos.STREAM)
    graph = None
    try:
        with node_process("uav_fuzzy_nav.ardupilot_node", "-p", "use_sim_time:=true"):
            graph = Graph(name, prof, "realtime", "", tmp_path / "logs", truth=truth_file,
                          extra={"uav_sim": ["-p", "vehicle_interface:=ardupilot",
                                             "-p", "wait_for_nodes:=[ardupilot_bridge]", "-p", "start_delay_s:=2.0"]})
            deadline = time.monotonic() + sc.duration_s + 120.0
            while "DONE" not in modes:
                assert time.monotonic() < deadline, f"{name} not done: modes {modes[-5:]}"
                assert graph.dead() is None, graph.dead()
                rclpy.spin_once(node, timeout_sec=0.02)
    finally:
        if graph is not None:
            codes, pids = stop_graph(graph)
        node.destroy_node()
        rclpy.try_shutdown()
    check_stopped(codes, pids)

    truth = read_truth(truth_file)
    exp = sc.expected
    assert not any(t.collided for t in truth)
    sep = min(t.min_separation_m for t in truth)
    assert sep > exp.get("min_separation_gt_m", -np.inf), sep  # (scenario 4 asserts no collision only)
    assert sum(t.cmd_source == "controller" for t in truth) > 0.95 * len(truth)  # the bridge's commands flew it
    if "resolution_direction" in exp:
        engaged = {s["direction"] for s in status if s["critical"].startswith("intruder")}
        assert engaged == {exp["resolution_direction"]}, engaged
    # beside the in-process run of the same scenario
    out = tmp_path / "inproc"
    run = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", "--scenario", name, "--out", str(out), "--no-plot"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    with open(out / name / "trajectory.csv") as f:
        ref = np.array([[float(r["x_m"]), float(r["y_m"])] for r in csv.DictReader(f)])
    flown = np.array([[t.x_m, t.y_m] for t in truth])
    n = min(len(ref), len(flown))
    dev = np.hypot(*(flown[:n] - ref[:n]).T)
    print(f"{name}: {len(truth)} steps through the ArduPilot bridge, min separation {sep:.2f} m, "
          f"path against in-process: median {np.median(dev):.3f} m, max {dev.max():.3f} m")
    assert dev.max() <= PATH_TOLERANCE_M, dev.max()

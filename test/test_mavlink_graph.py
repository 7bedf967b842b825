"""Scenario 5 end to end through MAVLink, in real time, as on a PX4 vehicle: the sim is the
MAVLink vehicle (``graph.mavlink_vehicle``: PX4's heartbeat and OFFBOARD, position and attitude at
20 Hz, its intruders as ADS-B), and our graph meets it only through the ``mavlink_bridge``
(odometry, origin, traffic; setpoints back) and the ``traffic`` node (ADS-B to intruders about
the autopilot's EKF origin). Besides scenario 5's intruder at our altitude, a second aircraft
crosses right over the UAV 100 m above. The truth (the vehicle's own file, every step) must keep
the separation at or above r_a from the first, which is resolved anticlockwise as the paper says;
the second must raise no conflict and no alert.
"""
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
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from uav_fuzzy_nav.configio import resolve  # noqa: E402
from uav_fuzzy_nav.detection_rows import F  # noqa: E402
from uav_fuzzy_nav.profile import profile_to_mapping  # noqa: E402
from uav_fuzzy_nav.ros import convert, qos  # noqa: E402
from uav_fuzzy_nav.testing import node_process  # noqa: E402
from uav_fuzzy_sim.graph.supervisor import Graph  # noqa: E402
from uav_fuzzy_sim.graph.truth import read_truth  # noqa: E402
from uav_fuzzy_sim.sim.scenario import load_scenario  # noqa: E402

from procs import check_stopped, stop_graph  # noqa: E402

pytestmark = pytest.mark.realtime
ADDRESS_ABOVE = 0x100001  # the vehicle's ADS-B address of its second intruder (0x100000 + index)


def _free_udp_port() -> int:
    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.timeout(300)
def test_scenario_5_and_an_aircraft_100_m_above_through_mavlink_and_ads_b(tmp_path):
    spec = yaml.safe_load(open(resolve("scenarios", "s5_slow_uav_intruder")))
    # right over the UAV's track at about t = 7 s, 100 m up
    spec["intruders"].append({"name": "above", "position": [10.0, 7.0], "velocity": [-1.5, 0.0], "radius_m": 0.5,
                              "altitude_m": 100.0})
    scenario_file = tmp_path / "s5_mavlink.yaml"
    scenario_file.write_text(yaml.safe_dump(spec))
    sc = load_scenario(str(scenario_file))
    prof = tmp_path / "profile.yaml"
    prof.write_text(yaml.safe_dump(profile_to_mapping(sc.profile)))
    (tmp_path / "logs").mkdir()
    truth_file = tmp_path / "truth.csv"
    port = _free_udp_port()

    rclpy.init()
    node = rclpy.create_node("mavlink_graph_probe")
    modes, conflicts, status = [], [], []
    node.create_subscription(String, "nav_mode", lambda m: modes.append(m.data), qos.LATCHED)
    node.create_subscription(PointCloud2, "conflicts", lambda m: conflicts.append(convert.conflicts_from_cloud(m)[0]),
                             qos.STREAM)
    node.create_subscription(DiagnosticStatus, "nav_status", lambda m: status.append(
        {kv.key: kv.value for kv in m.values}), qos.STREAM)
    mission = node.create_publisher(PathMsg, "mission", qos.LATCHED)
    mission.publish(convert.path(node.get_clock().now().to_msg(), sc.waypoints))
    wall = ["-p", "use_sim_time:=false"]
    graph = Graph("unused", prof, "realtime", "", tmp_path / "logs", only=("conflict_detector", "fuzzy_controller"),
                  extra={"conflict_detector": wall + ["-p", "sync_inputs:=[intruders]",
                                                      "-p", "intruder_topics:=[traffic/intruders]"],
                         "fuzzy_controller": wall + ["-p", "sync_inputs:=[none]"]})
    vehicle = None
    try:
        with node_process("uav_fuzzy_nav.mavlink_node", "-p", f"url:=udpin:127.0.0.1:{port}"), \
                node_process("uav_fuzzy_nav.traffic_node", "-r", "fix:=origin", "-p", "origin_source:=topic"):
            vehicle = subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.graph.mavlink_vehicle", "--scenario",
                                        str(scenario_file), "--url", f"udpout:127.0.0.1:{port}", "--truth",
                                        str(truth_file), "--duration-s", "24"],
                                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            deadline = time.monotonic() + 120.0
            while vehicle.poll() is None:
                assert time.monotonic() < deadline, "the MAVLink vehicle did not finish its 24 s"
                assert graph.dead() is None, graph.dead()
                rclpy.spin_once(node, timeout_sec=0.02)
            out = vehicle.communicate()[0]
            assert vehicle.returncode == 0, out
    finally:
        if vehicle is not None and vehicle.poll() is None:
            vehicle.kill()
            vehicle.communicate()
        codes, pids = stop_graph(graph)
        node.destroy_node()
        rclpy.try_shutdown()
    check_stopped(codes, pids)

    truth = read_truth(truth_file)
    assert len(truth) >= 470, len(truth)  # 24 s at 20 Hz
    sep = np.array([t.separation_m["intruder_1"] for t in truth])
    assert sep.min() >= sc.profile.guidance.r_a_m, sep.min()
    assert sum(t.cmd_source == "controller" for t in truth) > 0.95 * len(truth)  # setpoints kept coming
    above = np.array([t.separation_m["above"] for t in truth])
    assert above.min() >= 99.0  # it did cross right over us
    rows = np.concatenate([c for c in conflicts if len(c)])
    over, level = rows[rows[:, F["id"]] == ADDRESS_ABOVE], rows[rows[:, F["id"]] == 0x100000]
    assert len(over) > 20 and (over[:, F["conflict"]] == 0).all() and (over[:, F["alert"]] == 0).all()
    assert len(level) > 20 and (level[:, F["conflict"]] == 1).any()
    assert "AVOID" in modes
    engaged = [s for s in status if s["critical"].startswith("intruder")]
    assert engaged and {s["critical"] for s in engaged} == {f"intruder:{0x100000}"}
    assert {s["direction"] for s in engaged} == {"acw"}  # scenario 5: the slower UAV passes behind

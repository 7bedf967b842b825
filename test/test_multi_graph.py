"""Several UAVs through the ROS graph, as a user runs it: one sim process and a detector and a
controller process per equipped vehicle, each in its own namespace, over DDS.

* lockstep on a busy machine: the graph's outcome of the 8-UAV antipodal swap and the crossing
  pair is the in-process one, step for step;
* real time, with a vehicle flown by a foreign publisher (plain rclpy, standard messages only) on
  a collision course with an equipped UAV, on a loaded machine: the equipped UAV keeps its
  separation from it, measured on the sim's ground truth.

The session uses its own ROS_DOMAIN_ID with LOCALHOST discovery and leaves no process behind.
"""
import csv
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # leased for this pytest process (uav_fuzzy_nav.testing)

from uav_fuzzy_sim.evaluation.fleet import check_expected_multi, run_multi  # noqa: E402
from uav_fuzzy_sim.sim.scenario import load_scenario  # noqa: E402

from procs import alive, descendants  # noqa: E402

R_A = 1.7
EXTERNAL = Path(__file__).parent / "data" / "multi_external.yaml"


def bringup(out: Path, *args: str, timeout: float = 600.0) -> subprocess.CompletedProcess:
    """bringup to its end; past ``timeout`` it is stopped with SIGTERM (it then stops every node
    process it started: a SIGKILL would orphan them) and the test fails."""
    proc = subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--out", str(out), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out_, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.terminate()
        out_, err = proc.communicate(timeout=60)
        pytest.fail(f"bringup {' '.join(args)} did not end within {timeout} s: {err[-3000:]}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out_, err)


def test_multi_uav_graph_in_lockstep_on_a_busy_machine_is_the_in_process_run(tmp_path, busy_machine):
    # the eight-UAV swap with each vehicle's detector and controller composed into one process
    for name, layout in (("m4_eight_antipodal", "vehicle"), ("m2_crossing", "process")):
        r = bringup(tmp_path, "--scenario", name, "--layout", layout)
        assert r.returncode == 0, r.stderr[-3000:]
        graph = json.loads((tmp_path / name / "metrics.json").read_text())
        assert graph["runner"] == "ros_graph" and check_expected_multi(graph) == []
        # 1 sim + a detector and a controller per vehicle (composed: one process per vehicle),
        # every one ended through its lifecycle
        assert len(graph["node_exit_codes"]) == 1 + (1 if layout == "vehicle" else 2) * graph["vehicles_total"]
        assert set(graph["node_exit_codes"].values()) == {0}
        inproc, _ = run_multi(load_scenario(name))
        assert graph["steps"] == inproc["steps"]
        for v, gm in graph["vehicles"].items():
            im = inproc["vehicles"][v]
            assert gm["steps_without_fresh_command"] == 0 and gm["steps_without_status"] == 0
            for key in ("min_separation_m", "goal_reached", "time_to_goal_s", "path_length_m", "resolutions"):
                assert gm[key] == im[key], (name, v, key)
        assert graph["pairs"] == inproc["pairs"]
        assert (tmp_path / name / "trajectory.png").stat().st_size > 0 and (tmp_path / name / "pairs.md").exists()


DRIVER = textwrap.dedent("""
    # A foreign stack: plain rclpy and geometry_msgs, nothing of ours. It flies uav2 straight on
    # (a constant Twist at 20 Hz), as an autopilot holding its course would.
    import rclpy
    from geometry_msgs.msg import Twist
    rclpy.init()
    node = rclpy.create_node("foreign_driver", namespace="/uav2")
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    def send():
        t = Twist()
        t.linear.x = 1.6
        pub.publish(t)
    node.create_timer(0.05, send)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
""")


@pytest.mark.realtime
def test_an_equipped_uav_avoids_a_vehicle_driven_from_outside_in_real_time_under_load(tmp_path, background_load):
    driver = subprocess.Popen([sys.executable, "-c", DRIVER])
    try:
        time.sleep(1.0)
        r = bringup(tmp_path, "--scenario", str(EXTERNAL), "--clock", "realtime", timeout=300)
    finally:
        driver.terminate()
        driver.wait(timeout=10)
    assert r.returncode == 0, r.stderr[-3000:]
    d = tmp_path / "multi_external"
    m = json.loads((d / "metrics.json").read_text())
    assert len(m["node_exit_codes"]) == 3  # the sim, uav1's detector and controller: uav2 is not ours
    with open(d / "truth_uav1.csv") as f:
        own = list(csv.DictReader(f))
    with open(d / "truth_uav2.csv") as f:
        ext = list(csv.DictReader(f))
    assert len(own) == len(ext) > 100
    sep = [float(row["sep:uav2"]) for row in own]
    # the foreign publisher's commands were the ones applied to uav2 (it flew straight at 1.6 m/s)
    applied = [row for row in ext if row["cmd_source"] == "controller"]
    assert len(applied) > 0.9 * len(ext)
    assert all(float(row["cmd_v_m_s"]) == 1.6 and float(row["cmd_omega_rad_s"]) == 0.0 for row in applied)
    assert float(ext[-1]["y_m"]) > 5.0  # it flew on across uav1's route (which it did not avoid)
    # without avoidance they meet at (20, 0) at t = 10 s; the truth says uav1 kept its separation
    assert min(sep) > R_A, min(sep)
    assert m["vehicles"]["uav1"]["goal_reached"] and not m["collided"]
    assert any(r_["kind"] == "intruder" and r_["obstacle"] == "uav2" for r_ in m["vehicles"]["uav1"]["resolutions"])


@pytest.fixture(autouse=True)
def nothing_left_behind():
    before = set(descendants(os.getpid()))
    yield
    deadline = time.monotonic() + 10
    left = [p for p in descendants(os.getpid()) if p not in before and alive(p)]
    while left and time.monotonic() < deadline:
        time.sleep(0.2)
        left = [p for p in descendants(os.getpid()) if p not in before and alive(p)]
    assert not left, left

"""The graph through each autopilot bridge, in real time, as on a vehicle: ``bringup --bridge``
makes the sim the autopilot (ArduPilot's native ROS 2 topics with a stand-alone ADS-B receiver
over MAVLink, or a PX4-like MAVLink vehicle with ADS-B on its link), and our detector and
controller meet it only through the bridge (odometry, origin; commands back) and the traffic
node (ADS-B reports to intruders about the bridge's origin). The scan stays a ROS topic. Both
cores are kept busy (``background_load``).

* Scenario 3 (static obstacles: the scan beside the autopilot) through the MAVLink bridge meets
  its expectations, and its path stays within ``bringup.PATH_TOLERANCE_M`` of the in-process run
  (``--check``); the ArduPilot bridge flies it in ``make bridges``.
* Two ADS-B encounters at once (``config/vertical/v1_overflight``): scenario 5's intruder at our
  altitude, resolved anticlockwise with the truth's separation at or above r_a, and an aircraft
  crossing right over the UAV 100 m above, which must raise no conflict and no alert.

Every figure is the sim's truth of every step; ``make bridges`` flies all six scenarios through
both bridges (docs/ardupilot.md, docs/mavlink.md).
"""
import json
import os
import time

import numpy as np
import pytest

DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # leased for this pytest process (uav_fuzzy_nav.testing)

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from uav_fuzzy_nav.detection_rows import F  # noqa: E402
from uav_fuzzy_nav.ros import convert, qos  # noqa: E402
from uav_fuzzy_sim.graph.bringup import PATH_TOLERANCE_M  # noqa: E402
from uav_fuzzy_sim.graph.mavlink_vehicle import ADSB_ADDRESS_BASE  # noqa: E402
from uav_fuzzy_sim.graph.truth import read_truth  # noqa: E402
from uav_fuzzy_sim.sim.scenario import load_scenario  # noqa: E402

from procs import alive, bringup, descendants  # noqa: E402

pytestmark = pytest.mark.realtime
BRIDGES = ("ardupilot", "mavlink")
LEVEL, ABOVE = ADSB_ADDRESS_BASE, ADSB_ADDRESS_BASE + 1  # the ADS-B addresses of the scenario's intruders 0, 1


def fly(bridge: str, scenario: str, out, timeout_s: float = 400.0):
    """``bringup --bridge BRIDGE --check`` of one scenario while a probe listens to the graph:
    (metrics, conflict rows, nav_status values, nav_mode values). The run must exit 0 and leave
    no process behind."""
    rclpy.init()
    node = rclpy.create_node("bridge_probe")
    modes, conflicts, status = [], [], []
    node.create_subscription(String, "nav_mode", lambda m: modes.append(m.data), qos.LATCHED)
    node.create_subscription(PointCloud2, "conflicts", lambda m: conflicts.append(convert.conflicts_from_cloud(m)[0]),
                             qos.STREAM)
    node.create_subscription(DiagnosticStatus, "nav_status", lambda m: status.append(
        {kv.key: kv.value for kv in m.values}), qos.STREAM)
    proc = bringup("--scenario", scenario, "--clock", "realtime", "--bridge", bridge, "--check", "--out", str(out))
    kids: set[int] = set()
    try:
        deadline = time.monotonic() + timeout_s
        while proc.poll() is None:
            assert time.monotonic() < deadline, f"bringup --bridge {bridge} {scenario}: no end in {timeout_s} s"
            kids.update(descendants(proc.pid))
            rclpy.spin_once(node, timeout_sec=0.05)
        _, err = proc.communicate()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        node.destroy_node()
        rclpy.try_shutdown()
    assert proc.returncode == 0, err[-3000:]
    assert len(kids) >= 5 and not any(alive(k) for k in kids)  # the sim, detector, controller, bridge, traffic
    name = load_scenario(scenario).name
    m = json.loads((out / name / "metrics.json").read_text())
    assert m["bridge"] == bridge and set(m["node_exit_codes"].values()) == {0}
    # the controller answered (nearly) every step's state, by its stamp: the bridge's stamps are the steps'
    assert m["steps_without_status"] <= 0.05 * m["steps"], (m["steps_without_status"], m["steps"])
    rows = np.concatenate([c for c in conflicts if len(c)]) if any(len(c) for c in conflicts) else np.zeros((0, 1))
    return m, read_truth(out / name / "truth.csv"), rows, status, modes


@pytest.mark.timeout(600)
@pytest.mark.parametrize("bridge", ["mavlink"])  # the ArduPilot six: make bridges (a minute each here)
def test_scenario_3_static_obstacles_through_the_bridge(tmp_path, background_load, bridge):
    m, truth, _, _, modes = fly(bridge, "s3_aligned_hazard", tmp_path)
    # --check passed: the expectations and the path tolerance; said again here with the figures
    assert m["goal_reached"] and not m["collided"]
    path = m["path_vs_in_process_m"]
    assert path["max"] <= PATH_TOLERANCE_M and path["steps"] > 500, path
    assert sum(t.cmd_source == "controller" for t in truth) > 0.95 * len(truth)  # the bridge's commands flew it
    assert "DONE" in modes
    print(f"s3 through {bridge}: min separation {m['min_separation_m']:.2f} m, path against in-process: "
          f"median {path['median']:.3f} m, max {path['max']:.3f} m")


@pytest.mark.timeout(600)
@pytest.mark.parametrize("bridge", BRIDGES)
def test_two_ads_b_encounters_one_at_our_level_one_100_m_above(tmp_path, background_load, bridge):
    """``config/vertical/v1_overflight``: scenario 5 and an aircraft crossing right over the UAV
    100 m above it."""
    sc = load_scenario("v1_overflight")
    m, truth, rows, status, modes = fly(bridge, "v1_overflight", tmp_path)
    assert m["goal_reached"] and not m["collided"]
    level = np.array([t.separation_m["intruder_1"] for t in truth])
    above = np.array([t.separation_m["above"] for t in truth])
    assert level.min() >= sc.profile.guidance.r_a_m, level.min()
    assert above.min() >= 99.0  # it did cross right over us
    assert sum(t.cmd_source == "controller" for t in truth) > 0.95 * len(truth)
    over, at_level = rows[rows[:, F["id"]] == ABOVE], rows[rows[:, F["id"]] == LEVEL]
    assert len(over) > 20 and (over[:, F["conflict"]] == 0).all() and (over[:, F["alert"]] == 0).all()
    assert len(at_level) > 20 and (at_level[:, F["conflict"]] == 1).any()
    assert "AVOID" in modes
    engaged = [s for s in status if s["critical"].startswith("intruder")]
    assert engaged and {s["critical"] for s in engaged} == {f"intruder:{LEVEL}"}
    assert {s["direction"] for s in engaged} == {"acw"}  # scenario 5: the slower UAV passes behind
    print(f"s5 + an aircraft 100 m above through {bridge}: separation {level.min():.2f} m (level), "
          f"{above.min():.1f} m (above); path against in-process max {m['path_vs_in_process_m']['max']:.3f} m")

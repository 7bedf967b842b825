"""The node graph as processes over DDS, in the shape of launch_testing (plain pytest + rclpy).

Every session uses its own ROS_DOMAIN_ID with LOCALHOST discovery; fixtures start the node
processes, wait until the graph is connected, and on teardown check the exit codes and that
no process is left. Tests subscribe to the real topics and assert with deadlines.
"""
import json
import math
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # leased for this pytest process (uav_fuzzy_nav.testing)

import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import Twist, TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry, Path as PathMsg  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from uav_fuzzy_nav.configio import kind_dir  # noqa: E402
from uav_fuzzy_nav.profile import load_profile, profile_to_mapping  # noqa: E402
from uav_fuzzy_nav.ros import convert, qos  # noqa: E402
from uav_fuzzy_sim.graph.supervisor import Graph  # noqa: E402
from uav_fuzzy_sim.sim.scenario import load_scenario  # noqa: E402
from uav_fuzzy_sim.graph.truth import read_truth  # noqa: E402

from procs import alive, bringup, check_stopped, children, stop_graph  # noqa: E402

R_A = 1.7
AGILE = load_profile("agile").vehicle


class Probe:
    """A test-owned node that records what the graph publishes."""

    def __init__(self, name="probe", stamped=True):
        """``stamped``: the graph is in lockstep (commands are TwistStamped there)."""
        self.name = name
        self.node = rclpy.create_node(name)
        self.odom, self.cmd, self.modes, self.status = [], [], [], []
        self.clock_ns = None
        n = self.node
        on_cmd = (lambda m: self.cmd.append((m.twist.linear.x, m.twist.angular.z))) if stamped else \
            (lambda m: self.cmd.append((m.linear.x, m.angular.z)))
        self.subs = [
            n.create_subscription(TwistStamped if stamped else Twist, "cmd_vel", on_cmd, qos.STREAM),
            n.create_subscription(String, "nav_mode", lambda m: self.modes.append(m.data), qos.LATCHED),
            n.create_subscription(DiagnosticStatus, "nav_status", lambda m: self.status.append(
                {kv.key: kv.value for kv in m.values}), qos.STREAM),
        ]
        n.create_subscription(Clock, "/clock", self._on_clock, qos.CLOCK)
        self.on_clock = None
        self.odom_sub = None

    def arm(self):
        """Subscribe to odom (the sim waits for that) once our other subscriptions are matched."""
        if self.odom_sub is None and all(s.get_publisher_count() >= 1 for s in self.subs):
            self.odom_sub = self.node.create_subscription(Odometry, "odom", lambda m: self.odom.append(
                (convert.stamp_to_ns(m.header.stamp), *convert.odometry_state(m))), qos.STREAM)
        return self.odom_sub is not None

    def _on_clock(self, msg):
        self.clock_ns = convert.stamp_to_ns(msg.clock)
        if self.on_clock:
            self.on_clock(self.clock_ns)

    def spin_until(self, predicate, timeout_s, what):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            rclpy.spin_once(self.node, timeout_sec=0.02)
            if predicate():
                return
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


@pytest.fixture(scope="module")
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def start_graph(tmp: Path, scenario_ref: str, probe: "Probe | None" = None, clock: str = "lockstep", **kw) -> Graph:
    """The three nodes of ``scenario_ref``; the sim also waits for ``probe`` and logs its truth
    to ``tmp/truth.csv``."""
    sc = load_scenario(scenario_ref)
    prof = tmp / "profile.yaml"
    prof.write_text(yaml.safe_dump(profile_to_mapping(sc.profile), sort_keys=False))
    (tmp / "logs").mkdir(exist_ok=True)
    return Graph(scenario_ref, prof, clock, "", tmp / "logs", truth=tmp / "truth.csv",
                 wait_for=(probe.name,) if probe else (), **kw)


def stop_and_check(graph: Graph) -> None:
    check_stopped(*stop_graph(graph))


@pytest.fixture(scope="module")
def s5_run(ros, tmp_path_factory):
    """Scenario 5 through the whole graph, recorded by a probe until the mission is done."""
    tmp = tmp_path_factory.mktemp("s5")
    probe = Probe("probe_s5")
    graph = start_graph(tmp, "s5_slow_uav_intruder", probe)  # the sim waits for the probe too
    try:
        probe.spin_until(probe.arm, 30.0, "the graph's publishers")
        probe.spin_until(lambda: probe.odom, 30.0, "the first odometry")
        probe.spin_until(lambda: "DONE" in probe.modes or graph.dead(), 90.0, "the mission to complete")
        assert graph.dead() is None, graph.dead()
        topics = dict(probe.node.get_topic_names_and_types())
    finally:
        stop_and_check(graph)
        probe.node.destroy_node()
    return probe, topics


def test_every_topic_exists_with_its_documented_type(s5_run):
    _, topics = s5_run
    expected = {
        "/odom": "nav_msgs/msg/Odometry", "/scan": "sensor_msgs/msg/LaserScan",
        "/intruders": "sensor_msgs/msg/PointCloud2", "/conflicts": "sensor_msgs/msg/PointCloud2",
        "/cmd_vel": "geometry_msgs/msg/TwistStamped",  # lockstep: stamped (Twist by default in real time)
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray", "/nav_mode": "std_msgs/msg/String",
        "/nav_status": "diagnostic_msgs/msg/DiagnosticStatus", "/mission": "nav_msgs/msg/Path",
        "/clock": "rosgraph_msgs/msg/Clock", "/world_markers": "visualization_msgs/msg/MarkerArray",
        "/conflict_markers": "visualization_msgs/msg/MarkerArray",
    }
    for name, typ in expected.items():
        assert typ in topics.get(name, []), (name, topics.get(name))


def test_every_cmd_vel_is_finite_and_within_table_3_limits(s5_run):
    probe, _ = s5_run
    cmd = np.array(probe.cmd)
    assert len(cmd) > 500
    assert np.isfinite(cmd).all()
    assert (cmd[:, 0] >= AGILE.v_min_m_s).all() and (cmd[:, 0] <= AGILE.v_max_m_s).all()
    assert (np.abs(cmd[:, 1]) <= AGILE.omega_max_rad_s + 1e-12).all()


def test_scenario_5_switches_modes_and_resolves_anticlockwise(s5_run):
    probe, _ = s5_run
    assert "AVOID" in probe.modes and "CRUISE" in probe.modes and probe.modes[-1] == "DONE"
    engaged = [s for s in probe.status if s["critical"].startswith("intruder")]
    assert engaged and {s["direction"] for s in engaged} == {"acw"}


def test_an_injected_intruder_on_a_collision_course_is_avoided(ros, tmp_path):
    """A foreign node publishes its own intruder into a running graph (no intruders in the scenario)."""
    scenario = tmp_path / "straight.yaml"
    scenario.write_text(yaml.safe_dump({
        "name": "t_straight", "profile": "agile", "duration_s": 40.0,
        "start": {"x_m": 0.0, "y_m": 0.0, "psi_deg": 90.0, "v_m_s": 2.0}, "waypoints": [[0.0, 50.0]]}))
    probe = Probe("probe_inject")
    pub = probe.node.create_publisher(PointCloud2, "intruders", qos.STREAM)
    p0, vel = np.array([0.3, 40.0]), np.array([0.0, -1.5])  # head-on, meeting about t = 11 s

    def publish(ns):
        p = p0 + vel * ns / 1e9
        pub.publish(convert.intruder_cloud(convert.ns_to_stamp(ns), p[None], vel[None], np.array([0.5]),
                                           np.array([1000.0])))
    probe.on_clock = publish
    # The sim waits for its own subscribers; our publisher must be matched to the detector too
    # before the first step, or the encounter (about 1 s of wall time in lockstep) can be missed.
    graph = start_graph(tmp_path, str(scenario), probe, extra={"uav_sim": ["-p", "start_delay_s:=2.0"]})
    try:
        probe.spin_until(lambda: pub.get_subscription_count() >= 1, 30.0, "the detector to match our intruders")
        probe.spin_until(probe.arm, 30.0, "the graph's publishers")
        assert probe.clock_ns is None or probe.clock_ns == 0, "the sim started before our publisher was matched"
        probe.spin_until(lambda: "DONE" in probe.modes or graph.dead(), 90.0, "the mission to complete")
        assert graph.dead() is None
    finally:
        stop_and_check(graph)
        probe.node.destroy_node()
    odom = np.array(probe.odom)
    intruder = p0 + np.outer(odom[:, 0] / 1e9, vel)
    sep = np.linalg.norm(odom[:, 1:3] - intruder, axis=1)
    assert sep.min() > R_A, sep.min()
    assert any(s["critical"] == "intruder:1000" for s in probe.status)
    assert odom[-1, 2] > 45.0  # and it got to its waypoint


@pytest.mark.realtime
def test_a_foreign_vehicle_replaces_the_sim_and_is_steered(ros, tmp_path):
    """Detector and controller only; a test node publishes odometry and the mission, flies the commands."""
    probe = Probe("probe_vehicle", stamped=False)
    odom_pub = probe.node.create_publisher(Odometry, "odom", qos.STREAM)
    mission_pub = probe.node.create_publisher(PathMsg, "mission", qos.LATCHED)
    mission_pub.publish(convert.path(convert.ns_to_stamp(0), np.array([[20.0, 20.0]])))
    prof = tmp_path / "profile.yaml"
    prof.write_text(yaml.safe_dump(profile_to_mapping(load_profile("agile"))))
    (tmp_path / "logs").mkdir()
    no_sync = ["-p", "sync_inputs:=[none]", "-p", "use_sim_time:=false"]
    graph = Graph("unused", prof, "realtime", "", tmp_path / "logs", only=("conflict_detector", "fuzzy_controller"),
                  extra={"conflict_detector": no_sync, "fuzzy_controller": no_sync})
    state = {"x": 0.0, "y": 0.0, "psi": 0.0, "v": 1.5, "k": 0}
    try:
        probe.spin_until(lambda: probe.node.count_subscribers("odom") >= 2, 30.0, "detector and controller")
        deadline = time.monotonic() + 30.0
        next_pub = time.monotonic()
        # fly 4 s of vehicle time (80 odometry steps) with at least 50 commands received: counting
        # commands alone ended the flight early when WAITING commands came before the first step
        while time.monotonic() < deadline and (state["k"] < 80 or len(probe.cmd) < 50):
            if time.monotonic() >= next_pub:  # a real-time vehicle at 20 Hz flying the latest command
                next_pub += 0.05
                if probe.cmd:
                    v, w = probe.cmd[-1]
                    state["psi"] += w * 0.05
                    state["x"] += v * math.cos(state["psi"]) * 0.05
                    state["y"] += v * math.sin(state["psi"]) * 0.05
                    state["v"] = v
                state["k"] += 1
                odom_pub.publish(convert.odometry(convert.ns_to_stamp(state["k"] * 50_000_000), state["x"],
                                                  state["y"], state["psi"], state["v"], 0.0))
            rclpy.spin_once(probe.node, timeout_sec=0.01)
        assert graph.dead() is None
    finally:
        stop_and_check(graph)
        probe.node.destroy_node()
    cmd = np.array(probe.cmd)
    assert len(cmd) >= 50 and np.isfinite(cmd).all()
    assert (cmd[:, 0] >= AGILE.v_min_m_s).all() and (np.abs(cmd[:, 1]) <= AGILE.omega_max_rad_s + 1e-12).all()
    assert (cmd[:20, 1] > 0).all()  # waypoint to the north-east: it turns left toward it
    assert math.hypot(20 - state["x"], 20 - state["y"]) < math.hypot(20, 20) - 2.0


def bringup_running(tmp_path, *args: str, processes: int = 3):
    """A bringup of scenario 2 (long enough) with its node processes started."""
    proc = bringup("--scenario", "s2_zigzag", "--out", str(tmp_path), *args)
    deadline = time.monotonic() + 30
    kids = []
    while time.monotonic() < deadline and len(kids) < processes:
        time.sleep(0.2)
        kids = children(proc.pid)
    assert len(kids) == processes, kids
    time.sleep(2.0)
    return proc, kids


@pytest.mark.parametrize("node,module", [("uav_sim", "sim_node"), ("conflict_detector", "detector_node"),
                                         ("fuzzy_controller", "controller_node")])
def test_killing_a_node_makes_bringup_exit_nonzero_and_name_it(ros, tmp_path, node, module):
    proc, kids = bringup_running(tmp_path)
    target = [k for k in kids if module in Path(f"/proc/{k}/cmdline").read_text()]
    assert target
    os.kill(target[0], signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert f"node {node} exited" in err
    assert not any(alive(k) for k in kids)


def test_killing_a_composed_graph_makes_bringup_exit_nonzero_and_name_its_nodes(ros, tmp_path):
    proc, kids = bringup_running(tmp_path, "--layout", "single", processes=1)
    assert "uav_fuzzy_nav.container" in Path(f"/proc/{kids[0]}/cmdline").read_text()
    os.kill(kids[0], signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert "process graph (uav_sim, conflict_detector, fuzzy_controller) exited" in err, err[-2000:]
    assert not any(alive(k) for k in kids)


@pytest.mark.parametrize("module,layout", [("detector_node", "process"), ("controller_node", "process"),
                                          ("uav_fuzzy_nav.container", "vehicle")])
def test_respawn_restarts_a_dead_node_and_the_run_carries_on(ros, tmp_path, module, layout):
    """Kill a node's process mid-run (composed: the process of the detector and the controller):
    it is started again, configures and activates itself, and the run reaches its goal."""
    proc = bringup("--scenario", "s5_slow_uav_intruder", "--respawn", "--out", str(tmp_path), "--layout", layout)
    deadline = time.monotonic() + 30
    kids = []
    while time.monotonic() < deadline and len(kids) < (3 if layout == "process" else 2):
        time.sleep(0.2)
        kids = children(proc.pid)
    time.sleep(2.0)
    target = [k for k in kids if module in Path(f"/proc/{k}/cmdline").read_text()]
    os.kill(target[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err[-2000:]
    assert "respawning" in err
    m = json.loads((tmp_path / "s5_slow_uav_intruder" / "metrics.json").read_text())
    assert sum(m["respawns"].values()) == 1 and set(m["node_exit_codes"].values()) == {0}
    assert m["goal_reached"] and not m["collided"]
    assert not any(alive(k) for k in kids)


def test_sigterm_stops_bringup_and_leaves_no_process(ros, tmp_path):
    proc, kids = bringup_running(tmp_path)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert kids and not any(alive(k) for k in kids)


def test_bringup_in_a_namespace(ros, tmp_path):
    proc = bringup("--scenario", "s6_fast_uav_intruder", "--namespace", "uav7", "--out", str(tmp_path))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    m = json.loads((tmp_path / "s6_fast_uav_intruder" / "metrics.json").read_text())
    assert m["goal_reached"] and m["min_separation_m"] > R_A and m["runner"] == "ros_graph"
    assert set(m["node_exit_codes"].values()) == {0}


@pytest.mark.realtime
def test_lost_odometry_puts_the_controller_in_failsafe_within_three_periods(ros, tmp_path):
    """Real time at 20 Hz; the sim is killed; the next command must be the loiter command and
    arrive within three control periods of the last odometry. Arrival is the middleware's
    reception time (``received_timestamp``), as the campaign and the bench time it, so that the
    probe's own callback delay is not counted (beside two spinners here the two agree within
    4 ms: 128-144 ms in 5 runs)."""
    sc = load_scenario("s2_zigzag")
    prof = tmp_path / "profile.yaml"
    prof.write_text(yaml.safe_dump(profile_to_mapping(sc.profile), sort_keys=False))
    (tmp_path / "logs").mkdir()
    probe = Probe("probe_failsafe", stamped=False)
    times = {"odom": [], "cmd": []}
    probe.node.create_subscription(Odometry, "odom", lambda m, info: times["odom"].append(
        info["received_timestamp"] * 1e-9), qos.STREAM)
    probe.node.create_subscription(Twist, "cmd_vel", lambda m, info: times["cmd"].append(
        (info["received_timestamp"] * 1e-9, m.linear.x, m.angular.z)), qos.STREAM)
    graph = Graph("s2_zigzag", prof, "realtime", "", tmp_path / "logs")
    try:
        # the controller commands from its start (WAITING); wait for the sim's steps to be answered
        probe.spin_until(lambda: len(times["odom"]) > 20 and probe.modes and probe.modes[-1] != "WAITING", 60.0,
                         "steps in real time")
        os.kill(graph.procs["uav_sim"].pid, signal.SIGKILL)
        probe.spin_until(lambda: "FAILSAFE" in probe.modes, 5.0, "FAILSAFE")
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            rclpy.spin_once(probe.node, timeout_sec=0.01)
        assert graph.procs["conflict_detector"].poll() is None and graph.procs["fuzzy_controller"].poll() is None
    finally:
        codes = graph.stop()
        probe.node.destroy_node()
    assert codes["conflict_detector"] == 0 and codes["fuzzy_controller"] == 0 and codes["uav_sim"] == -9
    last_odom = times["odom"][-1]
    after = [c for c in times["cmd"] if c[0] > last_odom]
    loiter = [c for c in after if c[1] == AGILE.v_min_m_s and c[2] == pytest.approx(0.5 * AGILE.omega_max_rad_s)]
    assert loiter, "no loiter command after the odometry stopped"
    assert loiter[0][0] - last_odom <= 3 * AGILE.dt_s, loiter[0][0] - last_odom
    gaps = np.diff([last_odom] + [c[0] for c in after])
    assert gaps.max() <= 3 * AGILE.dt_s, gaps.max()  # commands never stop
    assert len(loiter) >= 5  # and it keeps loitering, once per period


def test_the_graph_flies_through_sensor_faults(ros, tmp_path):
    """Noise on intruder states and ranges, 20 % of scan/intruder messages dropped: the run
    completes, every command is finite and within limits, and the intruder is still avoided."""
    faults = ["-p", "fault_intruder_pos_sigma_m:=0.1", "-p", "fault_intruder_vel_sigma_m_s:=0.05", "-p",
              "fault_range_sigma_m:=0.05", "-p", "fault_drop_rate:=0.2", "-p", "fault_seed:=3"]
    probe = Probe("probe_faults")
    graph = start_graph(tmp_path, "s5_slow_uav_intruder", probe, extra={"uav_sim": faults})
    try:
        probe.spin_until(probe.arm, 30.0, "the graph's publishers")
        probe.spin_until(lambda: "DONE" in probe.modes or graph.dead(), 120.0, "the mission to complete")
        assert graph.dead() is None, graph.dead()
    finally:
        stop_and_check(graph)
        probe.node.destroy_node()
    cmd = np.array(probe.cmd)
    assert len(cmd) > 300 and np.isfinite(cmd).all()
    assert (cmd[:, 0] >= AGILE.v_min_m_s).all() and (np.abs(cmd[:, 1]) <= AGILE.omega_max_rad_s + 1e-12).all()
    odom = np.array(probe.odom)
    intruder = load_scenario("s5_slow_uav_intruder").world.intruders[0]
    sep = np.linalg.norm(intruder.position(odom[:, 0] / 1e9) - odom[:, 1:3], axis=1)
    assert sep.min() > 1.0, sep.min()


def test_a_collision_through_the_graph_is_reported_from_the_sims_truth(ros, tmp_path):
    """An intruder overtaking from the blind sector astern: the controller cannot see it, the
    UAV is hit, and metrics.json must say so (it is built from the sim's truth, every step)."""
    scenario = kind_dir("faults") / "overtaken_blind.yaml"
    proc = bringup("--scenario", str(scenario), "--out", str(tmp_path))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    d = tmp_path / "overtaken_blind"
    m = json.loads((d / "metrics.json").read_text())
    truth = read_truth(d / "truth.csv")
    assert m["collided"] and truth[-1].collided and not any(t.collided for t in truth[:-1])
    assert m["steps"] == len(truth) and m["sim_time_s"] == pytest.approx(len(truth) * AGILE.dt_s)
    true_min = min(t.min_separation_m for t in truth)
    assert m["min_separation_m"] == round(true_min, 4) and 0.4 < true_min < 0.5


def test_two_graphs_in_different_namespaces_of_one_domain_do_not_cross_talk(ros, tmp_path):
    """Two namespaced bringups at once in this session's domain (each with its own /clock), the
    second composed into one process (its nodes' namespace and /clock remapping are their own)."""
    procs = [bringup("--scenario", "s5_slow_uav_intruder", "--namespace", ns, "--out", str(tmp_path / ns), *layout)
             for ns, layout in (("uav_a", ()), ("uav_b", ("--layout", "single")))]
    outs = [p.communicate(timeout=240) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-1000:] for o in outs]
    a, b = (json.loads((tmp_path / ns / "s5_slow_uav_intruder" / "metrics.json").read_text()) for ns in ("uav_a", "uav_b"))
    for key in ("steps", "min_separation_m", "resolutions", "waypoints_reached"):
        assert a[key] == b[key], key
    assert a["goal_reached"] and a["min_separation_m"] > R_A

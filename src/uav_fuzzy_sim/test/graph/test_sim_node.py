"""The uav_sim node in-process: what it publishes for a state, and how it takes commands."""
import os

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import rclpy  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from uav_fuzzy_nav.perception import scan_angles  # noqa: E402
from uav_fuzzy_nav.ros import convert  # noqa: E402
from uav_fuzzy_sim.graph.sim_node import UavSim  # noqa: E402


@pytest.fixture
def sim():
    rclpy.init()
    node = UavSim(parameter_overrides=[Parameter("scenario", value="s6_fast_uav_intruder")]).started()
    sent = {}
    for name in ("pub_clock", "pub_odom", "pub_scan", "pub_intruders"):
        getattr(node, name).publish = lambda m, name=name: sent.setdefault(name, []).append(m)
    yield node, sent
    node.destroy_node()
    rclpy.try_shutdown()


def test_state_is_published_as_standard_messages(sim):
    node, sent = sim
    node._publish_state()
    odom = sent["pub_odom"][-1]
    assert odom.header.frame_id == "map" and odom.child_frame_id == "base_link"
    x, y, psi, v, _ = convert.odometry_state(odom)
    assert (x, y, v) == (0.0, 0.0, 2.0) and psi == pytest.approx(np.pi / 2)
    scan = sent["pub_scan"][-1]
    assert scan.header.frame_id == "base_link" and len(scan.ranges) == 271 and scan.range_max == 10.0
    assert convert.scan_ranges(scan, scan_angles(node.profile.sensing)).shape == (271,)
    rows, _ = convert.intruders_from_cloud(sent["pub_intruders"][-1])
    assert rows.tolist() == [[-10.5, 14.0, 1.5, 0.0, 0.5, 0.0, 0.0, 0.0]]  # x y vx vy radius id z vz: the plane
    assert convert.stamp_to_ns(sent["pub_clock"][-1].clock) == 0


def test_lockstep_steps_on_a_command_and_rejects_non_finite_ones(sim):
    node, sent = sim
    node._publish_state()  # state 0, now waiting for its command
    cmd = Twist()
    cmd.linear.x, cmd.angular.z = float("nan"), 0.0
    node._on_cmd(cmd)
    assert node.k == 0 and node.rejected == 1
    cmd.linear.x, cmd.angular.z = 5.0, 9.0  # out of limits: clipped by the dynamics
    node._on_cmd(cmd)
    assert node.k == 1 and convert.stamp_to_ns(sent["pub_odom"][-1].header.stamp) == 50_000_000
    _, _, _, v, w = convert.odometry_state(sent["pub_odom"][-1])
    assert v <= node.profile.vehicle.v_max_m_s and abs(w) <= node.profile.vehicle.omega_max_rad_s


def test_lockstep_takes_only_the_command_stamped_for_the_current_state_and_logs_truth(tmp_path):
    from geometry_msgs.msg import TwistStamped
    from uav_fuzzy_sim.graph.truth import read_truth
    rclpy.init()
    truth = tmp_path / "truth.csv"
    node = UavSim(parameter_overrides=[Parameter("scenario", value="s6_fast_uav_intruder"),
                                       Parameter("cmd_vel_stamped", value=True),
                                       Parameter("lockstep_resend_s", value=0.01),
                                       Parameter("truth_file", value=str(truth))]).started()
    sent = []
    for name in ("pub_clock", "pub_odom", "pub_scan", "pub_intruders"):
        getattr(node, name).publish = lambda m, name=name: sent.append(name)
    try:
        node._publish_state()
        cmd = TwistStamped()
        cmd.twist.linear.x = 1.5
        cmd.header.stamp = convert.ns_to_stamp(50_000_000)  # the answer to a later state: not this one
        node._on_cmd(cmd)
        assert node.k == 0 and node.stale_cmds == 1
        node.started = True
        import time
        time.sleep(0.02)
        n = len(sent)
        node._lockstep_timer()  # no answer within lockstep_resend_s: a stall, the same state again
        assert node.stalls == 1 and sent[n:] == ["pub_clock", "pub_intruders", "pub_scan", "pub_odom"]
        assert node.k == 0
        cmd.header.stamp = convert.ns_to_stamp(0)
        node._on_cmd(cmd)
        assert node.k == 1
        node._on_cmd(cmd)  # the same answer again (a re-sent step answered twice): ignored
        assert node.k == 1 and node.stale_cmds == 2
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    rows = read_truth(truth)
    assert len(rows) == 1 and rows[0].k == 0 and rows[0].cmd_v_m_s == 1.5 and rows[0].cmd_source == "controller"
    assert rows[0].min_separation_m == pytest.approx(np.hypot(10.5, 14.0)) and not rows[0].collided


def test_truth_tail_follows_the_file_and_starts_over_when_it_is_written_anew(tmp_path):
    from uav_fuzzy_sim.sim.scenario import load_scenario
    from uav_fuzzy_sim.graph.truth import TruthLog, TruthTail, read_truth
    sc = load_scenario("s6_fast_uav_intruder")
    path = tmp_path / "truth.csv"
    log = TruthLog(path, sc)
    tail = TruthTail(path)
    for k in range(3):
        log.write(k, k * 0.05, (0.0, 0.1 * k, 0.0, 2.0, 0.0), (2.0, 0.0), 0, "controller")
    assert [r.k for r in tail.poll()] == [0, 1, 2]
    log.close()
    log = TruthLog(path, sc)  # a respawned sim
    log.write(0, 0.0, (0.0, 0.0, 0.0, 2.0, 0.0), (2.0, 0.0), 0, "controller")
    log.close()
    assert [r.k for r in tail.poll()] == [0] and len(tail.rows) == 1
    assert len(read_truth(path)) == 1
    with open(path, "a") as f:
        f.write("5,0.25,0,0,0,0,0,0,0,0,controller,1,0,0,0,0,1.0\n")  # a gap: step 1 missing
    with pytest.raises(ValueError, match="step 1 is missing"):
        read_truth(path)


def test_the_vertical_channel_flies_the_climb_command_and_the_truth_is_3d(tmp_path):
    """An intruder declared at altitude is published at it; linear.z climbs the own-ship through
    its lag and limit; the truth's separation to the intruder is the 3-D centre distance."""
    import yaml
    from uav_fuzzy_sim.graph.truth import read_truth
    from uav_fuzzy_nav.configio import resolve
    from uav_fuzzy_nav.profile import load_profile
    from uav_fuzzy_sim.sim.scenario import load_scenario
    sc = load_scenario("s6_fast_uav_intruder")
    spec = yaml.safe_load(open(resolve("scenarios", "s6_fast_uav_intruder")))
    spec["start"]["z_m"] = 20.0
    spec["intruders"][0].update(altitude_m=50.0, climb_m_s=-1.0)
    path = tmp_path / "up.yaml"
    path.write_text(yaml.safe_dump(spec))
    truth = tmp_path / "truth.csv"
    rclpy.init()
    try:
        node = UavSim(parameter_overrides=[Parameter("scenario", value=str(path)),
                                           Parameter("truth_file", value=str(truth))]).started()
        sent = {}
        for name in ("pub_odom", "pub_intruders"):
            getattr(node, name).publish = lambda m, name=name: sent.setdefault(name, []).append(m)
        node._publish_state()
        rows, _ = convert.intruders_from_cloud(sent["pub_intruders"][-1])
        assert rows[0, 6:].tolist() == [50.0, -1.0]
        assert convert.odometry_vertical(sent["pub_odom"][-1]) == (20.0, 0.0)
        lim = load_profile(sc.profile.name).vehicle
        cmd = Twist()
        cmd.linear.x, cmd.linear.z = 1.5, 10.0  # beyond the climb-rate limit: clipped
        steps = 60
        for _ in range(steps):
            node._on_cmd(cmd)
            if not node.lockstep:  # (in lockstep the answer itself advances the step)
                node._advance()
        assert node.k == steps
        node._close_outputs()
        z, vz = convert.odometry_vertical(sent["pub_odom"][-1])
        assert 0.0 < vz <= lim.vz_max_m_s and vz > 0.9 * lim.vz_max_m_s * (1 - np.exp(-steps * lim.dt_s / lim.tau_z_s))
        assert 20.0 < z < 20.0 + steps * lim.dt_s * lim.vz_max_m_s
        last = read_truth(truth)[-1]
        assert last.cmd_vz_m_s == lim.vz_max_m_s and last.z_m > 20.0
        p = sc.world.intruders[0].position(last.t_s)
        want = np.hypot(np.hypot(*(p - [last.x_m, last.y_m])), 50.0 - last.t_s - last.z_m)
        assert last.separation_m[sc.world.intruders[0].name] == pytest.approx(want, rel=1e-12)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def _sim_values(**changes) -> dict:
    from uav_fuzzy_sim.graph.sim_params import PARAMS
    values = {p.name: p.default for p in PARAMS}
    values.update(changes)
    return values


@pytest.mark.parametrize("changes,message", [
    ({"vehicle_interface": "mavlink"}, "parameter vehicle_interface: mavlink needs clock_mode realtime"),
    ({"vehicle_interface": "ardupilot", "clock_mode": "realtime", "scenario": "m1_head_on"},
     "parameter vehicle_interface: ardupilot needs clock_mode realtime and one vehicle"),
    ({"adsb_url": "udpout:127.0.0.1:14550"}, "parameter adsb_url: needs clock_mode realtime"),
])
def test_an_autopilot_interface_or_a_receiver_needs_real_time_and_one_vehicle(changes, message):
    from uav_fuzzy_nav.ros.params import ParameterError
    from uav_fuzzy_sim.graph.sim_params import make_config
    with pytest.raises(ParameterError, match=message):
        make_config(_sim_values(**changes))
    cfg = make_config(_sim_values(vehicle_interface="mavlink", clock_mode="realtime", adsb_url="udpout:127.0.0.1:9"))
    assert (cfg.vehicle_interface, cfg.mavlink_url, cfg.mavlink_mode) == ("mavlink", "udpout:127.0.0.1:14540",
                                                                          "offboard")


def test_bringup_refuses_a_bridge_in_lockstep_naming_the_flag(tmp_path):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", "s5_slow_uav_intruder",
                        "--bridge", "mavlink", "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--bridge mavlink: needs --clock realtime" in r.stderr
    r = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", "s5_slow_uav_intruder",
                        "--standby", "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--standby: needs --clock realtime" in r.stderr


def test_the_standby_takes_the_controllers_inputs_and_params(tmp_path, monkeypatch):
    """Graph(standby=True) gives the standby the controller's per-node arguments (a bridge's
    traffic topic, a campaign's remapping) and its params file re-keyed by node name only.
    (The plan only: no process is started, none could disturb the next test's graph.)"""
    from uav_fuzzy_sim.graph import supervisor as sv
    monkeypatch.setattr(sv.Graph, "_start", lambda self, name, mode: None)
    relay = ["-r", "conflicts:=conflicts_relay"]
    graph = sv.Graph("s1_straight", "agile", "realtime", "", tmp_path / "logs", extra={"fuzzy_controller": relay},
                     standby=True)
    args = graph.node_args[sv.STANDBY]
    assert sv.STANDBY in graph.nodes and graph.nodes[sv.STANDBY] == sv.STANDBY and args[-2:] == relay
    assert all(a in args for a in sv.STANDBY_ARGS)
    data = sv.load_yaml(sv.standby_params(tmp_path))
    assert list(data) == ["/**/fuzzy_controller_standby"]
    assert data["/**/fuzzy_controller_standby"] == sv.load_yaml(sv.params_file("fuzzy_controller"))["/**/fuzzy_controller"]
    with pytest.raises(ValueError, match="real time"):
        sv.Graph("s1_straight", tmp_path / "p.yaml", "lockstep", "", tmp_path / "logs", standby=True)

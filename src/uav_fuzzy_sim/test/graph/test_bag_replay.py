"""Recording a run into a rosbag2 MCAP bag (bringup --record) and replaying it (uav_fuzzy_sim.replay).

In the shape of launch_testing: a module fixture runs bringup on a short copy of scenario 1
(5 s of sim time, 100 lockstep steps) as a process in its own ROS domain, with deadlines;
teardown checks the exit codes and that no process of the run is left. The bag is then read
with two independent readers (rosbags' AnyReader, and mcap + mcap_ros2), replayed as
recorded (a match), and replayed after one cmd_vel was changed by one ulp (a mismatch).
"""
import json
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

#: the module-scoped fixture is shared: every test of this file on one xdist worker

ENV = dict(os.environ)  # this pytest process's leased domain (uav_fuzzy_nav.testing), localhost only
STEPS = 100  # 5 s at dt 0.05 s
GRAPH_TOPICS = {
    "/clock": "rosgraph_msgs/msg/Clock", "/odom": "nav_msgs/msg/Odometry", "/scan": "sensor_msgs/msg/LaserScan",
    "/intruders": "sensor_msgs/msg/PointCloud2", "/mission": "nav_msgs/msg/Path",
    "/world_markers": "visualization_msgs/msg/MarkerArray", "/conflicts": "sensor_msgs/msg/PointCloud2",
    "/conflict_markers": "visualization_msgs/msg/MarkerArray", "/cmd_vel": "geometry_msgs/msg/TwistStamped",
    "/bands": "sensor_msgs/msg/PointCloud2", "/bands_markers": "visualization_msgs/msg/MarkerArray",
    "/nav_mode": "std_msgs/msg/String", "/nav_status": "diagnostic_msgs/msg/DiagnosticStatus",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray", "/tf": "tf2_msgs/msg/TFMessage",
}
PER_STEP = ("/clock", "/odom", "/scan", "/intruders", "/conflicts", "/cmd_vel", "/nav_status", "/tf")


def leftovers(marker: str) -> list[str]:
    """Processes whose command line names ``marker`` (the run's own temporary directory)."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if marker in cmd:
            found.append(f"{pid}: {cmd[:200]}")
    return found


def run(args: list[str], timeout_s: float, marker: str) -> subprocess.CompletedProcess:
    """A command to its end within ``timeout_s`` (killed, with its group, after it); then no
    process of it may be left."""
    p = subprocess.Popen(args, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        procs = "\n".join(line[:300] for line in subprocess.run(
            ["ps", "-eo", "pid,stat,etime,time,args"], capture_output=True, text=True).stdout.splitlines()
            if marker in line)  # what was still running, and how much CPU it had had
        os.killpg(p.pid, 9)
        out, err = p.communicate()
        logs = "".join(f"--- {f.name}: {f.read_text(errors='replace')[-600:]}\n"
                       for f in sorted(Path(marker).glob("**/logs/*.log")))
        pytest.fail(f"{args[2]} did not end within {timeout_s} s:\n{out}\n{err}\n{procs}\n{logs}")
    deadline = time.monotonic() + 5.0
    while leftovers(marker) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not leftovers(marker), leftovers(marker)
    return subprocess.CompletedProcess(args, p.returncode, out, err)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Scenario 1 for 5 s through the graph, recorded: (bag directory, run directory)."""
    tmp = tmp_path_factory.mktemp("bag")
    src = Path(__file__).resolve().parents[4] / "config" / "scenarios" / "s1_straight.yaml"
    if not src.is_file():
        from uav_fuzzy_nav.configio import config_dir
        src = config_dir() / "scenarios" / "s1_straight.yaml"
    sc = yaml.safe_load(src.read_text())
    sc.update(name="s1_short", duration_s=STEPS * 0.05)
    (tmp / "s1_short.yaml").write_text(yaml.safe_dump(sc, sort_keys=False))
    t0 = time.monotonic()
    r = run([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", str(tmp / "s1_short.yaml"),
             "--clock", "lockstep", "--out", str(tmp / "out"), "--record", str(tmp / "out" / "s1.mcap")],
            240.0, str(tmp))  # 11-13 s here, beside two spinners too; see supervisor.LIFECYCLE_TIMEOUT_S
    logs = "".join(f"--- {f.name}: {f.read_text(errors='replace')[-600:]}\n" for f in sorted(tmp.glob("**/logs/*.log")))
    assert r.returncode == 0, r.stdout + r.stderr + logs
    if "warning:" in r.stderr:  # a lifecycle request asked again (lifecycle_calls.RESEND_S): shown in the summary
        warnings.warn(UserWarning("bringup: " + " | ".join(line for line in r.stderr.splitlines() if "warning:" in line)))
    assert "bag " in r.stdout and f"odometry of all {STEPS} truth steps" in r.stdout, r.stdout
    metrics = json.loads((tmp / "out" / "s1_short" / "metrics.json").read_text())
    assert all(c == 0 for c in metrics["node_exit_codes"].values()), metrics["node_exit_codes"]
    print(f"recorded in {time.monotonic() - t0:.1f} s")
    return tmp / "out" / "s1", tmp / "out" / "s1_short", tmp


def test_bag_layout_and_bringup_check(recorded):
    bag, run_dir, _ = recorded
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "s1.mcap"]
    check = json.loads((run_dir / "metrics.json").read_text())["bag"]
    assert check["ok"] and check["truth_steps"] == STEPS and check["n_missing"] == 0, check


def custom_data(bag: Path) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]


def test_rosbags_reads_every_topic_and_the_run_info(recorded):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from uav_fuzzy_sim.graph.truth import read_truth
    bag, run_dir, _ = recorded
    truth = read_truth(run_dir / "truth.csv")
    assert len(truth) == STEPS
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        for name, typ in GRAPH_TOPICS.items():
            assert topics.get(name) == typ, (name, topics.get(name))
        for name in PER_STEP:  # at least one per step (a re-sent state adds some)
            assert counts[name] >= STEPS, counts
        assert counts["/mission"] == 1 and counts["/world_markers"] == 1, counts
        odom = {}  # stamp -> the first odometry of it (a re-sent state repeats it)
        for c, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic == "/odom"]):
            o = reader.deserialize(raw, c.msgtype)
            odom.setdefault(o.header.stamp.sec * 10**9 + o.header.stamp.nanosec, o)
        assert sorted(odom)[:STEPS] == [round(r.k * 0.05 * 1e9) for r in truth]  # the odometry of every truth step
        for r in truth:
            o = odom[round(r.k * 0.05 * 1e9)]
            assert (o.pose.pose.position.x, o.pose.pose.position.y) == (r.x_m, r.y_m), r.k
        # log time = sim time: each odometry message's own stamp
        for c, t, raw in reader.messages(connections=[c for c in reader.connections if c.topic == "/odom"]):
            o = reader.deserialize(raw, c.msgtype)
            assert t == o.header.stamp.sec * 10**9 + o.header.stamp.nanosec
    info = json.loads(custom_data(bag)["uav_fuzzy_nav.run_info"])  # rosbags' Reader does not expose it
    assert info["scenario"] == "s1_short" and info["clock"] == "lockstep" and info["profile_name"] == "agile"
    assert set(info["params"]) == {"uav_sim", "conflict_detector", "fuzzy_controller"} and info["stamps"] == "sim time"
    assert "use_sim_time" in info["params"]["fuzzy_controller"]


def test_mcap_reads_it_too_with_tf_from_odometry(recorded):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    bag, _, _ = recorded
    odom, tf, seen = {}, {}, set()
    with open(bag / "s1.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, msg in reader.iter_decoded_messages(topics=["/odom", "/tf", "/cmd_vel"]):
            seen.add(channel.topic)
            if channel.topic == "/odom":
                odom[message.log_time] = msg
            elif channel.topic == "/tf":
                assert len(msg.transforms) == 1
                tf[message.log_time] = msg.transforms[0]
        assert {m.name for m in reader.iter_metadata()} >= {"rosbag2"}
    assert seen == {"/odom", "/tf", "/cmd_vel"}
    assert len(odom) >= STEPS and odom.keys() == tf.keys()
    for t, o in odom.items():
        x = tf[t]
        assert (x.header.frame_id, x.child_frame_id) == ("map", "base_link") == (o.header.frame_id, o.child_frame_id)
        assert (x.header.stamp.sec, x.header.stamp.nanosec) == (o.header.stamp.sec, o.header.stamp.nanosec)
        p, q = o.pose.pose.position, o.pose.pose.orientation
        assert (x.transform.translation.x, x.transform.translation.y, x.transform.translation.z) == (p.x, p.y, p.z)
        assert (x.transform.rotation.z, x.transform.rotation.w) == (q.z, q.w)


def replay(bag: Path, tmp: Path, name: str) -> subprocess.CompletedProcess:
    logs = tmp / f"replay_{name}"
    return run([sys.executable, "-m", "uav_fuzzy_sim.replay", str(bag), "--log-dir", str(logs)], 45.0, str(logs))


def test_replay_of_the_recording_matches(recorded):
    bag, _, tmp = recorded
    r = replay(bag / "s1.mcap", tmp, "same")  # the .mcap file names the same bag as its directory
    assert r.returncode == 0, r.stdout + r.stderr
    assert "result: MATCH" in r.stdout
    fed = int(r.stdout.split(" steps fed")[0].split()[-1])
    assert fed >= STEPS - 1, r.stdout  # every step (the last may not be fed if its answer was cut off)
    assert f"/cmd_vel {fed}" in r.stdout and f"/nav_status {fed}" in r.stdout and f"/conflicts {fed}" in r.stdout


def tampered_copy(bag: Path, dst: Path, step: int) -> float:
    """A copy of ``bag`` with cmd_vel of ``step`` changed by one ulp; returns the new value."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    changed = None
    with Reader(bag) as reader, Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for k, v in custom_data(bag).items():
            if k == "uav_fuzzy_nav.run_info":  # and a params file that is not the current one
                info = json.loads(v)
                info["params"]["conflict_detector"] += "# changed\n"
                v = json.dumps(info)
            writer.set_custom_data(k, v)
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest,
                                             offered_qos_profiles=c.ext.offered_qos_profiles)
                 for c in reader.connections}
        for c, t, raw in reader.messages():
            if c.topic == "/cmd_vel" and t == round(step * 0.05 * 1e9) and changed is None:
                msg = ts.deserialize_cdr(raw, c.msgtype)
                msg.twist.linear.x = changed = float(np.nextafter(msg.twist.linear.x, np.inf))
                raw = ts.serialize_cdr(msg, c.msgtype)
            writer.write(conns[c.id], t, raw)
    assert changed is not None
    return changed


def test_replay_finds_one_changed_command(recorded):
    bag, _, tmp = recorded
    new = tampered_copy(bag, tmp / "tampered", 50)
    r = replay(tmp / "tampered", tmp, "tampered")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "result: MISMATCH (1)" in r.stdout, r.stdout
    line = next(ln for ln in r.stdout.splitlines() if "step 50 " in ln)
    assert "/cmd_vel" in line and "twist.linear.x" in line and repr(new) in line, line
    assert "the params file of conflict_detector" in r.stderr and "differs from the one recorded" in r.stderr, \
        r.stderr


def test_replay_refuses_what_is_not_a_bag(tmp_path):
    r = run([sys.executable, "-m", "uav_fuzzy_sim.replay", str(tmp_path)], 30.0, str(tmp_path))
    assert r.returncode == 2 and str(tmp_path) in r.stderr and "metadata.yaml" in r.stderr, r.stderr
    r = run([sys.executable, "-m", "uav_fuzzy_sim.replay", str(tmp_path / "nope.mcap")], 30.0, str(tmp_path))
    assert r.returncode == 2 and "nope.mcap" in r.stderr and "no such file" in r.stderr, r.stderr
    r = run([sys.executable, "-m", "uav_fuzzy_sim.replay", str(tmp_path), "--step-timeout-s", "0"], 30.0,
            str(tmp_path))
    assert r.returncode == 2 and "--step-timeout-s" in r.stderr, r.stderr


def test_record_paths_one_bag_per_scenario(tmp_path):
    from uav_fuzzy_sim.graph.bag import BagError, bag_path, prepare_path
    assert bag_path("out/s1.mcap", "s1_straight", False) == Path("out/s1")
    assert bag_path("out/bags", "s1_straight", False) == Path("out/bags")
    assert bag_path("out/bags", "s2_zigzag", True) == Path("out/bags/s2_zigzag")
    assert bag_path("out/{scenario}.mcap", "s2_zigzag", True) == Path("out/s2_zigzag")
    assert bag_path("out/bags.mcap", "s2_zigzag", True) == Path("out/bags/s2_zigzag")
    old = tmp_path / "old"
    old.mkdir()
    (old / "metadata.yaml").write_text("x")
    (old / "old.mcap").write_text("x")
    prepare_path(old)  # an earlier bag is replaced
    assert not old.exists()
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "metrics.json").write_text("{}")
    with pytest.raises(BagError, match="not a bag directory"):
        prepare_path(tmp_path / "results")  # anything else is not touched
    assert (tmp_path / "results" / "metrics.json").exists()
    r = run([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", "s1_straight", "--out", str(tmp_path),
             "--record", str(tmp_path / "results")], 30.0, str(tmp_path))
    assert r.returncode == 2 and "not a bag directory" in r.stderr, r.stderr  # before any node is started


def test_the_truth_check_counts_resent_states_and_names_missing_steps():
    from rclpy.serialization import serialize_message

    from uav_fuzzy_nav.ros import convert
    from uav_fuzzy_sim.graph.bag import BagContents, BagMessage, check_against_truth
    from uav_fuzzy_sim.graph.truth import TruthRow

    def odom(k, x):
        return BagMessage("/odom", "nav_msgs/msg/Odometry", 0, serialize_message(
            convert.odometry(convert.ns_to_stamp(k * 50_000_000), x, 0.0, 0.0, 1.0, 0.0)))

    def tf():
        return BagMessage("/tf", "tf2_msgs/msg/TFMessage", 0, b"")

    truth = [TruthRow(k, k * 0.05, float(k), 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0, "controller", 5.0, False, {})
             for k in range(3)]
    # steps 0, 0 again (re-sent), 1, 2 and the pending state 3: complete
    msgs = [odom(0, 0.0), odom(0, 0.0), odom(1, 1.0), odom(2, 2.0), odom(3, 3.0)]
    c = check_against_truth(BagContents(Path("b"), {}, msgs + [tf() for _ in msgs]), truth, 0.05)
    assert c["ok"] and c["resent"] == 1 and c["pending_state"] and c["odom_steps"] == 3, c
    c = check_against_truth(BagContents(Path("b"), {}, [msgs[0], msgs[3], tf(), tf()]), truth, 0.05)
    assert not c["ok"] and c["missing_steps"] == [1], c  # a lost step
    c = check_against_truth(BagContents(Path("b"), {}, [msgs[0], odom(1, 1.5), msgs[3]] + [tf()] * 3), truth, 0.05)
    assert not c["ok"] and c["position_mismatch_steps"] == [1], c  # not the state the sim flew
    c = check_against_truth(BagContents(Path("b"), {}, msgs[:4] + [odom(7, 7.0)] + [tf()] * 5), truth, 0.05)
    assert not c["ok"] and c["unexpected_stamps_ns"] == [350_000_000], c
    # the run ended after step 1 (DONE), the sim stepped on while the graph stopped: a ragged end of
    # the bag after the run is a tail, not a loss ...
    c = check_against_truth(BagContents(Path("b"), {}, msgs[:3] + [tf()] * 3), truth, 0.05, run_steps=2)
    assert c["ok"] and c["tail_missing"] == 1 and c["n_missing"] == 0, c
    # ... but a step of the run missing is, and so is a gap in the tail with later steps recorded
    c = check_against_truth(BagContents(Path("b"), {}, [msgs[0], msgs[3], tf(), tf()]), truth, 0.05, run_steps=2)
    assert not c["ok"] and c["missing_steps"] == [1], c
    truth4 = truth + [TruthRow(3, 0.15, 3.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0, "controller", 5.0, False, {})]
    c = check_against_truth(BagContents(Path("b"), {}, msgs[:3] + [odom(3, 3.0)] + [tf()] * 4), truth4, 0.05,
                            run_steps=2)
    assert not c["ok"] and c["missing_steps"] == [2], c


def _raw(stamp_ns: int) -> bytes:
    """A CDR_LE message whose first field is a builtin_interfaces/Time (what make_plan reads)."""
    import struct
    return b"\x00\x01\x00\x00" + struct.pack("<iI", stamp_ns // 10**9, stamp_ns % 10**9)


def _status(stamp_ns: int, mode: str) -> bytes:
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message
    return serialize_message(DiagnosticStatus(values=[KeyValue(key="stamp_ns", value=str(stamp_ns)),
                                                      KeyValue(key="mode", value=mode)]))


def test_a_recording_that_ends_raggedly_is_fed_up_to_its_first_incomplete_step(tmp_path):
    """The graph is stopped while the sim still steps: the steps after the run's end (DONE) may
    lack an input. The plan feeds the steps before the first such step and names what is missing;
    a gap before DONE, or in a run that never reached DONE, is refused."""
    from uav_fuzzy_sim.graph.bag import BagContents, BagMessage
    from uav_fuzzy_sim.graph.replay import BagError, make_plan
    types = {"clock": "rosgraph_msgs/msg/Clock", "intruders": "sensor_msgs/msg/PointCloud2",
             "scan": "sensor_msgs/msg/LaserScan", "odom": "nav_msgs/msg/Odometry",
             "conflicts": "sensor_msgs/msg/PointCloud2", "cmd_vel": "geometry_msgs/msg/TwistStamped",
             "nav_status": "diagnostic_msgs/msg/DiagnosticStatus", "mission": "nav_msgs/msg/Path"}
    info = {"scenario": "x", "clock": "lockstep", "namespace": "", "profile_yaml": "", "dt_s": 0.05}

    def bag(lacking: dict[int, str], done_at: int | None = 3) -> BagContents:
        msgs = [BagMessage("/mission", types["mission"], 0, _raw(0))]
        for k in range(1, 6):
            ns = k * 50_000_000
            for role in ("clock", "intruders", "scan", "odom", "conflicts", "cmd_vel", "nav_status"):
                if lacking.get(k) != role:
                    msgs.append(BagMessage(f"/{role}", types[role], ns,
                                           _status(ns, "DONE" if done_at and k >= done_at else "AVOID")
                                           if role == "nav_status" else _raw(ns)))
        return BagContents(tmp_path / "b.mcap", info, msgs)

    plan = make_plan(bag({4: "clock"}))
    assert plan.steps == [50_000_000, 100_000_000, 150_000_000]
    assert plan.incomplete == [200_000_000, 250_000_000] and plan.missing == "/clock"
    full = make_plan(bag({}))
    assert len(full.steps) == 5 and not full.incomplete
    with pytest.raises(BagError, match=r"0.100 s has no /clock message, before the run's end \(DONE at 0.150 s\)"):
        make_plan(bag({2: "clock"}))
    with pytest.raises(BagError, match="never reached DONE"):
        make_plan(bag({4: "clock"}, done_at=None))
    with pytest.raises(BagError, match="0.050 s has no /scan"):
        make_plan(bag({1: "scan"}))

"""Lockstep determinism and replay, over the six paper scenarios: two graphs at once on a busy
machine give identical truth files and the in-process trajectories, and the bags the first one
records replay to the same outputs. One file, so that one worker runs the recording before the
tests that read it (``--dist loadfile``).
"""
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_sim.graph.truth import read_truth

from procs import bringup, read_csv

AGILE = load_profile("agile").vehicle


@pytest.fixture(scope="module")
def demo_bags(tmp_path_factory):
    """Where the determinism test records one bag per scenario (as make demo does)."""
    return tmp_path_factory.mktemp("demo_bags")


@pytest.fixture(scope="module")
def demo_runs(tmp_path_factory):
    """Where the determinism test writes its first graph's and the in-process runner's outputs
    (``graph/<scenario>``, ``inproc/<scenario>``), which the parity test reads."""
    return tmp_path_factory.mktemp("demo_runs")


@pytest.mark.timeout(1800)  # two graphs of the six scenarios on a busy machine (up to 900 s each)
def test_lockstep_is_deterministic_on_a_busy_machine_for_every_scenario(tmp_path, busy_machine, demo_bags,
                                                                       demo_runs, lease_domain):
    """All six scenarios, twice at once in two other domains, with both cores kept busy, the
    first graph as separate processes and the second composed into one (``--layout single``):
    the sim's truth files are identical byte for byte, and every trajectory equals the in-process
    runner's. No wall-clock timeout decides what a lockstep step computes. The first run also
    records a bag per scenario (as make demo does): each opens with rosbags and with mcap and
    holds the odometry of every truth step (replayed by the next test)."""
    bags = demo_bags
    d1, d2 = lease_domain(), lease_domain()
    procs = [bringup("--scenario", "all", "--out", str(tmp_path / str(d)),
                     *(("--record", str(bags)) if i == 0 else ("--layout", "single")),
                     env={**os.environ, "ROS_DOMAIN_ID": str(d)})
             for i, d in enumerate((d1, d2))]
    outs = [p.communicate(timeout=900) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-1000:] for o in outs]
    inproc = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", "--scenario", "all", "--out",
                             str(tmp_path / "inproc"), "--no-plot"], capture_output=True, text=True)
    assert inproc.returncode == 0, inproc.stderr
    for name in ("graph", "inproc"):  # the parity test reads these
        (demo_runs / name).symlink_to(tmp_path / (str(d1) if name == "graph" else name))
    names = sorted(p.name for p in (tmp_path / str(d1)).iterdir() if p.is_dir())
    assert len(names) == 6
    for name in names:
        # the run ends at DONE; the sim may take a few more steps before it is stopped
        n = json.loads((tmp_path / str(d1) / name / "metrics.json").read_text())["steps"]
        a, b = ((tmp_path / str(d) / name / "truth.csv").read_text().splitlines()[: n + 1]
                for d in (d1, d2))
        assert a == b and len(a) == n + 1, name
        g = read_csv(tmp_path / str(d1) / name / "trajectory.csv")
        i = read_csv(tmp_path / "inproc" / name / "trajectory.csv")
        assert len(g) == len(i), name
        dev = max(math.hypot(float(x["x_m"]) - float(y["x_m"]), float(x["y_m"]) - float(y["y_m"])) for x, y in zip(g, i))
        assert dev <= 1e-6, (name, dev)
        m = json.loads((tmp_path / str(d1) / name / "metrics.json").read_text())
        assert m["steps_without_status"] == 0 and m["steps_without_fresh_command"] == 0, name
        composed = json.loads((tmp_path / str(d2) / name / "metrics.json").read_text())
        assert m["layout"] == "process" and len(m["node_exit_codes"]) == 3, name
        assert composed["layout"] == "single" and composed["node_exit_codes"] == {"graph": 0}, name
        # the run's steps (to DONE): the sim steps on while the graph stops, and the recording
        # may end raggedly after them (bringup's own check allows that tail, and only that)
        truth = [t for t in read_truth(tmp_path / str(d1) / name / "truth.csv") if t.k < n]
        check_bag(bags / name, truth)
        # the replay must feed at least every truth step (its recording may end raggedly after)
        (bags / f"{name}.truth_end_s").write_text(f"{max(t.k for t in truth) * AGILE.dt_s:.3f}")


def test_lockstep_graph_reproduces_the_in_process_trajectory(tmp_path, demo_runs):
    """Parity: scenario 6 through the graph equals the in-process runner within 1e-6 m (the
    determinism test's runs; flown here if it did not run).

    Not zero in principle: the heading crosses the wire as a quaternion (atan2 of its
    components rounds differently from the in-process float), everything else is float64
    or float32 on both sides (scan ranges are quantized to float32 in both).
    """
    if (demo_runs / "graph").exists():
        tmp_path = demo_runs
    else:
        proc = bringup("--scenario", "s6_fast_uav_intruder", "--out", str(tmp_path / "graph"))
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err
        inproc = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", "--scenario", "s6_fast_uav_intruder",
                                 "--out", str(tmp_path / "inproc"), "--no-plot"], capture_output=True, text=True)
        assert inproc.returncode == 0, inproc.stderr
    g = read_csv(tmp_path / "graph" / "s6_fast_uav_intruder" / "trajectory.csv")
    i = read_csv(tmp_path / "inproc" / "s6_fast_uav_intruder" / "trajectory.csv")
    assert len(g) == len(i) > 400
    dev = max(math.hypot(float(a["x_m"]) - float(b["x_m"]), float(a["y_m"]) - float(b["y_m"])) for a, b in zip(g, i))
    assert dev <= 1e-6, dev
    mg = json.loads((tmp_path / "graph" / "s6_fast_uav_intruder" / "metrics.json").read_text())
    mi = json.loads((tmp_path / "inproc" / "s6_fast_uav_intruder" / "metrics.json").read_text())
    assert mg["runner"] == "ros_graph" and mi["runner"] == "in_process"
    for key in ("steps", "min_separation_m", "resolutions", "waypoints_reached", "collided"):
        assert mg[key] == mi[key], key




@pytest.mark.timeout(1200)  # records the six itself when the determinism test ran elsewhere
def test_every_recorded_scenario_replays_to_the_same_outputs(tmp_path, demo_bags, lease_domain):
    """The bags of the six scenarios (recorded by the determinism test, or here if it did not
    run) fed back into fresh detector and controller nodes, composed into one process
    (``--layout vehicle``), give the recorded outputs, step by step; three replays at a time,
    each in its own domain. (The tour and test_bag_replay replay into separate processes.)"""
    names = sorted(p.name for p in demo_bags.iterdir() if p.is_dir())
    if len(names) < 6:
        proc = bringup("--scenario", "all", "--record", str(demo_bags), "--out", str(tmp_path))
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err[-2000:]
        names = sorted(p.name for p in demo_bags.iterdir() if p.is_dir())
    assert len(names) == 6, names
    domains = [lease_domain() for _ in range(3)]
    for batch in (names[:3], names[3:]):
        procs = [(name, subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.replay", str(demo_bags / name),
                                          "--layout", "vehicle"],
                                         env={**os.environ, "ROS_DOMAIN_ID": str(domains[i])},
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
                 for i, name in enumerate(batch)]
        for name, proc in procs:
            out, err = proc.communicate(timeout=300)
            assert proc.returncode == 0, (name, out[-2000:], err[-2000:])
            assert "result: MATCH" in out, out[-1000:]
            end = demo_bags / f"{name}.truth_end_s"
            if end.exists():  # the steps fed reach the end of the truth (re.search: "fed t=A..B s")
                fed_to = float(re.search(r"fed t=[0-9.]+\.\.([0-9.]+) s", out).group(1))
                assert fed_to >= float(end.read_text()) - 1e-6, (name, fed_to, out[-1000:])


def check_bag(bag: Path, truth) -> None:
    """Both readers open the bag; the odometry of every truth step is in it, with its stamp."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    stamps = {int(round(t.k * AGILE.dt_s * 1e9)) for t in truth}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        topics = {c.topic for c in reader.connections}
        assert {"/odom", "/scan", "/intruders", "/conflicts", "/cmd_vel", "/nav_status", "/tf"} <= topics, topics
        odom = [c for c in reader.connections if c.topic == "/odom"]
        seen = {stamp.sec * 10**9 + stamp.nanosec
                for stamp in (reader.deserialize(raw, c.msgtype).header.stamp
                              for c, _, raw in reader.messages(connections=odom))}
    assert stamps <= seen, (bag, len(stamps - seen))
    with open(next(bag.glob("*.mcap")), "rb") as f:
        count = sum(1 for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/odom"]))
    assert count >= len(stamps), (bag, count, len(stamps))

"""Intruders that turn or change speed near the CPA (config/manoeuvring), through the graph."""
import json
import math
import subprocess
import sys

from uav_fuzzy_sim.evaluation.metrics import check_expected
from uav_fuzzy_sim.sim.scenario import load_scenario, manoeuvring_names

from procs import bringup, read_csv


def test_manoeuvring_intruders_through_the_lockstep_graph_equal_the_in_process_runner(tmp_path):
    """Both scenarios through the graph in lockstep, composed into one process (``--layout
    single``): the sim publishes the manoeuvring intruder's true track (closed form,
    ``intruder_motion``), each scenario meets its expectations (resolved, no loss of separation),
    and the path is the in-process runner's within the parity test's 1e-6 m."""
    assert manoeuvring_names() == ["t1_turning_intruder", "t2_decelerating_intruder"]
    proc = bringup("--scenario", "manoeuvring", "--out", str(tmp_path / "graph"), "--layout", "single")
    _, err = proc.communicate(timeout=400)
    assert proc.returncode == 0, err[-2000:]
    inproc = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", "--scenario", "manoeuvring", "--out",
                             str(tmp_path / "inproc"), "--no-plot"], capture_output=True, text=True)
    assert inproc.returncode == 0, inproc.stderr
    for name in manoeuvring_names():
        m = json.loads((tmp_path / "graph" / name / "metrics.json").read_text())
        assert check_expected(m) == [], (name, check_expected(m))
        assert {r["obstacle"] for r in m["resolutions"]} == {"intruder_1"}, name
        assert load_scenario(name).world.intruders[0].manoeuvre is not None
        g = read_csv(tmp_path / "graph" / name / "trajectory.csv")
        i = read_csv(tmp_path / "inproc" / name / "trajectory.csv")
        assert len(g) == len(i) > 400, name
        dev = max(math.hypot(float(a["x_m"]) - float(b["x_m"]), float(a["y_m"]) - float(b["y_m"])) for a, b in zip(g, i))
        assert dev <= 1e-6, (name, dev)

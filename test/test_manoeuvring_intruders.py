"""Intruders that turn or change speed near the CPA (config/manoeuvring), through the graph."""
import json

from uav_fuzzy_sim.evaluation.metrics import check_expected
from uav_fuzzy_sim.sim.scenario import load_scenario, manoeuvring_names

from procs import fly_graph_and_inproc, path_deviation_m


def test_manoeuvring_intruders_through_the_lockstep_graph_equal_the_in_process_runner(tmp_path):
    """Both scenarios through the graph in lockstep, composed into one process (``--layout
    single``): the sim publishes the manoeuvring intruder's true track (closed form,
    ``intruder_motion``), each scenario meets its expectations (resolved, no loss of separation),
    and the path is the in-process runner's within the parity test's 1e-6 m."""
    assert manoeuvring_names() == ["t1_turning_intruder", "t2_decelerating_intruder"]
    fly_graph_and_inproc("manoeuvring", tmp_path, "--layout", "single")
    for name in manoeuvring_names():
        m = json.loads((tmp_path / "graph" / name / "metrics.json").read_text())
        assert check_expected(m) == [], (name, check_expected(m))
        assert {r["obstacle"] for r in m["resolutions"]} == {"intruder_1"}, name
        assert load_scenario(name).world.intruders[0].manoeuvre is not None
        n_g, n_i, dev = path_deviation_m(*(tmp_path / run / name / "trajectory.csv" for run in ("graph", "inproc")))
        assert n_g == n_i > 400 and dev <= 1e-6, (name, n_g, n_i, dev)

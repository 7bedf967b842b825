"""The paper's scenario 4 (a concave cluster, a local minimum) through the ROS graph with
``static_resolution: manoeuvre`` (profile ``agile_manoeuvre_static``): the controller node flies
its manoeuvre stage against its own scan's returns as stationary points, and the simulator's
truth keeps r_a from every obstacle, in lockstep (close to the in-process path) and in real time
on a loaded machine with a foreign reader of ``nav_status``. (That a lockstep result does not
depend on the load is ``test_determinism.py``'s, for every scenario.) The paper's cascade (and ``fuzzy_manoeuvre``) comes
within 1.04 m of the cluster here."""
import csv
import json
import math
import os
import subprocess
import sys
import time

import pytest
import yaml

from procs import alive, children

DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # leased for this pytest process (uav_fuzzy_nav.testing)
R_A = 1.7
CONFIG = os.path.join(os.path.dirname(__file__), "..", "config", "scenarios", "s4_local_minimum.yaml")


def scenario(tmp_path) -> str:
    sc = yaml.safe_load(open(CONFIG).read())
    sc.update(name="s4_static", profile="agile_manoeuvre_static", duration_s=40.0)
    path = tmp_path / "s4_static.yaml"
    path.write_text(yaml.safe_dump(sc, sort_keys=False))
    return str(path)


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def bringup(tmp_path, clock: str, spin=None) -> tuple[dict, list[dict]]:
    """bringup to its end (deadline 240 s), its exit code 0 and no node process left; (metrics, truth)."""
    log = open(tmp_path / f"bringup_{clock}.log", "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", scenario(tmp_path),
                             "--clock", clock, "--out", str(tmp_path / clock), "--timeout-s", "150"],
                            stdout=log, stderr=subprocess.STDOUT,
                            env={**os.environ, "ROS_DOMAIN_ID": str(DOMAIN), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    kids: set[int] = set()
    try:
        deadline, looked = time.monotonic() + 240, 0.0
        while proc.poll() is None and time.monotonic() < deadline:
            if spin is not None:
                spin()
            else:
                time.sleep(0.2)
            if time.monotonic() - looked > 0.5:
                kids, looked = kids | set(children(proc.pid)), time.monotonic()
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=30)
        log.close()
    text = (tmp_path / f"bringup_{clock}.log").read_text()
    assert proc.returncode == 0, text[-3000:]
    assert len(kids) >= 3 and not any(alive(k) for k in kids), "a node process was left behind"
    run = tmp_path / clock / "s4_static"
    return json.loads((run / "metrics.json").read_text()), rows(run / "truth.csv")


def test_lockstep_graph_passes_the_local_minimum_keeping_r_a(tmp_path):
    metrics, truth = bringup(tmp_path, "lockstep")
    assert metrics["goal_reached"] and not metrics["collided"]
    assert min(float(r["min_separation_m"]) for r in truth) > R_A  # from the sim's truth, every step
    inproc = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", "--scenario", scenario(tmp_path), "--out",
                             str(tmp_path / "inproc"), "--no-plot"], capture_output=True, text=True)
    assert inproc.returncode == 0, inproc.stderr
    g = rows(tmp_path / "lockstep" / "s4_static" / "trajectory.csv")
    i = rows(tmp_path / "inproc" / "s4_static" / "trajectory.csv")
    # the same way round, close to the in-process path (not bit-equal: the candidate choice is
    # near a tie at a few steps, which the odometry's heading through a quaternion can tip)
    dev = max(math.hypot(float(a["x_m"]) - float(b["x_m"]), float(a["y_m"]) - float(b["y_m"])) for a, b in zip(g, i))
    assert dev < 1.0, dev


@pytest.mark.realtime
def test_realtime_under_load_passes_the_local_minimum_keeping_r_a(tmp_path, background_load, foreign_status_reader):
    executor, statuses = foreign_status_reader(DOMAIN)
    metrics, truth = bringup(tmp_path, "realtime", spin=lambda: executor.spin_once(timeout_sec=0.05))
    assert metrics["clock"] == "realtime" and metrics["goal_reached"] and not metrics["collided"]
    assert min(float(r["min_separation_m"]) for r in truth) > R_A
    static = [s for s in statuses if s.get("critical") == "static"]
    assert len(static) >= 10, len(static)  # the foreign reader sees the obstacle being passed
    v = [float(s["cmd_v"]) for s in statuses if s.get("cmd_v")]
    assert v and all(math.isfinite(x) and 1.0 <= x <= 2.0 for x in v)

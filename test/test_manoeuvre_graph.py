"""The ``manoeuvre`` resolution under Table 3's turn rate flown by the ROS graph (issue 13; the
``paper`` profile with the resolution's options set here, not the study's tuned values, so that
what is tested does not move with a new study): in lockstep on a busy
machine it equals the in-process runner (the controller node rebuilds the intruders' relative
velocities from the conflicts stream, as the core has them), and in real time under load, with
a foreign subscriber reading ``nav_status``, it keeps d_m from a slow intruder it overtakes by
turning *and* slowing down (Table 3's 5 deg/s turn rate), from the simulator's truth."""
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
#: overtaking a slow intruder slightly to the left of the route (5 s to the unmitigated CPA, 0.3 m miss)
SCENARIO = {
    "name": "t_manoeuvre_overtake", "profile": "paper", "duration_s": 60.0,
    "profile_overrides": {"guidance": {"intruder_resolution": "manoeuvre", "intruder_heading_gain": 3.0,
                                       "resolution_speed": "when_needed", "manoeuvre_sense": "least_cost",
                                       "release_rule": "clear_path"}},
    "description": "eastbound at 2 m/s; a slow intruder 6 m ahead, 0.3 m to the left, eastbound at 0.8 m/s",
    "start": {"x_m": 0.0, "y_m": 0.0, "psi_deg": 0.0, "v_m_s": 2.0},
    "waypoints": [[50.0, 0.0]],
    "intruders": [{"name": "intruder_1", "position": [6.0, 0.3], "velocity": [0.8, 0.0], "radius_m": 0.5}],
}


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def run_bringup(tmp_path, clock, domain, timeout_s=240, layout="process"):
    scenario = tmp_path / "t_manoeuvre_overtake.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO, sort_keys=False))
    log = open(tmp_path / f"bringup_{clock}.log", "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", str(scenario), "--clock", clock,
                             "--out", str(tmp_path / clock), "--timeout-s", "150", "--layout", layout], stdout=log,
                            stderr=subprocess.STDOUT,
                            env={**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    return proc, log, scenario


def finish(proc, log, tmp_path, clock, kids, processes=3):
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    log.close()
    text = (tmp_path / f"bringup_{clock}.log").read_text()
    assert proc.returncode == 0, text[-3000:]
    assert len(kids) >= processes and not any(alive(k) for k in kids), "a node process was left behind"
    return tmp_path / clock / SCENARIO["name"]


def truth_min_separation(run) -> float:
    return min(float(r["min_separation_m"]) for r in rows(run / "truth.csv"))


def test_lockstep_graph_equals_the_in_process_runner_on_a_busy_machine(tmp_path, busy_machine):
    proc, log, scenario = run_bringup(tmp_path, "lockstep", DOMAIN, layout="single")  # composed: same truth
    kids: set[int] = set()
    deadline = time.monotonic() + 240
    while proc.poll() is None and time.monotonic() < deadline:
        kids |= set(children(proc.pid))
        time.sleep(0.5)
    run = finish(proc, log, tmp_path, "lockstep", kids, processes=1)
    inproc = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", "--scenario", str(scenario), "--out",
                             str(tmp_path / "inproc"), "--no-plot"], capture_output=True, text=True)
    assert inproc.returncode == 0, inproc.stderr
    g, i = rows(run / "trajectory.csv"), rows(tmp_path / "inproc" / SCENARIO["name"] / "trajectory.csv")
    assert len(g) == len(i)
    dev = max(math.hypot(float(a["x_m"]) - float(b["x_m"]), float(a["y_m"]) - float(b["y_m"])) for a, b in zip(g, i))
    assert dev <= 1e-6, dev
    same = [a["mode"] == b["mode"] for a, b in zip(g, i) if "DONE" not in (a["mode"], b["mode"])]
    assert all(same) and len(same) >= len(g) - 1  # (the graph's last row says DONE, the runner's CRUISE)
    assert "AVOID" in {a["mode"] for a in g}
    m = json.loads((run / "metrics.json").read_text())
    assert m["goal_reached"] and truth_min_separation(run) > R_A
    assert min(float(a["v_m_s"]) for a in g) < 1.5  # it slowed down: speed is a resolution dimension here


@pytest.mark.realtime
def test_realtime_under_load_keeps_separation_and_reports_the_manoeuvre(tmp_path, background_load,
                                                                        foreign_status_reader):
    executor, statuses = foreign_status_reader(DOMAIN)
    proc, log, _ = run_bringup(tmp_path, "realtime", DOMAIN)
    kids: set[int] = set()
    try:
        deadline, looked = time.monotonic() + 240, 0.0
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() - looked > 1.0:
                kids, looked = kids | set(children(proc.pid)), time.monotonic()
    finally:
        run = finish(proc, log, tmp_path, "realtime", kids)
    m = json.loads((run / "metrics.json").read_text())
    assert m["clock"] == "realtime" and m["goal_reached"]
    assert truth_min_separation(run) > R_A
    avoid = [s for s in statuses if s.get("mode") == "AVOID" and s.get("critical", "").startswith("intruder")]
    assert len(avoid) >= 20, len(avoid)
    v = [float(s["cmd_v"]) for s in statuses if s.get("cmd_v")]
    assert all(math.isfinite(x) and 1.0 <= x <= 2.0 for x in v)
    assert min(float(s["cmd_v"]) for s in avoid) < 1.5  # the foreign reader sees the speed resolution


def blind_sector_scenario(memory_s: float) -> dict:
    """Encounter 5350 of the study's test set (seed 2001) under ``agile_manoeuvre``: an intruder at
    about our speed overtakes through the blind sector behind the field of regard; without the
    blind-sector memory the UAV turns back to its route when it loses sight of it and loses r_a
    (docs/evaluation.md "The induced losses, one by one")."""
    import numpy as np
    from uav_fuzzy_nav.profile import load_profile
    from uav_fuzzy_sim.evaluation import study
    es = study.SetSpec("test", 10000, 2001, 1.5, (-2.0, 2.0), (0.5, 1.5), (15.0, 55.0)).generate(
        load_profile("agile")).take(np.array([5350]))
    return {"name": "t_blind_sector", "profile": "agile_manoeuvre", "duration_s": float(es.duration_s),
            "profile_overrides": {"guidance": {"cruise_speed_m_s": 1.5, "intruder_memory_s": memory_s}},
            "description": "study test encounter 5350: an overtaker through the blind sector",
            "start": {"x_m": 0.0, "y_m": 0.0, "psi_deg": 0.0, "v_m_s": 1.5},
            "waypoints": [es.route_end.tolist()],
            "intruders": [{"name": "intruder_1", "position": es.intruder_p0[0, 0].tolist(),
                           "velocity": es.intruder_v[0, 0].tolist(), "radius_m": 0.5}]}


def test_the_blind_sector_memory_through_the_lockstep_graph_equals_the_in_process_runner(tmp_path):
    """The detector node's memory (its track table coasted, detection_rows.coast_tracks) flies what
    the in-process loop's (perception.remember) does, and keeps r_a, which the same encounter
    without memory loses (in-process)."""
    runs = {}
    for memory in (0.0, 60.0):
        path = tmp_path / f"blind_{memory:g}.yaml"
        path.write_text(yaml.safe_dump(blind_sector_scenario(memory), sort_keys=False))
        out = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.run", "--scenario", str(path), "--out",
                              str(tmp_path / f"inproc_{memory:g}"), "--no-plot"], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr[-2000:]
        runs[memory] = rows(tmp_path / f"inproc_{memory:g}" / "t_blind_sector" / "trajectory.csv")
    graph = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", str(tmp_path / "blind_60.yaml"),
                            "--clock", "lockstep", "--out", str(tmp_path / "graph"), "--timeout-s", "200",
                            "--layout", "single"], capture_output=True, text=True, timeout=300)
    assert graph.returncode == 0, graph.stdout[-2000:] + graph.stderr[-2000:]
    run = tmp_path / "graph" / "t_blind_sector"
    g, i = rows(run / "trajectory.csv"), runs[60.0]
    assert len(g) == len(i)
    dev = max(math.hypot(float(a["x_m"]) - float(b["x_m"]), float(a["y_m"]) - float(b["y_m"])) for a, b in zip(g, i))
    assert dev <= 1e-6, dev
    assert truth_min_separation(run) > R_A
    m0, m60 = (json.loads((tmp_path / f"inproc_{m}" / "t_blind_sector" / "metrics.json").read_text()) for m in (0, 60))
    assert m0["min_separation_m"] < R_A < m60["min_separation_m"]  # without the memory it loses r_a

"""Dense traffic scenarios and the density figures (evaluation.density)."""
import json
import math
import subprocess
import sys
from itertools import combinations

import numpy as np
import pytest

from uav_fuzzy_sim.evaluation.density import (circle_swap, density_row, nominal_losses, path_to_goal_m,
                                              random_missions)
from uav_fuzzy_sim.evaluation.fleet import run_multi
from uav_fuzzy_sim.sim.scenario import scenario_from_mapping


def test_a_circle_swap_puts_n_uavs_on_the_circle_headed_at_their_antipodes():
    m = circle_swap(16, 40.0)
    assert len(m["vehicles"]) == 16 and m["profile_overrides"]["guidance"]["resolution_sense"] == "cooperative"
    for v in m["vehicles"]:
        x, y = v["start"]["x_m"], v["start"]["y_m"]
        assert math.hypot(x, y) == pytest.approx(40.0, abs=1e-3)
        assert v["waypoints"][0] == pytest.approx([-x, -y], abs=1e-3)
        assert math.radians(v["start"]["psi_deg"]) == pytest.approx(math.atan2(-y, -x), abs=1e-5)
    assert len(nominal_losses(m, 3.0)) == 16 * 15 // 2  # straight, every pair meets at the centre
    scenario_from_mapping(m, "circle.yaml")  # a valid multi-UAV scenario
    with pytest.raises(ValueError, match="at least 2"):
        circle_swap(1, 10.0)


def test_random_missions_are_seeded_and_keep_their_gaps():
    a, b = random_missions(12, 100.0, seed=3), random_missions(12, 100.0, seed=3)
    assert a == b and a != random_missions(12, 100.0, seed=4)
    starts = np.array([[v["start"]["x_m"], v["start"]["y_m"]] for v in a["vehicles"]])
    goals = np.array([v["waypoints"][0] for v in a["vehicles"]])
    for pts in (starts, goals):
        assert min(math.dist(p, q) for p, q in combinations(pts, 2)) >= 8.0
    assert (np.abs(np.vstack([starts, goals])) <= 50.0).all()
    assert (np.hypot(*(goals - starts).T) >= 50.0).all()


def test_the_closed_form_conflicts_equal_a_dense_sampling_of_the_straight_flights():
    m = random_missions(14, 80.0, seed=11)
    vs = m["vehicles"]
    p = np.array([[v["start"]["x_m"], v["start"]["y_m"]] for v in vs])
    g = np.array([v["waypoints"][0] for v in vs])
    leg = np.hypot(*(g - p).T)
    vel = (g - p) / leg[:, None] * 2.0
    brute = set()
    for i, j in combinations(range(len(vs)), 2):
        t = np.linspace(0.0, min(leg[i], leg[j]) / 2.0, 20001)
        d = np.hypot(*((p[j] - p[i])[:, None] + (vel[j] - vel[i])[:, None] * t))
        if d.min() < 6.0:
            brute.add((vs[i]["name"], vs[j]["name"]))
    assert set(nominal_losses(m, 6.0)) == brute and brute


def test_path_to_goal_stops_at_the_goal():
    t = np.arange(5) * 1.0
    xy = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 5]], dtype=float)
    assert path_to_goal_m(t, xy, 3.0) == pytest.approx(3.0) and path_to_goal_m(t, xy, None) is None


def test_four_uavs_swapping_resolve_every_conflict_in_fast_time():
    m = circle_swap(4, 20.0)
    sc = scenario_from_mapping(m, "c4.yaml")
    metrics, traces = run_multi(sc)
    paths = {v: path_to_goal_m(tr.t, tr.xy, metrics["vehicles"][v]["time_to_goal_s"]) for v, tr in traces.items()}
    row = density_row(m, metrics, sc.profile.guidance.r_a_m, paths, sc.profile.guidance.waypoint_radius_m)
    assert row["conflicts"] == 6 and row["los_pairs"] == 0 and row["ipr"] == 1.0
    assert row["goals"] == 4 and not row["collided"] and 0.0 < row["path_overhead"] < 0.2


def test_the_cli_writes_the_table_and_refuses_a_size_below_two(tmp_path):
    r = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.evaluation.density", "--circle", "3", "--random",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = json.loads((tmp_path / "density.json").read_text())
    assert [x["scenario"] for x in rows] == ["dense_circle_3"] and "| dense_circle_3 | in_process | 3 |" in (
        tmp_path / "density.md").read_text()
    r = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.evaluation.density", "--circle", "1", "--out",
                        str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "at least 2" in r.stderr

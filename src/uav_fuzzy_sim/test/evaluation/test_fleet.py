"""Several equipped UAVs in one world (fleet.py): scenario files, simultaneous sensing, the
reciprocity rule, per-vehicle and per-pair metrics, and every multi-UAV scenario's outcome."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.conflict import CW
from uav_fuzzy_nav.guidance import INTRUDER
from uav_fuzzy_nav.profile import with_guidance
from uav_fuzzy_sim.evaluation.fleet import check_expected_multi, run_multi, start_agents, step_agents, traffic
from uav_fuzzy_sim.sim.scenario import load_scenario, multi_names, scenario_from_mapping

MULTI = ["m1_head_on", "m2_crossing", "m3_four_swap", "m4_eight_antipodal", "m5_mixed"]


def with_sense(sc, sense):
    return replace(sc, vehicles=tuple(replace(v, profile=with_guidance(v.profile, resolution_sense=sense)) for v in sc.vehicles))


def test_the_multi_uav_scenarios_are_listed_apart_from_the_paper_ones():
    assert multi_names() == MULTI
    sc = load_scenario("m4_eight_antipodal")
    assert sc.multi and len(sc.vehicles) == 8 and all(v.equipped for v in sc.vehicles)
    assert {v.profile.guidance.resolution_sense for v in sc.vehicles} == {"cooperative"}
    assert not load_scenario("s6_fast_uav_intruder").multi


@pytest.mark.parametrize("name", MULTI)
def test_every_multi_uav_scenario_meets_its_expected_outcome_in_process(name):
    m, traces = run_multi(load_scenario(name))
    assert check_expected_multi(m) == [], check_expected_multi(m)
    # the pair figures are the trajectories' own: the brute-force minimum distance of each pair
    for pair, p in m["pairs"].items():
        a, b = pair.split("-")
        d = np.linalg.norm(traces[a].xy - traces[b].xy, axis=1)
        assert p["min_separation_m"] == pytest.approx(d.min(), abs=1e-4)
        assert p["losses_of_separation"] == 0 and not p["collided"]
    assert all(v["time_to_goal_s"] > 0 for v in m["vehicles"].values())


@pytest.mark.parametrize("name", ["m1_head_on", "m2_crossing"])
def test_reciprocity_both_uavs_of_a_pair_deviate_right(name):
    m, _ = run_multi(load_scenario(name))
    for vehicle, vm in m["vehicles"].items():
        first = [r for r in vm["resolutions"] if r["kind"] == "intruder"][0]
        assert first["direction"] == "cw", (vehicle, vm["resolutions"])
    assert m["min_pair_separation_m"] > 3.0  # d_m: the pair resolved to the separation asked of it


@pytest.mark.parametrize("name", ["m3_four_swap", "m4_eight_antipodal"])
def test_without_a_reciprocity_rule_the_swaps_collide_and_with_either_they_do_not(name):
    """A rule both UAVs of a pair agree on is what resolves the swaps: with the smaller-turn rule
    the vehicles choose senses that cancel each other and collide; with cw whenever feasible, or
    with the side of the miss they share, none loses separation."""
    sc = load_scenario(name)
    plain, _ = run_multi(with_sense(sc, "smaller_turn"))
    assert plain["collided"] and plain["losses_of_separation"] >= 1
    for sense in ("right", "miss_side", "cooperative"):
        rule, _ = run_multi(with_sense(sc, sense))
        assert not rule["collided"] and rule["losses_of_separation"] == 0 and rule["goal_reached"], sense


def test_the_shared_sense_rules_give_both_uavs_of_a_pair_the_same_sense():
    """Two UAVs of one type (one cruise speed) meeting at one point at one time: the swaps'
    geometry, mirror-symmetric about the bisector of their courses, so each one's smaller turn
    is the other's mirror image. Where each has both senses feasible, smaller_turn has them pick
    opposite senses (cancelling deviations), miss_side never (a tie: cw for both); off the
    collision course (a near miss, speeds differing) miss_side agrees too."""
    from uav_fuzzy_nav.conflict import conflict_metrics, resolve
    rng = np.random.default_rng(3)
    n = 4000
    psi_a, psi_b = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n)
    sa = rng.uniform(1.0, 2.0, n)
    sb = np.where(np.arange(n) < n // 2, sa, rng.uniform(1.0, 2.0, n))  # half one speed, half two
    va = sa[:, None] * np.stack([np.cos(psi_a), np.sin(psi_a)], -1)
    vb = sb[:, None] * np.stack([np.cos(psi_b), np.sin(psi_b)], -1)
    t_meet = rng.uniform(2.0, 6.0, n)[:, None]
    meet = rng.uniform(-5, 5, (n, 2))
    offset = np.where(rng.random(n) < 0.5, 0.0, rng.uniform(-2.5, 2.5, n))[:, None] * np.array([[0.0, 1.0]])
    same = np.arange(n) < n // 2
    disagree = {}
    for name, (pa, pb) in {"collision course": (meet - va * t_meet, meet - vb * t_meet),
                           "near miss": (meet - va * t_meet, meet - vb * t_meet + offset)}.items():
        for sense in ("smaller_turn", "miss_side", "cooperative"):
            ra = resolve(conflict_metrics(pa, va, pb, vb, 3.0, 10.0), vb, sa, psi_a, 3.0, sense)
            rb = resolve(conflict_metrics(pb, vb, pa, va, 3.0, 10.0), va, sb, psi_b, 3.0, sense)
            free = ra.feasible_cw & ra.feasible_acw & rb.feasible_cw & rb.feasible_acw  # a free choice each
            differ = (ra.direction != rb.direction) & (ra.direction != 0) & (rb.direction != 0)
            disagree[name, sense] = int(np.sum(free & (same if name == "collision course" else ~same) & differ))
            # each held to one sense, and not the same one: no rule can make them agree
            opposite = (ra.feasible_cw != ra.feasible_acw) & (rb.feasible_cw != rb.feasible_acw) & \
                (ra.feasible_cw != rb.feasible_cw)
            disagree[name, sense, "held"] = int(np.sum(differ & ~free))
            disagree[name, sense, "beyond opposite"] = int(np.sum(differ & ~opposite))
            assert free.sum() > 500 and (differ & ~free).sum() > 0 or sense == "cooperative"
    for name in ("collision course", "near miss"):
        assert disagree[name, "miss_side"] == 0 and disagree[name, "cooperative"] == 0, disagree
        assert disagree[name, "cooperative", "beyond opposite"] == 0, disagree  # cooperative: only there
        assert disagree[name, "miss_side", "beyond opposite"] > 0, disagree  # (miss_side differs elsewhere too)
    assert disagree["collision course", "smaller_turn"] > 100, disagree


def test_every_vehicle_senses_the_others_as_they_were_before_anyone_moved():
    sc = load_scenario("m3_four_swap")
    agents = start_agents(sc)
    before = [a.state.uav.position[0].copy() for a in agents]
    p1, v1 = traffic(agents, 1)
    assert p1.shape == (1, 3, 2)
    np.testing.assert_array_equal(p1[0], np.stack([before[0], before[2], before[3]]))
    records = step_agents(agents, sc.world)
    for i, rec in enumerate(records):
        others = [before[j] for j in range(4) if j != i]
        np.testing.assert_allclose(rec.detection.intruder_metrics.range_m[0],
                                   [np.linalg.norm(o - before[i]) for o in others])
    assert any(not np.array_equal(a.state.uav.position[0], b) for a, b in zip(agents, before))


def test_only_what_is_inside_a_vehicles_own_field_of_regard_is_in_view():
    """Two vehicles one behind the other, both eastbound: the rear one sees the front one ahead,
    the front one has it in its 90 deg blind sector behind."""
    data = {"name": "trail", "profile": "agile", "duration_s": 1.0,
            "vehicles": [{"name": "front", "start": {"x_m": 5.0, "psi_deg": 0.0}, "waypoints": [[50.0, 0.0]]},
                         {"name": "rear", "start": {"x_m": 0.0, "psi_deg": 0.0}, "waypoints": [[50.0, 0.0]]}]}
    sc = scenario_from_mapping(data, "trail.yaml")
    records = step_agents(start_agents(sc), sc.world)
    assert not records[0].detection.intruder_valid[0, 0] and records[1].detection.intruder_valid[0, 0]


def test_a_head_on_pair_engages_each_other_as_intruders_and_latches_cw():
    sc = load_scenario("m1_head_on")
    agents = start_agents(sc)
    seen = [set(), set()]
    for _ in range(200):
        for i, rec in enumerate(step_agents(agents, sc.world)):
            if rec.command.critical_kind[0] == INTRUDER:
                seen[i].add(int(rec.command.direction[0]))
    assert seen == [{CW}, {CW}]


@pytest.mark.parametrize("change,message", [
    (lambda d: d["vehicles"][0].update(speed=1), "unknown key 'speed'"),
    (lambda d: d["vehicles"][0].update(name="uav 1"), "must be a plain name"),
    (lambda d: d["vehicles"][1].update(name="uav1"), "name 'uav1' used twice"),
    (lambda d: d["vehicles"][0].update(controller="autopilot"), "controller: must be external or one of"),
    (lambda d: d.update(start={"x_m": 0.0}), "start: not with vehicles"),
    (lambda d: d["vehicles"][1].pop("waypoints"), r"vehicles\[1\].waypoints: missing required key"),
    (lambda d: d["vehicles"][1].update(profile_overrides={"vehicle": {"dt_s": 0.1}}), "the same dt_s"),
    (lambda d: d["vehicles"][0].update(profile_overrides={"guidance": {"resolution_sense": "left"}}),
     "resolution_sense"),
])
def test_a_bad_multi_uav_scenario_is_refused_naming_file_and_key(change, message):
    path = Path(__file__).resolve().parents[2] / "config" / "multi" / "m1_head_on.yaml"
    data = yaml.safe_load(path.read_text())
    change(data)
    with pytest.raises(ConfigError, match=message) as exc:
        scenario_from_mapping(data, "bad.yaml")
    assert "bad.yaml" in str(exc.value)


def test_bringup_refuses_recording_a_multi_uav_scenario_naming_it(tmp_path):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", "m1_head_on", "--record",
                        str(tmp_path / "bag"), "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "m1_head_on: --record and --foxglove are for single-UAV scenarios" in r.stderr

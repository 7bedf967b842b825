"""The paper's section 4 claims, on our six scenarios run in fast time (in-process, no ROS).

Scenarios 1, 2, 3, 5, 6: every waypoint not aborted is reached, min separation > r_a = 1.7 m,
no collision; scenario 3 aborts its hazardous waypoint; scenario 4 ends without collision
(the paper reports a separation violation there: we report what happens); scenario 5
resolves anticlockwise (v_u < v_a), scenario 6 clockwise (v_u > v_a). The `paper` profile
(Table 3's 5 deg/s) is run too, and its outcome is pinned so a change is seen.
"""
import pytest

from uav_fuzzy_sim.evaluation.run import check_expected, run_scenario
from uav_fuzzy_sim.sim.scenario import load_scenario

#: the module-scoped fixture is shared: every test of this file on one xdist worker

R_A = 1.7


@pytest.fixture(scope="module")
def runs():
    names = ["s1_straight", "s2_zigzag", "s3_aligned_hazard", "s4_local_minimum",
             "s5_slow_uav_intruder", "s6_fast_uav_intruder"]
    return {n: run_scenario(load_scenario(n))[0] for n in names}


@pytest.mark.parametrize("name", ["s1_straight", "s2_zigzag", "s3_aligned_hazard",
                                  "s5_slow_uav_intruder", "s6_fast_uav_intruder"])
def test_waypoints_reached_separation_kept_no_collision(runs, name):
    m = runs[name]
    assert not m["collided"]
    assert m["waypoints_reached"] + m["waypoints_aborted"] == m["waypoints_total"]
    assert m["goal_reached"]
    assert m["min_separation_m"] > R_A
    assert m["separation_violations"] == 0
    assert check_expected(m) == []


def test_scenario_3_aborts_the_hazardous_waypoint(runs):
    m = runs["s3_aligned_hazard"]
    assert m["aborted_waypoints"] == [1] and m["waypoints_aborted"] == 1
    assert m["waypoints_reached"] == 3


def test_scenario_4_local_minimum_ends_without_collision(runs):
    m = runs["s4_local_minimum"]
    assert not m["collided"] and m["goal_reached"]
    # What happens (docs/results.md): the UAV breaks through a 2.2 m gap, so r_a cannot be kept.
    assert m["min_separation_m"] < R_A and m["separation_violations"] >= 1


def test_scenario_5_resolves_anticlockwise_and_6_clockwise(runs):
    for name, direction in (("s5_slow_uav_intruder", "acw"), ("s6_fast_uav_intruder", "cw")):
        m = runs[name]
        intruder = [r for r in m["resolutions"] if r["obstacle"] == "intruder_1"]
        assert intruder and intruder[0]["direction"] == direction, (name, m["resolutions"])
        assert any(s["to"] == "AVOID" for s in m["mode_switches"])


def test_modes_switch_through_the_cascade(runs):
    m = runs["s1_straight"]
    seen = {(s["from"], s["to"]) for s in m["mode_switches"]}
    assert ("CRUISE", "AVOID") in seen and ("AVOID", "TRACK") in seen
    assert any(s["to"] == "CRUISE" for s in m["mode_switches"])


def test_paper_profile_5_deg_s_cannot_keep_separation_from_static_obstacles():
    """Table 3 as written: with a turn radius above the sensing range the UAV hits the obstacles."""
    outcomes = {n: run_scenario(load_scenario(n, profile="paper"))[0]
                for n in ("s1_straight", "s5_slow_uav_intruder")}
    assert outcomes["s1_straight"]["collided"]
    assert outcomes["s5_slow_uav_intruder"]["min_separation_m"] < R_A

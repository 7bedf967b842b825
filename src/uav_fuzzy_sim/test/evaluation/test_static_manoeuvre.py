"""``fuzzy_manoeuvre_static``: the paper's six scenarios in fast time, scenario 4 without a loss of r_a."""
import numpy as np
import pytest

from uav_fuzzy_nav.resolution import make_controller
from uav_fuzzy_sim.evaluation.metrics import check_expected
from uav_fuzzy_sim.evaluation.run import run_scenario
from uav_fuzzy_sim.sim.dynamics import UAVState
from uav_fuzzy_sim.sim.engines import COMPILED, REFERENCE
from uav_fuzzy_sim.sim.loop import closed_loop_step, start_state
from uav_fuzzy_sim.sim.scenario import load_scenario

NAMES = ["s1_straight", "s2_zigzag", "s3_aligned_hazard", "s4_local_minimum",
         "s5_slow_uav_intruder", "s6_fast_uav_intruder"]


@pytest.mark.parametrize("name", NAMES)
def test_every_paper_scenario_meets_its_expectations(name):
    sc = load_scenario(name)
    metrics, _ = run_scenario(sc, make_controller("fuzzy_manoeuvre_static", sc.profile))
    assert check_expected(metrics) == [], (name, check_expected(metrics))
    assert metrics["min_separation_m"] >= sc.profile.guidance.r_a_m  # no violation of r_a in any


def test_the_local_minimum_is_passed_without_a_loss_that_fuzzy_manoeuvre_has():
    sc = load_scenario("s4_local_minimum")
    r_a = sc.profile.guidance.r_a_m
    static, _ = run_scenario(sc, make_controller("fuzzy_manoeuvre_static", sc.profile))
    plain, _ = run_scenario(sc, make_controller("fuzzy_manoeuvre", sc.profile))
    assert static["goal_reached"] and static["min_separation_m"] >= r_a
    assert plain["min_separation_m"] < r_a  # the OAFLC's static path: 1.04 m (the paper's violation)
    assert static["separation_violations"] == 0


def test_compiled_and_reference_fly_the_same_path():
    sc = load_scenario("s4_local_minimum")
    paths = []
    for engine in (COMPILED, REFERENCE):
        ctrl = make_controller("fuzzy_manoeuvre_static", sc.profile)
        s = sc.start
        st = start_state(UAVState.make(s.x_m, s.y_m, np.radians(s.psi_deg), s.v_m_s), sc.waypoints, 0)
        xy = []
        for _ in range(300):  # 15 s: into the cluster and out
            st, rec = closed_loop_step(st, sc.world, ctrl, engine=engine)
            xy.append((float(st.uav.x_m[0]), float(st.uav.y_m[0])))
        paths.append(np.array(xy))
    np.testing.assert_allclose(paths[0], paths[1], atol=1e-9)

"""The one switch between the numpy reference and the compiled stages (sim.engines)."""
import numpy as np
import pytest

from uav_fuzzy_nav.resolution import make_controller
from uav_fuzzy_sim.sim.dynamics import UAVState
from uav_fuzzy_sim.sim.engines import COMPILED, ENGINES, REFERENCE, engine
from uav_fuzzy_sim.sim.loop import closed_loop_step, start_state
from uav_fuzzy_sim.sim.scenario import load_scenario


def test_engines_by_name():
    assert engine("compiled") is COMPILED and engine("reference") is REFERENCE and set(ENGINES) == {"compiled",
                                                                                                   "reference"}
    with pytest.raises(ValueError, match="choose from compiled, reference"):
        engine("numba")


@pytest.mark.parametrize("controller", ["fuzzy", "velocity_obstacle"])
def test_both_engines_fly_the_same_steps(controller):
    """Forty steps of s4 (walls in view from the start) through each engine: the same states."""
    sc = load_scenario("s4_local_minimum")
    states = {}
    for e in (COMPILED, REFERENCE):
        ctrl = make_controller(controller, sc.profile)
        s0 = sc.start
        st = start_state(UAVState.make(s0.x_m, s0.y_m, np.radians(s0.psi_deg), s0.v_m_s), sc.waypoints,
                         len(sc.world.intruders))
        for _ in range(40):
            st, _ = closed_loop_step(st, sc.world, ctrl, engine=e)
        states[e.name] = st.uav
    a, b = states["compiled"], states["reference"]
    for f in ("x_m", "y_m", "psi_rad", "v_m_s", "omega_rad_s"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=1e-9, err_msg=f)

"""Every registered resolution stage offers the ResolutionStage interface the loops call directly."""
import pytest

from uav_fuzzy_nav.guidance import CascadeController
from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_nav.resolution import CONTROLLERS, CruiseOnly, ResolutionStage, make_controller


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_stage_satisfies_the_protocol(name):
    stage = make_controller(name, load_profile("agile"))
    assert isinstance(stage, ResolutionStage), name
    # the compiled form is there exactly when the stage says it is (FusedLoop reads ``kernel``)
    assert stage.compiled == (stage.kernel is not None), name
    # the cascades, and ``none`` (U_I alone in the same kernel)
    assert stage.compiled == (isinstance(stage, (CascadeController, CruiseOnly)) and stage.kernel is not None)


def test_an_object_without_the_members_is_not_a_stage():
    class StepOnly:
        name, profile = "x", None

        def step(self, *args):
            return None

    assert not isinstance(StepOnly(), ResolutionStage)


def test_unknown_name_lists_the_choices():
    with pytest.raises(ValueError, match="choose from fuzzy, fuzzy_tuned"):
        make_controller("nope", load_profile("agile"))


def test_the_old_module_name_is_the_registry():
    import uav_fuzzy_nav.baselines as old
    import uav_fuzzy_nav.resolution as new
    assert old is new and old.CONTROLLERS is CONTROLLERS


def test_static_resolution_is_chosen_by_the_profile_and_checked_where_it_is_set():
    from uav_fuzzy_nav.profile import with_guidance
    from uav_fuzzy_nav.resolution import StaticManoeuvre
    from uav_fuzzy_nav.resolution.registry import cascade_for
    static = load_profile("agile_manoeuvre_static")
    assert isinstance(cascade_for(static), StaticManoeuvre) and isinstance(make_controller("fuzzy", static), StaticManoeuvre)
    assert isinstance(cascade_for(load_profile("agile_manoeuvre")), CascadeController)
    with pytest.raises(ValueError, match="static_resolution: manoeuvre needs intruder_resolution: manoeuvre"):
        with_guidance(load_profile("agile"), static_resolution="manoeuvre")
    with pytest.raises(ValueError, match="static_resolution must be one of oaflc, manoeuvre"):
        with_guidance(load_profile("agile"), static_resolution="bands")


def test_the_controller_node_refuses_static_resolution_without_its_scan():
    from uav_fuzzy_nav.ros.controller_params import PARAMS, make_config
    from uav_fuzzy_nav.ros.params import ParameterError
    values = {p.name: p.default for p in PARAMS}
    assert make_config({**values, "profile": "agile_manoeuvre_static"}).profile.guidance.static_resolution == "manoeuvre"
    with pytest.raises(ParameterError, match=r"parameter sync_inputs: .*needs the scan"):
        make_config({**values, "profile": "agile_manoeuvre_static", "sync_inputs": ["none"]})


def test_static_manoeuvre_without_a_scan_flies_the_oaflc_and_refuses_a_wrong_one():
    import numpy as np

    from uav_fuzzy_nav.guidance import GuidanceState
    from uav_fuzzy_nav.perception import detect, scan_angles
    from uav_fuzzy_nav.resolution.cascade import _manoeuvre
    prof = load_profile("agile_manoeuvre_static")
    angles = scan_angles(prof.sensing)
    wall = np.where(np.abs(angles) < 0.4, 4.0, np.inf)[None]  # a wall 4 m ahead
    pos, psi, v = np.zeros((1, 2)), np.zeros(1), np.full(1, 2.0)
    det = detect(pos, np.array([[2.0, 0.0]]), psi, wall, angles, np.zeros((1, 0, 2)), np.zeros((1, 0, 2)),
                 prof.sensing, prof.guidance)
    args = (pos, psi, v, np.zeros(1), np.array([[30.0, 0.0]]), np.zeros(1, bool), GuidanceState.start(1, 0))
    stage, plain = make_controller("fuzzy", prof), _manoeuvre(prof)
    stage.observe_scan(None)
    cmd, _ = stage.step(det, *args)
    ref, _ = plain.step(det, *args)
    assert cmd.omega_rad_s[0] == ref.omega_rad_s[0] and cmd.mode[0] == ref.mode[0] != 0  # the OAFLC avoids
    cmd, _ = stage.step(det, *args)  # no scan observed for this step either: the same
    assert cmd.omega_rad_s[0] == ref.omega_rad_s[0]
    stage.observe_scan(np.full((2, len(angles)), np.inf))
    with pytest.raises(ValueError, match="a scan of shape"):
        stage.step(det, *args)

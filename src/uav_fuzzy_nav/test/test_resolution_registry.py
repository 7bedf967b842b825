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

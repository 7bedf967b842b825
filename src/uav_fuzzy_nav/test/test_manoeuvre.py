"""The ``manoeuvre`` resolution (issue 13): the compiled choice equals the numpy reference under
every option, the cascade kernel equals its reference with it, and the choices mean what the
options say on hand-built encounters."""

import numpy as np
import pytest

from uav_fuzzy_nav import compiled
from uav_fuzzy_nav import conflict as cf
from uav_fuzzy_nav import manoeuvre as mv
from uav_fuzzy_nav.bands import first_loss, propagate
from uav_fuzzy_nav.configio import ConfigError, from_mapping
from uav_fuzzy_nav.guidance import INTRUDER
from uav_fuzzy_nav.profile import GuidanceConfig, load_profile, with_guidance

from test_compiled import check_cascade_kernel

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="numba not installed")

OPTIONS = [
    {},
    {"resolution_speed": "when_needed"},
    {"resolution_speed": "always", "manoeuvre_speed_cost": 0.3},
    {"manoeuvre_sense": "least_cost", "manoeuvre_prefer": "waypoint"},
    {"resolution_speed": "when_needed", "manoeuvre_sense": "least_cost", "release_rule": "clear_path",
     "manoeuvre_heading_step_deg": 15.0, "manoeuvre_horizon_s": 6.0},
    {"sum_z": 2.0, "sum_position_sigma_m": 0.25, "sum_velocity_sigma_m_s": 0.1},
]


def manoeuvre_profile(name="agile", **changes):
    prof = load_profile(name)
    return with_guidance(prof, intruder_resolution="manoeuvre", intruder_heading_gain=3.0, **changes)


def plan_compiled(pos, psi, v, omega, wp, valid, ip, iv, side, prof):
    from uav_fuzzy_nav.compiled.manoeuvre import path_clear, plan_row
    q = mv.plan_vector(prof)
    out = [plan_row(pos[b, 0], pos[b, 1], psi[b], v[b], omega[b], wp[b, 0], wp[b, 1], valid[b], ip[b], iv[b],
                    int(side[b]), q) for b in range(len(psi))]
    clear = [path_clear(pos[b, 0], pos[b, 1], psi[b], v[b], omega[b], wp[b, 0], wp[b, 1], valid[b], ip[b], iv[b], q)
             for b in range(len(psi))]
    return (np.array([o[0] for o in out]), np.array([o[1] for o in out]), np.array([o[2] for o in out]),
            np.array(clear))


@pytest.mark.parametrize("profile", ["agile", "paper"])
@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()) or "default")
def test_compiled_choice_equals_the_numpy_reference(profile, options):
    prof = manoeuvre_profile(profile, **options)
    rng = np.random.default_rng(5)
    B, N = 150, 3
    pos = rng.uniform(-5, 5, (B, 2))
    psi, v, omega = rng.uniform(-np.pi, np.pi, B), rng.uniform(1.0, 2.0, B), rng.uniform(-0.3, 0.3, B)
    ip = pos[:, None, :] + rng.uniform(-8, 8, (B, N, 2))
    iv = rng.uniform(-2, 2, (B, N, 2))
    valid = rng.random((B, N)) < 0.8
    wp = pos + rng.uniform(-30, 30, (B, 2))
    side = rng.choice([cf.CW, cf.ACW], B)
    off_a, v_a, free_a, clear_a = plan_compiled(pos, psi, v, omega, wp, valid, ip, iv, side, prof)
    off_b, v_b, free_b = mv.plan_reference(pos, psi, v, omega, wp, valid, ip, iv, side, prof)
    clear_b = mv.path_clear_reference(pos, psi, v, omega, wp, valid, ip, iv, prof)
    np.testing.assert_array_equal(free_a, free_b)
    np.testing.assert_allclose(off_a, off_b, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v_a, v_b, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(clear_a, clear_b)
    assert free_b.any() and (~free_b).any() and clear_b.any() and (~clear_b).any()  # both cases exercised
    if prof.guidance.manoeuvre_sense == "rule":  # never against the latched side
        assert np.all(off_b * side >= 0)
    if prof.guidance.resolution_speed == "hold":
        np.testing.assert_array_equal(v_b, np.clip(v, prof.vehicle.v_min_m_s, prof.vehicle.v_max_m_s))
    else:
        assert (v_b != v).any()  # some rows resolve by speed


@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()) or "default")
def test_cascade_kernel_equals_the_reference_with_the_manoeuvre_resolution(options):
    cmd_b = check_cascade_kernel(manoeuvre_profile("agile", **options), 101, 300, 2)
    assert (cmd_b.critical_kind == INTRUDER).sum() > 20


def head_on(prof, miss_m=0.0, rng_m=8.0):
    """Own-ship at the origin eastbound at 2 m/s, an intruder ahead coming west at 1 m/s."""
    pos, psi, v, omega = np.zeros((1, 2)), np.zeros(1), np.full(1, 2.0), np.zeros(1)
    ip, iv = np.array([[[rng_m, miss_m]]]), np.array([[[-1.0, 0.0]]])
    return pos, psi, v, omega, np.array([[50.0, 0.0]]), np.ones((1, 1), bool), ip, iv


def test_the_chosen_candidate_is_free_and_the_smallest_deviation_that_is():
    prof = manoeuvre_profile("agile")
    pos, psi, v, omega, wp, valid, ip, iv = head_on(prof, miss_m=0.3, rng_m=14.0)
    off, speed, free = mv.plan_reference(pos, psi, v, omega, wp, valid, ip, iv, np.array([cf.CW]), prof)
    assert free[0] and off[0] < 0 and speed[0] == 2.0  # cw (the latched side), present speed
    m = mv.model(prof)
    step = np.radians(prof.guidance.manoeuvre_heading_step_deg)
    # flown again here: the chosen offset keeps d_m, the next smaller one on that side does not
    for o, expect_free in ((off[0], True), (off[0] + step, False)):
        path = propagate(pos, psi, v, omega, np.array([[o]]), np.array([[2.0]]), m)
        t_los, _ = first_loss(path, ip, iv, valid, m)
        assert (t_los[0, 0] == np.inf) == expect_free, o


def test_sum_makes_the_candidate_check_keep_the_widened_separation():
    """With SUM on, the chosen candidate keeps d_m + z sigma_p (here 0.5 m more): it deviates
    further than without, and the offset chosen without SUM is no longer free."""
    prof = manoeuvre_profile("agile")
    wide = manoeuvre_profile("agile", sum_z=2.0, sum_position_sigma_m=0.25)
    args = head_on(prof, miss_m=0.3, rng_m=14.0)
    off, _, free = mv.plan_reference(*args, np.array([cf.CW]), prof)
    off_w, _, free_w = mv.plan_reference(*args, np.array([cf.CW]), wide)
    assert free[0] and free_w[0] and off_w[0] < off[0] < 0
    pos, psi, v, omega, wp, valid, ip, iv = args
    for m, o, expect_free in ((mv.model(wide), off[0], False), (mv.model(wide), off_w[0], True)):
        t_los, d_min = first_loss(propagate(pos, psi, v, omega, np.array([[o]]), np.array([[2.0]]), m), ip, iv, valid, m)
        assert (t_los[0, 0] == np.inf) == expect_free
    assert d_min[0, 0] >= prof.guidance.d_m_m + 0.5


def test_at_the_paper_turn_rate_speed_resolves_a_crossing_no_heading_can():
    """At 5 deg/s no heading flown at the present speed keeps d_m from an intruder crossing from
    the left on a collision course (6 s to the collision); slowing down (``when_needed``) does."""
    prof = manoeuvre_profile("paper")
    pos, psi, v, omega = np.zeros((1, 2)), np.zeros(1), np.full(1, 2.0), np.zeros(1)
    ip, iv, valid = np.array([[[12.0, 9.0]]]), np.array([[[0.0, -1.5]]]), np.ones((1, 1), bool)
    wp, side = np.array([[50.0, 0.0]]), np.array([cf.ACW])
    _, _, free_hold = mv.plan_reference(pos, psi, v, omega, wp, valid, ip, iv, side, prof)
    prof_speed = with_guidance(prof, resolution_speed="when_needed")
    _, speed, free_speed = mv.plan_reference(pos, psi, v, omega, wp, valid, ip, iv, side, prof_speed)
    assert not free_hold[0]
    assert free_speed[0] and speed[0] == prof.vehicle.v_min_m_s
    agile = manoeuvre_profile("agile")  # at 30 deg/s a heading alone suffices
    assert mv.plan_reference(pos, psi, v, omega, wp, valid, ip, iv, side, agile)[2][0]


def test_clear_path_holds_the_resolution_until_the_way_back_is_free():
    prof = manoeuvre_profile("agile", release_rule="clear_path")
    # the intruder is abeam, passing parallel 2 m to the left: d_c = 2 m is not < 1.2 d_m ... the way
    # back to a waypoint on the left crosses its path
    pos, psi, v, omega = np.zeros((1, 2)), np.zeros(1), np.full(1, 2.0), np.zeros(1)
    ip, iv, valid = np.array([[[1.0, 3.0]]]), np.array([[[2.0, 0.0]]]), np.ones((1, 1), bool)
    assert not mv.path_clear_reference(pos, psi, v, omega, np.array([[20.0, 20.0]]), valid, ip, iv, prof)[0]
    assert mv.path_clear_reference(pos, psi, v, omega, np.array([[20.0, -20.0]]), valid, ip, iv, prof)[0]


def test_options_are_validated_by_name():
    for key in ("release_rule", "resolution_speed", "manoeuvre_sense", "manoeuvre_prefer", "intruder_resolution"):
        with pytest.raises(ConfigError, match=key):
            from_mapping(GuidanceConfig, {key: "sideways"}, "p.yaml:guidance")
    with pytest.raises(ConfigError, match="release_factor"):
        from_mapping(GuidanceConfig, {"release_factor": 0.5}, "p.yaml:guidance")


@pytest.mark.parametrize("name", ["agile_manoeuvre", "paper_manoeuvre"])
def test_the_study_profiles_select_the_manoeuvre_resolution_on_their_base_vehicle(name):
    prof, base = load_profile(name), load_profile(name.split("_")[0])
    assert prof.guidance.intruder_resolution == "manoeuvre"
    assert prof.vehicle == base.vehicle and prof.sensing == base.sensing

"""Kinematic bands: the compiled kernel against the numpy reference, the grids and the profile
section, run-length bands and the choice rule. (Against brute-force manoeuvres flown by the
simulator's dynamics: uav_fuzzy_sim/test/evaluation/test_bands.py.)"""
from dataclasses import replace

import numpy as np
import pytest

from uav_fuzzy_nav import bands as bd
from uav_fuzzy_nav import conflict as cf
from uav_fuzzy_nav import compiled
from uav_fuzzy_nav.configio import ConfigError, from_mapping
from uav_fuzzy_nav.profile import BandsConfig, Profile, load_profile, with_guidance


def scene(rng, B, N, prof):
    pos = rng.uniform(-20, 20, (B, 2))
    psi = rng.uniform(-np.pi, np.pi, B)
    v = rng.uniform(0.5, 2.5, B)  # some outside [v_min, v_max]: the command is clipped as the vehicle clips it
    omega = rng.uniform(-1.2, 1.2, B) * prof.vehicle.omega_max_rad_s
    ip = pos[:, None, :] + rng.uniform(-11, 11, (B, N, 2))
    iv = rng.uniform(-2.5, 2.5, (B, N, 2))
    return pos, psi, v, omega, ip, iv, bd.intruders_in_view(pos, psi, ip, prof)


@pytest.mark.skipif(not compiled.AVAILABLE, reason="numba not installed")
@pytest.mark.parametrize("profile", ["agile", "paper"])
def test_compiled_bands_equal_the_numpy_reference(profile):
    prof = load_profile(profile)
    rng = np.random.default_rng(3)
    args = scene(rng, 60, 3, prof)
    a, r = bd.compute_bands(*args, prof), bd.compute_bands_reference(*args, prof)
    for name in ("heading_conflict", "speed_conflict"):
        np.testing.assert_array_equal(getattr(a, name), getattr(r, name), err_msg=name)
    for name in ("heading_time_to_los_s", "speed_time_to_los_s", "heading_min_separation_m",
                 "speed_min_separation_m", "heading_end_m", "speed_end_m"):
        x, y = getattr(a, name), getattr(r, name)
        np.testing.assert_array_equal(np.isinf(x), np.isinf(y), err_msg=name)
        np.testing.assert_allclose(x[np.isfinite(x)], y[np.isfinite(y)], rtol=0, atol=1e-9, err_msg=name)
    assert 0.05 < a.heading_conflict.mean() < 0.95 and 0.05 < a.speed_conflict.mean() < 0.95
    # a coarser prediction step runs too (and agrees with its own reference)
    coarse = replace(prof, bands=replace(prof.bands, time_step_s=0.25))
    assert (bd.compute_bands(*args, coarse).heading_conflict == bd.compute_bands_reference(*args, coarse)
            .heading_conflict).all()
    # crowded: several intruders can enter on one chord, the earliest one is the loss (not the first in order)
    crowded = scene(np.random.default_rng(1), 60, 8, prof)
    a_c, r_c = bd.compute_bands(*crowded, prof), bd.compute_bands_reference(*crowded, prof)
    for name in ("heading_time_to_los_s", "speed_time_to_los_s"):
        x, y = getattr(a_c, name), getattr(r_c, name)
        np.testing.assert_array_equal(np.isinf(x), np.isinf(y), err_msg=name)
        np.testing.assert_allclose(x[np.isfinite(x)], y[np.isfinite(y)], rtol=0, atol=1e-9, err_msg=name)
    # with sensor uncertainty mitigation on: equal again, and more candidates in conflict
    wide = with_guidance(prof, sum_z=2.0, sum_position_sigma_m=0.25, sum_velocity_sigma_m_s=0.1)
    a_w, r_w = bd.compute_bands(*args, wide), bd.compute_bands_reference(*args, wide)
    np.testing.assert_array_equal(a_w.heading_conflict, r_w.heading_conflict)
    np.testing.assert_array_equal(a_w.speed_conflict, r_w.speed_conflict)
    finite = np.isfinite(r_w.heading_time_to_los_s)
    np.testing.assert_allclose(a_w.heading_time_to_los_s[finite], r_w.heading_time_to_los_s[finite], rtol=0, atol=1e-9)
    assert (a.heading_conflict <= a_w.heading_conflict).all() and a_w.heading_conflict.sum() > a.heading_conflict.sum()


@pytest.mark.parametrize("fn", [bd.compute_bands, bd.compute_bands_reference])
def test_sum_widens_the_separation_by_the_uncertainty_grown_by_the_chord_end(fn):
    """Straight ahead, an intruder head-on with a lateral miss of 3.3 m (d_m 3 m): free
    without SUM; with z sigma_v = 0.1 m/s the protected distance at the closest approach is
    3 + 0.1 t, so the miss is a conflict when the CPA is 5 s away and free when it is 2 s away
    (and with z sigma_p = 0.5 m, a conflict at once at any range)."""
    prof = load_profile("agile")
    ahead = int(np.argmin(np.abs(bd.candidate_headings(prof))))  # the candidate heading 0

    def straight_ahead_in_conflict(cpa_s, widen_p=0.0, widen_v=0.0):
        p = with_guidance(prof, sum_z=1.0, sum_position_sigma_m=widen_p, sum_velocity_sigma_m_s=widen_v)
        v = prof.vehicle.v_min_m_s  # closing at v + 1 m/s
        ip = np.array([[[cpa_s * (v + 1.0), 3.3]]])
        b = fn(np.zeros((1, 2)), np.zeros(1), np.full(1, v), np.zeros(1), ip, np.array([[[-1.0, 0.0]]]),
               np.ones((1, 1), bool), p)
        assert b.heading_min_separation_m[0, ahead] == pytest.approx(3.3, abs=1e-6)  # the true miss, unwidened
        return bool(b.heading_conflict[0, ahead])

    assert not straight_ahead_in_conflict(5.0) and not straight_ahead_in_conflict(2.0)
    assert straight_ahead_in_conflict(5.0, widen_v=0.1) and not straight_ahead_in_conflict(2.0, widen_v=0.1)
    assert straight_ahead_in_conflict(2.0, widen_p=0.5)


def test_grids_follow_the_profile():
    prof = load_profile("agile")
    h, s = bd.candidate_headings(prof), bd.candidate_speeds(prof)
    assert len(h) == 72 and h[0] == -np.pi and np.allclose(np.diff(h), np.radians(5.0))
    assert s.tolist() == pytest.approx(np.linspace(1.0, 2.0, 11).tolist())
    three = replace(prof, bands=replace(prof.bands, speed_resolution_m_s=0.3))
    assert bd.candidate_speeds(three).tolist() == pytest.approx([1.0, 1.25, 1.5, 1.75, 2.0])  # at most 0.3 apart
    m = bd.Manoeuvre.of(prof)
    assert m.step_s == prof.vehicle.dt_s and m.steps == 200 and m.d_m_m == 3.0  # time_step_s 0: the vehicle's dt
    assert bd.Manoeuvre.of(load_profile("paper")).steps == 300  # 15 s look-ahead


def test_bands_section_is_optional_and_bounded():
    assert load_profile("agile").bands == BandsConfig() == load_profile("paper").bands
    assert from_mapping(Profile, {"name": "x"}, "x.yaml").bands == BandsConfig()
    with pytest.raises(ConfigError, match=r"x.yaml.bands.heading_resolution_deg: must be >= 0.5"):
        from_mapping(Profile, {"name": "x", "bands": {"heading_resolution_deg": 0.1}}, "x.yaml")
    with pytest.raises(ConfigError, match=r"bands: unknown key 'lookahead_s'"):
        from_mapping(Profile, {"name": "x", "bands": {"lookahead_s": 5.0}}, "x.yaml")  # the guidance's, not here


def test_contiguous_bands():
    vals = np.arange(6.0)
    c = np.array([1, 1, 0, 0, 1, 1], bool)
    assert bd.contiguous_bands(vals, c) == [(0.0, 1.0, True), (2.0, 3.0, False), (4.0, 5.0, True)]
    assert bd.contiguous_bands(vals, c, circular=True) == [(2.0, 3.0, False), (4.0, 1.0, True)]  # lo > hi: wraps
    assert bd.contiguous_bands(vals, np.zeros(6, bool), circular=True) == [(0.0, 5.0, False)]
    assert bd.contiguous_bands(np.zeros(0), np.zeros(0, bool)) == []


def test_choice_nearest_free_heading_else_the_fallback():
    prof = load_profile("agile")
    pos, psi, v = np.zeros((2, 2)), np.zeros(2), np.full(2, 2.0)
    # row 0: head-on at 10 m (the beam is free); row 1: a stationary intruder 2 m ahead, inside d_m
    ip = np.array([[[10.0, 0.0]], [[2.0, 0.0]]])
    iv = np.array([[[-1.0, 0.0]], [[0.0, 0.0]]])
    b = bd.compute_bands(pos, psi, v, np.zeros(2), ip, iv, np.ones((2, 1), bool), prof)
    for fallback in bd.FALLBACKS:
        ch = bd.choose(b, psi, v, fallback)
        assert ch.heading_free.tolist() == [True, False] and ch.speed_free.tolist() == [False, False]
        free_h = b.headings_rad[~b.heading_conflict[0]]
        nearest = free_h[np.argmin(np.abs(free_h))]
        assert ch.heading_rad[0] == nearest and 0 < abs(np.degrees(nearest)) < 90  # the nearest edge of the free band
    assert np.all(b.heading_time_to_los_s[1] == 0.0)  # lost at once: every candidate's loss is t = 0
    latest = bd.choose(b, psi, v, "latest_loss")
    assert latest.heading_rad[1] == b.headings_rad[np.argmin(np.abs(b.headings_rad))]  # all equal: nearest the present
    recover = bd.choose(b, psi, v, "max_separation")
    d = b.heading_min_separation_m[1]
    best = b.headings_rad[d == d.max()]
    assert recover.heading_rad[1] == best[np.argmin(np.abs(best))]  # the largest separation, nearest the present
    assert d.max() > 0.2 and d[np.argmin(np.abs(b.headings_rad))] < 1e-9  # it passes beside, not through
    with pytest.raises(ValueError, match="fallback must be one of"):
        bd.choose(b, psi, v, "magic")


@pytest.mark.parametrize("fn", [bd.compute_bands, bd.compute_bands_reference])
def test_non_finite_input_never_reads_free(fn):
    prof = load_profile("agile")
    pos = np.array([[np.nan, 0.0], [0.0, 0.0], [0.0, 0.0]])
    ip = np.array([[[5.0, 0.0]], [[np.inf, 0.0]], [[np.nan, 0.0]]])
    valid = np.array([[True], [True], [False]])  # row 2: the bad intruder is out of view, ignored
    b = fn(pos, np.zeros(3), np.ones(3), np.zeros(3), ip, np.zeros((3, 1, 2)), valid, prof)
    assert b.heading_conflict[:2].all() and b.speed_conflict[:2].all()
    assert (b.heading_time_to_los_s[:2] == 0).all() and not b.heading_conflict[2].any()


@pytest.mark.parametrize("psi_deg", [0.0, 30.0, 150.0, -60.0, -160.0])  # at 150 and -60 wrap lands on +pi
@pytest.mark.parametrize("fn", [bd.compute_bands, bd.compute_bands_reference])
def test_the_exactly_opposite_heading_is_free_if_either_turn_clears(fn, psi_deg):
    """A heading on the grid (0, 30, ... deg), so that one candidate is exactly opposite: flown
    both ways round (DAIDALUS counts it free if either turn reaches it clear). An obstacle-like
    intruder 3.6 m to the right blocks the right turn only: the heading is free by the left
    turn; one to the left blocks only the left turn: free by the right; one on each side blocks
    both: in conflict. (The scene is the one at heading 0, rotated.)"""
    prof = load_profile("agile")
    psi = np.radians(psi_deg)
    headings = bd.candidate_headings(prof)
    opp = int(bd.opposite_candidate(np.array([psi]), headings)[0])
    assert opp >= 0 and abs(abs(np.degrees(cf.wrap_angle(headings[opp] - psi))) - 180.0) < 1e-6
    rot = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])

    def bands(*ys):
        ip = (rot @ np.array([[1.5, y] for y in ys]).T).T[None]
        return fn(np.zeros((1, 2)), np.array([psi]), np.ones(1), np.zeros(1), ip, np.zeros_like(ip),
                  np.ones((1, len(ys)), bool), prof)
    right_blocked = bands(-3.6)
    assert not right_blocked.heading_conflict[0, opp] and right_blocked.opposite_left[0]
    assert right_blocked.heading_conflict[0, (opp + 1) % len(headings)]  # 175 deg to the right: blocked
    left_blocked = bands(3.6)
    assert not left_blocked.heading_conflict[0, opp] and not left_blocked.opposite_left[0]
    assert left_blocked.heading_conflict[0, opp - 1]  # 175 deg to the left: blocked
    assert bands(-3.6, 3.6).heading_conflict[0, opp]
    # off the grid by more than the tolerance: one turn only (the shorter way round), as before
    assert bd.opposite_candidate(np.array([psi + 1e-6]), headings)[0] == -1

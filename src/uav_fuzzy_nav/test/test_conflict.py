"""Eq. 1-13 checked against brute force (sampled straight-line motion) and hand cases."""
import numpy as np
import pytest

from uav_fuzzy_nav import conflict as cf


def brute_cpa(p_u, v_u, p_a, v_a, horizon=200.0, n=400001):
    t = np.linspace(0.0, horizon, n)
    rel = (p_a - p_u)[None] + np.outer(t, v_a - v_u)
    d = np.linalg.norm(rel, axis=1)
    k = int(np.argmin(d))
    return d[k], t[k]


def test_eq_1_to_10_match_brute_force_on_random_encounters():
    rng = np.random.default_rng(11)
    n = 200
    p_u = rng.uniform(-10, 10, (n, 2))
    v_u = rng.uniform(-2, 2, (n, 2))
    p_a = rng.uniform(-10, 10, (n, 2))
    v_a = rng.uniform(-2, 2, (n, 2))
    m = cf.conflict_metrics(p_u, v_u, p_a, v_a, d_m=3.0, lookahead_s=10.0)
    assert m.d_c_m.shape == (n,)
    for i in range(n):
        d_min, t_min = brute_cpa(p_u[i], v_u[i], p_a[i], v_a[i])
        if m.tau_s[i] >= 0:  # converging: CPA in the future
            assert m.d_c_m[i] == pytest.approx(d_min, abs=2e-3)
            assert m.tau_s[i] == pytest.approx(t_min, abs=2e-3)
        else:  # diverging: the closest point is now
            assert t_min == 0.0 and m.range_m[i] == pytest.approx(d_min)
        assert m.conflict[i] == (m.d_c_m[i] < 3.0 and 0 <= m.tau_s[i] < 10.0)


def test_hand_cases_head_on_crossing_and_degenerate():
    # head-on, 10 m apart, closing at 3 m/s: d_c = 0, d_p = 10, tau = 10/3
    m = cf.conflict_metrics(np.zeros(2), np.array([1.0, 0]), np.array([10.0, 0]), np.array([-2.0, 0]), 1.7, 5.0)
    assert m.d_c_m == pytest.approx(0.0) and m.d_p_m == pytest.approx(10.0)
    assert m.tau_s == pytest.approx(10.0 / 3.0) and bool(m.conflict)
    # offset by 2 m: d_c = 2 (eq. 7), no conflict for d_m = 1.7
    m = cf.conflict_metrics(np.zeros(2), np.array([1.0, 0]), np.array([10.0, 2.0]), np.zeros(2), 1.7, 20.0)
    assert m.d_c_m == pytest.approx(2.0) and not m.conflict
    # zero relative velocity: finite metrics, tau = inf, never a conflict
    m = cf.conflict_metrics(np.zeros(2), np.array([1.0, 1.0]), np.array([1.0, 0]), np.array([1.0, 1.0]), 3.0, 10.0)
    assert np.isinf(m.tau_s) and not m.conflict and np.isfinite(m.d_c_m)
    # diverging: tau < 0, no conflict even though d_c < d_m
    m = cf.conflict_metrics(np.zeros(2), np.array([-1.0, 0]), np.array([2.0, 0]), np.zeros(2), 3.0, 10.0)
    assert m.tau_s < 0 and not m.conflict


def test_sightline_rates_eq_2():
    r = np.array([10.0, 0.0])
    r_dot, th_dot = cf.sightline_rates(r, np.array([0.0, 1.0]), np.array([-1.0, 0.0]))
    assert r_dot == pytest.approx(-1.0)  # closing along the sightline
    assert th_dot == pytest.approx(-0.1)  # UAV moving north: the sightline turns clockwise


def test_vectorized_over_encounters_and_obstacles():
    p_u = np.zeros((4, 1, 2))
    v_u = np.tile(np.array([1.0, 0.0]), (4, 1, 1))
    p_a = np.random.default_rng(0).uniform(-5, 5, (4, 7, 2))
    m = cf.conflict_metrics(p_u, v_u, p_a, np.zeros((4, 7, 2)), 2.0, 10.0)
    assert m.d_c_m.shape == (4, 7) and m.v_r.shape == (4, 7, 2)
    one = cf.conflict_metrics(p_u[2, 0], v_u[2, 0], p_a[2, 3], np.zeros(2), 2.0, 10.0)
    assert one.d_c_m == pytest.approx(m.d_c_m[2, 3]) and one.tau_s == pytest.approx(m.tau_s[2, 3])


@pytest.mark.parametrize("v_u,v_a", [(1.0, 2.0), (2.0, 1.0), (1.5, 1.5), (2.0, 0.7)])
def test_collision_heading_eq_4_to_6_leads_to_intercept(v_u, v_a):
    p_a = np.array([-8.0, 9.0])
    va = v_a * np.array([np.cos(-0.6), np.sin(-0.6)])  # intruder heading across, toward the UAV side
    psi, s_u, ok = cf.collision_heading(p_a, va, v_u)
    assert ok
    vu = v_u * np.array([np.cos(psi), np.sin(psi)])
    d_min, t_min = brute_cpa(np.zeros(2), vu, p_a, va)
    assert d_min < 1e-2
    assert s_u == pytest.approx(v_u * t_min, abs=1e-2)


def crossing(v_u, v_a, r0=9.5):
    """UAV northbound at the origin, intruder from the west heading east, meeting at (0, 12)."""
    t_hit = 12.0 / v_u
    p_a0 = np.array([-v_a * t_hit, 12.0])
    for s in np.linspace(0, t_hit, 4000):
        p_u, p_a = np.array([0.0, v_u * s]), p_a0 + np.array([v_a * s, 0.0])
        if np.linalg.norm(p_a - p_u) < r0:
            return p_u, np.array([0.0, v_u]), p_a, np.array([v_a, 0.0])
    raise AssertionError


@pytest.mark.parametrize("v_u,v_a", [(1.0, 2.0), (1.0, 1.5), (2.0, 1.0), (2.0, 1.5)])
def test_resolution_heading_eq_11_to_13_makes_cpa_equal_d_m(v_u, v_a):
    """Flying the resolution heading at constant speed, the CPA distance is exactly d_m."""
    p_u, vu, p_a, va = crossing(v_u, v_a)
    m = cf.conflict_metrics(p_u, vu, p_a, va, 3.0, 20.0)
    res = cf.resolve(m, va, v_u, np.pi / 2, 3.0)
    for heading, feasible in ((res.heading_cw_rad, res.feasible_cw), (res.heading_acw_rad, res.feasible_acw)):
        if feasible:
            new_vu = v_u * np.array([np.cos(heading), np.sin(heading)])
            d_min, _ = brute_cpa(p_u, new_vu, p_a, va)
            assert d_min == pytest.approx(3.0, abs=2e-3)


def test_resolution_choice_slow_uav_acw_fast_uav_cw():
    """The rule behind scenarios 5 and 6: v_u < v_a -> anticlockwise, v_u > v_a -> clockwise."""
    for v_u, v_a, expected in [(1.0, 2.0, cf.ACW), (1.0, 1.5, cf.ACW), (2.0, 1.0, cf.CW), (2.0, 1.5, cf.CW)]:
        p_u, vu, p_a, va = crossing(v_u, v_a)
        m = cf.conflict_metrics(p_u, vu, p_a, va, 3.0, 20.0)
        res = cf.resolve(m, va, v_u, np.pi / 2, 3.0)
        assert int(res.direction) == expected, (v_u, v_a)
        if v_u < v_a:
            assert not res.feasible_cw  # the slow UAV cannot pass ahead of the intruder
        else:
            assert res.feasible_cw and res.feasible_acw
    # the chosen direction turns the UAV the way its name says (cw = right, acw = left)
    p_u, vu, p_a, va = crossing(1.0, 2.0)
    res = cf.resolve(cf.conflict_metrics(p_u, vu, p_a, va, 3.0, 20.0), va, 1.0, np.pi / 2, 3.0)
    assert cf.wrap_angle(res.heading_acw_rad - np.pi / 2) > 0


def test_no_intercept_when_a_slow_uav_cannot_catch_a_receding_intruder():
    _, s_u, ok = cf.collision_heading(np.array([-8.0, 9.0]), 2.0 * np.array([np.cos(0.3), np.sin(0.3)]), 1.0)
    assert not ok and np.isinf(s_u)


def test_law_of_cosines_roots_and_static_limit():
    hi, lo, ok_hi, ok_lo = cf.law_of_cosines_ratio(np.array([0.0, -0.9, 0.5]), np.array([2.0, 0.5, 0.5]))
    assert hi[0] == pytest.approx(np.sqrt(3.0)) and ok_hi[0] and not ok_lo[0]
    assert ok_hi[1] and ok_lo[1]  # gamma < 1, approaching from ahead: two solutions
    assert not ok_hi[2] and not ok_lo[2]  # gamma < 1 and cos > 0: none
    heading, feasible = cf.resolution_heading(np.array(0.4), np.zeros(2), 1.0, 0.0)
    assert heading == pytest.approx(0.4) and feasible  # static: fly along theta_m

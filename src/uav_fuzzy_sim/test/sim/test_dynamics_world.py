"""Table 3 dynamics (lags, limits) and the world geometry (ray casting, separation)."""
import numpy as np
import pytest

from uav_fuzzy_nav.profile import VehicleLimits
from uav_fuzzy_sim.sim.dynamics import UAVState, step
from uav_fuzzy_sim.sim.world import Circle, Intruder, Polygon, World

LIM = VehicleLimits(omega_max_deg_s=30.0)


def run(state, v_c, w_c, seconds, lim=LIM):
    for _ in range(int(round(seconds / lim.dt_s))):
        state = step(state, v_c, w_c, lim)
    return state


def test_speed_follows_a_first_order_lag_with_tau_v():
    s = run(UAVState.make(0, 0, 0, 1.0), 2.0, 0.0, LIM.tau_v_s)
    assert s.v_m_s[0] == pytest.approx(1.0 + (1 - np.exp(-1)), abs=1e-6)  # 63 % after one tau
    assert run(s, 2.0, 0.0, 30.0).v_m_s[0] == pytest.approx(2.0, abs=1e-4)


def test_acceleration_limit_binds_when_the_lag_would_exceed_it():
    lim = VehicleLimits(a_max_m_s2=0.1, tau_v_s=1.0)
    s = run(UAVState.make(0, 0, 0, 1.0), 2.0, 0.0, 1.0, lim)
    assert s.v_m_s[0] == pytest.approx(1.1, abs=1e-9)


def test_turn_rate_lag_and_limit_and_heading_integration():
    s = run(UAVState.make(0, 0, 0, 1.0), 1.0, 10.0, 10 * LIM.tau_theta_s)
    assert s.omega_rad_s[0] == pytest.approx(LIM.omega_max_rad_s, rel=1e-4)  # command clipped to omega_max
    s = run(UAVState.make(0, 0, 0, 1.0), 1.0, 0.2, LIM.tau_theta_s)
    assert s.omega_rad_s[0] == pytest.approx(0.2 * (1 - np.exp(-1)), abs=1e-6)
    # a steady turn closes a circle of radius v / omega
    s = UAVState.make(0, 0, 0, 1.0, 0.2)
    s = run(s, 1.0, 0.2, 2 * np.pi / 0.2)
    assert np.hypot(s.x_m[0], s.y_m[0]) < 0.02


def test_speed_limits_and_non_finite_commands():
    s = step(UAVState.make(0, 0, 0, 1.0), np.nan, np.inf, LIM)
    assert np.isfinite(s.v_m_s).all() and s.omega_rad_s[0] == 0.0
    s = run(UAVState.make(0, 0, 0, 1.5), 0.0, 0.0, 60.0)
    assert s.v_m_s[0] == pytest.approx(LIM.v_min_m_s, abs=1e-6)  # command clipped to v_min


def test_batched_step_equals_one_at_a_time():
    rng = np.random.default_rng(0)
    b = UAVState.make(rng.normal(size=8), rng.normal(size=8), rng.uniform(-3, 3, 8), rng.uniform(1, 2, 8),
                      rng.uniform(-0.3, 0.3, 8))
    v_c, w_c = rng.uniform(0, 3, 8), rng.uniform(-1, 1, 8)
    nb = step(b, v_c, w_c, LIM)
    for i in range(8):
        ni = step(b.take(i), v_c[i:i + 1], w_c[i:i + 1], LIM)
        assert ni.x_m[0] == nb.x_m[i] and ni.psi_rad[0] == nb.psi_rad[i] and ni.v_m_s[0] == nb.v_m_s[i]


SQUARE = Polygon("sq", np.array([[4.0, -1.0], [6.0, -1.0], [6.0, 1.0], [4.0, 1.0]]))
WORLD = World((SQUARE,), (Circle("c", np.array([0.0, 5.0]), 1.0),),
              (Intruder("i", np.array([-3.0, 0.0]), np.array([1.0, 0.5])),))


def test_ray_casting_against_polygon_and_circle():
    angles = np.array([[0.0, np.pi / 2, np.pi, np.arctan2(1.0, 4.0)]])
    r = WORLD.cast(np.zeros((1, 2)), angles, 10.0)
    assert r[0, 0] == pytest.approx(4.0)        # square face
    assert r[0, 1] == pytest.approx(4.0)        # circle: 5 - 1
    assert np.isinf(r[0, 2])                    # nothing behind
    assert r[0, 3] == pytest.approx(np.hypot(4.0, 1.0))  # square corner
    assert np.isinf(WORLD.cast(np.zeros((1, 2)), np.array([[0.0]]), 3.0)[0, 0])  # beyond range


def test_signed_separation_and_intruders():
    sep = WORLD.static_separation(np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.5], [7.0, 2.0]]))
    assert sep[0].tolist() == pytest.approx([4.0, 4.0])
    assert sep[1, 0] == pytest.approx(-1.0)     # inside the square
    assert sep[2, 1] == pytest.approx(-0.5)     # inside the circle
    assert sep[3, 0] == pytest.approx(np.sqrt(2.0))
    p, v = WORLD.intruder_states(2.0)
    assert p[0].tolist() == [-1.0, 1.0] and v[0].tolist() == [1.0, 0.5]

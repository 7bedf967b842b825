"""Manoeuvring intruders (``sim.intruder_motion``): the closed-form track against a fine
integration, the scenario schema, and what the manoeuvres of config/manoeuvring do unmitigated."""
import copy

import numpy as np
import pytest

from uav_fuzzy_nav.configio import ConfigError, load_yaml, resolve
from uav_fuzzy_sim.sim.intruder_motion import Manoeuvre, track
from uav_fuzzy_sim.sim.scenario import load_scenario, manoeuvring_names, scenario_from_mapping
from uav_fuzzy_sim.sim.world import Intruder


def _integrate(p0, v0, m: Manoeuvre, t_end: float, dt: float = 1e-3):
    """Trapezoidal integration of the manoeuvre's velocity (the rotation or the acceleration
    applied per step), independent of the closed form."""
    p, v = np.array(p0, dtype=float), np.array(v0, dtype=float)
    for k in range(int(round(t_end / dt))):
        t = k * dt
        vn = v
        if m.start_s <= t < m.start_s + m.duration_s:
            if m.turn_rad_s:
                c, s = np.cos(m.turn_rad_s * dt), np.sin(m.turn_rad_s * dt)
                vn = np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])
            else:
                vn = v + m.accel_m_s2 * dt * v / np.linalg.norm(v)
        p, v = p + 0.5 * (v + vn) * dt, vn
    return p, v


@pytest.mark.parametrize("m", [Manoeuvre(2.0, 3.0, turn_rad_s=0.4), Manoeuvre(0.5, 2.0, turn_rad_s=-1.0),
                               Manoeuvre(1.0, 4.0, accel_m_s2=-0.3), Manoeuvre(0.0, 5.0, accel_m_s2=0.2)])
def test_the_closed_form_track_is_the_integrated_one_before_during_and_after(m):
    p0, v0 = [1.0, 2.0], [1.5, 0.5]
    for t in (0.0, 1.0, m.start_s + 0.5 * m.duration_s, 8.0):
        p, v = track(np.array(p0), np.array(v0), t, m.start_s, m.duration_s, m.turn_rad_s, m.accel_m_s2)
        pi, vi = _integrate(p0, v0, m, t)
        assert np.abs(p - pi).max() < 1e-6 and np.abs(v - vi).max() < 1e-9, (t, p, pi)


def test_a_track_broadcasts_over_times_and_intruders_and_a_plain_intruder_flies_straight():
    p0 = np.array([[[0.0, 0.0], [5.0, 5.0]]])  # (E=1, N=2, 2)
    v0 = np.array([[[1.0, 0.0], [0.0, -1.0]]])
    t = np.arange(0.0, 10.0, 0.5)[:, None, None]
    p, v = track(p0, v0, t, np.array([[1.0, 0.0]]), np.array([[2.0, 0.0]]), np.array([[0.5, 0.0]]), 0.0)
    assert p.shape == v.shape == (20, 1, 2, 2)
    assert np.allclose(p[:, 0, 1], p0[0, 1] + v0[0, 1] * t[:, 0])  # zero duration: straight
    assert np.allclose(np.linalg.norm(v[:, 0, 0], axis=-1), 1.0)  # a turn keeps the speed
    plain = Intruder("a", np.array([1.0, 2.0]), np.array([1.5, 0.5]))
    assert np.allclose(plain.position(np.array([0.0, 2.0])), [[1.0, 2.0], [4.0, 3.0]])
    assert plain.velocity_at(7.0) is plain.velocity


@pytest.mark.parametrize("change,match", [
    ({"turn_deg_s": 5.0, "accel_m_s2": 0.1}, "one of the two"),
    ({}, "one of the two"),
    ({"turn_deg_s": 5.0, "duration_s": 0.0}, r"manoeuvre.duration_s: must be > 0"),
    ({"turn_deg_s": 5.0, "start_s": -1.0}, "start_s must be >= 0"),
    ({"accel_m_s2": -1.0}, "must stay > 0"),
    ({"turn_deg_s": "fast"}, r"manoeuvre.turn_deg_s: must be a finite number"),
    ({"turn_deg_s": 5.0, "bogus": 1}, "manoeuvre: unknown key 'bogus'"),
])
def test_a_bad_manoeuvre_names_the_scenario_and_key(change, match):
    doc = copy.deepcopy(load_yaml(resolve("manoeuvring", "t1_turning_intruder")))
    m = {"start_s": 8.0, "duration_s": 6.0}
    m.update(change)
    doc["intruders"][0]["manoeuvre"] = m
    with pytest.raises(ConfigError, match=match):
        scenario_from_mapping(doc, "t1.yaml")


def test_the_manoeuvring_scenarios_are_safe_straight_on_and_collisions_with_their_manoeuvre():
    """What makes them hard: on its initial course and speed each intruder passes well clear
    (the detector's prediction), and with its manoeuvre it would hit the unmitigated own-ship."""
    for name in manoeuvring_names():
        sc = load_scenario(name)
        t = np.arange(0.0, 40.0, 0.05)
        own = np.array([sc.start.x_m, sc.start.y_m]) + np.outer(t, [0.0, sc.profile.guidance.cruise_speed_m_s])
        i = sc.world.intruders[0]
        straight = np.linalg.norm(i.p0 + np.outer(t, i.velocity) - own, axis=1).min()
        manoeuvred = np.linalg.norm(i.position(t) - own, axis=1).min()
        assert straight > 4.0 and manoeuvred < i.radius_m, (name, straight, manoeuvred)

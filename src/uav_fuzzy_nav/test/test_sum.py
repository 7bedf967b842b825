"""Sensor uncertainty mitigation (SUM, ``conflict.protected_distance``): the widened separation,
its effect on detection and on the eq. 11 cone, and that it catches the conflicts that noisy
intruder states hide."""
import numpy as np
import pytest

from uav_fuzzy_nav import conflict as cf
from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.perception import detect, detect_reference, scan_angles
from uav_fuzzy_nav.profile import load_profile, with_guidance

AGILE = load_profile("agile")
SIGMA_P, SIGMA_V = 0.25, 0.1
SUM = with_guidance(AGILE, sum_z=2.0, sum_position_sigma_m=SIGMA_P, sum_velocity_sigma_m_s=SIGMA_V)


def test_protected_distance_is_d_m_plus_z_sigma_p_plus_z_sigma_v_tau_clipped_to_the_look_ahead():
    tau = np.array([-3.0, 0.0, 4.0, 10.0, 25.0, np.inf])
    d = cf.protected_distance(3.0, tau, 10.0, 0.5, 0.2)
    np.testing.assert_allclose(d, [3.5, 3.5, 4.3, 5.5, 5.5, 5.5])
    np.testing.assert_array_equal(cf.protected_distance(3.0, tau, 10.0), 3.0)  # off: eq. 10's d_m
    assert SUM.guidance.sum_widening == pytest.approx((0.5, 0.2))
    assert AGILE.guidance.sum_widening == (0.0, 0.0)  # off unless a profile says so


def test_the_profile_rejects_a_negative_uncertainty(tmp_path):
    from uav_fuzzy_nav.profile import load_profile as load
    bad = tmp_path / "p.yaml"
    bad.write_text("base: agile\nguidance:\n  sum_position_sigma_m: -1.0\n")
    with pytest.raises(ConfigError, match="sum_position_sigma_m"):
        load(str(bad))


def head_on(offset_m: np.ndarray, range_m: float = 20.0):
    """Own-ship at the origin eastbound at 1.5 m/s; intruders westbound at 1 m/s, ``range_m``
    ahead and ``offset_m`` to the side: the miss d_c is the offset, tau = range / 2.5 m/s."""
    n = len(offset_m)
    ip = np.stack([np.full(n, range_m), offset_m], axis=-1)[None]
    iv = np.tile([-1.0, 0.0], (1, n, 1))
    angles = scan_angles(AGILE.sensing)
    return (np.zeros((1, 2)), np.array([[1.5, 0.0]]), np.zeros(1), np.full((1, len(angles)), np.inf), angles, ip, iv)


@pytest.mark.parametrize("engine", [detect, detect_reference])
def test_sum_flags_the_intruder_whose_miss_lies_within_the_uncertainty_and_widens_the_cone(engine):
    # tau = 8 s: d_m = 3 + 2 * 0.25 + 2 * 0.1 * 8 = 5.1 m
    offsets = np.array([2.5, 4.0, 6.0])
    plain = engine(*head_on(offsets), AGILE.sensing, AGILE.guidance)
    mitigated = engine(*head_on(offsets), SUM.sensing, SUM.guidance)
    assert mitigated.intruder_metrics.tau_s[0] == pytest.approx([8.0] * 3)
    assert plain.intruder_metrics.conflict[0].tolist() == [True, False, False]
    assert mitigated.intruder_metrics.conflict[0].tolist() == [True, True, False]
    # eq. 11: the cone of the wider circle asks for a larger turn on either side
    for name in ("heading_cw_rad", "heading_acw_rad"):
        turn = lambda det: np.abs(cf.wrap_angle(getattr(det.intruder_resolution, name)[0, 0]))  # noqa: E731
        assert turn(mitigated) > turn(plain) + np.radians(3.0), name


def test_sum_catches_the_conflicts_that_noisy_intruder_states_hide():
    """A true miss of 2.9 m (inside d_m = 3 m) perceived through Gaussian noise of SIGMA_P and
    SIGMA_V per axis: eq. 10 alone misses it about half the time; with z = 2 SUM misses it in
    at most a few per cent (the perceived miss is off by about sqrt(sigma_p^2 + (sigma_v tau)^2)
    <= sigma_p + sigma_v tau)."""
    rng = np.random.default_rng(3)
    n = 2000
    args = list(head_on(np.full(n, 2.9)))
    args[5] = args[5] + rng.normal(0.0, SIGMA_P, args[5].shape)
    args[6] = args[6] + rng.normal(0.0, SIGMA_V, args[6].shape)
    missed_plain = 1.0 - detect(*args, AGILE.sensing, AGILE.guidance).intruder_metrics.conflict.mean()
    missed_sum = 1.0 - detect(*args, SUM.sensing, SUM.guidance).intruder_metrics.conflict.mean()
    assert missed_plain > 0.3
    assert missed_sum < 0.03


def test_fuzzy_manoeuvre_keeps_the_sensors_uncertainty_over_its_tuned_guidance():
    from uav_fuzzy_nav.resolution import make_controller
    g = make_controller("fuzzy_manoeuvre", SUM).profile.guidance
    assert g.intruder_resolution == "manoeuvre"  # the tuned guidance
    assert (g.sum_z, g.sum_position_sigma_m, g.sum_velocity_sigma_m_s) == (2.0, SIGMA_P, SIGMA_V)

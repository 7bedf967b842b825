"""Encounter sets whose intruders manoeuvre near their CPA (``generate(manoeuvring=True)``,
``montecarlo --manoeuvring``): the draws, the saved form, and the runners flying the true track."""
import json

import numpy as np
import pytest
import yaml

from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_sim.evaluation import classification
from uav_fuzzy_sim.evaluation import encounters as enc
from uav_fuzzy_sim.evaluation import manoeuvring as man
from uav_fuzzy_sim.evaluation import montecarlo as mc
from uav_fuzzy_sim.sim.faults import SensorFaults

AGILE = load_profile("agile")


def test_manoeuvres_are_drawn_beside_the_same_encounters_within_their_limits():
    plain, es = enc.generate(300, 9, AGILE, intruders=2), enc.generate(300, 9, AGILE, intruders=2, manoeuvring=True)
    assert plain.manoeuvres is None
    for k in ("angle_deg", "speed_ratio", "miss_m", "t_cpa_s", "intruder_p0", "intruder_v"):
        np.testing.assert_array_equal(getattr(plain, k), getattr(es, k))
    m = es.manoeuvres
    lead = es.t_cpa_s - m.start_s
    assert np.all((lead <= man.MANOEUVRE_LEAD_S[1] + 1e-12) & (m.start_s >= 0))  # near the CPA
    assert np.all((m.duration_s > 0) & (m.duration_s <= man.MANOEUVRE_DURATION_S[1]))
    turn = m.turn_rad_s != 0
    assert np.all(turn != (m.accel_m_s2 != 0)) and 0.3 < turn.mean() < 0.7  # a turn or a speed change
    assert np.all(np.abs(m.turn_rad_s) <= AGILE.vehicle.omega_max_rad_s + 1e-12)
    assert np.all(np.degrees(np.abs(m.turn_rad_s) * m.duration_s) <= man.MAX_TURN_DEG + 1e-9)
    end_speed = es.intruder_speed_m_s + m.accel_m_s2 * m.duration_s
    lo, hi = man.MANOEUVRE_SPEED_FACTOR
    assert np.all((end_speed >= lo * es.intruder_speed_m_s - 1e-9) & (end_speed <= hi * es.intruder_speed_m_s + 1e-9))
    # the true track leaves the straight line after the manoeuvre starts, never before
    t = np.arange(0.0, es.duration_s, 0.5)[:, None, None]
    p, _ = enc.intruder_track(es, t)
    off = np.linalg.norm(p - (es.intruder_p0 + es.intruder_v * t[..., None]), axis=-1)
    assert np.all(off[t <= m.start_s[None]] < 1e-9)
    assert np.median(off[-1]) > 1.0


def test_a_manoeuvring_set_round_trips_and_a_bad_manoeuvre_names_its_key(tmp_path):
    es = enc.generate(10, 4, AGILE, intruders=2, manoeuvring=True)
    path = tmp_path / "set.yaml"
    enc.save(es, path)
    back = enc.load(path)
    for k in ("start_s", "duration_s", "turn_rad_s", "accel_m_s2"):
        np.testing.assert_allclose(getattr(back.manoeuvres, k), getattr(es.manoeuvres, k), rtol=1e-12, atol=1e-12)
    enc.save(enc.generate(3, 4, AGILE), tmp_path / "plain.yaml")
    assert enc.load(tmp_path / "plain.yaml").manoeuvres is None
    doc = yaml.safe_load(path.read_text())
    doc["encounters"][1]["intruders"][0]["manoeuvre"] = {"start_s": 3.0, "duration_s": 2.0, "turn_deg_s": 5.0,
                                                          "accel_m_s2": 0.1}
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match=r"encounters\[1\]\.intruders\[0\]\.manoeuvre: give turn_deg_s"):
        enc.load(path)
    doc["encounters"][1]["intruders"][0]["manoeuvre"] = {"start_s": 3.0, "duration_s": 100.0, "accel_m_s2": -1.0}
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match=r"intruders\[0\]\.manoeuvre: the speed change ends at"):
        enc.load(path)


def test_the_runner_measures_the_true_track_and_both_engines_fly_it_alike():
    """``none`` flies straight: its minimum separation is the closed-form one between its line
    and the manoeuvring track at every step (not the straight-line miss), which the
    classification's unmitigated separation also gives; the cascade's compiled stages and the
    numpy reference fly the same encounters."""
    es = enc.generate(24, 6, AGILE, manoeuvring=True)
    none = mc.run_set(es, "none", AGILE, progress=False)
    t = np.arange(int(round(es.duration_s / AGILE.vehicle.dt_s)))[:, None, None] * AGILE.vehicle.dt_s
    own = np.stack([es.own_speed_m_s * t[..., 0], np.zeros_like(t[..., 0])], -1)  # (T, 1, 2)
    truth = np.linalg.norm(enc.intruder_track(es, t)[0] - own[:, :, None, :], axis=-1).min(axis=(0, 2))
    np.testing.assert_allclose(none["min_sep_m"], truth, rtol=0, atol=1e-9)
    assert np.mean(np.abs(truth - np.abs(es.miss_m[:, 0])) > 0.5) > 0.3  # the manoeuvres changed the encounters
    cls = classification.classify(es, AGILE, 0.5)
    np.testing.assert_allclose(cls["unmitigated_min_sep_m"], truth, rtol=0, atol=1e-9)
    compiled = mc.run_set(es, "fuzzy", AGILE, progress=False)
    reference = mc.run_set(es, "fuzzy", AGILE, progress=False, engine="reference")
    np.testing.assert_allclose(compiled["min_sep_m"], reference["min_sep_m"], rtol=0, atol=1e-6)


def test_manoeuvring_intruders_cannot_also_be_equipped(tmp_path):
    es = enc.generate(4, 6, AGILE, manoeuvring=True)
    with pytest.raises(ValueError, match="cannot also be equipped"):
        mc.run_chunk(es, "fuzzy", AGILE, SensorFaults(), 0, intruder_controller="fuzzy")
    code = mc.main(["--generate", "4", "--manoeuvring", "--intruder-controller", "fuzzy", "--controller", "fuzzy",
                    "--no-plot", "--quiet", "--out", str(tmp_path)])
    assert code == 2


def test_the_command_flies_a_manoeuvring_set_and_says_so(tmp_path):
    code = mc.main(["--generate", "12", "--seed", "3", "--manoeuvring", "--controller", "fuzzy_manoeuvre", "--no-plot",
                    "--quiet", "--out", str(tmp_path)])
    assert code == 0
    report = json.loads((tmp_path / "montecarlo.json").read_text())
    assert report["manoeuvring_intruders"] is True and report["cluster"] is None
    assert "Every intruder flies one manoeuvre" in (tmp_path / "report.md").read_text()

"""Alerting performance on unmitigated tracks (evaluation.alert_performance): a head-on pair's
lead times by hand, what exact straight-line prediction implies (no nuisance, no flip), what
noise and manoeuvres change, weights, and the command."""
import dataclasses
import json
import math

import numpy as np
import pytest

from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_sim.evaluation import alert_performance as ap
from uav_fuzzy_sim.evaluation import encounters as enc

AGILE, PAPER = load_profile("agile"), load_profile("paper")


def head_on(profile, range0_m=40.0, speed_m_s=2.0):
    """One encounter: the intruder dead ahead at ``range0_m``, flying at us (miss 0)."""
    es = enc.generate(1, 3, profile)
    v_u = es.own_speed_m_s
    return dataclasses.replace(es, intruder_p0=np.array([[[range0_m, 0.0]]]),
                               intruder_v=np.array([[[-speed_m_s, 0.0]]]),
                               t_cpa_s=np.array([[range0_m / (v_u + speed_m_s)]]), miss_m=np.zeros((1, 1)),
                               angle_deg=np.full((1, 1), 180.0))


@pytest.mark.parametrize("profile", [AGILE, PAPER], ids=["agile", "paper"])
def test_the_needed_time_is_the_one_the_profiles_warning_threshold_was_derived_from(profile):
    warning_tau = ap.al.AlertVolumes.of_profile(profile).tau_s[2]
    assert ap.manoeuvre_time_s(profile) == pytest.approx(warning_tau, abs=0.05)


def test_a_head_on_pair_is_alerted_at_first_sight_with_the_lead_the_sensing_range_leaves():
    es = head_on(AGILE)
    closing = es.own_speed_m_s + 2.0
    tl = ap.timeline(es, AGILE)
    dt = AGILE.vehicle.dt_s
    wc = ap.well_clear_m(AGILE)
    assert tl.t_seen_s[0, 0] == pytest.approx((40.0 - AGILE.sensing.range_m) / closing, abs=dt)
    assert (40.0 - wc) / closing < tl.t_lowc_s[0, 0] <= (40.0 - wc) / closing + dt + 1e-9  # first step inside
    assert tl.min_range_m[0, 0] < 2 * closing * dt
    # d_c = 0 and tau = 2.5 s < the warning's 2.9 s at first sight: every level at once
    assert np.all(tl.t_first_s[0, 0] == tl.t_seen_s[0, 0])
    lead = tl.t_lowc_s[0, 0] - tl.t_first_before_s[0, 0]
    assert lead == pytest.approx([(AGILE.sensing.range_m - wc) / closing] * 3, abs=2 * dt)
    s = ap.summarize(tl, AGILE)
    assert s["missed_rate"] == 0.0 and s["late_rate"] == 1.0  # 1.75 s against the 2.89 s needed
    assert s["flip_rate"] == 0.0 and np.all(tl.raises[0, 0] == 1)


def test_an_intruder_never_seen_before_the_loss_is_a_missed_alert_of_the_sensor():
    es = head_on(AGILE)
    es = dataclasses.replace(es, intruder_p0=-es.intruder_p0, intruder_v=np.array([[[3.0, 0.0]]]),
                             t_cpa_s=np.array([[40.0 / (3.0 - es.own_speed_m_s)]]), angle_deg=np.zeros((1, 1)))  # overtaking from dead astern, outside the field of regard
    s = ap.summarize(ap.timeline(es, AGILE), AGILE)
    assert s["lowc_pairs"] == 1 and s["missed_rate"] == 1.0 and s["missed_unseen_rate"] == 1.0


def test_exact_straight_line_prediction_gives_no_nuisance_and_no_flip_and_noise_gives_both():
    es = enc.generate(400, 11, AGILE, miss_m=ap.WIDE_MISS_M)
    clean = ap.summarize(ap.timeline(es, AGILE), AGILE)
    noisy = ap.summarize(ap.timeline(es, AGILE, 0.25, 0.25, seed=1), AGILE)
    assert 0 < clean["lowc_pairs"] < 400
    # an alert says d_c < d_m = well clear with the CPA ahead: on a straight line the loss follows
    assert clean["nuisance_rate"] == 0.0 and clean["flip_rate"] == 0.0
    assert noisy["nuisance_rate"] > 0.05 and noisy["flip_rate"] > 0.02
    assert noisy["lowc_pairs"] == clean["lowc_pairs"]  # losses are the truth's, not the sensor's
    for s in (clean, noisy):
        assert s["missed_unseen_rate"] <= s["missed_rate"]
        assert s["late_rate"] + s["timely_rate"] + s["missed_rate"] == pytest.approx(1.0)


def test_sum_alerts_earlier_and_more_often_under_noise():
    """SUM's widened alert volumes, told the noise: fewer late alerts and longer leads, more
    nuisances (the trade the widening makes)."""
    es = enc.generate(400, 11, AGILE, miss_m=ap.WIDE_MISS_M)
    g = dataclasses.replace(AGILE.guidance, sum_z=2.0, sum_position_sigma_m=0.25, sum_velocity_sigma_m_s=0.25)
    with_sum = dataclasses.replace(AGILE, guidance=g)
    off = ap.summarize(ap.timeline(es, AGILE, 0.25, 0.25, seed=1), AGILE)
    on = ap.summarize(ap.timeline(es, with_sum, 0.25, 0.25, seed=1), with_sum)
    assert on["lowc_pairs"] == off["lowc_pairs"]
    assert on["late_rate"] <= off["late_rate"] and on["nuisance_rate"] > off["nuisance_rate"]
    assert on["lead_s"]["CORRECTIVE"]["quantiles"]["p50"] >= off["lead_s"]["CORRECTIVE"]["quantiles"]["p50"]


def test_manoeuvring_intruders_turn_some_alerts_into_nuisances():
    es = enc.generate(300, 5, AGILE, manoeuvring=True)
    s = ap.summarize(ap.timeline(es, AGILE), AGILE)
    assert s["lowc_pairs"] < 300 and s["nuisance_rate"] > 0.0


def test_weights_carry_through_every_rate():
    es = enc.generate(200, 13, AGILE, miss_m=ap.WIDE_MISS_M)
    tl = ap.timeline(es, AGILE, 0.25, 0.25, seed=2)
    keep = np.arange(200) % 3 == 0
    weighted = ap.summarize(tl, AGILE, np.where(keep, 2.0, 0.0))
    sub = ap.summarize(ap.AlertTimeline(*(getattr(tl, f)[keep] for f in ap.AlertTimeline.__dataclass_fields__)), AGILE)
    for key in ("lowc_rate", "missed_rate", "late_rate", "nuisance_rate", "flip_rate"):
        assert weighted[key] == pytest.approx(sub[key]) or (math.isnan(weighted[key]) and math.isnan(sub[key])), key
    assert weighted["lead_s"]["CORRECTIVE"]["quantiles"] == pytest.approx(sub["lead_s"]["CORRECTIVE"]["quantiles"])


def test_blocks_give_the_same_timeline():
    es = enc.generate(50, 17, AGILE, intruders=2)
    a, b = ap.timeline(es, AGILE, 0.1, 0.1, seed=4), ap.timeline(es, AGILE, 0.1, 0.1, seed=4, block=50)
    for f in ap.AlertTimeline.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_the_command_writes_the_table_and_refuses_bad_arguments(tmp_path, capsys):
    assert ap.main(["--generate", "20", "--profile", "agile", "--sigma", "0", "0.2", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "alerting.json").read_text())["rows"]
    assert [(r["set"], r["sigma"]) for r in rows] == [("straight", 0.0), ("straight", 0.2), ("wide", 0.0), ("wide", 0.2)]
    assert "| agile | wide | 0.2 | off |" in (tmp_path / "alerting.md").read_text()
    assert ap.main(["--generate", "20", "--profile", "agile", "--sigma", "0", "0.2", "--sum-z", "2", "--out",
                    str(tmp_path / "sum")]) == 0
    rows = json.loads((tmp_path / "sum" / "alerting.json").read_text())["rows"]
    assert [(r["set"], r["sigma"], r["sum_z"]) for r in rows if r["set"] == "wide"] == [
        ("wide", 0.0, 0.0), ("wide", 0.2, 0.0), ("wide", 0.2, 2.0)]
    for bad, flag in ((["--generate", "0"], "--generate"), (["--sigma", "-1"], "--sigma"),
                      (["--profile", "no_such_profile"], "no_such_profile"), (["--encounters", "/no/file"], "--encounters"), (["--sum-z", "-1"], "--sum-z")):
        assert ap.main([*bad, "--out", str(tmp_path / "bad")]) == 2
        assert flag in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
    (tmp_path / "a_file").write_text("")
    assert ap.main(["--generate", "5", "--profile", "agile", "--out", str(tmp_path / "a_file")]) == 2
    assert "--out" in capsys.readouterr().err

"""Importance weights through every rate, on sets whose answer is known: a weight k is the
encounter counted k times, a weight 0 is the encounter left out, and an importance-sampled miss
distance gives back the uniform draw's rates."""
import json

import numpy as np
import pytest

from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_sim.evaluation import encounters as enc
from uav_fuzzy_sim.evaluation import montecarlo as mc
from uav_fuzzy_sim.evaluation.montecarlo.scoring import by_angle, summarize
from uav_fuzzy_sim.evaluation.statistics import bootstrap_ratio, effective_sample_size, rate

AGILE = load_profile("agile")
RATES = ("p_los", "p_nmac", "p_lowc", "p_static_collision", "risk_ratio", "lowc_ratio", "risk_ratio_resolvable",
         "alert_rate", "alert_rate_no_conflict", "path_overhead_pct")


def synthetic(es: enc.EncounterSet, seed: int):
    """Per-encounter results and classification of the shape the engine returns, drawn so that
    every rate has events: (controller's, unequipped reference's, classification)."""
    rng = np.random.default_rng(seed)
    n = len(es)
    ref = {"min_sep_m": np.abs(es.miss_m[:, 0]) + rng.uniform(0, 0.1, n)}
    res = {"min_sep_m": ref["min_sep_m"] + rng.uniform(-0.5, 2.0, n).clip(-ref["min_sep_m"] + 0.01),
           "min_static_m": rng.uniform(-0.2, 3.0, n), "alerted": rng.random(n) < 0.6,
           "path_m": rng.uniform(40, 60, n), "progress_m": np.full(n, 40.0), "rejoin_s": rng.uniform(1, 9, n)}
    cls = {"resolvable": rng.random(n) < 0.8, "unmitigated_min_sep_m": np.abs(es.miss_m[:, 0])}
    return res, ref, cls


def take(d: dict, idx) -> dict:
    return {k: v[idx] for k, v in d.items()}


def test_a_weight_of_k_is_the_encounter_counted_k_times():
    es = enc.generate(120, 4, AGILE)
    res, ref, cls = synthetic(es, 0)
    k = np.random.default_rng(1).integers(0, 4, len(es))
    weighted = summarize(res, ref, cls, enc.EncounterSet(**{**es.__dict__, "weight": k.astype(float)}), AGILE, 0.5)
    idx = np.repeat(np.arange(len(es)), k)
    repeated = summarize(take(res, idx), take(ref, idx), take(cls, idx), es.take(idx), AGILE, 0.5)
    for key in RATES:
        assert weighted[key] == pytest.approx(repeated[key], rel=1e-12), key
    for part in ("by_class", "by_speed_ratio"):
        for name, row in repeated[part].items():
            assert weighted[part][name]["p_los"] == pytest.approx(row["p_los"], rel=1e-12), (part, name)
    for bin_, p in by_angle(take(res, idx), es.take(idx), 1.7).items():
        w = by_angle(res, enc.EncounterSet(**{**es.__dict__, "weight": k.astype(float)}), 1.7)[bin_]
        assert w == pytest.approx(p, rel=1e-12, nan_ok=True), bin_
    assert weighted["weighted"] and "weighted" not in repeated
    assert weighted["effective_encounters"] < len(es)
    lo, hi = weighted["risk_ratio_ci95"]
    assert lo <= weighted["risk_ratio"] <= hi


def test_a_weight_of_zero_leaves_the_encounter_out():
    es = enc.generate(80, 5, AGILE)
    res, ref, cls = synthetic(es, 2)
    keep = np.arange(len(es)) % 3 != 0
    weighted = summarize(res, ref, cls, enc.EncounterSet(**{**es.__dict__, "weight": keep * 2.5}), AGILE, 0.5)
    subset = summarize(take(res, keep), take(ref, keep), take(cls, keep), es.take(keep), AGILE, 0.5)
    for key in RATES:
        assert weighted[key] == pytest.approx(subset[key], rel=1e-12), key


def test_without_weights_the_rates_are_the_plain_means():
    x = np.array([True, False, True, True])
    assert rate(x) == 0.75 and rate(x, np.array([1.0, 3.0, 0.0, 0.0])) == 0.25
    assert np.isnan(rate(np.zeros(0))) and np.isnan(rate(x, np.zeros(4)))
    assert effective_sample_size(None, 7) == 7 and effective_sample_size(np.array([1.0, 1.0, 0.0]), 3) == 2
    num, den = np.r_[np.ones(30), np.zeros(70)], np.r_[np.ones(60), np.zeros(40)]
    assert bootstrap_ratio(num, den) == bootstrap_ratio(num, den, weights=np.ones(100))


def test_an_importance_sampled_miss_gives_back_the_uniform_rates():
    """Misses from N(0, 0.6) truncated to [-2, 2], weighted: the fraction of |miss| below r is
    r / 2 under the uniform draw the set stands for; everything but the miss is the uniform set's."""
    uniform = enc.generate(20000, 3, AGILE)
    es = enc.generate(20000, 3, AGILE, importance_miss_m=0.6)
    for key in ("kind", "angle_deg", "speed_ratio", "t_cpa_s"):
        np.testing.assert_array_equal(getattr(es, key), getattr(uniform, key))
    assert es.weight.mean() == pytest.approx(1.0)
    ess = effective_sample_size(es.weight, len(es))
    assert 1000 < ess < len(es)
    miss = np.abs(es.miss_m[:, 0])
    for r in (0.25, 0.5, 1.0, 1.7):
        truth = r / 2
        assert rate(miss < r, es.weight) == pytest.approx(truth, abs=4 * np.sqrt(truth * (1 - truth) / ess)), r
        assert np.mean(miss < r) > truth  # the close ones were sampled more
    with pytest.raises(ValueError, match="mass"):
        enc.generate(10, 0, AGILE, miss_m=(5.0, 8.0), importance_miss_m=0.5)


def test_weights_round_trip_and_bad_ones_name_the_key(tmp_path):
    es = enc.generate(6, 2, AGILE, importance_miss_m=0.8)
    enc.save(es, tmp_path / "w.yaml")
    back = enc.load(tmp_path / "w.yaml")
    np.testing.assert_array_equal(back.weight, es.weight)
    np.testing.assert_array_equal(back.take(slice(1, 3)).weight, es.weight[1:3])
    enc.save(enc.generate(3, 2, AGILE), tmp_path / "plain.yaml")
    assert enc.load(tmp_path / "plain.yaml").weight is None
    text = (tmp_path / "w.yaml").read_text()
    lines = text.splitlines()
    first = next(i for i, line in enumerate(lines) if "weight:" in line)
    cases = {"one_missing": "\n".join(lines[:first] + lines[first + 1:]),
             "negative": text.replace("weight: ", "weight: -", 1),
             "text": text.replace("weight: ", "weight: heavy #", 1),
             "zero": "\n".join(line.split("weight:")[0] + "weight: 0.0" if "weight:" in line else line
                               for line in lines)}
    expect = {"one_missing": r"encounters\[0\]\.weight: missing", "negative": r"encounters\[0\]\.weight: must be >= 0",
              "text": r"encounters\[0\]\.weight: must be a finite number", "zero": r"weight: all zero"}
    for name, body in cases.items():
        (tmp_path / f"{name}.yaml").write_text(body)
        with pytest.raises(ConfigError, match=rf"{name}\.yaml\.{expect[name]}" if name != "zero" else expect[name]):
            enc.load(tmp_path / f"{name}.yaml")


def test_the_command_weights_its_report(tmp_path, capsys):
    out = tmp_path / "mc"
    assert mc.main(["--generate", "40", "--seed", "3", "--importance-miss", "0.6", "--controller", "fuzzy",
                    "--out", str(out), "--no-plot", "--quiet", "--workers", "1"]) == 0
    report = json.loads((out / "montecarlo.json").read_text())
    assert report["weighted"]
    es = enc.generate(40, 3, AGILE, importance_miss_m=0.6)
    with np.load(out / "agile_per_encounter.npz") as d:
        for name in ("none", "fuzzy"):
            row = report["results"]["agile"][name]
            assert row["p_los"] == pytest.approx(rate(d[f"{name}__min_sep_m"] < AGILE.guidance.r_a_m, es.weight))
            assert row["effective_encounters"] == pytest.approx(effective_sample_size(es.weight, 40))
    assert "Importance-weighted" in (out / "report.md").read_text()
    assert mc.main(["--generate", "5", "--importance-miss", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--importance-miss must be > 0" in capsys.readouterr().err

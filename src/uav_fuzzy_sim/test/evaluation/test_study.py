"""``python -m uav_fuzzy_sim.study`` (issue 13) at tiny sizes: the tuning flies the training sets only,
the test sets are flown once, after it, by every controller; the split is recorded; the written
profile is the chosen guidance and flies the test set to the reported figures; bad flags exit 2."""
import json
import subprocess
import sys

import numpy as np
import pytest

from uav_fuzzy_nav.profile import load_profile, with_cruise_speed
from uav_fuzzy_sim.evaluation import montecarlo as mc
from uav_fuzzy_sim.evaluation import study

#: the module-scoped fixture is shared: every test of this file on one xdist worker

TINY = ["--profile", "agile", "--train-n", "24", "--train-nuisance-n", "12", "--test-n", "24", "--test-nuisance-n",
        "24", "--shaped-n", "12", "--samples", "2", "--refine", "1", "--quiet", "--chunk", "12", "--skip-scenarios"]


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    distributed = pytest.importorskip("dask.distributed")
    out = tmp_path_factory.mktemp("study")
    profiles = out / "profiles"
    profiles.mkdir()
    calls = []
    real_fly = study.fly

    def spy(benches, variants, args):
        calls.append(([b.spec.name for b in benches], sorted(variants)))
        return real_fly(benches, variants, args)

    study.fly = spy
    try:
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                      dashboard_address=None) as cluster:
            code = study.main(TINY + ["--out", str(out), "--write-profiles", str(profiles),
                                      "--scheduler", cluster.scheduler_address])
    finally:
        study.fly = real_fly
    assert code == 0
    return out, profiles, calls


def test_the_tuning_never_flies_a_test_set(tiny_study):
    _, _, calls = tiny_study
    test_names = {"test", "test_nuisance", "test_shaped"}
    first_test = next(i for i, (names, _) in enumerate(calls) if test_names & set(names))
    assert all(not (test_names & set(names)) for names, _ in calls[:first_test])
    assert first_test == len(calls) - 1  # the test sets: one run, after the tuning, every controller
    names, variants = calls[-1]
    assert set(names) == test_names and variants == sorted(study.TEST_CONTROLLERS)


def test_the_split_and_every_controller_are_in_the_report(tiny_study):
    out, _, _ = tiny_study
    report = json.loads((out / "study.json").read_text())
    roles = {s["name"]: (s["role"], s["seed"]) for s in report["sets"]}
    assert {r for r, _ in roles.values()} == {"training", "test"}
    train_seeds = {seed for role, seed in roles.values() if role == "training"}
    test_seeds = {seed for role, seed in roles.values() if role == "test"}
    assert not train_seeds & test_seeds and len(test_seeds) == 3
    rows = report["profiles"]["agile"]["test"]["test"]
    assert set(rows) == set(study.TEST_CONTROLLERS)
    for name, r in rows.items():
        lo, hi = r["p_los_ci95"]
        assert lo <= r["p_los"] <= hi
        if name != "none":
            assert "risk_ratio_resolvable_ci95" in r and "induced_los" in r
    opts = [o["option"] for o in report["profiles"]["agile"]["tuning"]["options"]]
    assert opts == ["fuzzy (paper parameters)"] + [label for label, _ in study.OPTIONS]
    md = (out / "study.md").read_text()
    assert "Test set `test_nuisance`" in md and "Targets" in md and "seed" in md
    # the alerting of each test set's unmitigated tracks (evaluation.alert_performance)
    alerting = report["profiles"]["agile"]["alerting"]
    assert set(alerting) == {name for name, (role, _) in roles.items() if role == "test"}
    assert "Alerting on the unmitigated tracks of test set `test_nuisance`" in md


def test_the_written_profile_is_the_chosen_guidance_and_reproduces_its_test_row(tiny_study):
    out, profiles, _ = tiny_study
    path = profiles / "agile_manoeuvre.yaml"
    text = path.read_text()
    assert "training sets only" in text and "seed 1001" in text  # provenance: the training seeds
    prof = load_profile(str(path))
    report = json.loads((out / "study.json").read_text())
    chosen = report["profiles"]["agile"]["tuning"]["chosen"]
    for key, value in chosen.items():
        assert getattr(prof.guidance, key) == pytest.approx(value, abs=5e-4), key
    # flown again here through montecarlo's own runner: the figure of the report's row
    spec = next(s for s in study.sets(study_args())[1] if s.name == "test")
    es = spec.generate(prof)
    res = mc.run_set(es, "fuzzy_manoeuvre", with_cruise_speed(prof, spec.own_speed_m_s),
                     progress=False)
    p_los = float(np.mean(res["min_sep_m"] < prof.guidance.r_a_m))
    assert p_los == pytest.approx(report["profiles"]["agile"]["test"]["test"]["fuzzy_manoeuvre"]["p_los"], abs=1e-12)


def study_args():
    import argparse
    return argparse.Namespace(train_n=24, train_nuisance_n=12, train_seed=1001, test_n=24, test_nuisance_n=24,
                              shaped_n=12, test_seed=2001)


def test_bad_flags_exit_2_naming_them(tmp_path):
    for args, words in ((["--train-n", "0"], "--train-n"), (["--test-seed", "1001"], "--test-seed"),
                        (["--profile", "nope"], "nope"), (["--write-profiles", str(tmp_path / "x")], "not a directory")):
        proc = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.study", *args, "--out", str(tmp_path / "o")],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, (args, proc.stderr)
        assert words in proc.stderr, (args, proc.stderr)


def test_wilson_interval():
    assert study.wilson(0, 100)[0] == 0.0 and 0.0 < study.wilson(0, 100)[1] < 0.05
    lo, hi = study.wilson(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-3) and hi == pytest.approx(0.5962, abs=1e-3)


def test_the_scenario_check_flies_each_scenario_with_its_own_overrides():
    """No changes: the chosen column equals the base one, and agile meets all six (as make demo);
    scenario 5's slow cruise (its own override) is kept under a guidance change."""
    base = load_profile("agile")
    rows = study.scenario_check(base, {})
    assert [r["scenario"] for r in rows][:1] == ["s1_straight"] and len(rows) == 6
    assert all(r["base"] == r["chosen"] and not r["base"]["missed"] for r in rows)


def test_fuzzy_manoeuvre_flies_as_an_equipped_intruder_with_its_own_speed_range():
    """An equipped intruder's stack has its own v_max (encounters.intruder_stack): the tuned
    guidance still applies (same turn rate, lags and sensor)."""
    from uav_fuzzy_sim.evaluation import encounters as enc
    prof = load_profile("agile")
    es = enc.generate(3, 4, prof)
    es = enc.EncounterSet(**{**es.__dict__, "duration_s": 6.0})
    res = mc.run_set(es, "fuzzy_manoeuvre", prof, intruder_controller="fuzzy_manoeuvre", progress=False)
    assert np.isfinite(res["min_sep_m"]).all()

"""Encounter generation, classification, fault model, baselines and the Monte Carlo runner."""
import json

import numpy as np
import pytest

from uav_fuzzy_nav import conflict as cf
from uav_fuzzy_nav.resolution import CONTROLLERS, make_controller
from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.guidance import GuidanceState
from uav_fuzzy_nav.perception import detect, scan_angles
from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_sim.evaluation import classification
from uav_fuzzy_sim.evaluation import encounters as enc
from uav_fuzzy_sim.evaluation import montecarlo as mc
from uav_fuzzy_sim.sim.faults import FaultInjector, SensorFaults

AGILE = load_profile("agile")


def test_generated_encounters_have_the_requested_unmitigated_cpa():
    es = enc.generate(200, 3, AGILE)
    v_u = np.array([es.own_speed_m_s, 0.0])
    for e in range(0, 200, 7):
        p0, va = es.intruder_p0[e, 0], es.intruder_v[e, 0]
        m = cf.conflict_metrics(np.zeros(2), v_u, p0, va, 3.0, 100.0)
        assert m.d_c_m == pytest.approx(abs(es.miss_m[e, 0]), abs=1e-9)
        assert m.tau_s == pytest.approx(es.t_cpa_s[e, 0], abs=1e-9)
        rel = (es.angle_deg[e, 0] - 0.0) % 360
        assert np.degrees(np.arctan2(va[1], va[0])) % 360 == pytest.approx(rel, abs=1e-9)
        assert np.hypot(*va) == pytest.approx(es.speed_ratio[e, 0] * es.own_speed_m_s)
    assert set(es.kind) == set(enc.CLASSES)


def test_encounter_set_round_trips_through_yaml_and_bad_files_name_the_key(tmp_path):
    es = enc.generate(12, 5, AGILE, intruders=2, fields=2)
    path = tmp_path / "set.yaml"
    enc.save(es, path)
    back = enc.load(path)
    np.testing.assert_allclose(back.intruder_p0, es.intruder_p0, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(back.field, es.field)
    assert [p.name for p in back.fields[1]] == [p.name for p in es.fields[1]]
    text = path.read_text().replace("miss_m:", "mis_m:", 1)
    (tmp_path / "bad.yaml").write_text(text)
    with pytest.raises(ConfigError, match=r"bad.yaml.encounters\[0\].intruders\[0\].miss_m: missing"):
        enc.load(tmp_path / "bad.yaml")
    (tmp_path / "kind.yaml").write_text(path.read_text().replace("kind: ", "kind: x", 1))
    with pytest.raises(ConfigError, match=r"encounters\[0\].kind"):
        enc.load(tmp_path / "kind.yaml")


def test_classification_separates_resolvable_from_hopeless_encounters():
    # head-on, seen 20 s ahead: resolvable; overtaken from straight behind, miss 0: not seen
    # until it is inside the 90 deg blind sector's edge -> too late at this closing speed
    p0, va = enc.intruder_states(np.array([[180.0], [0.0]]), np.array([[1.0], [1.5]]), np.array([[0.0], [0.0]]),
                                 np.array([[20.0], [20.0]]), 2.0)
    es = enc.EncounterSet(0, 2.0, 30.0, np.array(["head_on", "overtaking"]), np.array([[180.0], [0.0]]),
                          np.array([[1.0], [1.5]]), np.zeros((2, 1)), np.full((2, 1), 20.0), p0, va, np.full(2, -1))
    cls = classification.classify(es, AGILE, 0.5)
    assert cls["resolvable"][0] and not cls["resolvable"][1]
    assert cls["t_seen_s"][1] >= 19.9  # in view only at the collision itself
    assert cls["unmitigated_min_sep_m"][0] < 1e-6
    assert cls["t_seen_s"][0] < 20.0 - 10.0 / 4.0 + 0.1  # inside 10 m at a 4 m/s closing speed


@pytest.mark.parametrize("kind", ["two intruders", "manoeuvring"])
def test_the_compiled_classification_is_the_reference(kind):
    """The kernel's search (one manoeuvre at a time, abandoned at its first step inside the
    threshold, stopped at the first that resolves) finds the reference's first resolving one."""
    es = (enc.generate(40, 11, AGILE, intruders=2) if kind == "two intruders"
          else enc.generate(40, 6, AGILE, manoeuvring=True))
    threshold_m = 4.0  # some encounters resolvable, some not (at the NMAC 0.5 m all are)
    ref = classification.classify(es, AGILE, threshold_m, block=16, engine="reference")
    fast = classification.classify(es, AGILE, threshold_m, block=16)
    np.testing.assert_array_equal(fast["resolving_manoeuvre"], ref["resolving_manoeuvre"])
    np.testing.assert_array_equal(fast["t_seen_s"], ref["t_seen_s"])
    np.testing.assert_array_equal(fast["resolvable"], ref["resolvable"])
    assert 0 < ref["resolvable"].sum() < len(es)  # both labels occur
    assert len(set(ref["resolving_manoeuvre"][ref["resolvable"]])) > 2  # not only the first manoeuvres resolve
    straight = ref["unmitigated_min_sep_m"] >= threshold_m  # straight at cruise is the family's first manoeuvre
    np.testing.assert_array_equal(ref["resolving_manoeuvre"][straight], 0)
    with pytest.raises(ValueError, match="reference"):
        classification.classify(es, AGILE, 0.5, engine="numpy")


def test_fault_injector_noise_drop_delay():
    ranges = np.full((3, 5), 5.0)
    ranges[:, 0] = np.inf
    p, v = np.zeros((3, 1, 2)), np.ones((3, 1, 2))
    inj = FaultInjector(SensorFaults(range_sigma_m=0.5, intruder_pos_sigma_m=0.5), 1, 10.0)
    r2, p2, v2 = inj(ranges, p, v)
    assert np.isinf(r2[:, 0]).all() and not np.allclose(r2[:, 1:], 5.0) and not np.allclose(p2, 0.0)
    np.testing.assert_array_equal(v2, v)
    delay = FaultInjector(SensorFaults(delay_steps=2), 1, 10.0)
    seen = [delay(ranges, p + k, v)[1][0, 0, 0] for k in range(5)]
    assert seen == [0, 0, 0, 1, 2]
    drop = FaultInjector(SensorFaults(drop_rate=1.0), 1, 10.0)
    assert [drop(ranges, p + k, v)[1][0, 0, 0] for k in range(3)] == [0, 0, 0]
    with pytest.raises(ValueError, match="drop_rate"):
        SensorFaults(drop_rate=1.5)
    with pytest.raises(ValueError, match="range_sigma_m"):
        SensorFaults(range_sigma_m=float("nan"))


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_controller_commands_finite_values_within_limits(name):
    rng = np.random.default_rng(7)
    B, N = 16, 3
    angles = scan_angles(AGILE.sensing)
    ranges = np.where(rng.random((B, len(angles))) < 0.2, rng.uniform(0.3, 10, (B, len(angles))), np.inf)
    pos, psi = rng.uniform(-5, 5, (B, 2)), rng.uniform(-np.pi, np.pi, B)
    v = rng.uniform(1.0, 2.0, B)
    vel = v[:, None] * np.stack([np.cos(psi), np.sin(psi)], -1)
    ip, iv = pos[:, None, :] + rng.uniform(-9, 9, (B, N, 2)), rng.uniform(-2, 2, (B, N, 2))
    det = detect(pos, vel, psi, ranges, angles, ip, iv, AGILE.sensing, AGILE.guidance)
    ctrl = make_controller(name, AGILE)
    if hasattr(ctrl, "observe_scan"):
        ctrl.observe_scan(ranges)
    cmd, _ = ctrl.step(det, pos, psi, v, np.zeros(B), pos + [20.0, 0.0], np.zeros(B, bool), GuidanceState.start(B, N))
    lim = AGILE.vehicle
    assert np.all(np.isfinite(cmd.v_m_s)) and np.all(np.isfinite(cmd.omega_rad_s))
    assert np.all((cmd.v_m_s >= lim.v_min_m_s) & (cmd.v_m_s <= lim.v_max_m_s))
    assert np.all(np.abs(cmd.omega_rad_s) <= lim.omega_max_rad_s + 1e-12)


def test_unknown_controller_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown controller 'x'.*fuzzy"):
        make_controller("x", AGILE)


def test_batched_chunks_equal_one_encounter_at_a_time_and_workers_agree():
    es = enc.generate(6, 11, AGILE)
    prof = AGILE
    es = mc._subset(es, np.arange(6))
    es = enc.EncounterSet(**{**es.__dict__, "duration_s": 8.0})  # short: the intruders are still closing
    batched = mc.run_set(es, "fuzzy", prof, chunk=6, progress=False)
    singles = mc.run_set(es, "fuzzy", prof, chunk=1, progress=False)
    pooled = mc.run_set(es, "fuzzy", prof, chunk=3, workers=2, progress=False)
    for k in mc.PER_ENCOUNTER:
        np.testing.assert_array_equal(batched[k], singles[k], err_msg=k)
        np.testing.assert_array_equal(batched[k], pooled[k], err_msg=k)


def test_dask_local_cluster_gives_the_same_results():
    distributed = pytest.importorskip("dask.distributed")
    es = enc.generate(4, 2, AGILE)
    es = enc.EncounterSet(**{**es.__dict__, "duration_s": 3.0})
    local = mc.run_set(es, "geometric", AGILE, chunk=2, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as c:
        remote = mc.run_set(es, "geometric", AGILE, chunk=2, scheduler=c.scheduler_address, progress=False)
    for k in mc.PER_ENCOUNTER:
        np.testing.assert_array_equal(local[k], remote[k], err_msg=k)


def test_cli_writes_report_and_refuses_bad_input(tmp_path, capsys):
    out = tmp_path / "mc"
    assert mc.main(["--generate", "6", "--seed", "1", "--out", str(out), "--controller", "fuzzy", "geometric",
                    "--workers", "1", "--quiet", "--no-plot", "--save-encounters", str(tmp_path / "e.yaml"),
                    "--sweep", "drop", "delay", "--sweep-n", "3", "--sweep-controllers", "fuzzy"]) == 0
    report = json.loads((out / "montecarlo.json").read_text())
    rows = report["results"]["agile"]
    assert set(rows) == {"none", "fuzzy", "geometric"}
    for m in rows.values():
        assert 0.0 <= m["p_nmac"] <= m["p_los"] <= m["p_lowc"] <= 1.0  # NMAC inside LoS inside LoWC
    assert "lowc_ratio" in rows["fuzzy"] and len(rows["fuzzy"]["lowc_ratio_ci95"]) == 2 and "lowc_ratio" not in rows["none"]
    assert "risk_ratio" in rows["fuzzy"] and "risk_ratio" not in rows["none"]
    assert report["sweeps"]["agile/drop"]["levels"][0] == 0.0 and report["sweeps"]["agile/delay"]["levels"] == [0, 2, 5, 10]
    # level 0 of every sweep is the fault-free run
    assert report["sweeps"]["agile/drop"]["p_los"]["fuzzy"][0] == report["sweeps"]["agile/delay"]["p_los"]["fuzzy"][0]
    assert "| fuzzy |" in (out / "report.md").read_text()
    # the alerting along the unmitigated tracks (evaluation.alert_performance), in the report too
    alerting = report["alerting"]["agile"]
    assert alerting["pairs"] == 6 and set(alerting["lead_s"]) == {"PREVENTIVE", "CORRECTIVE", "WARNING"}
    assert "Alerting on the unmitigated tracks" in (out / "report.md").read_text()
    # the saved set reruns to the same numbers
    assert mc.main(["--encounters", str(tmp_path / "e.yaml"), "--out", str(tmp_path / "again"), "--controller",
                    "fuzzy", "--workers", "1", "--quiet", "--no-plot"]) == 0
    again = json.loads((tmp_path / "again" / "montecarlo.json").read_text())["results"]["agile"]["fuzzy"]
    assert again["p_los"] == rows["fuzzy"]["p_los"] and again["min_separation_m"] == rows["fuzzy"]["min_separation_m"]
    capsys.readouterr()
    assert mc.main(["--generate", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--generate must be >= 1" in capsys.readouterr().err
    (tmp_path / "broken.yaml").write_text("encounters: []\n")
    assert mc.main(["--encounters", str(tmp_path / "broken.yaml"), "--out", str(tmp_path / "x")]) == 2
    assert "broken.yaml.encounters" in capsys.readouterr().err
    assert mc.main(["--generate", "3", "--profile", "nope", "--out", str(tmp_path / "x")]) == 2


def test_tuned_variant_resolves_better_than_nothing_and_is_configurable(tmp_path):
    es = enc.generate(24, 9, AGILE)
    none = mc.run_set(es, "none", AGILE, chunk=24, progress=False)["min_sep_m"]
    tuned = mc.run_set(es, "fuzzy_tuned", AGILE, chunk=24, progress=False)["min_sep_m"]
    assert (tuned < AGILE.guidance.r_a_m).sum() < (none < AGILE.guidance.r_a_m).sum() / 2
    assert (tuned < 0.5).sum() < (none < 0.5).sum()
    from uav_fuzzy_nav.profile import GuidanceConfig
    with pytest.raises(ValueError, match="intruder_resolution must be one of"):
        GuidanceConfig(intruder_resolution="magic")


def test_encounters_with_static_fields_run_per_field_and_report_static_separation():
    es = enc.generate(6, 4, AGILE, fields=2)
    es = enc.EncounterSet(**{**es.__dict__, "duration_s": 4.0, "field": np.array([0, 1, 0, 1, 0, 1])})
    assert len(mc.chunks(es, 10)) == 2
    res = mc.run_set(es, "fuzzy", AGILE, chunk=10, progress=False)
    assert np.isfinite(res["min_static_m"]).all() and (res["min_static_m"] > 0).all()
    with pytest.raises(ValueError, match="one static field"):
        mc.run_chunk(es, "fuzzy", AGILE, SensorFaults(), 0)


def test_the_agile_tuned_profile_is_the_fuzzy_tuned_controller():
    es = enc.generate(5, 12, AGILE)
    es = enc.EncounterSet(**{**es.__dict__, "duration_s": 6.0})
    tuned = load_profile("agile_tuned")
    a = mc.run_set(es, "fuzzy", tuned, progress=False)
    b = mc.run_set(es, "fuzzy_tuned", AGILE, progress=False)
    for k in mc.PER_ENCOUNTER:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_the_loss_of_well_clear_ratio_counts_separations_below_d_m_against_the_unequipped_run():
    """LoWC below the profile's d_m (3 m): 3 of 8 unequipped encounters, 1 of 8 equipped -> 1/3;
    an encounter between r_a and d_m is a LoWC and not a LoS."""
    from uav_fuzzy_sim.evaluation.montecarlo.scoring import summarize, well_clear_m
    es = enc.generate(8, 2, AGILE)
    assert well_clear_m(AGILE) == AGILE.guidance.d_m_m == 3.0
    blank = {"min_static_m": np.full(8, np.inf), "alerted": np.zeros(8, bool), "path_m": np.ones(8),
             "progress_m": np.ones(8), "rejoin_s": np.full(8, np.nan)}
    ref = {**blank, "min_sep_m": np.array([0.2, 2.0, 2.9, 5, 6, 7, 8, 9.0])}
    own = {**blank, "min_sep_m": np.array([2.5, 3.5, 4.0, 5, 6, 7, 8, 9.0])}
    cls = {"resolvable": np.ones(8, bool), "unmitigated_min_sep_m": ref["min_sep_m"]}
    m = summarize(own, ref, cls, es, AGILE, 0.5)
    assert m["p_lowc"] == 1 / 8 and m["p_los"] == 0.0 and m["lowc_ratio"] == pytest.approx(1 / 3)
    lo, hi = m["lowc_ratio_ci95"]
    assert lo <= 1 / 3 <= hi

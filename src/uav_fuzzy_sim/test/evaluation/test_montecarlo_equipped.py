"""Monte Carlo with equipped intruders: the intruders fly a controller of their own on the same
encounters (``montecarlo --intruder-controller``)."""
import json
from dataclasses import replace

import numpy as np
import pytest

from uav_fuzzy_nav.resolution import CONTROLLERS
from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_sim.evaluation import encounters as enc
from uav_fuzzy_sim.evaluation import montecarlo as mc

AGILE = load_profile("agile")


def _close(a, b):
    """Equal up to rounding (the equipped intruder integrates its straight line step by step)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))
    np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], rtol=0, atol=1e-9)


def test_intruder_vehicle_and_stack_rules():
    lim = AGILE.vehicle
    fast, slow = enc.intruder_vehicle(AGILE, 2.73), enc.intruder_vehicle(AGILE, 0.8)
    assert (fast.v_min_m_s, fast.v_max_m_s) == (lim.v_min_m_s, 2.73)  # cruises at its top speed
    assert (slow.v_min_m_s, slow.v_max_m_s) == (0.8, 0.8)
    assert replace(fast, v_max_m_s=lim.v_max_m_s) == lim  # nothing else changes
    stack = enc.intruder_stack(AGILE, 2.73)
    assert stack.guidance.cruise_speed_m_s == stack.vehicle.v_max_m_s == pytest.approx(2.8)
    assert replace(stack.guidance, cruise_speed_m_s=AGILE.guidance.cruise_speed_m_s) == AGILE.guidance
    assert stack.sensing == AGILE.sensing
    for v in np.random.default_rng(0).uniform(0.3, 3.5, 200):  # never below its vehicle's top speed
        top = enc.intruder_stack(AGILE, v).vehicle.v_max_m_s
        assert v <= top < v + enc.STACK_SPEED_STEP_M_S + 1e-12


def test_equipped_none_intruders_fly_the_straight_line_and_give_the_unequipped_results():
    # two intruders per encounter (each equipped intruder also senses the other), a static field,
    # intruder speeds on both sides of the profile's v_min..v_max
    es = enc.generate(10, 21, AGILE, intruders=2, fields=1, t_cpa_s=(8.0, 12.0))
    speed = es.intruder_speed_m_s
    assert (speed > AGILE.vehicle.v_max_m_s).any() and (speed < AGILE.vehicle.v_max_m_s).any()
    for controller in ("fuzzy", "orca"):  # fuzzy: the fused kernel against closed_loop_step
        ref = mc.run_set(es, controller, AGILE, chunk=10, progress=False)
        eq = mc.run_set(es, controller, AGILE, chunk=10, progress=False, intruder_controller="none")
        for k in mc.PER_ENCOUNTER:
            _close(eq[k], ref[k])
        assert not eq["intruder_alerted"].any()
        assert eq["intruder_max_dev_m"].max() < 1e-9  # the unmitigated straight line, at its speed
    assert (ref["min_sep_m"] < AGILE.guidance.r_a_m).any() or ref["alerted"].any()  # not a vacuous set


def _head_on() -> enc.EncounterSet:
    angle, ratio, miss, t_cpa = (np.array([[x]]) for x in (180.0, 1.0, 0.3, 12.0))
    p0, v = enc.intruder_states(angle, ratio, miss, t_cpa, 2.0)
    return enc.EncounterSet(0, 2.0, 25.0, np.array(["head_on"]), angle, ratio, miss, t_cpa, p0, v, np.full(1, -1))


def test_fuzzy_against_fuzzy_head_on_both_manoeuvre_and_keep_more_separation():
    es = _head_on()
    both = mc.run_set(es, "fuzzy", AGILE, progress=False, intruder_controller="fuzzy")
    one = mc.run_set(es, "fuzzy", AGILE, progress=False, intruder_controller="none")
    assert both["alerted"][0] and both["intruder_alerted"][0]
    assert both["intruder_max_dev_m"][0] >= 1.0  # the intruder really turned (truth)
    assert not one["intruder_alerted"][0] and one["intruder_max_dev_m"][0] < 1e-9
    assert both["min_sep_m"][0] > one["min_sep_m"][0]
    assert both["min_sep_m"][0] >= AGILE.guidance.r_a_m


def test_equipped_chunks_equal_one_encounter_at_a_time_and_on_dask():
    es = enc.generate(5, 4, AGILE)
    es = replace(es, duration_s=14.0)
    batched = mc.run_set(es, "fuzzy", AGILE, chunk=5, progress=False, intruder_controller="orca")
    singles = mc.run_set(es, "fuzzy", AGILE, chunk=1, progress=False, intruder_controller="orca")
    for k in mc.PER_ENCOUNTER + mc.EQUIPPED_PER_ENCOUNTER:
        np.testing.assert_array_equal(batched[k], singles[k], err_msg=k)
    assert batched["intruder_alerted"].any()
    distributed = pytest.importorskip("dask.distributed")
    short = replace(es.take(np.arange(2)), duration_s=3.0)
    local = mc.run_set(short, "geometric", AGILE, chunk=1, progress=False, intruder_controller="fuzzy")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as c:
        remote = mc.run_set(short, "geometric", AGILE, chunk=1, scheduler=c.scheduler_address, progress=False,
                            intruder_controller="fuzzy")
    for k in mc.PER_ENCOUNTER + mc.EQUIPPED_PER_ENCOUNTER:
        np.testing.assert_array_equal(local[k], remote[k], err_msg=k)


def test_per_vehicle_stacks_may_differ_only_in_speeds():
    stacks = [enc.intruder_stack(AGILE, 1.2), enc.intruder_stack(AGILE, 2.6)]
    ctrl = mc.MixedStackStage("none", stacks, np.array([[1.0, 1.0], [1.2, 2.6]]))
    assert len(ctrl.groups) == 2 and ctrl.profile.vehicle.v_max_m_s == pytest.approx(2.6)
    other = replace(stacks[1], sensing=replace(AGILE.sensing, range_m=9.0))
    with pytest.raises(ValueError, match="may differ only"):
        mc.MixedStackStage("none", [stacks[0], other], np.ones((2, 2)))
    with pytest.raises(ValueError, match="v_range_m_s"):
        mc.MixedStackStage("none", stacks, np.ones((2, 3)))


def test_cli_flies_every_row_on_the_same_encounters(tmp_path, monkeypatch):
    seen = {}
    run_jobs = mc.run_jobs

    def spy(jobs, *args, **kw):
        seen.update(jobs)
        return run_jobs(jobs, *args, **kw)

    monkeypatch.setattr(mc.jobs, "run_jobs", spy)
    out = tmp_path / "mc"
    assert mc.main(["--generate", "8", "--seed", "3", "--t-cpa-s", "8", "12", "--out", str(out), "--controller",
                    "fuzzy", "--intruder-controller", "none", "orca", "--equipped-controllers", "fuzzy", "geometric",
                    "--equipped-n", "5", "--workers", "1", "--quiet", "--no-plot",
                    "--save-encounters", str(tmp_path / "e.yaml")]) == 0
    es = enc.generate(8, 3, AGILE, t_cpa_s=(8.0, 12.0))
    equipped = {k: j for k, j in seen.items() if " vs " in k}
    assert set(equipped) == {"fuzzy vs none", "fuzzy vs orca", "geometric vs none", "geometric vs orca",
                             "geometric vs unequipped"}
    for key, job in seen.items():
        n = 5 if key in equipped else 8
        for name in ("intruder_p0", "intruder_v", "kind", "field"):
            np.testing.assert_array_equal(getattr(job.es, name), getattr(es, name)[:n], err_msg=f"{key}: {name}")
        assert job.intruder_controller == (key.split(" vs ")[1] if key in equipped and "unequipped" not in key
                                           else None)
    report = json.loads((out / "montecarlo.json").read_text())
    eq = report["equipped"]["agile"]
    rows = eq["rows"]
    assert eq["encounters"] == 5 and list(rows) == [
        "none vs unequipped", "fuzzy vs unequipped", "fuzzy vs none", "fuzzy vs orca", "geometric vs unequipped",
        "geometric vs none", "geometric vs orca"]
    for own in ("fuzzy", "geometric"):  # equipped-as-none = unequipped, on the same 5 encounters
        for k in ("p_los", "p_nmac", "risk_ratio", "induced_los", "alert_rate"):
            assert rows[f"{own} vs none"][k] == rows[f"{own} vs unequipped"][k], (own, k)
        assert rows[f"{own} vs none"]["intruder_manoeuvre_rate"] == 0.0
    assert 0.0 <= rows["fuzzy vs orca"]["intruder_alert_rate"] <= 1.0
    assert "risk_ratio" not in rows["none vs unequipped"]
    text = (out / "report.md").read_text()
    assert "### Equipped intruders" in text and "| fuzzy vs orca |" in text and "first 5 of the 8" in text
    npz = np.load(out / "agile_per_encounter.npz")
    assert npz["fuzzy_vs_orca__intruder_alerted"].shape == (5,)
    # the saved set records its intruder controllers: rerun without the flag flies the same rows
    assert enc.load(tmp_path / "e.yaml").intruder_controllers == ("none", "orca")
    seen.clear()
    assert mc.main(["--encounters", str(tmp_path / "e.yaml"), "--out", str(tmp_path / "again"), "--controller",
                    "fuzzy", "--equipped-n", "5", "--workers", "1", "--quiet", "--no-plot"]) == 0
    again = json.loads((tmp_path / "again" / "montecarlo.json").read_text())["equipped"]["agile"]["rows"]
    assert again["fuzzy vs orca"]["min_separation_m"] == rows["fuzzy vs orca"]["min_separation_m"]


def test_cli_refuses_an_unknown_intruder_controller_by_name(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        mc.main(["--generate", "3", "--intruder-controller", "fuzzy", "nope", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--intruder-controller" in err and "'nope'" in err
    assert all(name in err for name in CONTROLLERS)  # the choices are CONTROLLERS, whatever it holds
    assert mc.main(["--generate", "3", "--intruder-controller", "none", "--equipped-n", "0",
                    "--out", str(tmp_path / "x")]) == 2
    assert "--equipped-n must be >= 1" in capsys.readouterr().err


def test_a_set_naming_an_unknown_intruder_controller_is_refused_naming_file_and_key(tmp_path, capsys):
    es = replace(enc.generate(3, 1, AGILE), intruder_controllers=("orca",))
    enc.save(es, tmp_path / "set.yaml")
    assert "intruder_controllers:\n- orca" in (tmp_path / "set.yaml").read_text()
    (tmp_path / "bad.yaml").write_text((tmp_path / "set.yaml").read_text().replace("- orca", "- orcaa"))
    with pytest.raises(ConfigError, match=r"bad.yaml.intruder_controllers\[0\]: must be one of .*'orcaa'"):
        enc.load(tmp_path / "bad.yaml")
    (tmp_path / "scalar.yaml").write_text((tmp_path / "set.yaml").read_text().replace(
        "intruder_controllers:\n- orca", "intruder_controllers: orca"))
    with pytest.raises(ConfigError, match=r"scalar.yaml.intruder_controllers: must be a list"):
        enc.load(tmp_path / "scalar.yaml")
    assert mc.main(["--encounters", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "x")]) == 2
    assert "bad.yaml.intruder_controllers[0]" in capsys.readouterr().err
    assert enc.load(tmp_path / "set.yaml").intruder_controllers == ("orca",)
    plain = enc.generate(3, 1, AGILE)
    enc.save(plain, tmp_path / "plain.yaml")
    assert "intruder_controllers" not in (tmp_path / "plain.yaml").read_text()  # older files unchanged
    assert enc.load(tmp_path / "plain.yaml").intruder_controllers == ()

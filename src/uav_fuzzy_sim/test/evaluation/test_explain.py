"""Explaining one encounter (evaluation.explain): the trace flies what the Monte Carlo flew, and the
diagnosis names the cause the facts show."""
import numpy as np
import pytest

from uav_fuzzy_nav.profile import load_profile, with_cruise_speed
from uav_fuzzy_sim.evaluation import encounters as enc
from uav_fuzzy_sim.evaluation import explain
from uav_fuzzy_sim.evaluation.montecarlo import run_set

AGILE = load_profile("agile")


def test_the_trace_flies_the_monte_carlos_encounter():
    es = enc.generate(4, 21, AGILE)
    prof = with_cruise_speed(AGILE, es.own_speed_m_s)
    mc = run_set(es, "fuzzy_manoeuvre", prof, progress=False)["min_sep_m"]
    for i in range(len(es)):
        tr = explain.trace(es, i, "fuzzy_manoeuvre", prof)
        assert tr["sep_m"].min() == pytest.approx(mc[i], abs=1e-9)
        assert set(explain.COLUMNS) == set(tr)


def synthetic(in_view, bearing, sep):
    n = len(in_view)
    return {"t_s": 0.05 * np.arange(n), "sep_m": np.asarray(sep, float), "sensed": np.asarray(in_view),
            "rel_bearing_deg": np.asarray(bearing, float), "mode": np.zeros(n, int)}


def test_the_diagnosis_names_the_blind_sector_the_range_or_the_resolution():
    d = explain.diagnose(synthetic([1, 1, 0, 0], [120, 134.9, 150, 160], [5, 4, 3, 2]), 0, AGILE)
    assert "blind sector" in d.cause and d.last_in_view_s == pytest.approx(0.10) and d.view_changes == 1
    d = explain.diagnose(synthetic([1, 1, 0, 0], [10, 20, 30, 30], [5, 4, 3, 2]), 1, AGILE)
    assert "range" in d.cause
    d = explain.diagnose(synthetic([1, 1, 1, 1], [10, 20, 30, 30], [5, 4, 3, 2]), 2, AGILE)
    assert "in view at the closest approach" in d.cause and d.in_view_at_min
    memory = explain.diagnose({**synthetic([1, 1, 0, 0], [120, 134.9, 150, 160], [5, 4, 3, 2]),
                               "in_play": np.array([1, 1, 1, 0])}, 4, load_profile("agile_manoeuvre"))
    assert "longer than the 60 s memory" in memory.cause
    coasted = explain.diagnose({**synthetic([1, 1, 0, 0], [120, 134.9, 150, 160], [5, 4, 3, 2]),
                                "in_play": np.array([1, 1, 1, 1])}, 5, load_profile("agile_manoeuvre"))
    assert coasted.cause.startswith("remembered")
    d = explain.diagnose(synthetic([0, 0], [0, 0], [5, 4]), 3, AGILE)
    assert d.cause.startswith("never") and d.last_in_view_s == np.inf


def test_the_command_traces_and_refuses_bad_arguments(tmp_path, capsys):
    assert explain.main(["--generate", "3", "--seed", "21", "--index", "1", "--csv", str(tmp_path / "t.csv")]) == 0
    assert "#1: min sep" in capsys.readouterr().out
    assert (tmp_path / "t.csv").read_text().startswith(",".join(explain.COLUMNS))
    assert explain.main(["--generate", "3", "--index", "3"]) == 2
    assert "--index" in capsys.readouterr().err
    assert explain.main(["--study-set", "nope", "--index", "0"]) == 2
    assert "--study-set" in capsys.readouterr().err
    assert explain.main(["--generate", "3", "--seed", "21", "--index", "1", "--csv", str(tmp_path)]) == 2  # a directory
    assert "--csv" in capsys.readouterr().err

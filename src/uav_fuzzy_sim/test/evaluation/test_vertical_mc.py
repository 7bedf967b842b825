"""The Monte Carlo with vertical geometry (evaluation/vertical.py): co-altitude is the planar
stack exactly; intruders far above raise nothing; the cylinder truth is the rule it states."""
import numpy as np

from uav_fuzzy_nav.profile import load_profile
from uav_fuzzy_sim.evaluation import encounters as enc
from uav_fuzzy_sim.evaluation import vertical as vt

AGILE = load_profile("agile")
ES = enc.generate(60, 5, AGILE)


def _fly(geo, controller="fuzzy", vertical=True):
    return vt.fly(ES, geo, controller, AGILE, vertical, 0.5, 1.0, 3.0)


def test_co_altitude_flies_exactly_the_planar_stack():
    level = vt.VerticalGeometry(np.zeros_like(ES.t_cpa_s), np.zeros_like(ES.t_cpa_s))
    a, b = _fly(level, vertical=True), _fly(level, vertical=False)
    assert a["alerted"].any()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_intruders_far_above_raise_no_alert_and_the_planar_stack_alerts_on_them():
    far = vt.VerticalGeometry(np.full(ES.t_cpa_s.shape, AGILE.guidance.h_m_m + 20.0), np.zeros_like(ES.t_cpa_s))
    v, p = _fly(far, vertical=True), _fly(far, vertical=False)
    assert not v["alerted"].any() and p["alerted"].mean() > 0.5
    assert not v["nmac"].any() and not v["los"].any() and v["min_separation_3d_m"].min() >= 30.0


def test_the_report_counts_what_altitude_removed():
    geo = vt.draw_vertical(ES, 6)
    runs = {name: _fly(geo, "none" if name == "unequipped" else "fuzzy", name == "vertical") for name in vt.RUNS}
    rep = vt.summarize(runs)
    removed = rep["altitude_removed_alerts"]["encounters"]
    assert removed == int(np.sum(runs["planar"]["alerted"] & ~runs["vertical"]["alerted"])) > 0
    assert rep["vertical"]["alert_rate"] < rep["planar"]["alert_rate"]
    assert rep["unequipped"]["alert_rate"] == 0.0 and "risk_ratio" in rep["vertical"]
    # the cylinder: an unequipped NMAC needs both distances small at one step
    ref = runs["unequipped"]
    assert (ref["min_separation_3d_m"][ref["nmac"]] < np.hypot(0.5, 1.0)).all()

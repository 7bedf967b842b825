"""One run's figures from the truth of every encounter (``summarize``; the rates themselves in ``evaluation.statistics``)."""
from __future__ import annotations


import numpy as np

from uav_fuzzy_nav.profile import Profile

from ...sim.separation import well_clear_m
from .. import encounters as enc
from ..statistics import bootstrap_ratio, effective_sample_size, induced_los, no_conflict, nuisance_alert_rate, rate

from .engine import MANOEUVRE_M

__all__ = ["summarize", "well_clear_m"]


def summarize(res: dict, ref: dict | None, cls: dict, es: enc.EncounterSet, profile: Profile, nmac_m: float) -> dict:
    """The row of one controller: rates, ratios with 95 % intervals, counts. With importance
    weights (``es.weight``) every rate, ratio and interval is weighted (``statistics``); counts,
    the minimum and the medians stay those of the encounters flown."""
    w = es.weight
    r_a = profile.guidance.r_a_m
    sep = res["min_sep_m"]
    los, nmac, lowc = sep < r_a, sep < nmac_m, sep < well_clear_m(profile)
    out = {"encounters": len(sep), "p_los": rate(los, w), "p_nmac": rate(nmac, w), "p_lowc": rate(lowc, w),
           "min_separation_m": float(sep.min()), "median_min_separation_m": float(np.median(sep))}
    if w is not None:
        out["weighted"] = True
        out["effective_encounters"] = effective_sample_size(w, len(sep))
    if np.isfinite(res["min_static_m"]).any():
        out["p_static_collision"] = rate(res["min_static_m"] <= 0, w)
    if ref is not None:
        ref_nmac = ref["min_sep_m"] < nmac_m
        out["risk_ratio"] = _ratio(nmac, ref_nmac, w)
        out["risk_ratio_ci95"] = list(bootstrap_ratio(nmac.astype(float), ref_nmac.astype(float), weights=w))
        out["induced_los"] = induced_los(sep, ref["min_sep_m"], r_a)
        if w is not None:
            out["induced_los_rate"] = rate((sep < r_a) & (ref["min_sep_m"] >= r_a), w)
        ref_lowc = ref["min_sep_m"] < well_clear_m(profile)
        out["lowc_ratio"] = _ratio(lowc, ref_lowc, w)
        out["lowc_ratio_ci95"] = list(bootstrap_ratio(lowc.astype(float), ref_lowc.astype(float), weights=w))
        rv = cls["resolvable"]
        out["risk_ratio_resolvable"] = _ratio(nmac[rv], ref_nmac[rv], None if w is None else w[rv])
    out["no_conflict_encounters"] = int(no_conflict(cls["unmitigated_min_sep_m"], r_a).sum())
    out["alert_rate_no_conflict"] = nuisance_alert_rate(res["alerted"], cls["unmitigated_min_sep_m"], r_a, w)
    out["alert_rate"] = rate(res["alerted"], w)
    overhead = res["path_m"] / np.maximum(res["progress_m"], 1e-9) - 1.0
    out["path_overhead_pct"] = 100 * rate(overhead, w)
    rej = res["rejoin_s"][res["alerted"]]
    out["rejoin_median_s"] = float(np.nanmedian(rej)) if np.isfinite(rej).any() else float("nan")
    out["never_rejoined"] = int(np.sum(np.isnan(rej)))
    out["alerted"] = int(res["alerted"].sum())
    resolvable = cls["resolvable"]
    out["resolvable_encounters"] = int(resolvable.sum())
    out["nmac_resolvable"] = int(np.sum(nmac & resolvable))
    out["nmac_unresolvable"] = int(np.sum(nmac & ~resolvable))
    sub = lambda x, m: rate(x[m], None if w is None else w[m])  # noqa: E731
    out["by_class"] = {k: {"n": int(np.sum(es.kind == k)), "p_los": sub(los, es.kind == k),
                           "p_nmac": sub(nmac, es.kind == k)} for k in enc.CLASSES if np.any(es.kind == k)}
    slow = es.speed_ratio[:, 0] < 1.0
    out["by_speed_ratio"] = {name: {"n": int(m.sum()), "p_los": sub(los, m), "p_nmac": sub(nmac, m)}
                             for name, m in (("intruder slower", slow), ("intruder faster", ~slow)) if m.any()}
    return out


def _ratio(num: np.ndarray, den: np.ndarray, w: np.ndarray | None) -> float:
    """rate(num) / rate(den) (NaN when no reference encounter has the event)."""
    return rate(num, w) / rate(den, w) if den.any() else float("nan")


def by_angle(res: dict, es: enc.EncounterSet, r_a: float, width_deg: float = 30.0) -> dict:
    a = es.angle_deg[:, 0] % 360.0
    bins = np.arange(0, 360 + width_deg, width_deg)
    which = np.digitize(a, bins) - 1
    los = res["min_sep_m"] < r_a
    w = es.weight
    return {f"{bins[i]:.0f}-{bins[i + 1]:.0f}": rate(los[which == i], None if w is None else w[which == i])
            if np.any(which == i) else float("nan") for i in range(len(bins) - 1)}




def summarize_equipped(res: dict, ref: dict, cls: dict, es: enc.EncounterSet, profile: Profile, nmac_m: float) -> dict:
    """``summarize`` of an equipped run (``min_sep_m``: the own-ship's to its intruders, the
    pair's for one intruder) plus the intruders' side: alert rate (mode left CRUISE), manoeuvre
    rate (true position >= MANOEUVRE_M off the straight line) and the median largest deviation."""
    out = summarize(res, ref, cls, es, profile, nmac_m)
    out["intruder_alert_rate"] = rate(res["intruder_alerted"], es.weight)
    out["intruder_manoeuvre_rate"] = rate(res["intruder_max_dev_m"] >= MANOEUVRE_M, es.weight)
    out["intruder_max_deviation_median_m"] = float(np.median(res["intruder_max_dev_m"]))
    return out

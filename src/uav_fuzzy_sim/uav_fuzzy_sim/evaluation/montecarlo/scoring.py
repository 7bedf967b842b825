"""One run's figures from the truth of every encounter (``summarize``; the rates themselves in ``evaluation.statistics``)."""
from __future__ import annotations


import numpy as np

from uav_fuzzy_nav.profile import Profile

from .. import encounters as enc
from ..statistics import bootstrap_ratio, induced_los, no_conflict, nuisance_alert_rate

from .engine import MANOEUVRE_M

def well_clear_m(profile: Profile) -> float:
    """The well-clear volume of the loss-of-well-clear ratio: a horizontal distance, the
    detector's own protected separation ``d_m`` (eq. 10; 3 m in both profiles), beside NMAC
    (0.5 m) and LoS (r_a, 1.7 m). Planar, with no time (tau_mod) term: a cylinder, not DO-365's
    volume scaled down."""
    return profile.guidance.d_m_m


def summarize(res: dict, ref: dict | None, cls: dict, es: enc.EncounterSet, profile: Profile, nmac_m: float) -> dict:
    r_a = profile.guidance.r_a_m
    sep = res["min_sep_m"]
    los, nmac, lowc = sep < r_a, sep < nmac_m, sep < well_clear_m(profile)
    out = {"encounters": len(sep), "p_los": float(los.mean()), "p_nmac": float(nmac.mean()),
           "p_lowc": float(lowc.mean()),
           "min_separation_m": float(sep.min()), "median_min_separation_m": float(np.median(sep))}
    if np.isfinite(res["min_static_m"]).any():
        out["p_static_collision"] = float((res["min_static_m"] <= 0).mean())
    if ref is not None:
        ref_nmac = ref["min_sep_m"] < nmac_m
        out["risk_ratio"] = float(nmac.mean() / ref_nmac.mean()) if ref_nmac.any() else float("nan")
        out["risk_ratio_ci95"] = list(bootstrap_ratio(nmac.astype(float), ref_nmac.astype(float)))
        out["induced_los"] = induced_los(sep, ref["min_sep_m"], r_a)
        ref_lowc = ref["min_sep_m"] < well_clear_m(profile)
        out["lowc_ratio"] = float(lowc.mean() / ref_lowc.mean()) if ref_lowc.any() else float("nan")
        out["lowc_ratio_ci95"] = list(bootstrap_ratio(lowc.astype(float), ref_lowc.astype(float)))
        rv = cls["resolvable"]
        ref_rv = ref_nmac[rv]
        out["risk_ratio_resolvable"] = float(nmac[rv].mean() / ref_rv.mean()) if ref_rv.any() else float("nan")
    out["no_conflict_encounters"] = int(no_conflict(cls["unmitigated_min_sep_m"], r_a).sum())
    out["alert_rate_no_conflict"] = nuisance_alert_rate(res["alerted"], cls["unmitigated_min_sep_m"], r_a)
    out["alert_rate"] = float(res["alerted"].mean())
    overhead = res["path_m"] / np.maximum(res["progress_m"], 1e-9) - 1.0
    out["path_overhead_pct"] = float(100 * np.mean(overhead))
    rej = res["rejoin_s"][res["alerted"]]
    out["rejoin_median_s"] = float(np.nanmedian(rej)) if np.isfinite(rej).any() else float("nan")
    out["never_rejoined"] = int(np.sum(np.isnan(rej)))
    out["alerted"] = int(res["alerted"].sum())
    resolvable = cls["resolvable"]
    out["resolvable_encounters"] = int(resolvable.sum())
    out["nmac_resolvable"] = int(np.sum(nmac & resolvable))
    out["nmac_unresolvable"] = int(np.sum(nmac & ~resolvable))
    out["by_class"] = {k: {"n": int(np.sum(es.kind == k)), "p_los": float(los[es.kind == k].mean()),
                           "p_nmac": float(nmac[es.kind == k].mean())} for k in enc.CLASSES if np.any(es.kind == k)}
    slow = es.speed_ratio[:, 0] < 1.0
    out["by_speed_ratio"] = {name: {"n": int(m.sum()), "p_los": float(los[m].mean()), "p_nmac": float(nmac[m].mean())}
                             for name, m in (("intruder slower", slow), ("intruder faster", ~slow)) if m.any()}
    return out


def by_angle(res: dict, es: enc.EncounterSet, r_a: float, width_deg: float = 30.0) -> dict:
    a = es.angle_deg[:, 0] % 360.0
    bins = np.arange(0, 360 + width_deg, width_deg)
    which = np.digitize(a, bins) - 1
    los = res["min_sep_m"] < r_a
    return {f"{bins[i]:.0f}-{bins[i + 1]:.0f}": float(los[which == i].mean()) if np.any(which == i) else float("nan")
            for i in range(len(bins) - 1)}




def summarize_equipped(res: dict, ref: dict, cls: dict, es: enc.EncounterSet, profile: Profile, nmac_m: float) -> dict:
    """``summarize`` of an equipped run (``min_sep_m``: the own-ship's to its intruders, the
    pair's for one intruder) plus the intruders' side: alert rate (mode left CRUISE), manoeuvre
    rate (true position >= MANOEUVRE_M off the straight line) and the median largest deviation."""
    out = summarize(res, ref, cls, es, profile, nmac_m)
    out["intruder_alert_rate"] = float(res["intruder_alerted"].mean())
    out["intruder_manoeuvre_rate"] = float((res["intruder_max_dev_m"] >= MANOEUVRE_M).mean())
    out["intruder_max_deviation_median_m"] = float(np.median(res["intruder_max_dev_m"]))
    return out

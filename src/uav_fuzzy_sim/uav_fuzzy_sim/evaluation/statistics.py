"""The safety rates of an encounter set, written once for the Monte Carlo report and the study.

Every input is per encounter and comes from the simulator's truth: ``sep_m`` the minimum
separation flown, ``ref_sep_m`` the same encounter flown unequipped (``none``), ``alerted``
whether the controller ever left cruise, ``unmitigated_sep_m`` the straight-line miss distance.
"""
from __future__ import annotations

import numpy as np


def induced_los(sep_m: np.ndarray, ref_sep_m: np.ndarray, r_a_m: float) -> int:
    """Losses of separation (below r_a) in encounters the unequipped flight kept above r_a."""
    return int(np.sum((sep_m < r_a_m) & (ref_sep_m >= r_a_m)))


def no_conflict(unmitigated_sep_m: np.ndarray, r_a_m: float) -> np.ndarray:
    """The encounters that never threaten r_a when nobody manoeuvres (where an alert is a nuisance)."""
    return unmitigated_sep_m >= r_a_m


def nuisance_alert_rate(alerted: np.ndarray, unmitigated_sep_m: np.ndarray, r_a_m: float) -> float:
    """The alert rate among the encounters with no conflict; NaN when there are none."""
    quiet = no_conflict(unmitigated_sep_m, r_a_m)
    return float(alerted[quiet].mean()) if quiet.any() else float("nan")


def bootstrap_ratio(num: np.ndarray, den: np.ndarray, reps: int = 2000, seed: int = 0) -> tuple[float, float]:
    """95 % percentile interval of mean(num) / mean(den), resampling encounters jointly."""
    rng = np.random.default_rng(seed)
    n = len(num)
    # resamples in blocks of about 10^7 draws: memory stays flat for a million encounters
    per = max(1, min(reps, 10_000_000 // max(n, 1)))
    a, b = np.empty(reps), np.empty(reps)
    for start in range(0, reps, per):
        idx = rng.integers(0, n, (min(per, reps - start), n))
        a[start:start + len(idx)], b[start:start + len(idx)] = num[idx].mean(axis=1), den[idx].mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(b > 0, a / b, np.nan)
    r = r[np.isfinite(r)]
    if len(r) == 0:
        return float("nan"), float("nan")
    return float(np.percentile(r, 2.5)), float(np.percentile(r, 97.5))

"""The safety rates of an encounter set, written once for the Monte Carlo report and the study.

Every input is per encounter and comes from the simulator's truth: ``sep_m`` the minimum
separation flown, ``ref_sep_m`` the same encounter flown unequipped (``none``), ``alerted``
whether the controller ever left cruise, ``unmitigated_sep_m`` the straight-line miss distance.

*Importance weights*: a set drawn from another distribution than the one it stands for carries
one weight per encounter (``EncounterSet.weight``: true density over sampling density, any
positive scale). Every rate is then the self-normalized estimate sum(w x) / sum(w), and every
interval resamples encounters with their weights; ``weights=None`` is every encounter once, with
the same arithmetic as before weights existed.
"""
from __future__ import annotations

import numpy as np


def rate(x: np.ndarray, weights: np.ndarray | None = None) -> float:
    """The mean of ``x`` (a flag or a value per encounter), weighted by ``weights``; NaN over no
    encounter (or no weight)."""
    x = np.asarray(x, dtype=float)
    if weights is None:
        return float(x.mean()) if len(x) else float("nan")
    total = float(np.sum(weights))
    return float(np.dot(weights, x) / total) if total > 0 else float("nan")


def effective_sample_size(weights: np.ndarray | None, n: int) -> float:
    """Kish's effective number of encounters, (sum w)^2 / sum w^2: ``n`` without weights; a
    set whose weights are very uneven estimates about as well as this many uniform draws."""
    if weights is None:
        return float(n)
    w = np.asarray(weights, dtype=float)
    return float(w.sum() ** 2 / np.dot(w, w)) if np.any(w > 0) else 0.0


def induced_los(sep_m: np.ndarray, ref_sep_m: np.ndarray, r_a_m: float) -> int:
    """Losses of separation (below r_a) in encounters the unequipped flight kept above r_a."""
    return int(np.sum((sep_m < r_a_m) & (ref_sep_m >= r_a_m)))


def no_conflict(unmitigated_sep_m: np.ndarray, r_a_m: float) -> np.ndarray:
    """The encounters that never threaten r_a when nobody manoeuvres (where an alert is a nuisance)."""
    return unmitigated_sep_m >= r_a_m


def nuisance_alert_rate(alerted: np.ndarray, unmitigated_sep_m: np.ndarray, r_a_m: float,
                        weights: np.ndarray | None = None) -> float:
    """The alert rate among the encounters with no conflict; NaN when there are none."""
    quiet = no_conflict(unmitigated_sep_m, r_a_m)
    return rate(alerted[quiet], None if weights is None else weights[quiet]) if quiet.any() else float("nan")


def bootstrap_ratio(num: np.ndarray, den: np.ndarray, reps: int = 2000, seed: int = 0,
                    weights: np.ndarray | None = None) -> tuple[float, float]:
    """95 % percentile interval of mean(num) / mean(den), resampling encounters jointly (each
    with its weight: the ratio of weighted means is sum(w num) / sum(w den))."""
    rng = np.random.default_rng(seed)
    n = len(num)
    if weights is not None:
        num, den = weights * num, weights * den  # the weights' total cancels in the ratio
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

"""Alerting performance, as a detect-and-avoid evaluation reports it: the detector's alert levels
evaluated along every intruder's *unmitigated* track (nobody manoeuvres, as DO-365's alerting
requirements are stated), against the loss of well clear that track reaches. No ROS.

Each (encounter, intruder) pair is one alerting encounter. At every step of the truth (the own-ship
on its straight mission at cruise speed, the intruder on ``intruder_track``, so manoeuvring
intruders too), the intruder is *seen* while it is inside the field of regard and the sensing
range (``perception.in_field_of_regard``, the sim's own sensing rule); a seen intruder gets the
CPA metrics of eq. 1-9 (``conflict.conflict_metrics``) from its *perceived* state (the truth,
plus Gaussian noise of ``sigma_p_m`` / ``sigma_v_m_s`` per axis and step when asked), and its
shown level steps through the detector's hysteresis (``alerting.step_levels``); an unseen one is
dropped with its state, as the detector drops a track. Losses come from the true range alone.

Per pair, with the well-clear distance ``sim.separation.well_clear_m`` (eq. 10's d_m):

- *LoWC*: the true range falls below well clear; ``t_lowc`` the first step it does;
- *lead* of a level: ``t_lowc`` minus the first time the shown level reached it (if before);
- *needed* time ``manoeuvre_time_s``: what a full-rate turn takes to move the own-ship d_m sideways
  at cruise speed, plus the turn-rate lag (the profiles derive their warning threshold from it);
- *alert*: CORRECTIVE or above, the level at which the own-ship must act (eq. 10's conflict);
- *missed*: a LoWC pair alerted before its loss by no alert; split by whether the intruder was
  ever seen before the loss (``missed_unseen``: the sensor's limit, not the alerting's);
- *late*: alerted before the loss, but with a lead below the needed time;
- *nuisance*: an alert on a pair that never loses well clear;
- *flip*: an alerted pair whose alert was lowered below CORRECTIVE and raised again.

Rates carry the set's importance weights (``statistics.rate``; a pair weighs as its encounter).
``--sum-z`` adds, for each noisy row, the same noise with SUM's alert volumes told it
(``alerting.AlertVolumes``: every level's d_c threshold widened by z sigma_p + z sigma_v
clip(tau, 0, T), its near range by z sigma_p).

    python -m uav_fuzzy_sim.evaluation.alert_performance --generate 2000 --profile agile paper \\
        --manoeuvring --sigma 0 0.25 --out results/alerting
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uav_fuzzy_nav import alerting as al
from uav_fuzzy_nav.conflict import conflict_metrics
from uav_fuzzy_nav.perception import in_field_of_regard
from uav_fuzzy_nav.profile import Profile, load_profile, with_guidance

from ..sim.separation import well_clear_m
from . import encounters as enc
from .manoeuvring import intruder_track
from .statistics import rate

LEVELS = ("PREVENTIVE", "CORRECTIVE", "WARNING")
ALERT = al.CORRECTIVE  #: the level an *alert* means here: the own-ship must act
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
#: the miss distances of the ``wide`` set (m): the study's nuisance sets' (``study``), where most
#: pairs never lose well clear, so that nuisance alerts can show
WIDE_MISS_M = (-8.0, 8.0)


def manoeuvre_time_s(profile: Profile) -> float:
    """The time the own-ship needs to get d_m sideways: a full-rate turn at cruise speed v,
    (v / omega)(1 - cos(omega t)) = d_m, plus the turn-rate lag; inf if no turn gets there."""
    v, w = profile.guidance.cruise_speed_m_s, profile.vehicle.omega_max_rad_s
    c = 1.0 - profile.guidance.d_m_m * w / v
    return math.acos(c) / w + profile.vehicle.tau_theta_s if c >= -1.0 else math.inf


@dataclass(frozen=True)
class AlertTimeline:
    """Per (encounter, intruder) pair, arrays (E, N): the unmitigated truth and what the alerting
    showed along it. Times in s from the encounter's start; inf where it never happened."""

    t_lowc_s: np.ndarray        # first step inside well clear (true range)
    min_range_m: np.ndarray     # the unmitigated minimum true range
    t_seen_s: np.ndarray        # first step seen (field of regard and sensing range)
    t_first_s: np.ndarray       # (E, N, 3) first step shown at PREVENTIVE, CORRECTIVE, WARNING or above
    t_first_before_s: np.ndarray  # (E, N, 3) the same, counting only steps up to t_lowc (inf if none)
    raises: np.ndarray          # (E, N, 3) how often the shown level rose to each level from below it


def timeline(es: enc.EncounterSet, profile: Profile, sigma_p_m: float = 0.0, sigma_v_m_s: float = 0.0,
             seed: int = 0, block: int = 5000) -> AlertTimeline:
    """The alerting of every pair of ``es`` on its unmitigated track (module docstring), in blocks
    of ``block`` encounters; the noise is drawn from ``seed`` (the same draws for the same set)."""
    parts = [_timeline_block(es.take(slice(i, i + block)), profile, sigma_p_m, sigma_v_m_s, seed + i)
             for i in range(0, len(es), block)]
    return AlertTimeline(*(np.concatenate([getattr(p, f) for p in parts]) for f in AlertTimeline.__dataclass_fields__))


def _timeline_block(es: enc.EncounterSet, profile: Profile, sigma_p_m: float, sigma_v_m_s: float,
                    seed: int) -> AlertTimeline:
    g, dt = profile.guidance, profile.vehicle.dt_s
    volumes = al.AlertVolumes.of_profile(profile)
    wc = well_clear_m(profile)
    rng = np.random.default_rng(seed)
    shape = es.t_cpa_s.shape
    level = np.zeros(shape, dtype=np.int8)
    held = np.full((*shape, 3), -np.inf)
    t_lowc, t_seen, min_range = np.full(shape, np.inf), np.full(shape, np.inf), np.full(shape, np.inf)
    t_first, t_first_before = np.full((*shape, 3), np.inf), np.full((*shape, 3), np.inf)
    raises = np.zeros((*shape, 3), dtype=np.int32)
    v_u = np.array([es.own_speed_m_s, 0.0])  # the own-ship's unmitigated flight: eastbound, psi = 0
    for k in range(int(np.ceil((float(es.t_cpa_s.max()) + 5.0) / dt)) + 1):
        t = k * dt
        p_u = np.array([es.own_speed_m_s * t, 0.0])
        p_a, v_a = intruder_track(es, t)
        rel = p_a - p_u
        true_range = np.linalg.norm(rel, axis=-1)
        min_range = np.minimum(min_range, true_range)
        t_lowc = np.where((true_range < wc) & np.isinf(t_lowc), t, t_lowc)
        seen = in_field_of_regard(np.arctan2(rel[..., 1], rel[..., 0]), true_range, profile.sensing)
        t_seen = np.where(seen & np.isinf(t_seen), t, t_seen)
        if sigma_p_m > 0.0 or sigma_v_m_s > 0.0:
            p_a = p_a + rng.normal(0.0, sigma_p_m, p_a.shape)
            v_a = v_a + rng.normal(0.0, sigma_v_m_s, v_a.shape)
        m = conflict_metrics(p_u, v_u, p_a, v_a, g.d_m_m, g.lookahead_s)
        before = np.where(seen, level, al.NONE)
        new, held = al.step_levels(before, np.where(seen[..., None], held, -np.inf), m.d_c_m, m.tau_s,
                                   m.range_m, t, volumes)
        new = np.where(seen, new, al.NONE).astype(np.int8)
        held = np.where(seen[..., None], held, -np.inf)
        shown = new[..., None] >= np.arange(1, 4)
        raises += shown & (level[..., None] < np.arange(1, 4))
        t_first = np.where(shown & np.isinf(t_first), t, t_first)
        t_first_before = np.where(shown & np.isinf(t_first_before) & (t <= t_lowc)[..., None], t, t_first_before)
        level = new
    return AlertTimeline(t_lowc, min_range, t_seen, t_first, t_first_before, raises)


def summarize(tl: AlertTimeline, profile: Profile, weights: np.ndarray | None = None) -> dict:
    """The rates and lead-time distributions of a timeline (module docstring); ``weights`` (E,)."""
    e, n = tl.t_lowc_s.shape
    w = None if weights is None else np.repeat(np.asarray(weights, dtype=float), n)
    flat = {f: getattr(tl, f).reshape(e * n, *getattr(tl, f).shape[2:]) for f in AlertTimeline.__dataclass_fields__}
    need = manoeuvre_time_s(profile)
    lowc = np.isfinite(flat["t_lowc_s"])
    with np.errstate(invalid="ignore"):  # inf - inf: no loss and no alert
        lead = flat["t_lowc_s"][:, None] - flat["t_first_before_s"]  # (P, 3), not finite where not alerted before
    alerted_before = np.isfinite(flat["t_first_before_s"][:, ALERT - 1])
    alerted = np.isfinite(flat["t_first_s"][:, ALERT - 1])
    seen_before = flat["t_seen_s"] <= flat["t_lowc_s"]

    def sub(mask: np.ndarray, x: np.ndarray) -> float:
        return rate(x[mask], None if w is None else w[mask]) if mask.any() else float("nan")

    out = {"pairs": int(e * n), "lowc_pairs": int(lowc.sum()), "well_clear_m": well_clear_m(profile),
           "needed_s": need, "alert_level": al.LEVEL_NAMES[ALERT],
           "lowc_rate": rate(lowc, w),
           "missed_rate": sub(lowc, ~alerted_before),
           "missed_unseen_rate": sub(lowc, ~alerted_before & ~seen_before),
           "late_rate": sub(lowc, alerted_before & (lead[:, ALERT - 1] < need)),
           "timely_rate": sub(lowc, alerted_before & (lead[:, ALERT - 1] >= need)),
           "nuisance_rate": sub(~lowc, alerted),
           "flip_rate": sub(alerted, flat["raises"][:, ALERT - 1] > 1),
           "lead_s": {}}
    for i, name in enumerate(LEVELS):
        got = lowc & np.isfinite(lead[:, i])
        out["lead_s"][name] = {"alerted_before_loss": sub(lowc, np.isfinite(lead[:, i])),
                               "quantiles": dict(zip((f"p{round(q * 100)}" for q in QUANTILES),
                                                     _quantiles(lead[got, i], None if w is None else w[got])))}
    return out


def _quantiles(x: np.ndarray, w: np.ndarray | None) -> list[float]:
    """Weighted quantiles of ``x`` (the inverse of the weighted empirical CDF); NaN if empty."""
    if not len(x):
        return [float("nan")] * len(QUANTILES)
    order = np.argsort(x)
    cw = np.cumsum(np.ones(len(x)) if w is None else w[order])
    return [float(x[order][min(np.searchsorted(cw, q * cw[-1]), len(x) - 1)]) for q in QUANTILES]


def table(rows: list[dict]) -> str:
    """Markdown: one row per (profile, set, noise) summary (``summarize`` plus ``profile``, ``set``, ``sigma``)."""
    head = ("| profile | set | noise sigma | SUM z | LoWC pairs | needed (s) | missed (unseen) | late | nuisance | flip | "
            "lead p5 / p50 / p95 (s): preventive | corrective | warning |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        lead = " | ".join(" / ".join(_fmt(r["lead_s"][n]["quantiles"][p]) for p in ("p5", "p50", "p95"))
                          for n in LEVELS)
        lines.append(f"| {r['profile']} | {r['set']} | {r['sigma']} | {r['sum_z'] or 'off'} | {r['lowc_pairs']} of {r['pairs']} | "
                     f"{r['needed_s']:.2f} | {_fmt(r['missed_rate'])} ({_fmt(r['missed_unseen_rate'])}) | "
                     f"{_fmt(r['late_rate'])} | {_fmt(r['nuisance_rate'])} | {_fmt(r['flip_rate'])} | {lead} |")
    return "\n".join(lines) + "\n"


def report_lines(a: dict, what: str = "") -> list[str]:
    """Markdown lines of one ``summarize`` result: the rates in a sentence, the leads per level in a
    table (the Monte Carlo report and study.md)."""
    lines = [f"\nAlerting on the unmitigated tracks{what}, clean sensing ({a['pairs']} pairs, {a['lowc_pairs']} lose "
             f"well clear at {a['well_clear_m']:g} m; an alert is {a['alert_level']} or above; needed lead "
             f"{a['needed_s']:.2f} s): missed {_fmt(a['missed_rate'])} (never seen before the loss "
             f"{_fmt(a['missed_unseen_rate'])}), late {_fmt(a['late_rate'])}, timely {_fmt(a['timely_rate'])}, "
             f"nuisance {_fmt(a['nuisance_rate'])}, flip {_fmt(a['flip_rate'])}.\n",
             "| level | alerted before the loss | lead p5 | p25 | p50 | p75 | p95 (s) |", "|---|---|---|---|---|---|---|"]
    for level, d in a["lead_s"].items():
        lines.append(f"| {level} | {_fmt(d['alerted_before_loss'])} | "
                     + " | ".join(_fmt(v) for v in d["quantiles"].values()) + " |")
    return lines + [""]


def _fmt(x: float) -> str:
    return "—" if x != x else f"{x:.3f}" if abs(x) < 10 else f"{x:.1f}"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.evaluation.alert_performance",
                                     description=__doc__.splitlines()[0])
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--generate", type=int, default=2000, metavar="N", help="encounters (encounters.generate)")
    src.add_argument("--encounters", metavar="FILE", help="an encounter-set YAML (encounters.save)")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--intruders", type=int, default=1, help="intruders per generated encounter")
    parser.add_argument("--profile", nargs="+", default=["agile", "paper"])
    parser.add_argument("--manoeuvring", action="store_true", help="also a generated set whose intruders manoeuvre "
                        "(besides the straight set, miss within +-2 m, and the wide set, +-8 m)")
    parser.add_argument("--sigma", type=float, nargs="+", default=[0.0],
                        help="noise on perceived intruder position (m) and velocity (m/s), per axis (0 = none)")
    parser.add_argument("--sum-z", type=float, default=0.0, metavar="Z",
                        help="also each noisy row with SUM's alert volumes told the noise (z-score Z; 0 = not)")
    parser.add_argument("--out", default="results/alerting", help="directory for alerting.json and alerting.md")
    return parser


def check_args(args: argparse.Namespace) -> list[str]:
    bad = [f"--generate: must be > 0, got {args.generate}"] if args.encounters is None and args.generate <= 0 else []
    bad += [f"--intruders: must be >= 1, got {args.intruders}"] if args.intruders < 1 else []
    bad += [f"--sigma: must be >= 0 and finite, got {s}" for s in args.sigma if not 0.0 <= s < math.inf]
    bad += [f"--sum-z: must be in [0, 5], got {args.sum_z}"] if not 0.0 <= args.sum_z <= 5.0 else []
    bad += [f"--encounters: no such file: {args.encounters}"] if args.encounters and not Path(args.encounters).is_file() else []
    return bad


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    bad = check_args(args)
    try:
        profiles = [load_profile(name) for name in args.profile]
    except (ValueError, OSError) as exc:
        bad.append(f"--profile: {exc}")
    if bad:
        print("error: " + "; ".join(bad), file=sys.stderr)
        return 2
    rows = []
    t0 = time.perf_counter()
    for profile in profiles:
        sets = {}
        if args.encounters:
            try:
                sets[Path(args.encounters).name] = enc.load(args.encounters)
            except (ValueError, OSError) as exc:
                print(f"error: --encounters: {exc}", file=sys.stderr)
                return 2
        else:
            sets["straight"] = enc.generate(args.generate, args.seed, profile, intruders=args.intruders)
            sets["wide"] = enc.generate(args.generate, args.seed + 1, profile, intruders=args.intruders,
                                        miss_m=WIDE_MISS_M)
            if args.manoeuvring:
                sets["manoeuvring"] = enc.generate(args.generate, args.seed, profile, intruders=args.intruders,
                                                   manoeuvring=True)
        for name, es in sets.items():
            for sigma in args.sigma:
                for z in (0.0, args.sum_z) if args.sum_z and sigma > 0 else (0.0,):
                    p = with_guidance(profile, sum_z=z, sum_position_sigma_m=sigma, sum_velocity_sigma_m_s=sigma) if z else profile
                    s = summarize(timeline(es, p, sigma, sigma, seed=args.seed), p, es.weight)
                    rows.append({"profile": profile.name, "set": name, "sigma": sigma, "sum_z": z, **s})
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "alerting.json").write_text(json.dumps({"rows": rows, "seconds": time.perf_counter() - t0}, indent=1))
        (out / "alerting.md").write_text(table(rows))
    except OSError as exc:
        print(f"error: --out: {exc}", file=sys.stderr)
        return 2
    print(table(rows), end="")
    print(f"-> {out / 'alerting.md'} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

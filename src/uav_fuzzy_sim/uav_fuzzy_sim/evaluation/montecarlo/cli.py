"""``python -m uav_fuzzy_sim.montecarlo``: safety of the resolution stages over many encounters.

The command line of the package (its docstring says what each figure means).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from uav_fuzzy_nav.resolution import CONTROLLERS
from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.profile import load_profile, with_cruise_speed

from .. import alert_performance
from .. import encounters as enc
from ..statistics import rate
from ...sim.faults import SensorFaults

from . import jobs
from .engine import ENGINES, _subset
from .jobs import Job, classify_set, run_equipped
from .report import plot, write_report
from .scoring import by_angle, summarize

SWEEPS = {"noise": ("position / velocity / range noise sigma (m, m/s, m)", (0.0, 0.1, 0.25, 0.5),
                    lambda s: SensorFaults(intruder_pos_sigma_m=s, intruder_vel_sigma_m_s=s, range_sigma_m=s)),
          "drop": ("dropped sensor updates (rate)", (0.0, 0.2, 0.5, 0.8), lambda s: SensorFaults(drop_rate=s)),
          "delay": ("sensor updates late (steps of 0.05 s)", (0, 2, 5, 10), lambda s: SensorFaults(delay_steps=s))}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.montecarlo", description=__doc__.splitlines()[0])
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--encounters", help="encounter set YAML (written by --save-encounters)")
    src.add_argument("--generate", type=int, metavar="N", help="generate N encounters")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="results/montecarlo")
    parser.add_argument("--controller", nargs="+", default=list(CONTROLLERS), choices=list(CONTROLLERS))
    parser.add_argument("--profile", nargs="+", default=["agile"], help="profiles (config/profiles)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--scheduler", help="Dask scheduler address (runs the chunks on that cluster)")
    parser.add_argument("--chunk", type=int, default=250, help="encounters per batch")
    parser.add_argument("--nmac-m", type=float, default=0.5, help="near-collision distance (m)")
    parser.add_argument("--intruders", type=int, default=1, help="--generate: intruders per encounter")
    parser.add_argument("--fields", type=int, default=0, help="--generate: number of random static fields")
    parser.add_argument("--miss-m", type=float, nargs=2, default=(-2.0, 2.0), metavar=("LO", "HI"),
                        help="--generate: unmitigated miss distance range (m)")
    parser.add_argument("--speed-ratio", type=float, nargs=2, default=(0.5, 1.5), metavar=("LO", "HI"),
                        help="--generate: intruder / own speed range")
    parser.add_argument("--t-cpa-s", type=float, nargs=2, default=(15.0, 30.0), metavar=("LO", "HI"),
                        help="--generate: time of the unmitigated closest approach (s)")
    parser.add_argument("--own-speed", type=float, metavar="M_S",
                        help="--generate: the own-ship's cruise speed (default: the first profile's)")
    parser.add_argument("--manoeuvring", action="store_true",
                        help="--generate: every intruder flies one manoeuvre near its CPA (a turn of up to 90 deg or "
                             "a speed change; encounters.draw_manoeuvres); the same encounters otherwise")
    parser.add_argument("--importance-miss", type=float, metavar="SIGMA_M",
                        help="--generate: draw the miss distances from N(0, SIGMA_M) truncated to --miss-m instead of "
                             "uniformly, with importance weights that make every rate the uniform draw's "
                             "(close encounters sampled more; encounters.draw_importance_miss)")
    parser.add_argument("--save-encounters", help="write the encounter set to this YAML file")
    parser.add_argument("--noise", type=float, default=0.0, help="sensor noise sigma on intruder p, v and ranges")
    parser.add_argument("--drop-rate", type=float, default=0.0, help="probability a sensor update is lost")
    parser.add_argument("--delay-steps", type=int, default=0, help="sensor updates this many steps late")
    parser.add_argument("--sweep", nargs="*", default=[], choices=list(SWEEPS), help="fault sweeps for the report")
    parser.add_argument("--sweep-n", type=int, default=500, help="encounters per sweep point")
    parser.add_argument("--sweep-controllers", nargs="+", default=["fuzzy", "fuzzy_tuned", "orca"],
                        choices=list(CONTROLLERS))
    parser.add_argument("--intruder-controller", nargs="+", choices=list(CONTROLLERS), metavar="X",
                        help="also fly the encounters with the intruders equipped with each X (rows 'C vs X'); "
                             "default: the set's intruder_controllers, else unequipped only. Choices: "
                             + ", ".join(CONTROLLERS))
    parser.add_argument("--equipped-controllers", nargs="+", choices=list(CONTROLLERS), metavar="C",
                        help="own-ship controllers of the equipped rows (default: --controller)")
    parser.add_argument("--equipped-n", type=int, metavar="N",
                        help="equipped rows on the first N encounters (default: all)")
    parser.add_argument("--engine", default="compiled", choices=ENGINES,
                        help="compiled (default) or reference: the numpy stages (same results, slower)")
    parser.add_argument("--no-plot", action="store_true")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def check_args(args: argparse.Namespace) -> list[str]:
    """What is wrong with the flags, one message each (empty when nothing is)."""
    return [f"--{k.replace('_', '-')} must be {c}" for k, ok, c in (
        ("generate", args.generate is None or args.generate >= 1, ">= 1"), ("workers", args.workers >= 1, ">= 1"),
        ("chunk", args.chunk >= 1, ">= 1"), ("nmac_m", np.isfinite(args.nmac_m) and args.nmac_m > 0, "> 0"),
        ("intruders", args.intruders >= 1, ">= 1"), ("fields", args.fields >= 0, ">= 0"),
        ("sweep_n", args.sweep_n >= 1, ">= 1"),
        ("equipped_n", args.equipped_n is None or args.equipped_n >= 1, ">= 1"),
        ("miss_m", np.all(np.isfinite(args.miss_m)) and args.miss_m[0] <= args.miss_m[1], "finite LO <= HI"),
        ("speed_ratio", 0 < args.speed_ratio[0] <= args.speed_ratio[1] < 100, "0 < LO <= HI"),
        ("t_cpa_s", 0 < args.t_cpa_s[0] <= args.t_cpa_s[1] < 3600, "0 < LO <= HI"),
        ("own_speed", args.own_speed is None or (np.isfinite(args.own_speed) and args.own_speed > 0), "> 0"),
        ("importance_miss", args.importance_miss is None or (np.isfinite(args.importance_miss)
                                                             and args.importance_miss > 0), "> 0")) if not ok]


def load_inputs(args: argparse.Namespace):
    """(faults, profiles, encounter set) from the flags; ConfigError / ValueError name what is wrong."""
    faults = SensorFaults(args.noise, args.noise, args.noise, args.drop_rate, args.delay_steps)
    profiles = {name: load_profile(name) for name in args.profile}
    first = next(iter(profiles.values()))
    if args.own_speed is not None:
        for name, prof in profiles.items():
            if not prof.vehicle.v_min_m_s <= args.own_speed <= prof.vehicle.v_max_m_s:
                raise ValueError(f"--own-speed {args.own_speed} is outside profile {name}'s "
                                 f"v_min..v_max ({prof.vehicle.v_min_m_s}..{prof.vehicle.v_max_m_s})")
        first = with_cruise_speed(first, args.own_speed)
    if args.encounters:
        es = enc.load(args.encounters)
    else:
        es = enc.generate(args.generate, args.seed, first, intruders=args.intruders, fields=args.fields,
                          miss_m=tuple(args.miss_m), speed_ratio=tuple(args.speed_ratio), t_cpa_s=tuple(args.t_cpa_s),
                          manoeuvring=args.manoeuvring, importance_miss_m=args.importance_miss)
    if es.manoeuvres is not None and (args.intruder_controller or es.intruder_controllers):
        raise ValueError("manoeuvring intruders fly their manoeuvre; they cannot also be equipped "
                         "(--intruder-controller, or the set's intruder_controllers)")
    if args.intruder_controller:
        es = replace(es, intruder_controllers=tuple(dict.fromkeys(args.intruder_controller)))
    return faults, profiles, es


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    errors = check_args(args)
    if errors:
        print("error: " + "; ".join(errors), file=sys.stderr)
        return 2
    try:
        faults, profiles, es = load_inputs(args)
    except (ConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    intruders = list(es.intruder_controllers)
    equipped_own = list(dict.fromkeys(args.equipped_controllers or args.controller))
    n_eq = min(args.equipped_n or len(es), len(es))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.save_encounters:
        enc.save(es, args.save_encounters)
    wall0 = time.perf_counter()
    names = list(dict.fromkeys(["none"] + args.controller))  # none is the reference of risk_ratio
    report = {"encounters": len(es), "seed": es.seed, "source": args.encounters or f"--generate {args.generate}",
              "manoeuvring_intruders": es.manoeuvres is not None, "weighted": es.weight is not None,
              "engine": args.engine,
              "nmac_m": args.nmac_m, "faults": asdict(faults), "workers": args.workers, "results": {},
              "classification": {}, "by_angle_p_los": {}, "sweeps": {}, "equipped": {}}
    with jobs.session(args.scheduler) as cluster:
        for pname, prof in profiles.items():
            fly_profile(report, out, pname, with_cruise_speed(prof, es.own_speed_m_s), es, names, faults, intruders,
                        equipped_own, n_eq, args)
        # on a cluster: how many tasks the scheduler ran again (a worker died while it ran or held one)
        report["cluster"] = cluster.report() if cluster else None
    report["wall_time_s"] = time.perf_counter() - wall0
    (out / "montecarlo.json").write_text(json.dumps(report, indent=2) + "\n")
    write_report(out, report, not args.no_plot)
    print((out / "report.md").read_text())
    return 0


def fly_profile(report: dict, out: Path, pname: str, prof, es, names: list[str], faults, intruders: list[str],
                equipped_own: list[str], n_eq: int, args: argparse.Namespace) -> None:
    """Every controller (and the equipped rows and sweeps) under one profile, into ``report``."""
    cls = classify_set(es, prof, args.nmac_m, args.workers, args.scheduler)
    report["classification"][pname] = {"resolvable": int(cls["resolvable"].sum()),
                                       "never_seen": int(np.sum(~np.isfinite(cls["t_seen_s"])))}
    # the detector's alerting along the unmitigated tracks, clean sensing (evaluation.alert_performance)
    report.setdefault("alerting", {})[pname] = alert_performance.summarize(
        alert_performance.timeline(es, prof), prof, es.weight)
    runs = jobs.run_jobs({n: Job(es, n, prof, faults, args.seed, args.engine) for n in names}, args.workers,
                         args.scheduler, args.chunk, not args.quiet)
    raw = {n: runs[n] for n in names}
    rows = {n: summarize(raw[n], raw["none"] if n != "none" else None, cls, es, prof, args.nmac_m)
            for n in names}
    report["results"][pname] = rows
    report["by_angle_p_los"][pname] = {n: by_angle(raw[n], es, prof.guidance.r_a_m) for n in rows}
    eq_raw = {}
    if intruders:
        eq, eq_raw = run_equipped(es, n_eq, equipped_own, intruders, raw, cls, prof, faults, args)
        report["equipped"][pname] = eq
    np.savez_compressed(out / f"{pname}_per_encounter.npz", **{f"{n}__{k}": v for n in raw for k, v in raw[n].items()},
                        **{f"{n.replace(' ', '_')}__{k}": v for n in eq_raw for k, v in eq_raw[n].items()},
                        resolvable=cls["resolvable"], t_seen_s=cls["t_seen_s"])
    if not args.no_plot:
        plot(out, pname, raw, report["by_angle_p_los"][pname], prof.guidance.r_a_m, args.nmac_m)
    for key in args.sweep:
        report["sweeps"][f"{pname}/{key}"] = sweep(key, es, pname, prof, args)


def sweep(key: str, es, pname: str, prof, args: argparse.Namespace) -> dict:
    """One fault sweep (``SWEEPS[key]``) of the sweep controllers on the first ``--sweep-n`` encounters."""
    what, levels, make = SWEEPS[key]
    sub = _subset(es, np.arange(min(args.sweep_n, len(es))))
    p_los, p_nmac = {}, {}
    runs = jobs.run_jobs({f"{n}/{key}={lv}": Job(sub, n, prof, make(lv), args.seed, args.engine)
                          for n in args.sweep_controllers for lv in levels},
                         args.workers, args.scheduler, args.chunk, not args.quiet)
    for n in args.sweep_controllers:
        vals = [runs[f"{n}/{key}={lv}"]["min_sep_m"] for lv in levels]
        p_los[n] = [rate(v < prof.guidance.r_a_m, sub.weight) for v in vals]
        p_nmac[n] = [rate(v < args.nmac_m, sub.weight) for v in vals]
    return {"what": what, "profile": pname, "levels": list(levels), "encounters": len(sub),
            "p_los": p_los, "p_nmac": p_nmac}

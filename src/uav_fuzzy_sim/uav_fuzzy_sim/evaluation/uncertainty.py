"""Sensor uncertainty mitigation measured: each controller under Gaussian noise on the intruder
states, without and with SUM (``conflict.protected_distance``) told the noise it flies in (no ROS).

For every noise level sigma, the sensor perceives each intruder's position and velocity with
noise of sigma (m, m/s) per axis and per step (``sim.faults``: the same model as the Monte
Carlo's noise sweep, without its range noise: SUM is about intruder states). Each controller
flies the set twice: ``off`` (the profile as it is) and ``sum`` (the profile with ``sum_z`` =
``--z`` and both sigmas = the noise's). The unequipped reference (``none``) and the
classification are the truth's, shared by every row. Every figure comes from the simulator's
true states (``montecarlo.scoring.summarize``): p_los, p_nmac, the risk ratio, induced losses,
the alert rate and the alert rate on encounters that needed none.

    python -m uav_fuzzy_sim.evaluation.uncertainty --generate 600 --sigma 0.1 0.25 0.5 --out results/uncertainty
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from uav_fuzzy_nav.profile import Profile, load_profile, with_cruise_speed, with_guidance
from uav_fuzzy_nav.resolution.registry import CONTROLLERS

from ..sim.faults import SensorFaults
from . import classification
from . import encounters as enc
from . import montecarlo as mc
from .montecarlo.scoring import summarize

COLUMNS = ("p_los", "p_nmac", "risk_ratio", "induced_los", "alert_rate", "alert_rate_no_conflict", "path_overhead_pct")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.evaluation.uncertainty",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--generate", type=int, default=600, metavar="N", help="encounters (encounters.generate)")
    parser.add_argument("--seed", type=int, default=31)
    parser.add_argument("--profile", default="agile")
    parser.add_argument("--controller", nargs="+", default=["fuzzy", "fuzzy_manoeuvre"], choices=list(CONTROLLERS))
    parser.add_argument("--sigma", type=float, nargs="+", default=[0.1, 0.25, 0.5],
                        help="noise on intruder position (m) and velocity (m/s), per axis")
    parser.add_argument("--z", type=float, default=2.0, help="SUM's z-score")
    parser.add_argument("--nmac-m", type=float, default=0.5)
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--out", default="results/uncertainty", help="directory for uncertainty.json and .md")
    return parser


def check_args(args: argparse.Namespace) -> list[str]:
    bad = [f"--generate: must be > 0, got {args.generate}"] if args.generate <= 0 else []
    bad += [f"--sigma: must be > 0, got {s}" for s in args.sigma if not s > 0]
    bad += [f"--z: must be in (0, 5], got {args.z}"] if not 0 < args.z <= 5 else []
    bad += [f"--workers: must be >= 1, got {args.workers}"] if args.workers < 1 else []
    bad += ["--controller: none is the reference, not a row"] if "none" in args.controller else []
    return bad


def run(args: argparse.Namespace, profile: Profile) -> dict:
    es = enc.generate(args.generate, args.seed, profile)
    profile = with_cruise_speed(profile, es.own_speed_m_s)
    ref = mc.run_set(es, "none", profile, workers=args.workers, progress=False)
    cls = classification.classify(es, profile, args.nmac_m)
    rows = []
    for sigma in args.sigma:
        faults = SensorFaults(intruder_pos_sigma_m=sigma, intruder_vel_sigma_m_s=sigma)
        for ctrl in args.controller:
            for sum_on in (False, True):
                prof = (with_guidance(profile, sum_z=args.z, sum_position_sigma_m=sigma, sum_velocity_sigma_m_s=sigma)
                        if sum_on else profile)
                res = mc.run_set(es, ctrl, prof, faults, workers=args.workers, seed=args.seed, progress=False)
                s = summarize(res, ref, cls, es, prof, args.nmac_m)
                rows.append({"sigma": sigma, "controller": ctrl, "sum": "on" if sum_on else "off",
                             **{k: s[k] for k in COLUMNS}})
    return {"encounters": len(es), "seed": args.seed, "profile": args.profile, "z": args.z,
            "d_m_m": profile.guidance.d_m_m, "lookahead_s": profile.guidance.lookahead_s,
            "r_a_m": profile.guidance.r_a_m, "nmac_m": args.nmac_m, "rows": rows}


def markdown(report: dict) -> str:
    head = ("| sigma | controller | SUM | p_los | p_nmac | risk ratio | induced LOS | alert rate "
            "| alerts, no conflict | path overhead % |")
    lines = [f"{report['encounters']} encounters (seed {report['seed']}, {report['profile']}), SUM z = {report['z']}, "
             f"d_m = {report['d_m_m']} m, T = {report['lookahead_s']} s", "", head, "|" + "---|" * 10]
    for r in report["rows"]:
        vals = [f"{r[k]:.4f}" if isinstance(r[k], float) else str(r[k]) for k in COLUMNS]
        lines.append(f"| {r['sigma']} | {r['controller']} | {r['sum']} | " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    bad = check_args(args)
    if bad:
        print("uncertainty: " + "; ".join(bad), file=sys.stderr)
        return 2
    try:
        profile = load_profile(args.profile)
    except Exception as exc:  # noqa: BLE001 - a bad argument ends the command, naming it
        print(f"uncertainty: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    report = run(args, profile)
    report["wall_time_s"] = round(time.perf_counter() - t0, 1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "uncertainty.json").write_text(json.dumps(report, indent=2) + "\n")
    (out / "uncertainty.md").write_text(markdown(report))
    print(markdown(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

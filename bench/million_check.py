"""The first 10,000 encounters of ``bench/million.sh``'s run flown again in-process (the forked
pool, no cluster): every per-encounter result must equal the cluster's bit for bit.

    python bench/million_check.py OUT [--n 10000] [--generate 1000000] [--seed 7]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from uav_fuzzy_nav.profile import load_profile, with_cruise_speed
from uav_fuzzy_sim.evaluation import encounters as enc
from uav_fuzzy_sim.evaluation.montecarlo import jobs
from uav_fuzzy_sim.evaluation.montecarlo.jobs import Job
from uav_fuzzy_sim.sim.faults import SensorFaults


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--n", type=int, default=10_000)
    parser.add_argument("--generate", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args(argv)
    report = json.loads((args.out / "montecarlo.json").read_text())
    if report["encounters"] != args.generate or report["seed"] != args.seed:
        print(f"error: {args.out} holds {report['encounters']} encounters of seed {report['seed']}, "
              f"not --generate {args.generate} --seed {args.seed}", file=sys.stderr)
        return 2
    prof = load_profile("agile")
    es = enc.generate(args.generate, args.seed, prof)  # the same set the command drew
    sub = es.take(slice(0, args.n))
    prof = with_cruise_speed(prof, es.own_speed_m_s)
    t0 = time.perf_counter()
    runs = jobs.run_jobs({n: Job(sub, n, prof, SensorFaults(), args.seed, "compiled") for n in ("none", "fuzzy")},
                         2, None, 1000, False)
    wall = time.perf_counter() - t0
    with np.load(args.out / "agile_per_encounter.npz") as d:
        cluster = {k: d[k] for k in d.files}
    bad = []
    for name, raw in runs.items():
        for key, value in raw.items():
            if not np.array_equal(np.asarray(value), cluster[f"{name}__{key}"][: args.n], equal_nan=True):
                bad.append(f"{name}__{key}")
    print(f"{args.n} encounters in-process in {wall:.1f} s; {sum(len(r) for r in runs.values())} per-encounter "
          f"arrays compared with the cluster's: {'all identical' if not bad else 'DIFFER: ' + ', '.join(bad)}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())

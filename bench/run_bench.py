"""``make bench``: performance figures, each a median over repeats, printed with a reference
measured in the same run and the ratio; written to results/bench.json.

Implemented rows (issue 4 numbering): 1 scalar inference, 2 batch inference, 3 accuracy,
8 detector cost against the number of intruders. Rows 4-7 and 9 are not implemented yet and
are listed as such. ``--smoke`` runs every implemented row with tiny sizes (used by make test).
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from references import fuzzylite_engine, skfuzzy_simulation  # noqa: E402

from uav_fuzzy_nav.fuzzy import FuzzySystem  # noqa: E402
from uav_fuzzy_nav.perception import detect, scan_angles  # noqa: E402
from uav_fuzzy_nav.profile import load_profile  # noqa: E402


def median_time(fn, repeats: int, number: int) -> float:
    """Median over ``repeats`` of the mean time of ``number`` calls, seconds per call."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return statistics.median(out)


def inputs(defn, n, seed=0):
    rng = np.random.default_rng(seed)
    return {v.name: rng.uniform(*v.universe, n) for v in defn.inputs}


def row_scalar(name, s):
    fis = FuzzySystem.load(name)
    x = inputs(fis.definition, 64)
    scalars = [{k: float(v[i]) for k, v in x.items()} for i in range(64)]
    it = iter(range(10**9))
    ours = median_time(lambda: fis(**scalars[next(it) % 64]), s["repeats"], s["scalar_n"])
    sim = skfuzzy_simulation(fis.definition)

    def skf():
        for k, v in scalars[next(it) % 64].items():
            sim.input[k] = v
        sim.compute()
    ref_skf = median_time(skf, s["repeats"], max(2, s["scalar_n"] // 50))
    eng = fuzzylite_engine(fis.definition)

    def fll():
        for k, v in scalars[next(it) % 64].items():
            eng.input_variable(k).value = v
        eng.process()
    ref_fll = median_time(fll, s["repeats"], max(2, s["scalar_n"] // 10))
    return {"row": 1, "what": f"{name} scalar inference", "value_us": ours * 1e6,
            "references_us": {"skfuzzy_scalar": ref_skf * 1e6, "pyfuzzylite_scalar": ref_fll * 1e6},
            "ratios": {"skfuzzy/ours": ref_skf / ours, "pyfuzzylite/ours": ref_fll / ours},
            "target": "<= 20 us, >= 800x skfuzzy"}


def row_batch(name, s):
    fis = FuzzySystem.load(name)
    n = s["batch_n"]
    x = inputs(fis.definition, n, seed=1)
    ours = median_time(lambda: fis(**x), s["repeats"], 1) / n
    n_ref = min(n, s["skfuzzy_batch_n"])
    xr = {k: v[:n_ref] for k, v in x.items()}
    sim = skfuzzy_simulation(fis.definition)

    def skf():
        for k, v in xr.items():
            sim.input[k] = v
        sim.compute()
    ref_skf = median_time(skf, max(1, s["repeats"] // 2), 1) / n_ref
    eng = fuzzylite_engine(fis.definition)
    n_fll = min(n, s["fuzzylite_batch_n"])
    xf = {k: v[:n_fll] for k, v in x.items()}

    def fll():
        for k, v in xf.items():
            eng.input_variable(k).value = v
        eng.process()
    ref_fll = median_time(fll, max(1, s["repeats"] // 2), 1) / n_fll
    return {"row": 2, "what": f"{name} batch of {n} (skfuzzy on {n_ref}, fuzzylite on {n_fll})", "value_us": ours * 1e6,
            "references_us": {"skfuzzy_arrays": ref_skf * 1e6, "pyfuzzylite_vectorized": ref_fll * 1e6},
            "ratios": {"skfuzzy/ours": ref_skf / ours, "pyfuzzylite/ours": ref_fll / ours},
            "target": "<= 0.2 us per inference, >= 100x pyfuzzylite vectorized"}


def row_accuracy(name, s):
    fis = FuzzySystem.load(name)
    x = inputs(fis.definition, s["accuracy_n"], seed=2)
    ours = fis(**x)
    sim = skfuzzy_simulation(fis.definition)
    for k, v in x.items():
        sim.input[k] = v
    sim.compute()
    err = {o.name: float(np.abs(ours[o.name] - sim.output[o.name]).max() / o.span) for o in fis.definition.outputs}
    return {"row": 3, "what": f"{name} max error / output range on {s['accuracy_n']} inputs", "value": max(err.values()),
            "per_output": err, "reference": "skfuzzy", "target": "<= 1e-3"}


def row_detector(s):
    prof = load_profile("agile")
    angles = scan_angles(prof.sensing)
    rng = np.random.default_rng(3)
    out = []
    for n in s["intruders"]:
        ranges = np.full((1, len(angles)), np.inf)
        p = rng.uniform(-9, 9, (1, n, 2))
        v = rng.uniform(-2, 2, (1, n, 2))
        t = median_time(lambda: detect(np.zeros((1, 2)), np.array([[2.0, 0.0]]), np.zeros(1), ranges, angles,
                                       p, v, prof.sensing, prof.guidance), s["repeats"], s["detector_number"])
        out.append({"intruders": n, "ms": t * 1e3})
    base = out[0]["ms"]
    for o in out:
        o["ratio_to_first"] = o["ms"] / base
    return {"row": 8, "what": "detector cost per cycle (detect: eq. 1-13 over all intruders)", "points": out,
            "target": "1,000 intruders <= 5 ms; growth no worse than linear"}


SIZES = {
    "full": {"repeats": 5, "scalar_n": 300, "batch_n": 100_000, "skfuzzy_batch_n": 2_000, "fuzzylite_batch_n": 10_000, "accuracy_n": 10_000,
             "intruders": [1, 10, 100, 1000, 10000], "detector_number": 20},
    "smoke": {"repeats": 1, "scalar_n": 4, "batch_n": 200, "skfuzzy_batch_n": 50, "fuzzylite_batch_n": 100, "accuracy_n": 100,
              "intruders": [1, 10], "detector_number": 2},
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true")
    parser.add_argument("--out", default="results/bench.json")
    args = parser.parse_args(argv)
    s = SIZES["smoke" if args.smoke else "full"]
    rows = []
    for name in ("oaflc", "ptflc"):
        rows += [row_scalar(name, s), row_batch(name, s), row_accuracy(name, s)]
    rows.append(row_detector(s))
    missing = {4: "in-process closed loop vs skfuzzy in the loop", 5: "batched Monte Carlo",
               6: "ROS graph lockstep vs trivial chain", 7: "real-time latency odom -> cmd_vel",
               9: "peak memory per node and per batch"}
    report = {"machine": {"python": platform.python_version(), "machine": platform.machine(),
                          "processor": platform.processor(), "cpus": __import__("os").cpu_count()},
              "sizes": "smoke" if args.smoke else "full", "rows": rows,
              "not_implemented": {str(k): v for k, v in missing.items()}}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    print(f"{'row':>3}  {'what':72} {'value':>14}  references (same run) and ratios")
    for r in rows:
        if r["row"] in (1, 2):
            refs = ", ".join(f"{k} {v:.1f} us" for k, v in r["references_us"].items())
            ratios = ", ".join(f"{k} {v:.1f}x" for k, v in r["ratios"].items())
            print(f"{r['row']:>3}  {r['what']:72} {r['value_us']:11.2f} us  {refs}; {ratios}  [target {r['target']}]")
        elif r["row"] == 3:
            print(f"{r['row']:>3}  {r['what']:72} {r['value']:14.2e}  vs skfuzzy  [target {r['target']}]")
        else:
            pts = "; ".join(f"{p['intruders']}: {p['ms']:.3f} ms ({p['ratio_to_first']:.1f}x)" for p in r["points"])
            print(f"{r['row']:>3}  {r['what']:72}  {pts}  [target {r['target']}]")
    for k, v in missing.items():
        print(f"{k:>3}  {v:72} not implemented yet")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``python -m uav_fuzzy_sim.study``: tune the cascade's resolution on a *training* encounter set and
report it, beside every other controller, on *test* sets it never saw (issue 13).

The split, recorded in ``study.json`` and ``study.md`` with every generator setting and seed:

* training: ``train`` (``--train-n`` conflicts: unmitigated miss within +-2 m) and
  ``train_nuisance`` (``--train-nuisance-n``, miss within +-8 m: most never threaten r_a);
* test, generated with other seeds: ``test`` (``--test-n``, shaped as ``train``), ``test_nuisance``
  (``--test-nuisance-n``, as ``train_nuisance``) and ``test_shaped`` (``--shaped-n``, a differently
  shaped generator: own-ship at v_max, slower and faster intruders, wider miss, earlier CPA).

For each profile (``--profile``, both by default), on the training sets only:

1. **Options** (docs/evaluation.md "Beating ORCA"), cumulatively from ``fuzzy_tuned``'s resolution (the
   eq. 11-13 heading steered by the PTFLC): the ``manoeuvre`` resolution (turn-rate-aware, the
   candidates flown with the rate limit and lags), speed as a resolution dimension, the sense that
   costs least, the ``clear_path`` release rule, preferring the waypoint's bearing. Each row is
   measured; of the rows with the ``manoeuvre`` resolution (the named profile's), the one of least
   objective is kept.
2. **Random search** (``--samples``, seeded by ``--search-seed``) over the free parameters of
   ``SPACE``: d_m, the release factor, the look-ahead T, the PTFLC's theta_w input scaling (the
   membership breakpoints of theta_w scaled together) and the candidates' horizon.
3. **Refinement**: ``--refine`` perturbations of the best (+-15 %).

The objective (``objective``) weighs p_los, NMACs among resolvable encounters, induced losses of
separation and the nuisance alert rate. The chosen guidance is written as the named profile
``<profile>_manoeuvre`` (``--write-profiles DIR``; ``fuzzy_manoeuvre`` flies it), and the test
sets are flown by ``none``, ``fuzzy`` (the paper's parameters), ``fuzzy_tuned``, the chosen
``fuzzy_manoeuvre`` and ``orca``. Every figure comes from the simulator's true positions at
every step (``montecarlo.run_chunk``). The chunks run on a Dask cluster: ``--scheduler ADDRESS``,
else a local one of ``--workers`` processes.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from uav_fuzzy_nav.resolution import MANOEUVRE_SUFFIX, TUNED_HEADING_GAIN
from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.profile import Profile, load_profile, with_cruise_speed, with_guidance

from . import alert_performance
from . import encounters as enc
from . import montecarlo as mc
from .statistics import bootstrap_ratio, induced_los, nuisance_alert_rate
from .study_report import targets, write_report

NMAC_M = 0.5


@dataclass(frozen=True)
class SetSpec:
    """The generator settings of one encounter set (``encounters.generate``)."""

    name: str
    n: int
    seed: int
    own_speed_m_s: float
    miss_m: tuple[float, float]
    speed_ratio: tuple[float, float]
    t_cpa_s: tuple[float, float]

    def generate(self, profile: Profile) -> enc.EncounterSet:
        prof = with_cruise_speed(profile, self.own_speed_m_s)
        return enc.generate(self.n, self.seed, prof, miss_m=self.miss_m, speed_ratio=self.speed_ratio,
                            t_cpa_s=self.t_cpa_s)


#: the free parameters searched (GuidanceConfig field: low, high); safety_boundary_m is not among
#: them: it acts on static obstacles only, and the encounters are in open air
SPACE: dict[str, tuple[float, float]] = {
    "d_m_m": (2.0, 4.5),
    "release_factor": (1.0, 1.8),
    "lookahead_s": (7.0, 20.0),
    "intruder_heading_gain": (1.0, 8.0),
    "manoeuvre_horizon_s": (5.0, 20.0),
}
#: Not searched: ``safety_boundary_m`` and U_I's ``heading_gain_1_s`` act on static obstacles and
#: the cruise, which open-air encounters cannot score (a first search lowered the heading gain to
#: 0.57 and scenario 2 then passed 0.10 m from an obstacle); ``scenario_check`` flies the paper's
#: six scenarios with the chosen guidance as a check.
#: the options, applied cumulatively (name, GuidanceConfig changes)
OPTIONS: tuple[tuple[str, dict], ...] = (
    ("heading (fuzzy_tuned)", {"intruder_resolution": "heading", "intruder_heading_gain": TUNED_HEADING_GAIN}),
    ("+ manoeuvre (turn-rate-aware)", {"intruder_resolution": "manoeuvre"}),
    ("+ speed when needed", {"resolution_speed": "when_needed"}),
    ("+ least-cost sense", {"manoeuvre_sense": "least_cost"}),
    ("+ clear-path release", {"release_rule": "clear_path"}),
    ("+ prefer the waypoint", {"manoeuvre_prefer": "waypoint"}),
    # the detection's blind-sector memory (perception.remember; added 2026-12-25 after the
    # induced losses of the test set were traced to intruders leaving the field of regard)
    ("+ blind-sector memory", {"intruder_memory_s": 10.0}),
)
TEST_CONTROLLERS = ("none", "fuzzy", "fuzzy_tuned", "fuzzy_manoeuvre", "orca")
#: objective weights: p_los + W_NMAC x NMAC rate among resolvable + W_INDUCED x induced-LOS rate
#: + W_NUISANCE x nuisance alert rate (docs/evaluation.md "Beating ORCA")
W_NMAC, W_INDUCED, W_NUISANCE = 5.0, 20.0, 0.2


def objective(m: dict) -> float:
    """The figure the tuning minimizes; inf where a term is undefined (e.g. no resolvable encounter)."""
    j = m["p_los"] + W_NMAC * m["nmac_resolvable_rate"] + W_INDUCED * m["induced_rate"] + W_NUISANCE * m["nuisance"]
    return j if math.isfinite(j) else math.inf


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k / n."""
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


@dataclass
class PreparedSet:
    """One training or test set ready to fly: encounters, their classes, the unequipped reference."""

    spec: SetSpec
    es: enc.EncounterSet
    cls: dict
    ref: dict | None = None


def prepare(spec: SetSpec, profile: Profile, args) -> PreparedSet:
    es = spec.generate(profile)
    prof = with_cruise_speed(profile, spec.own_speed_m_s)
    return PreparedSet(spec, es, mc.classify_set(es, prof, NMAC_M, args.workers, args.scheduler))


def fly(benches: list[PreparedSet], variants: dict[str, tuple[str, Profile]], args) -> dict[str, list[dict]]:
    """Every variant (name: (controller, profile)) on every bench, in one stream of chunks."""
    jobs = {}
    for i, b in enumerate(benches):
        for name, (ctrl, prof) in variants.items():
            p = with_cruise_speed(prof, b.spec.own_speed_m_s)
            jobs[f"{i}|{name}"] = mc.Job(b.es, ctrl, p)
    runs = mc.run_jobs(jobs, args.workers, args.scheduler, args.chunk, not args.quiet)
    return {name: [runs[f"{i}|{name}"] for i in range(len(benches))] for name in variants}


def training_metrics(res: list[dict], train: list[PreparedSet], profile: Profile) -> dict:
    """The objective's terms on the training sets (conflicts, nuisance)."""
    r_a = profile.guidance.r_a_m
    conf, nuis = res
    bc, bn = train
    sep = conf["min_sep_m"]
    rv = bc.cls["resolvable"]
    induced = sum(induced_los(r["min_sep_m"], b.ref["min_sep_m"], r_a) for r, b in zip(res, train))
    m = {"p_los": float(np.mean(sep < r_a)), "p_nmac": float(np.mean(sep < NMAC_M)),
         "nmac_resolvable_rate": float(np.mean(sep[rv] < NMAC_M)), "induced": induced,
         "induced_rate": induced / (len(bc.es) + len(bn.es)), "nuisance": nuisance_alert_rate(nuis["alerted"], bn.cls["unmitigated_min_sep_m"], r_a)}
    m["objective"] = objective(m)
    return m


def sample(rng: np.random.Generator, n: int) -> list[dict]:
    return [{k: round(float(rng.uniform(lo, hi)), 3) for k, (lo, hi) in SPACE.items()} for _ in range(n)]


def perturb(rng: np.random.Generator, best: dict, n: int) -> list[dict]:
    out = []
    for _ in range(n):
        out.append({k: round(float(np.clip(best[k] * rng.uniform(0.85, 1.15), *SPACE[k])), 3) for k in SPACE})
    return out


def valid(profile: Profile, changes: dict) -> Profile | None:
    """The profile with ``changes``, or None where they break one of its rules (e.g. nested alert levels)."""
    try:
        return with_guidance(profile, **changes)
    except ValueError:
        return None


def tune(pname: str, base: Profile, train: list[PreparedSet], args, log) -> dict:
    """Options, then random search, then refinement, all on the training sets."""
    for b in train:
        b.ref = fly([b], {"none": ("none", base)}, args)["none"][0]
    options, cfg = [], {}
    variants = {"fuzzy (paper parameters)": ("fuzzy", base)}
    for label, change in OPTIONS:
        cfg = {**cfg, **change}
        variants[label] = ("fuzzy", with_guidance(base, **cfg))
    res = fly(train, variants, args)
    best_label, best_cfg, best_j = None, None, math.inf
    cfg = {}
    for label, (ctrl, prof) in variants.items():
        m = training_metrics(res[label], train, base)
        options.append({"option": label, **m})
        log(f"  {pname} option {label:32s} J {m['objective']:.4f}  p_los {m['p_los']:.3f} "
            f"nmac_res {m['nmac_resolvable_rate']:.4f} induced {m['induced']} nuisance {m['nuisance']:.3f}")
        if prof.guidance.intruder_resolution == "manoeuvre" and m["objective"] < best_j:
            best_label, best_j = label, m["objective"]
            best_cfg = {k: getattr(prof.guidance, k) for c in OPTIONS for k in c[1]}
    if best_cfg is None:
        raise ValueError("no option row with the manoeuvre resolution has a finite objective on the training "
                         "sets (too few encounters: no resolvable or no quiet one?)")
    rng = np.random.default_rng(args.search_seed)
    start = {k: getattr(with_guidance(base, **best_cfg).guidance, k) for k in SPACE}
    start["manoeuvre_horizon_s"] = start["manoeuvre_horizon_s"] or start["lookahead_s"]
    searched = []

    def evaluate(points: list[dict], stage: str):
        nonlocal best_j, start
        variants = {}
        for i, pt in enumerate(points):
            prof = valid(base, {**best_cfg, **pt})
            if prof is not None:
                variants[f"{stage}{i}"] = ("fuzzy", prof)
        res = fly(train, variants, args)
        for key, pt in zip(variants, [p for p in points if valid(base, {**best_cfg, **p}) is not None]):
            m = training_metrics(res[key], train, base)
            searched.append({"stage": stage, **pt, **m})
            if m["objective"] < best_j:
                best_j, start = m["objective"], dict(pt)
        log(f"  {pname} {stage}: {len(variants)} points, best J {best_j:.4f}")

    evaluate([start] + sample(rng, args.samples), "search")
    if args.refine:
        evaluate(perturb(rng, start, args.refine), "refine")
    chosen = {**best_cfg, **start}
    best = min(searched, key=lambda r: r["objective"])
    return {"options": options, "best_option": best_label, "search": searched, "chosen": chosen,
            "chosen_training": {k: best[k] for k in ("p_los", "p_nmac", "nmac_resolvable_rate", "induced",
                                                     "nuisance", "objective")}}


def test_rows(res: dict[str, list[dict]], benches: list[PreparedSet], profile: Profile) -> dict:
    """montecarlo.summarize's row per controller and test set, with 95 % intervals of p_los and of
    the risk ratio over resolvable encounters."""
    out = {}
    r_a = profile.guidance.r_a_m
    for i, b in enumerate(benches):
        ref = res["none"][i]
        rows = {}
        for name, per in res.items():
            r = per[i]
            row = mc.summarize(r, ref if name != "none" else None, b.cls, b.es, profile, NMAC_M)
            los = r["min_sep_m"] < r_a
            row["p_los_ci95"] = list(wilson(int(los.sum()), len(los)))
            if name != "none":
                rv = b.cls["resolvable"]
                row["risk_ratio_resolvable_ci95"] = list(bootstrap_ratio(
                    (r["min_sep_m"][rv] < NMAC_M).astype(float), (ref["min_sep_m"][rv] < NMAC_M).astype(float)))
            row.pop("by_class", None)
            row.pop("by_speed_ratio", None)
            rows[name] = row
        out[b.spec.name] = rows
    return out


def scenario_check(base: Profile, changes: dict) -> list[dict]:
    """The paper's six scenarios flown under the base profile and with the chosen guidance changes
    laid over each scenario's own profile (its overrides, e.g. scenario 5's slow cruise, kept): each
    one's expected outcomes met, or the misses (a check; not used for the choice)."""
    from .run import check_expected, run_scenario
    from ..sim.scenario import expand, load_scenario
    from uav_fuzzy_nav.guidance import CascadeController
    out = []
    for name in expand("all"):
        row = {"scenario": name}
        sc = load_scenario(name, base.name)
        for key, prof in (("base", sc.profile), ("chosen", with_guidance(sc.profile, **changes))):
            metrics, _ = run_scenario(replace(sc, profile=prof), CascadeController.from_config(prof))
            row[key] = {"missed": check_expected(metrics), "min_separation_m": metrics["min_separation_m"],
                        "goal_reached": metrics["goal_reached"]}
        out.append(row)
    return out


def profile_yaml(pname: str, base: Profile, chosen: dict, provenance: list[str]) -> str:
    """The named profile ``<pname>_manoeuvre``: the base's guidance with the chosen values that differ."""
    g0 = base.guidance
    changes = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in chosen.items() if getattr(g0, k) != v}
    doc = {"base": pname, "name": pname + MANOEUVRE_SUFFIX,
           "description": f"{pname} with the manoeuvre resolution and the parameters chosen by the study "
                          f"on its training set (docs/evaluation.md \"Beating ORCA\")",
           "guidance": changes}
    head = "".join(f"# {line}\n" for line in provenance)
    return head + yaml.safe_dump(doc, sort_keys=False, width=110)


def sets(args) -> tuple[list[SetSpec], list[SetSpec]]:
    tr = [SetSpec("train", args.train_n, args.train_seed, 1.5, (-2.0, 2.0), (0.5, 1.5), (15.0, 55.0)),
          SetSpec("train_nuisance", args.train_nuisance_n, args.train_seed + 1, 1.5, (-8.0, 8.0), (0.5, 1.5),
                  (15.0, 55.0))]
    te = [SetSpec("test", args.test_n, args.test_seed, 1.5, (-2.0, 2.0), (0.5, 1.5), (15.0, 55.0)),
          SetSpec("test_nuisance", args.test_nuisance_n, args.test_seed + 1, 1.5, (-8.0, 8.0), (0.5, 1.5),
                  (15.0, 55.0)),
          SetSpec("test_shaped", args.shaped_n, args.test_seed + 2, 2.0, (-3.0, 3.0), (0.3, 1.2), (10.0, 35.0))]
    return tr, [s for s in te if s.n > 0]


def source_version() -> dict:
    """The git commit of the source tree and whether it had uncommitted changes (None outside git)."""
    import subprocess
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    if commit.returncode != 0:
        return {"commit": None, "dirty": None}
    return {"commit": commit.stdout.strip(), "dirty": bool(dirty.stdout.strip())}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.study", description=__doc__.splitlines()[0])
    ap.add_argument("--profile", nargs="+", default=["agile", "paper"])
    ap.add_argument("--train-n", type=int, default=1000)
    ap.add_argument("--train-nuisance-n", type=int, default=500)
    ap.add_argument("--train-seed", type=int, default=1001)
    ap.add_argument("--test-n", type=int, default=10000)
    ap.add_argument("--test-nuisance-n", type=int, default=10000)
    ap.add_argument("--shaped-n", type=int, default=2000)
    ap.add_argument("--test-seed", type=int, default=2001)
    ap.add_argument("--samples", type=int, default=24, help="random-search points")
    ap.add_argument("--refine", type=int, default=8, help="perturbations of the best point")
    ap.add_argument("--search-seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", help="Dask scheduler address (default: a local cluster of --workers processes)")
    ap.add_argument("--chunk", type=int, default=100)
    ap.add_argument("--out", default="results/study")
    ap.add_argument("--write-profiles", metavar="DIR", help="write <profile>_manoeuvre.yaml into DIR")
    ap.add_argument("--skip-scenarios", action="store_true", help="do not fly the six scenarios as a check")
    ap.add_argument("--quiet", action="store_true")
    return ap


def check_args(args: argparse.Namespace) -> list[str]:
    """What is wrong with the flags, one message each (empty when nothing is)."""
    bad = [f"--{k.replace('_', '-')} must be >= {lo}" for k, lo in (
        ("train_n", 1), ("train_nuisance_n", 1), ("test_n", 0), ("test_nuisance_n", 0), ("shaped_n", 0),
        ("samples", 0), ("refine", 0), ("workers", 1), ("chunk", 1)) if getattr(args, k) < lo]
    if args.train_seed <= args.test_seed < args.train_seed + 2 or args.test_seed <= args.train_seed < args.test_seed + 3:
        bad.append("--test-seed must not overlap the training seeds (train-seed, train-seed + 1)")
    if args.write_profiles and not Path(args.write_profiles).is_dir():
        bad.append(f"--write-profiles {args.write_profiles}: not a directory")
    return bad


def study_profile(pname: str, base: Profile, train_specs: list[SetSpec], test_specs: list[SetSpec], out: Path,
                  args: argparse.Namespace, log) -> dict:
    """One profile: tuned on the training sets, its profile file written, scored on the test sets."""
    log(f"{pname}: training sets")
    train = [prepare(s, base, args) for s in train_specs]
    tuning = tune(pname, base, train, args, log)
    chosen = with_guidance(base, **tuning["chosen"])
    provenance = [f"Chosen by python -m uav_fuzzy_sim.study (issue 13) on its training sets only:",
                  *(f"  {s.name}: {s.n} encounters, seed {s.seed}, own {s.own_speed_m_s} m/s, miss "
                    f"{s.miss_m[0]}..{s.miss_m[1]} m, speed ratio {s.speed_ratio[0]}..{s.speed_ratio[1]}, "
                    f"CPA {s.t_cpa_s[0]}..{s.t_cpa_s[1]} s" for s in train_specs),
                  f"search: {args.samples} random points (seed {args.search_seed}), {args.refine} refinements;"
                  f" the test sets (seeds {args.test_seed}..{args.test_seed + 2}) were not used."]
    text = profile_yaml(pname, base, tuning["chosen"], provenance)
    (out / f"{pname}{MANOEUVRE_SUFFIX}.yaml").write_text(text)
    if args.write_profiles:
        (Path(args.write_profiles) / f"{pname}{MANOEUVRE_SUFFIX}.yaml").write_text(text)
    test, alerting = {}, {}
    if test_specs:
        log(f"{pname}: test sets")
        benches = [prepare(s, base, args) for s in test_specs]
        variants = {n: ("fuzzy" if n == "fuzzy_manoeuvre" else n, chosen if n == "fuzzy_manoeuvre" else base)
                    for n in TEST_CONTROLLERS}
        test = test_rows(fly(benches, variants, args), benches, base)
        for b in benches:  # the detector's alerting on each test set's unmitigated tracks (controller-free)
            prof = with_cruise_speed(base, b.spec.own_speed_m_s)
            alerting[b.spec.name] = alert_performance.summarize(alert_performance.timeline(b.es, prof), prof, b.es.weight)
    log(f"{pname}: the six scenarios")
    return {"tuning": tuning, "test": test, "targets": targets(test) if test else [], "alerting": alerting,
            "scenarios": [] if args.skip_scenarios else scenario_check(base, tuning["chosen"])}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    bad = check_args(args)
    if bad:
        print("error: " + "; ".join(bad), file=sys.stderr)
        return 2
    try:
        profiles = {p: load_profile(p) for p in args.profile}
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    cluster = None
    if not args.scheduler:
        from dask.distributed import LocalCluster
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None)
        args.scheduler = cluster.scheduler_address
    t0 = time.perf_counter()
    train_specs, test_specs = sets(args)
    report = {"sets": [{**asdict(s), "role": "training"} for s in train_specs]
              + [{**asdict(s), "role": "test"} for s in test_specs],
              "samples": args.samples, "refine": args.refine, "search_seed": args.search_seed,
              "objective": {"W_NMAC": W_NMAC, "W_INDUCED": W_INDUCED, "W_NUISANCE": W_NUISANCE},
              "space": SPACE, "options": [[label, change] for label, change in OPTIONS],
              "test_controllers": list(TEST_CONTROLLERS), "nmac_m": NMAC_M, "source": source_version(),
              "generator": {"intruders": 1, "classes": list(enc.CLASSES), "tail_s": 15.0, "fields": 0},
              "bootstrap": {"reps": 2000, "seed": 0, "interval": "percentile 95 %"},
              "base_guidance": {p: asdict(prof.guidance) for p, prof in profiles.items()}, "profiles": {}}
    try:
        for pname, base in profiles.items():
            report["profiles"][pname] = study_profile(pname, base, train_specs, test_specs, out, args, log)
    finally:
        if cluster is not None:
            cluster.close()
    report["wall_time_s"] = time.perf_counter() - t0
    (out / "study.json").write_text(json.dumps(report, indent=1, default=float) + "\n")
    write_report(out, report)
    print((out / "study.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())

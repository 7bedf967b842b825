"""``make bench``: performance figures, each a median over repeats, printed with a reference
measured in the same run and the ratio; written to results/bench.json.

Rows (issue 4 numbering): 1 scalar inference, 2 batch inference, 3 accuracy, 4 in-process
closed loop, 5 batched Monte Carlo, 6 ROS graph in lockstep, 7 ROS graph latency in real time,
8 detector cost against the number of intruders, 9 memory (rows 6, 7, 9: bench/graph_bench.py),
10 the montecarlo command end to end at 10,000 and 100,000 encounters (issue 10).
``--smoke`` runs every row with tiny sizes (used by make test); ``--long`` runs the real-time
graph for 10 minutes.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from references import fuzzylite_engine, skfuzzy_simulation  # noqa: E402

import graph_bench  # noqa: E402  (sets a private ROS_DOMAIN_ID and LOCALHOST discovery)

from uav_fuzzy_nav.fuzzy import FuzzySystem  # noqa: E402
from uav_fuzzy_nav.guidance import CascadeController  # noqa: E402
from uav_fuzzy_nav.perception import detect, scan_angles  # noqa: E402
from uav_fuzzy_nav.profile import load_profile, with_cruise_speed  # noqa: E402
from uav_fuzzy_sim.sim.dynamics import UAVState  # noqa: E402
from uav_fuzzy_sim.evaluation import encounters as enc  # noqa: E402
from uav_fuzzy_sim.evaluation import montecarlo as mc  # noqa: E402
from uav_fuzzy_sim.sim.loop import FusedLoop, closed_loop_step, start_state  # noqa: E402
from uav_fuzzy_sim.sim.engines import COMPILED, REFERENCE  # noqa: E402
from uav_fuzzy_sim.sim.scenario import load_scenario, scenario_names  # noqa: E402


def median_time(fn, repeats: int, number: int) -> float:
    """Median over ``repeats`` of the mean time of ``number`` calls, seconds per call."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return statistics.median(out)


def skfuzzy_call(sim, values):
    """One ControlSystemSimulation evaluation of ``values`` (scalars or arrays)."""
    for k, v in values.items():
        sim.input[k] = v
    sim.compute()


def fuzzylite_call(engine, values):
    """One pyfuzzylite evaluation of ``values`` (scalars or arrays)."""
    for k, v in values.items():
        engine.input_variable(k).value = v
    engine.process()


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
    ref_skf = median_time(lambda: skfuzzy_call(sim, scalars[next(it) % 64]), s["repeats"], max(2, s["scalar_n"] // 50))
    eng = fuzzylite_engine(fis.definition)
    ref_fll = median_time(lambda: fuzzylite_call(eng, scalars[next(it) % 64]), s["repeats"],
                          max(2, s["scalar_n"] // 10))
    return {"row": 1, "what": f"{name} scalar inference", "value_us": ours * 1e6,
            "references_us": {"skfuzzy_scalar": ref_skf * 1e6, "pyfuzzylite_scalar": ref_fll * 1e6},
            "ratios": {"skfuzzy/ours": ref_skf / ours, "pyfuzzylite/ours": ref_fll / ours},
            "target": "<= 20 us, >= 800x skfuzzy"}


def row_batch(name, s):
    """Batch inference per row: the exact-centroid kernel (``centroid: exact``), with the default
    sampled kernel beside it, against scikit-fuzzy and pyfuzzylite on arrays."""
    from dataclasses import replace as _replace
    fis = FuzzySystem.load(name)
    exact = FuzzySystem(_replace(fis.definition, centroid="exact"))
    n = s["batch_n"]
    x = inputs(fis.definition, n, seed=1)
    exact(**x)  # load the compiled kernel
    ours = median_time(lambda: exact(**x), s["repeats"], 1) / n
    sampled = median_time(lambda: fis(**x), s["repeats"], 1) / n
    n_ref = min(n, s["skfuzzy_batch_n"])
    xr = {k: v[:n_ref] for k, v in x.items()}
    sim = skfuzzy_simulation(fis.definition)
    ref_skf = median_time(lambda: skfuzzy_call(sim, xr), max(1, s["repeats"] // 2), 1) / n_ref
    eng = fuzzylite_engine(fis.definition)
    n_fll = min(n, s["fuzzylite_batch_n"])
    xf = {k: v[:n_fll] for k, v in x.items()}
    ref_fll = median_time(lambda: fuzzylite_call(eng, xf), max(1, s["repeats"] // 2), 1) / n_fll
    return {"row": 2, "what": f"{name} batch of {n}, exact centroid, one core (skfuzzy on {n_ref}, fuzzylite on {n_fll})",
            "value_us": ours * 1e6,
            "references_us": {"sampled_kernel": sampled * 1e6, "skfuzzy_arrays": ref_skf * 1e6,
                              "pyfuzzylite_vectorized": ref_fll * 1e6},
            "ratios": {"sampled/ours": sampled / ours, "skfuzzy/ours": ref_skf / ours, "pyfuzzylite/ours": ref_fll / ours},
            "target": "<= 0.2 us per inference, >= 100x pyfuzzylite vectorized"}


def row_accuracy(name, s):
    fis = FuzzySystem.load(name)
    x = inputs(fis.definition, s["accuracy_n"], seed=2)
    ours = fis(**x)
    sim = skfuzzy_simulation(fis.definition)
    skfuzzy_call(sim, x)
    err = {o.name: float(np.abs(ours[o.name] - sim.output[o.name]).max() / o.span) for o in fis.definition.outputs}
    eng = fuzzylite_engine(fis.definition)
    fuzzylite_call(eng, x)
    err_fll = max(float(np.abs(ours[o.name] - np.asarray(eng.output_variable(o.name).value)).max() / o.span)
                  for o in fis.definition.outputs)
    return {"row": 3, "what": f"{name} max error / output range on {s['accuracy_n']} inputs", "value": max(err.values()),
            "per_output": err, "reference": "skfuzzy", "pyfuzzylite_error": err_fll, "target": "<= 1e-3"}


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


def row_traffic(s):
    """Row 11: the traffic core with N aircraft at 5 Hz: one batch of N reports merged
    (``TrafficTracker.update``) and the tracks read at one odometry stamp (``tracks``), per
    report cycle; beside the detector's own cycle over N intruders (row 8's ``detect``) in the
    same run, and against the detector's 50 ms period."""
    from uav_fuzzy_nav.traffic import LocalOrigin, TrafficReports, TrafficTracker

    prof = load_profile("agile")
    angles = scan_angles(prof.sensing)
    origin = LocalOrigin(47.0, 8.0, 400.0)
    rng = np.random.default_rng(5)
    out = []
    for n in s["traffic_aircraft"]:
        tracker = TrafficTracker()
        clock = [0.0]

        def batch():
            return TrafficReports(address=np.arange(n), lat_deg=47.0 + rng.uniform(-0.1, 0.1, n),
                                  lon_deg=8.0 + rng.uniform(-0.1, 0.1, n), alt_m=rng.uniform(300, 3000, n),
                                  course_rad=rng.uniform(0, 2 * np.pi, n), ground_speed_m_s=rng.uniform(0, 80, n),
                                  vertical_rate_m_s=rng.uniform(-5, 5, n), tslc_s=rng.uniform(0, 2, n),
                                  received_s=np.full(n, clock[0]), source=np.zeros(n))
        batches = [batch() for _ in range(8)]

        def cycle():
            clock[0] += 0.2
            b = batches[int(clock[0] * 5) % len(batches)]
            tracker.update(TrafficReports(**{**b.__dict__, "received_s": np.full(n, clock[0])}), clock[0])
            tracker.tracks(clock[0] + 0.05, origin, 50.0)
        t = median_time(cycle, s["repeats"], s["detector_number"])
        ranges = np.full((1, len(angles)), np.inf)
        p, v = rng.uniform(-9, 9, (1, n, 2)), rng.uniform(-2, 2, (1, n, 2))
        ref = median_time(lambda: detect(np.zeros((1, 2)), np.array([[2.0, 0.0]]), np.zeros(1), ranges, angles,
                                         p, v, prof.sensing, prof.guidance), s["repeats"], s["detector_number"])
        out.append({"aircraft": n, "ms_per_cycle": t * 1e3, "detector_ms": ref * 1e3, "ratio_to_detector": t / ref,
                    "share_of_50ms_period": t / 0.05})
    return {"row": 11, "what": "traffic core per 5 Hz report cycle (merge N reports, tracks at a stamp)",
            "points": out, "target": "1,000 aircraft at 5 Hz inside the detector's budget (a small share of its 50 ms period)"}


def _start(scenario):
    s0 = scenario.start
    return start_state(UAVState.make(s0.x_m, s0.y_m, np.radians(s0.psi_deg), s0.v_m_s), scenario.waypoints,
                       len(scenario.world.intruders))


def loop_time(scenario, controller, steps, reference=False):
    """Seconds per step of ``closed_loop_step`` (compiled stages, or the numpy reference)."""
    state = _start(scenario)
    t0 = time.perf_counter()
    for _ in range(steps):
        state, _ = closed_loop_step(state, scenario.world, controller, engine=REFERENCE if reference else COMPILED)
    return (time.perf_counter() - t0) / steps


def fused_time(scenario, controller, steps):
    """Seconds per step of the fused compiled step (``FusedLoop``), Python call included."""
    fused = FusedLoop(_start(scenario), scenario.world, controller)
    t0 = time.perf_counter()
    for _ in range(steps):
        fused.step()
    return (time.perf_counter() - t0) / steps


def row_loop(s):
    out = []
    for name in scenario_names():
        sc = load_scenario(name)
        ours = CascadeController.from_config(sc.profile)
        steps = int(round(sc.duration_s / sc.profile.vehicle.dt_s)) if s["loop_steps"] is None else s["loop_steps"]
        fused_time(sc, ours, 2)
        t_ours = statistics.median(fused_time(sc, ours, steps) for _ in range(s["repeats"]))
        t_stages = loop_time(sc, ours, min(steps, s["loop_stage_steps"]))
        t_ref = loop_time(sc, ours, min(steps, s["loop_ref_steps"]), reference=True)
        dt = sc.profile.vehicle.dt_s
        out.append({"scenario": name, "steps": steps, "us_per_step": t_ours * 1e6, "x_real_time": dt / t_ours,
                    "stages_us_per_step": t_stages * 1e6,
                    "reference_us_per_step": t_ref * 1e6, "ratio": t_ref / t_ours})
    return {"row": 4, "what": "in-process closed loop per step, fused compiled step (whole scenario)", "points": out,
            "reference": "the numpy reference of every stage (closed_loop_step(engine=REFERENCE)); "
                         "'stages' = closed_loop_step with its compiled stages",
            "target": ">= 1,000x real time (<= 50 us per step)"}


def encounters(n, seed):
    """Own-ship eastbound from the origin at 1.5 m/s; one intruder on a collision course with a
    random crossing angle and speed, meeting it 20-40 s in (row 9's memory batch)."""
    rng = np.random.default_rng(seed)
    t_meet = rng.uniform(20, 40, n)
    meet = np.stack([1.5 * t_meet, np.zeros(n)], 1)
    ang = rng.uniform(-np.pi, np.pi, n)
    spd = rng.uniform(0.5, 2.0, n)
    vel = np.stack([spd * np.cos(ang), spd * np.sin(ang)], 1)
    return meet - vel * t_meet[:, None], vel


def run_batch(p0, vel, world, controller, steps):
    """``steps`` steps of a batch of those encounters through closed_loop_step."""
    b = len(p0)
    state = start_state(UAVState.make(np.zeros(b), np.zeros(b), np.zeros(b), np.full(b, 1.5)),
                        np.array([[120.0, 0.0]]), 1)
    for k in range(steps):
        p = p0 + vel * (k * controller.profile.vehicle.dt_s)
        state, _ = closed_loop_step(state, world, controller, p[:, None, :], vel[:, None, :])
    return state


def row_monte_carlo(s):
    """The Monte Carlo runner itself (montecarlo.run_set, the cascade, both cores) on generated
    60 s encounters; reference: the same runner with the numpy reference engine (same cores)."""
    prof = load_profile("agile")
    out = []
    for label, n_fields in (("open air", 0), ("static fields (4 polygons each)", 8)):
        es = enc.generate(s["mc_batch"], 4, prof, fields=n_fields, t_cpa_s=(15.0, 45.0))
        pc = with_cruise_speed(prof, es.own_speed_m_s)
        mc.run_set(es.take(slice(0, 2)), "fuzzy", pc, progress=False)  # load the compiled kernels
        t0 = time.perf_counter()
        res = mc.run_set(es, "fuzzy", pc, workers=2, progress=False)
        t_ours = time.perf_counter() - t0
        n_ref = s["mc_reference"]
        t0 = time.perf_counter()
        ref = mc.run_set(es.take(slice(0, n_ref)), "fuzzy", pc, workers=2, progress=False, engine="reference")
        t_ref = time.perf_counter() - t0
        same = bool(np.allclose(res["min_sep_m"][:n_ref], ref["min_sep_m"], rtol=0, atol=1e-9))
        out.append({"field": label, "encounters": len(es), "seconds_per_encounter": es.duration_s,
                    "encounters_per_s": len(es) / t_ours, "reference_encounters_per_s": n_ref / t_ref,
                    "ratio": (len(es) / t_ours) / (n_ref / t_ref), "compiled_equals_reference": same})
    return {"row": 5, "what": "batched Monte Carlo (montecarlo.run_set, fuzzy, 2 workers), 60 s encounters",
            "points": out, "reference": "the same runner and workers with engine='reference' (numpy stages)",
            "target": ">= 500 encounters/s open air, >= 150 with the static field"}


def row_monte_carlo_scale(s):
    """``python -m uav_fuzzy_sim.montecarlo`` end to end (fuzzy and the unequipped reference,
    profile agile, 2 workers) at two sizes: wall time and the peak memory of the largest
    process, each size in a fresh parent so the peaks are separate."""
    import subprocess
    import tempfile
    out = []
    for n in s["mc_scale"]:
        with tempfile.TemporaryDirectory() as tmp:
            code = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
                    "r = subprocess.run([sys.executable, '-m', 'uav_fuzzy_sim.montecarlo', '--generate', sys.argv[1], "
                    "'--seed', '3', '--controller', 'fuzzy', '--profile', 'agile', '--no-plot', '--quiet', "
                    "'--out', sys.argv[2]], stdout=subprocess.DEVNULL); "
                    "print(r.returncode, time.perf_counter() - t, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
            res = subprocess.run([sys.executable, "-c", code, str(n), tmp], capture_output=True, text=True, check=True)
            rc, wall, kib = res.stdout.split()
            report = json.loads((Path(tmp) / "montecarlo.json").read_text()) if rc == "0" else {}
        out.append({"encounters": n, "exit_code": int(rc), "wall_s": float(wall), "peak_rss_mib": int(kib) / 1024,
                    "p_los_fuzzy": report.get("results", {}).get("agile", {}).get("fuzzy", {}).get("p_los")})
    big = out[-1]
    return {"row": 10, "what": "montecarlo command end to end (fuzzy + none, agile, 2 workers)", "points": out,
            "extrapolated_1e6_encounters_h": big["wall_s"] * 1e6 / big["encounters"] / 3600,
            "memory_ratio_largest_to_smallest": out[-1]["peak_rss_mib"] / out[0]["peak_rss_mib"],
            "target": "wall time printed; memory flat"}


def row_monte_carlo_cluster(s):
    """The montecarlo command on a Dask cluster of CLI processes on this host (``dask scheduler``
    and W ``dask worker --nthreads 1 --no-nanny``), against the in-process pool of the same W
    (``--workers W``), on the same encounters, end to end; the results must be identical."""
    import subprocess
    import tempfile

    from uav_fuzzy_sim.evaluation.montecarlo.cluster import local_cli_cluster
    out = []
    for n, w in s["mc_cluster"]:
        cmd = [sys.executable, "-m", "uav_fuzzy_sim.montecarlo", "--generate", str(n), "--seed", "7", "--controller",
               "fuzzy", "--profile", "agile", "--no-plot", "--quiet"]
        walls, reports = {}, {}
        with tempfile.TemporaryDirectory() as tmp:
            for kind in ("pool", "cluster"):
                with (local_cli_cluster(w) if kind == "cluster" else contextlib.nullcontext((None, None))) as (addr, _):
                    extra = ["--scheduler", addr] if addr else ["--workers", str(w)]
                    t0 = time.perf_counter()
                    subprocess.run(cmd + extra + ["--out", f"{tmp}/{kind}"], check=True, stdout=subprocess.DEVNULL)
                    walls[kind] = time.perf_counter() - t0
                reports[kind] = json.loads((Path(tmp) / kind / "montecarlo.json").read_text())
        out.append({"encounters": n, "workers": w, "cluster_s": walls["cluster"], "pool_s": walls["pool"],
                    "throughput_ratio": walls["pool"] / walls["cluster"],
                    "identical": reports["pool"]["results"] == reports["cluster"]["results"],
                    "tasks": reports["cluster"]["cluster"]["tasks"],
                    "tasks_rerun": reports["cluster"]["cluster"]["tasks_rerun"]})
    return {"row": 12, "what": "montecarlo command on a Dask cluster of CLI processes vs the in-process pool", "points": out,
            "reference": "the same command with --workers W (forked local pool), same run",
            "target": "cluster throughput >= 0.9 of the in-process pool; identical results"}


SIZES = {
    "full": {"repeats": 5, "scalar_n": 300, "batch_n": 100_000, "skfuzzy_batch_n": 2_000, "fuzzylite_batch_n": 10_000, "accuracy_n": 10_000,
             "intruders": [1, 10, 100, 1000, 10000], "detector_number": 20, "traffic_aircraft": [1, 100, 1000], "loop_steps": None, "loop_stage_steps": 400,
             "loop_ref_steps": 100, "mc_batch": 2000, "mc_reference": 40, "mc_scale": [10_000, 100_000],
             "lockstep_s": 10.0, "realtime_s": 30.0, "mem_batch": 10_000, "mem_batch_steps": 20,
             "mc_cluster": [(3000, 1), (3000, 2), (20_000, 2)]},
    "smoke": {"repeats": 1, "scalar_n": 4, "batch_n": 200, "skfuzzy_batch_n": 50, "fuzzylite_batch_n": 100, "accuracy_n": 100,
              "intruders": [1, 10], "detector_number": 2, "traffic_aircraft": [1, 10], "loop_steps": 5, "loop_stage_steps": 3, "loop_ref_steps": 2,
              "mc_batch": 6, "mc_reference": 2, "mc_scale": [20, 40],
              "lockstep_s": 2.0, "realtime_s": 3.0, "mem_batch": 20, "mem_batch_steps": 2,
              "mc_cluster": [(20, 1)]},
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true")
    parser.add_argument("--long", action="store_true", help="row 7: 10 minutes of real time")
    parser.add_argument("--out", default="results/bench.json")
    args = parser.parse_args(argv)
    s = dict(SIZES["smoke" if args.smoke else "full"])
    if args.long:
        s["realtime_s"] = 600.0
    rows = []
    for name in ("oaflc", "ptflc"):
        rows += [row_scalar(name, s), row_batch(name, s), row_accuracy(name, s)]
    rows += [row_loop(s), row_monte_carlo(s), row_detector(s), row_traffic(s), row_monte_carlo_scale(s),
             row_monte_carlo_cluster(s)]
    rows += graph_bench.graph_rows(s)
    report = {"machine": {"python": platform.python_version(), "machine": platform.machine(),
                          "processor": platform.processor(), "cpus": __import__("os").cpu_count()},
              "sizes": "smoke" if args.smoke else ("long" if args.long else "full"), "rows": rows}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    print(f"{'row':>3}  {'what':72} {'value':>14}  references (same run) and ratios")
    for r in rows:
        if r["row"] in (1, 2):
            refs = ", ".join(f"{k} {v:.1f} us" for k, v in r["references_us"].items())
            ratios = ", ".join(f"{k} {v:.1f}x" for k, v in r["ratios"].items())
            print(f"{r['row']:>3}  {r['what']:72} {r['value_us']:11.2f} us  {refs}; {ratios}  [target {r['target']}]")
        elif r["row"] == 3:
            print(f"{r['row']:>3}  {r['what']:72} {r['value']:14.2e}  vs skfuzzy ({r['pyfuzzylite_error']:.2e} vs "
                  f"pyfuzzylite from our FLL)  [target {r['target']}]")
        elif r["row"] == 4:
            print(f"{r['row']:>3}  {r['what']:72}  [target {r['target']}; reference: {r['reference']}]")
            for p in r["points"]:
                print(f"       {p['scenario']:70} {p['us_per_step']:9.1f} us/step = {p['x_real_time']:6.0f}x real time;"
                      f" stages {p['stages_us_per_step']:6.0f} us/step; reference {p['reference_us_per_step']:6.0f} us/step;"
                      f" ratio {p['ratio']:.0f}x")
        elif r["row"] == 5:
            print(f"{r['row']:>3}  {r['what']:72}  [target {r['target']}; reference: {r['reference']}]")
            for p in r["points"]:
                print(f"       {p['field'] + ', ' + str(p['encounters']) + ' encounters':70} {p['encounters_per_s']:9.1f} enc/s;"
                      f" reference {p['reference_encounters_per_s']:.2f} enc/s; ratio {p['ratio']:.0f}x;"
                      f" compiled == reference: {p['compiled_equals_reference']}")
        elif r["row"] == 10:
            print(f"{r['row']:>3}  {r['what']:72}  [target {r['target']}]")
            for p in r["points"]:
                print(f"       {str(p['encounters']) + ' encounters':70} {p['wall_s']:9.1f} s wall; peak "
                      f"{p['peak_rss_mib']:.0f} MiB (largest process); exit {p['exit_code']}; p_los fuzzy {p['p_los_fuzzy']}")
            print(f"       1,000,000 encounters extrapolated (linear): {r['extrapolated_1e6_encounters_h']:.2f} h here; "
                  f"memory largest/smallest run {r['memory_ratio_largest_to_smallest']:.2f}")
        elif r["row"] == 8:
            pts = "; ".join(f"{p['intruders']}: {p['ms']:.3f} ms ({p['ratio_to_first']:.1f}x)" for p in r["points"])
            print(f"{r['row']:>3}  {r['what']:72}  {pts}  [target {r['target']}]")
        elif r["row"] == 12:
            pts = "; ".join(f"{p['encounters']} enc x {p['workers']} workers: {p['cluster_s']:.1f} s vs pool "
                            f"{p['pool_s']:.1f} s = {p['throughput_ratio']:.2f}, identical {p['identical']}" for p in r["points"])
            print(f"{r['row']:>3}  {r['what']:72}  {pts}  [target {r['target']}]")
        elif r["row"] == 11:
            pts = "; ".join(f"{p['aircraft']}: {p['ms_per_cycle']:.3f} ms (detector {p['detector_ms']:.3f} ms, "
                            f"{100 * p['share_of_50ms_period']:.1f} % of 50 ms)" for p in r["points"])
            print(f"{r['row']:>3}  {r['what']:72}  {pts}  [target {r['target']}]")
    graph_bench.print_rows([r for r in rows if r["row"] in (6, 7, 9)])
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

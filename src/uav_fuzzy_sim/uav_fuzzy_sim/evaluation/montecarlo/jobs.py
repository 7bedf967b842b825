"""Encounter sets cut into chunks and flown on local processes or a Dask cluster (``run_set``, ``run_jobs``), and the unequipped classification."""
from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np

from uav_fuzzy_nav.profile import Profile

from .. import classification
from .. import encounters as enc
from ...sim.faults import SensorFaults

from .engine import MANOEUVRE_M, _subset, run_chunk
from .scoring import summarize, summarize_equipped

def _task(args):
    """Picklable wrapper for process pools and Dask: (key, index array, chunk, ...) -> (key, index array, results)."""
    key, idx, sub, controller, profile, faults, seed, engine, intruder = args
    return key, idx, run_chunk(sub, controller, profile, faults, seed, engine=engine, intruder_controller=intruder)


def chunks(es: enc.EncounterSet, size: int) -> list[np.ndarray]:
    """Index arrays of at most ``size`` encounters, each within one static field."""
    out = []
    for f in np.unique(es.field):
        idx = np.flatnonzero(es.field == f)
        out += [idx[i:i + size] for i in range(0, len(idx), size)]
    return out


def run_set(es: enc.EncounterSet, controller: str, profile: Profile, faults: SensorFaults = SensorFaults(),
            workers: int = 1, scheduler: str | None = None, chunk: int = 250, seed: int = 0,
            progress: bool = True, label: str = "", engine: str = "compiled",
            intruder_controller: str | None = None) -> dict[str, np.ndarray]:
    """Every encounter of ``es`` under ``controller`` (intruders unequipped, or flying
    ``intruder_controller``); results in the order of ``es``."""
    job = Job(es, controller, profile, faults, seed, engine, intruder_controller)
    return run_jobs({label or controller: job}, workers, scheduler, chunk, progress)[label or controller]


@dataclass(frozen=True)
class Job:
    """One encounter set under one controller, profile and fault setting; intruders unequipped
    (``intruder_controller`` None) or equipped with that controller."""

    es: enc.EncounterSet
    controller: str
    profile: Profile
    faults: SensorFaults = SensorFaults()
    seed: int = 0
    engine: str = "compiled"
    intruder_controller: str | None = None


def run_jobs(jobs: dict[str, Job], workers: int = 1, scheduler: str | None = None, chunk: int = 250,
             progress: bool = True) -> dict[str, dict[str, np.ndarray]]:
    """Every job's encounters, all chunks of all jobs through one stream of tasks (so no worker
    waits for the last chunk of one job before the next starts); results per job key, in the
    order of its set.

    Chunks are handed out lazily, a few per worker at a time, each carrying only its own
    encounters: memory stays flat however large the set (results are 6 numbers per encounter).
    With several workers and no sensor faults a small set is cut finer (at least two chunks per
    worker); ``chunk`` stays the upper bound. With faults the chunks stay as given: each chunk's
    noise is seeded ``seed + chunk index``, so the partition is part of what makes a faulted run
    reproducible."""
    parts = {}
    for key, job in jobs.items():
        size = chunk
        if workers > 1 and not scheduler and not job.faults.active:
            size = min(chunk, max(16, -(-len(job.es) // (2 * workers))))
        parts[key] = chunks(job.es, size)

    def tasks():
        for key, job in jobs.items():
            for i, idx in enumerate(parts[key]):
                yield (key, idx, _subset(job.es, idx), job.controller, job.profile, job.faults, job.seed + i,
                       job.engine, job.intruder_controller)

    results: dict[str, dict[str, np.ndarray]] = {key: {} for key in jobs}

    def collect(key, idx, res):
        for k, v in res.items():
            if k not in results[key]:
                results[key][k] = np.empty(len(jobs[key].es), dtype=v.dtype)
            results[key][k][idx] = v
        bar.update(len(idx))

    total = sum(len(j.es) for j in jobs.values())
    bar = _progress(total, ", ".join(jobs) if len(jobs) == 1 else f"{len(jobs)} runs", progress)
    n_parts = sum(len(p) for p in parts.values())
    map_tasks(_task, tasks(), workers if n_parts > 1 else 1, scheduler, collect)
    bar.close()
    return results


def map_tasks(fn, tasks, workers: int, scheduler: str | None, collect) -> None:
    """``collect(*fn(t))`` for every task: on a Dask cluster, on ``workers`` forked local
    processes, or in this process; at most a few tasks in flight per worker."""
    if scheduler:
        from dask.distributed import wait

        from . import cluster
        with cluster.use(scheduler) as c:  # the command's session, if there is one
            _windowed(tasks, 4 * c.threads(), lambda t: c.submit(fn, t),
                      lambda fs: wait(fs, return_when="FIRST_COMPLETED"), collect)
    elif workers > 1:
        from concurrent.futures import FIRST_COMPLETED, wait
        pool = _pool(workers)
        _windowed(tasks, 2 * workers, lambda t: pool.submit(fn, t),
                  lambda fs: wait(fs, return_when=FIRST_COMPLETED), collect)
    else:
        for t in tasks:
            collect(*fn(t))


def session(scheduler: str | None):
    """A context in which every set flown on ``scheduler`` shares one client, whose ``report()``
    says how many tasks the scheduler ran again; a null context (yielding None) without one."""
    if not scheduler:
        return nullcontext()
    from . import cluster
    return cluster.session(scheduler)


_POOLS: dict[int, ProcessPoolExecutor] = {}


def _pool(workers: int) -> ProcessPoolExecutor:
    """One pool of forked workers per size, kept for the whole command: the workers load the
    compiled kernels once, not once per controller and fault level (tasks carry all they need)."""
    if workers not in _POOLS:
        import atexit
        import multiprocessing as mp
        _POOLS[workers] = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork"))
        atexit.register(_POOLS[workers].shutdown)
    return _POOLS[workers]


def _classify_task(args):
    start, sub, profile, threshold_m = args
    return start, classification.classify(sub, profile, threshold_m)


def classify_set(es: enc.EncounterSet, profile: Profile, threshold_m: float, workers: int = 1,
                 scheduler: str | None = None, block: int = 2000) -> dict[str, np.ndarray]:
    """``classification.classify`` in blocks on the same workers as the encounters (identical result)."""
    out: dict[str, np.ndarray] = {}

    def collect(start, res):
        for k, v in res.items():
            if k not in out:
                out[k] = np.empty(len(es), dtype=v.dtype)
            out[k][start:start + len(v)] = v

    tasks = ((i, es.take(slice(i, i + block)), profile, threshold_m) for i in range(0, len(es), block))
    map_tasks(_classify_task, tasks, workers if len(es) > block else 1, scheduler, collect)
    return out


def _windowed(tasks, window: int, submit, wait_some, collect) -> None:
    """Keep at most ``window`` tasks in flight; collect each result as it completes."""
    pending = set()
    for t in tasks:
        pending.add(submit(t))
        if len(pending) >= window:
            done, pending = wait_some(pending)
            for fut in done:
                collect(*fut.result())
    while pending:
        done, pending = wait_some(pending)
        for fut in done:
            collect(*fut.result())


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="enc", disable=not enabled, file=sys.stderr, leave=False)




def run_equipped(es: enc.EncounterSet, n: int, own: list[str], intruders: list[str], raw: dict, cls: dict,
                 prof: Profile, faults: SensorFaults, args) -> tuple[dict, dict]:
    """The equipped rows of one profile on the first ``n`` encounters of ``es``: every own
    controller against every intruder controller (``C vs X``), and ``C vs unequipped`` on the same
    encounters (from ``raw``, the unequipped runs, or flown here for an own controller not among
    them). The reference of risk ratio and induced LOS is ``raw["none"]`` on those encounters.
    Returns (the report section, the per-encounter results of the rows flown here)."""
    sub = es if n == len(es) else _subset(es, np.arange(n))
    jobs = {f"{c} vs {x}": Job(sub, c, prof, faults, args.seed, args.engine, x) for c in own for x in intruders}
    jobs.update({f"{c} vs unequipped": Job(sub, c, prof, faults, args.seed, args.engine) for c in own if c not in raw})
    wall0 = time.perf_counter()
    runs = run_jobs(jobs, args.workers, args.scheduler, args.chunk, not args.quiet)
    wall = time.perf_counter() - wall0
    head = lambda r: {k: v[:n] for k, v in r.items()}  # noqa: E731
    ref, cls_sub = head(raw["none"]), head(cls)
    rows = {"none vs unequipped": summarize(ref, None, cls_sub, sub, prof, args.nmac_m)}
    for c in own:
        if c != "none":
            rows[f"{c} vs unequipped"] = summarize(head(raw[c]) if c in raw else runs[f"{c} vs unequipped"], ref,
                                                   cls_sub, sub, prof, args.nmac_m)
        for x in intruders:
            rows[f"{c} vs {x}"] = summarize_equipped(runs[f"{c} vs {x}"], ref, cls_sub, sub, prof, args.nmac_m)
    section = {"encounters": n, "own_controllers": own, "intruder_controllers": intruders,
               "manoeuvre_m": MANOEUVRE_M, "stack_speed_step_m_s": enc.STACK_SPEED_STEP_M_S,
               "wall_time_s": wall, "rows": rows}
    return section, runs

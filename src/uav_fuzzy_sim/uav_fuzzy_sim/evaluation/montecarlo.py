"""``python -m uav_fuzzy_sim.montecarlo``: safety of the resolution stages over many encounters.

Runs an encounter set (``--encounters FILE`` or ``--generate N --seed S``) through the batched
in-process core for each controller (``--controller``, default all of
``uav_fuzzy_nav.baselines.CONTROLLERS``) and profile, in chunks, on ``--workers K`` local
processes or on a Dask cluster (``--scheduler ADDRESS``), with a progress bar. The core is the
compiled one (the cascade's chunks fly whole in one kernel call); ``--engine reference`` runs
the numpy reference stages instead, with the same results. Writes ``DIR/montecarlo.json``,
``DIR/report.md`` and plots.

Metrics per controller and profile (separation is centre to centre, own-ship to intruder):
``p_los`` (min separation < r_a), ``p_nmac`` (< ``--nmac-m``), ``risk_ratio`` (p_nmac / p_nmac of
``none`` on the same encounters, bootstrap 95 % interval), ``induced_los`` (encounters ``none``
passes with >= r_a that the controller does not), ``alert_rate_no_conflict`` (share of the
encounters whose unmitigated separation is >= r_a in which the controller manoeuvres),
path-length overhead, time to rejoin the route, NMACs among *resolvable* encounters
(``encounters.classify``), and outcomes by encounter class, angle and speed ratio.

*Equipped intruders* (``--intruder-controller X [X ...]``): the same encounters again with every
intruder flying controller X (``encounters.intruder_vehicle`` and ``intruder_stack``: its own
speed; its course as its mission), one row per own controller (``--equipped-controllers``,
default ``--controller``) and X (``fuzzy vs orca``), optionally on the first ``--equipped-n``
encounters. The own-ship batch and each intruder index are ``fleet.Agent``s
stepped together by ``fleet.step_agents`` (each senses the others through its own field of
regard and range); every figure comes from the true positions at every step. The reference of
their risk ratio and induced LOS stays ``none`` against unequipped intruders on the same
encounters; they add the intruder's alert rate (its mode left CRUISE), its manoeuvre rate (its
true position >= ``MANOEUVRE_M`` off its unmitigated straight-line position at some step) and
the pair's minimum separation.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, fields, is_dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from uav_fuzzy_nav.baselines import CONTROLLERS, make_controller
from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.guidance import CRUISE
from uav_fuzzy_nav.profile import Profile, load_profile, with_cruise_speed

from . import encounters as enc
from ..sim.dynamics import UAVState, clamp_command
from ..sim.faults import FaultInjector, SensorFaults
from ..sim import compiled
from .fleet import Agent, step_agents
from ..sim.loop import FusedLoop, closed_loop_step, start_state
from ..sim.separation import centre_separation
from ..sim.world import World
from .statistics import bootstrap_ratio, induced_los, no_conflict, nuisance_alert_rate

PER_ENCOUNTER = ("min_sep_m", "min_static_m", "alerted", "path_m", "progress_m", "rejoin_s")
#: the equipped runs' extra per-encounter results: any intruder's mode left CRUISE; the largest
#: distance of an intruder's true position from its unmitigated straight-line position
EQUIPPED_PER_ENCOUNTER = ("intruder_alerted", "intruder_max_dev_m")
#: an equipped intruder *manoeuvred* when its true position got this far off its straight line (m)
MANOEUVRE_M = 0.1


def _subset(es: enc.EncounterSet, idx: np.ndarray) -> enc.EncounterSet:
    return es.take(idx)


def run_chunk(es: enc.EncounterSet, controller: str, profile: Profile, faults: SensorFaults, seed: int,
              route_tol_m: float = 0.5, engine: str = "compiled",
              intruder_controller: str | None = None) -> dict[str, np.ndarray]:
    """Fly one chunk (every encounter in one static field) as one batch; per-encounter results.

    ``engine``: ``compiled`` flies the cascade's encounters whole in one compiled call
    (``compiled.fly_encounters``) when it can (a cascade controller, no sensor faults, unequipped
    intruders), and every other case through ``closed_loop_step``'s compiled stages; ``reference``
    runs the numpy reference of every stage. The results are the same (a test checks it on a saved
    set). ``intruder_controller``: the intruders fly that controller (``_fly_equipped``) instead
    of straight lines; sensor faults then apply to the own-ship's sensing only."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    fields = set(es.field.tolist())
    if len(fields) != 1:
        raise ValueError("a chunk must share one static field")
    f = fields.pop()
    world = World(polygons=es.fields[f]) if f >= 0 else World()
    ctrl = make_controller(controller, profile)
    B, N = es.intruder_p0.shape[:2]
    dt = profile.vehicle.dt_s
    steps = int(round(es.duration_s / dt))
    state = start_state(UAVState.make(np.zeros(B), np.zeros(B), np.zeros(B), np.full(B, es.own_speed_m_s)),
                        es.route_end[None], N)
    inject = FaultInjector(faults, seed, profile.sensing.range_m) if faults.active else None
    truth = OwnTruth(B, world if f >= 0 else None, route_tol_m, dt)
    if intruder_controller is not None:
        return _fly_equipped(es, state, world, ctrl, intruder_controller, profile, steps, truth, inject,
                             engine == "reference")
    if engine == "compiled" and not faults.active and getattr(ctrl, "compiled", False):
        return _fly_compiled(es, state, world, ctrl, steps, f >= 0, route_tol_m)
    for k in range(steps):
        t = k * dt
        p = es.intruder_p0 + es.intruder_v * t
        pos = state.uav.position
        truth.before_step(pos, p)
        state, rec = closed_loop_step(state, world, ctrl, p, es.intruder_v, perceive=inject,
                                      reference=engine == "reference")
        truth.after_step(k, pos, state, rec.command.mode != CRUISE)
    return truth.results(state.uav.x_m)


ENGINES = ("compiled", "reference")


class OwnTruth:
    """``run_chunk``'s ground-truth bookkeeping of the own-ship batch, from true positions at
    every step (``compiled.fly_encounters`` mirrors it inside its kernel): minimum separation to
    the intruders and to static obstacles (``world``; None in open air), manoeuvre, path, rejoin."""

    def __init__(self, batch: int, world: World | None, route_tol_m: float, dt_s: float):
        self.world, self.route_tol_m, self.dt_s = world, route_tol_m, dt_s
        self.min_sep = np.full(batch, np.inf)
        self.min_static = np.full(batch, np.inf)
        self.alerted = np.zeros(batch, dtype=bool)
        self.path = np.zeros(batch)
        self.last_alert = np.full(batch, -1)
        self.rejoined = np.full(batch, -1)

    def before_step(self, pos: np.ndarray, intruder_p: np.ndarray) -> None:
        """The true own-ship (B, 2) and intruder (B, N, 2) positions at the start of a step."""
        self.min_sep = np.minimum(self.min_sep, centre_separation(pos, intruder_p).min(axis=1))
        if self.world is not None:
            self.min_static = np.minimum(self.min_static, self.world.static_separation(pos).min(axis=1))

    def after_step(self, k: int, pos: np.ndarray, state, alert: np.ndarray) -> None:
        """Step ``k`` flown from ``pos`` to ``state`` (a LoopState) with ``alert`` (mode not CRUISE)."""
        self.alerted |= alert
        self.last_alert = np.where(alert, k, self.last_alert)
        new = state.uav.position
        self.path += np.linalg.norm(new - pos, axis=-1)
        on_route = (np.abs(new[:, 1]) < self.route_tol_m) & (np.abs(state.uav.psi_rad) < np.radians(10.0))
        self.rejoined = np.where(alert, -1, np.where((self.rejoined < 0) & (self.last_alert >= 0) & on_route, k,
                                                     self.rejoined))

    def results(self, progress_m: np.ndarray) -> dict[str, np.ndarray]:
        return _results(self.min_sep, self.min_static, self.alerted, self.path, progress_m, self.last_alert,
                        self.rejoined, self.dt_s)


class PerVehicle:
    """One resolution stage (a ``CONTROLLERS`` name) for B vehicles that differ in speed (equipped
    intruders), so that one ``fleet.Agent`` holds them all.

    ``stacks``: each row's stack configuration (``encounters.intruder_stack``); one controller per
    distinct one, stepping its rows (they may differ only in v_min, v_max and cruise speed: one
    scan and one ``detect`` serve the batch). ``v_range_m_s`` (2, B): each row's vehicle speed
    range (``encounters.intruder_vehicle``); every speed command is clipped to its row's range, so
    the loop's dynamics (``profile``: v_min..v_max spanning every row) fly each vehicle within its
    own. One controller call per distinct stack per step (profiled here: about 0.1 ms for the
    cascade, 0.4 ms for ORCA with nothing in view)."""

    def __init__(self, name: str, stacks: Sequence[Profile], v_range_m_s: np.ndarray):
        rows: dict[Profile, list[int]] = {}
        for b, prof in enumerate(stacks):
            rows.setdefault(prof, []).append(b)
        self._v_range = np.asarray(v_range_m_s, dtype=float)
        if self._v_range.shape != (2, len(stacks)) or np.any(self._v_range[0] > self._v_range[1]):
            raise ValueError(f"v_range_m_s must be (2, {len(stacks)}) with low <= high")
        first = stacks[0]
        lim = replace(first.vehicle, v_min_m_s=min(min(p.vehicle.v_min_m_s for p in rows), self._v_range[0].min()),
                      v_max_m_s=max(max(p.vehicle.v_max_m_s for p in rows), self._v_range[1].max()))
        for prof in rows:
            same = replace(prof, name=first.name, description=first.description,
                           vehicle=replace(prof.vehicle, v_min_m_s=lim.v_min_m_s, v_max_m_s=lim.v_max_m_s),
                           guidance=replace(prof.guidance, cruise_speed_m_s=first.guidance.cruise_speed_m_s))
            if same != replace(first, vehicle=lim):
                raise ValueError("PerVehicle stacks may differ only in v_min_m_s, v_max_m_s and cruise_speed_m_s")
        self.name = name
        self.profile = replace(first, vehicle=lim)
        self.groups = [(make_controller(name, prof), _index(idx)) for prof, idx in rows.items()]
        self.ranges: np.ndarray | None = None

    def observe_scan(self, ranges: np.ndarray) -> None:
        self.ranges = ranges

    def step(self, det, position, psi, v, omega, waypoint, final, state):
        return self._step(False, det, position, psi, v, omega, waypoint, final, state)

    def step_reference(self, det, position, psi, v, omega, waypoint, final, state):
        return self._step(True, det, position, psi, v, omega, waypoint, final, state)

    def _step(self, reference, det, position, psi, v, omega, waypoint, final, state):
        B = len(psi)
        final = np.broadcast_to(final, (B,))
        rows = [r for _, r in self.groups]
        cmds, states = [], []
        for (ctrl, r), det_r, state_r in zip(self.groups, _split_rows(det, rows), _split_rows(state, rows)):
            observe = getattr(ctrl, "observe_scan", None)
            if observe is not None and self.ranges is not None:
                observe(self.ranges[r])
            fn = getattr(ctrl, "step_reference", ctrl.step) if reference else ctrl.step
            cmd, st = fn(det_r, position[r], psi[r], v[r], omega[r], waypoint[r], final[r], state_r)
            cmds.append(cmd)
            states.append(st)
        cmd = _merge(B, rows, cmds)
        v_c, w_c = clamp_command(cmd.v_m_s, cmd.omega_rad_s, self.profile.vehicle)  # non-finite, turn rate
        cmd = replace(cmd, v_m_s=np.clip(v_c, self._v_range[0], self._v_range[1]), omega_rad_s=w_c)
        return cmd, _merge(B, rows, states)


def _index(idx: list[int]):
    """A slice where the rows are contiguous (a view, cheaper than fancy indexing), else an array."""
    return slice(idx[0], idx[-1] + 1) if idx == list(range(idx[0], idx[-1] + 1)) else np.array(idx)


_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def _field_names(cls: type) -> tuple[str, ...] | None:
    """The field names of a dataclass type (cached), None for anything else."""
    if cls not in _FIELD_NAMES:
        _FIELD_NAMES[cls] = tuple(f.name for f in fields(cls)) if is_dataclass(cls) else None
    return _FIELD_NAMES[cls]


def _split_rows(obj, groups: list) -> list:
    """``[perception.take_rows(obj, rows) for rows in groups]`` (every array of a nested dataclass
    indexed along its first axis), walking the dataclass once for all groups."""
    names = _field_names(type(obj))
    if names is None:
        return [None if obj is None else obj[rows] for rows in groups]
    cls = type(obj)
    return [cls(*vals) for vals in zip(*(_split_rows(getattr(obj, n), groups) for n in names))]


def _merge(batch: int, rows: list, parts: list):
    """One dataclass of (batch, ...) arrays from ``parts`` (the same dataclass) holding ``rows`` each."""
    out = []
    for n in _field_names(type(parts[0])):
        arrs = [np.asarray(getattr(p, n)) for p in parts]
        a = np.empty((batch,) + arrs[0].shape[1:], dtype=arrs[0].dtype)
        for r, x in zip(rows, arrs):
            a[r] = x
        out.append(a)
    return type(parts[0])(*out)


def _fly_equipped(es, own_state, world, own_ctrl, intruder: str, profile: Profile, steps: int, truth: OwnTruth,
                  inject, reference: bool) -> dict[str, np.ndarray]:
    """The chunk with equipped intruders: the own-ship batch and each intruder index one
    ``fleet.Agent`` of B vehicles (the intruders flown by ``PerVehicle(intruder, ...)``: each its
    ``encounters.intruder_vehicle`` and ``intruder_stack`` for its speed, its mission
    ``encounters.course_waypoints``), all stepped together by ``fleet.step_agents``. Every result
    comes from the true positions."""
    B, N = es.intruder_p0.shape[:2]
    speed = es.intruder_speed_m_s
    course = np.arctan2(es.intruder_v[..., 1], es.intruder_v[..., 0])
    goal = enc.course_waypoints(es)
    agents = [Agent("own", own_ctrl, own_state, inject)]
    for j in range(N):
        vehicles = [enc.intruder_vehicle(profile, s) for s in speed[:, j]]
        ctrl = PerVehicle(intruder, [enc.intruder_stack(profile, s) for s in speed[:, j]],
                          np.array([[v.v_min_m_s for v in vehicles], [v.v_max_m_s for v in vehicles]]))
        uav = UAVState.make(es.intruder_p0[:, j, 0], es.intruder_p0[:, j, 1], course[:, j], speed[:, j])
        agents.append(Agent(f"intruder_{j}", ctrl, start_state(uav, goal[:, j, None, :], N)))
    dt = profile.vehicle.dt_s
    int_alerted = np.zeros(B, dtype=bool)
    int_dev = np.zeros(B)
    for k in range(steps):
        pos = agents[0].state.uav.position
        ip = np.stack([a.state.uav.position for a in agents[1:]], axis=1)  # (B, N, 2)
        truth.before_step(pos, ip)
        int_dev = np.maximum(int_dev, np.linalg.norm(ip - (es.intruder_p0 + es.intruder_v * (k * dt)), axis=-1)
                             .max(axis=1))
        records = step_agents(agents, world, reference=reference)
        truth.after_step(k, pos, agents[0].state, records[0].command.mode != CRUISE)
        for rec in records[1:]:
            int_alerted |= rec.command.mode != CRUISE
    return {**truth.results(agents[0].state.uav.x_m), "intruder_alerted": int_alerted, "intruder_max_dev_m": int_dev}


def _results(min_sep, min_static, alerted, path, progress, last_alert, rejoined, dt) -> dict[str, np.ndarray]:
    rejoin = np.where(last_alert < 0, 0.0, np.where(rejoined >= 0, (rejoined - last_alert) * dt, np.nan))
    return {"min_sep_m": min_sep, "min_static_m": min_static, "alerted": alerted, "path_m": path,
            "progress_m": progress, "rejoin_s": rejoin}


def _fly_compiled(es, state, world, ctrl, steps, has_static, route_tol_m) -> dict[str, np.ndarray]:
    """The whole chunk in one compiled call: the fused step plus run_chunk's bookkeeping."""
    fl = FusedLoop(state, world, ctrl)
    B = len(fl.x)
    p0 = np.ascontiguousarray(es.intruder_p0, dtype=float)
    iv = np.ascontiguousarray(es.intruder_v, dtype=float)
    min_sep, min_static, path = np.full(B, np.inf), np.full(B, np.inf), np.zeros(B)
    alerted = np.zeros(B, dtype=bool)
    last_alert, rejoined = np.full(B, -1, dtype=np.int64), np.full(B, -1, dtype=np.int64)
    compiled.fly_encounters(steps, fl.x, fl.y, fl.psi, fl.v, fl.w, fl.waypoints, fl.status, fl.active,
                            fl.g_mode, fl.g_dir, fl.g_sdir, p0, iv, fl.rel, *fl.kernel_args, *fl.scratch, fl.cmd,
                            np.empty_like(p0), bool(has_static), float(route_tol_m), float(np.radians(10.0)),
                            min_sep, min_static, alerted, path, last_alert, rejoined)
    return _results(min_sep, min_static, alerted, path, fl.x, last_alert, rejoined, ctrl.profile.vehicle.dt_s)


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
        from dask.distributed import Client, wait
        with Client(scheduler) as client:
            window = 4 * max(1, sum(client.nthreads().values()))
            _windowed(tasks, window, lambda t: client.submit(fn, t, pure=False),
                      lambda fs: wait(fs, return_when="FIRST_COMPLETED"), collect)
    elif workers > 1:
        from concurrent.futures import FIRST_COMPLETED, wait
        pool = _pool(workers)
        _windowed(tasks, 2 * workers, lambda t: pool.submit(fn, t),
                  lambda fs: wait(fs, return_when=FIRST_COMPLETED), collect)
    else:
        for t in tasks:
            collect(*fn(t))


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
    return start, enc.classify(sub, profile, threshold_m)


def classify_set(es: enc.EncounterSet, profile: Profile, threshold_m: float, workers: int = 1,
                 scheduler: str | None = None, block: int = 2000) -> dict[str, np.ndarray]:
    """``encounters.classify`` in blocks on the same workers as the encounters (identical result)."""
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


# --- metrics ---------------------------------------------------------------------------------
def summarize(res: dict, ref: dict | None, cls: dict, es: enc.EncounterSet, profile: Profile, nmac_m: float) -> dict:
    r_a = profile.guidance.r_a_m
    sep = res["min_sep_m"]
    los, nmac = sep < r_a, sep < nmac_m
    out = {"encounters": len(sep), "p_los": float(los.mean()), "p_nmac": float(nmac.mean()),
           "min_separation_m": float(sep.min()), "median_min_separation_m": float(np.median(sep))}
    if np.isfinite(res["min_static_m"]).any():
        out["p_static_collision"] = float((res["min_static_m"] <= 0).mean())
    if ref is not None:
        ref_nmac = ref["min_sep_m"] < nmac_m
        out["risk_ratio"] = float(nmac.mean() / ref_nmac.mean()) if ref_nmac.any() else float("nan")
        out["risk_ratio_ci95"] = list(bootstrap_ratio(nmac.astype(float), ref_nmac.astype(float)))
        out["induced_los"] = induced_los(sep, ref["min_sep_m"], r_a)
        rv = cls["resolvable"]
        ref_rv = ref_nmac[rv]
        out["risk_ratio_resolvable"] = float(nmac[rv].mean() / ref_rv.mean()) if ref_rv.any() else float("nan")
    out["no_conflict_encounters"] = int(no_conflict(cls["unmitigated_min_sep_m"], r_a).sum())
    out["alert_rate_no_conflict"] = nuisance_alert_rate(res["alerted"], cls["unmitigated_min_sep_m"], r_a)
    out["alert_rate"] = float(res["alerted"].mean())
    overhead = res["path_m"] / np.maximum(res["progress_m"], 1e-9) - 1.0
    out["path_overhead_pct"] = float(100 * np.mean(overhead))
    rej = res["rejoin_s"][res["alerted"]]
    out["rejoin_median_s"] = float(np.nanmedian(rej)) if np.isfinite(rej).any() else float("nan")
    out["never_rejoined"] = int(np.sum(np.isnan(rej)))
    out["alerted"] = int(res["alerted"].sum())
    resolvable = cls["resolvable"]
    out["resolvable_encounters"] = int(resolvable.sum())
    out["nmac_resolvable"] = int(np.sum(nmac & resolvable))
    out["nmac_unresolvable"] = int(np.sum(nmac & ~resolvable))
    out["by_class"] = {k: {"n": int(np.sum(es.kind == k)), "p_los": float(los[es.kind == k].mean()),
                           "p_nmac": float(nmac[es.kind == k].mean())} for k in enc.CLASSES if np.any(es.kind == k)}
    slow = es.speed_ratio[:, 0] < 1.0
    out["by_speed_ratio"] = {name: {"n": int(m.sum()), "p_los": float(los[m].mean()), "p_nmac": float(nmac[m].mean())}
                             for name, m in (("intruder slower", slow), ("intruder faster", ~slow)) if m.any()}
    return out


def by_angle(res: dict, es: enc.EncounterSet, r_a: float, width_deg: float = 30.0) -> dict:
    a = es.angle_deg[:, 0] % 360.0
    bins = np.arange(0, 360 + width_deg, width_deg)
    which = np.digitize(a, bins) - 1
    los = res["min_sep_m"] < r_a
    return {f"{bins[i]:.0f}-{bins[i + 1]:.0f}": float(los[which == i].mean()) if np.any(which == i) else float("nan")
            for i in range(len(bins) - 1)}


# --- report ----------------------------------------------------------------------------------
def _fmt(v, pct=False):
    if isinstance(v, float):
        if not np.isfinite(v):
            return "n/a"
        return f"{v:.3f}" if not pct else f"{v:.1f}"
    return str(v)


def write_report(out: Path, report: dict, plots: bool) -> None:
    lines = [f"# Monte Carlo safety report\n", f"Encounters: {report['encounters']} (seed {report['seed']}, "
             f"source {report['source']}); NMAC below {report['nmac_m']} m; LOS below r_a; sensor faults: "
             f"{report['faults']}.\n", "Resolvable: some manoeuvre of a simple family (straight, or turns at 1/2 "
             "and full rate for 1-8 s or to the end, at v_min or v_max) started when the intruder first enters "
             "the field of regard and range keeps it at or above the NMAC distance (`encounters.classify`).\n"]
    for prof, rows in report["results"].items():
        c = report["classification"][prof]
        lines.append(f"\n## Profile `{prof}`\n\nResolvable encounters: {c['resolvable']} of {report['encounters']}; "
                     f"never seen before the CPA: {c['never_seen']}.\n")
        lines.append("| controller | p_los | p_nmac | risk ratio (95 % CI) | risk ratio, resolvable | induced LOS | "
                     "NMAC resolvable / unresolvable | alert rate, no conflict | path overhead % | rejoined route (of alerted), "
                     "median s | min sep m |")
        lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for name, m in rows.items():
            rr = (f"{_fmt(m['risk_ratio'])} ({_fmt(m['risk_ratio_ci95'][0])}-{_fmt(m['risk_ratio_ci95'][1])})"
                  if "risk_ratio" in m else "—")
            rrr = _fmt(m["risk_ratio_resolvable"]) if "risk_ratio_resolvable" in m else "—"
            lines.append(f"| {name} | {m['p_los']:.3f} | {m['p_nmac']:.4f} | {rr} | {rrr} | {m.get('induced_los', '—')} | "
                         f"{m['nmac_resolvable']} / {m['nmac_unresolvable']} | {_fmt(m['alert_rate_no_conflict'])} | "
                         f"{_fmt(m['path_overhead_pct'], True)} | {m.get('alerted', 0) - m['never_rejoined']} of {m.get('alerted', '?')}, "
                         f"{_fmt(m['rejoin_median_s'], True)} | "
                         f"{m['min_separation_m']:.2f} |")
        lines.append("\np_los / p_nmac by encounter class:\n")
        classes = [k for k in enc.CLASSES if any(k in m["by_class"] for m in rows.values())]
        lines.append("| controller | " + " | ".join(classes) + " | intruder slower | intruder faster |")
        lines.append("|---|" + "---|" * (len(classes) + 2))
        for name, m in rows.items():
            cells = [f"{m['by_class'][k]['p_los']:.3f} / {m['by_class'][k]['p_nmac']:.3f}" for k in classes]
            cells += [f"{m['by_speed_ratio'][k]['p_los']:.3f} / {m['by_speed_ratio'][k]['p_nmac']:.3f}"
                      if k in m["by_speed_ratio"] else "—" for k in ("intruder slower", "intruder faster")]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        if plots:
            lines.append(f"\n![min separation]({prof}_min_separation.png) ![by angle]({prof}_los_by_angle.png)\n")
        if report.get("equipped", {}).get(prof):
            lines += _equipped_lines(report["equipped"][prof], report["encounters"])
    if report.get("sweeps"):
        lines.append("\n## Sensor faults\n")
        for key, sweep in report["sweeps"].items():
            lines.append(f"\n{sweep['what']} (profile `{sweep['profile']}`, first {sweep['encounters']} encounters):\n")
            lines.append("| controller | " + " | ".join(str(lv) for lv in sweep["levels"]) + " |")
            lines.append("|---|" + "---|" * len(sweep["levels"]))
            for name, vals in sweep["p_los"].items():
                lines.append(f"| {name} p_los | " + " | ".join(f"{v:.3f}" for v in vals) + " |")
            for name, vals in sweep["p_nmac"].items():
                lines.append(f"| {name} p_nmac | " + " | ".join(f"{v:.4f}" for v in vals) + " |")
    lines.append(f"\nWall time: {report['wall_time_s']:.0f} s on {report['workers']} worker(s).\n")
    (out / "report.md").write_text("\n".join(lines) + "\n")


def _equipped_lines(eq: dict, total: int) -> list[str]:
    """The report's "Equipped intruders" table of one profile."""
    which = "every encounter" if eq["encounters"] == total else f"the first {eq['encounters']} of the {total} encounters"
    lines = [f"\n### Equipped intruders\n\nOn {which}: `C vs X` is own-ship controller C against intruders flying "
             f"controller X (their own speed and course; `encounters.intruder_vehicle`, `intruder_stack`), `C vs "
             f"unequipped` the same encounters with straight-line intruders. Risk ratio and induced LOS against "
             f"`none vs unequipped`. Intruder alerted: its mode left CRUISE; manoeuvred: its true position got >= "
             f"{eq['manoeuvre_m']} m off its straight line. Equipped rows: {eq['wall_time_s']:.0f} s wall time.\n",
             "| own vs intruder | p_los | p_nmac | risk ratio (95 % CI) | induced LOS | NMAC resolvable / unresolvable "
             "| own alert rate | intruder alerted | intruder manoeuvred | intruder max deviation m, median "
             "| min sep m (min / median) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, m in eq["rows"].items():
        rr = (f"{_fmt(m['risk_ratio'])} ({_fmt(m['risk_ratio_ci95'][0])}-{_fmt(m['risk_ratio_ci95'][1])})"
              if "risk_ratio" in m else "—")
        side = ((_fmt(m["intruder_alert_rate"]), _fmt(m["intruder_manoeuvre_rate"]),
                 f"{m['intruder_max_deviation_median_m']:.2f}") if "intruder_alert_rate" in m else ("—", "—", "—"))
        lines.append(f"| {name} | {m['p_los']:.3f} | {m['p_nmac']:.4f} | {rr} | {m.get('induced_los', '—')} | "
                     f"{m['nmac_resolvable']} / {m['nmac_unresolvable']} | {_fmt(m['alert_rate'])} | "
                     + " | ".join(side) + f" | {m['min_separation_m']:.2f} / {m['median_min_separation_m']:.2f} |")
    return lines


def plot(out: Path, prof: str, raw: dict, angles: dict, r_a: float, nmac_m: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.5))
    bins = np.linspace(0, 10, 51)
    for name, res in raw.items():
        ax.hist(np.clip(res["min_sep_m"], 0, 10), bins=bins, histtype="step", label=name)
    ax.axvline(r_a, color="k", ls="--", lw=1, label="r_a")
    ax.axvline(nmac_m, color="r", ls=":", lw=1, label="NMAC")
    ax.set(xlabel="minimum separation (m)", ylabel="encounters", title=f"minimum separation, profile {prof}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / f"{prof}_min_separation.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, a in angles.items():
        ax.plot(range(len(a)), list(a.values()), marker="o", label=name)
    ax.set_xticks(range(len(a)), list(a), rotation=45, fontsize=7)
    ax.set(xlabel="encounter angle (deg, intruder course relative to own)", ylabel="p_los",
           title=f"loss of separation by encounter angle, profile {prof}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / f"{prof}_los_by_angle.png", dpi=110)
    plt.close(fig)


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


def summarize_equipped(res: dict, ref: dict, cls: dict, es: enc.EncounterSet, profile: Profile, nmac_m: float) -> dict:
    """``summarize`` of an equipped run (``min_sep_m``: the own-ship's to its intruders, the
    pair's for one intruder) plus the intruders' side: alert rate (mode left CRUISE), manoeuvre
    rate (true position >= MANOEUVRE_M off the straight line) and the median largest deviation."""
    out = summarize(res, ref, cls, es, profile, nmac_m)
    out["intruder_alert_rate"] = float(res["intruder_alerted"].mean())
    out["intruder_manoeuvre_rate"] = float((res["intruder_max_dev_m"] >= MANOEUVRE_M).mean())
    out["intruder_max_deviation_median_m"] = float(np.median(res["intruder_max_dev_m"]))
    return out


SWEEPS = {"noise": ("position / velocity / range noise sigma (m, m/s, m)", (0.0, 0.1, 0.25, 0.5),
                    lambda s: SensorFaults(intruder_pos_sigma_m=s, intruder_vel_sigma_m_s=s, range_sigma_m=s)),
          "drop": ("dropped sensor updates (rate)", (0.0, 0.2, 0.5, 0.8), lambda s: SensorFaults(drop_rate=s))}


def main(argv: list[str] | None = None) -> int:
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
    args = parser.parse_args(argv)
    errors = [f"--{k.replace('_', '-')} must be {c}" for k, ok, c in (
        ("generate", args.generate is None or args.generate >= 1, ">= 1"), ("workers", args.workers >= 1, ">= 1"),
        ("chunk", args.chunk >= 1, ">= 1"), ("nmac_m", np.isfinite(args.nmac_m) and args.nmac_m > 0, "> 0"),
        ("intruders", args.intruders >= 1, ">= 1"), ("fields", args.fields >= 0, ">= 0"),
        ("sweep_n", args.sweep_n >= 1, ">= 1"),
        ("equipped_n", args.equipped_n is None or args.equipped_n >= 1, ">= 1"),
        ("miss_m", np.all(np.isfinite(args.miss_m)) and args.miss_m[0] <= args.miss_m[1], "finite LO <= HI"),
        ("speed_ratio", 0 < args.speed_ratio[0] <= args.speed_ratio[1] < 100, "0 < LO <= HI"),
        ("t_cpa_s", 0 < args.t_cpa_s[0] <= args.t_cpa_s[1] < 3600, "0 < LO <= HI"),
        ("own_speed", args.own_speed is None or (np.isfinite(args.own_speed) and args.own_speed > 0), "> 0")) if not ok]
    if errors:
        print("error: " + "; ".join(errors), file=sys.stderr)
        return 2
    try:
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
                              miss_m=tuple(args.miss_m), speed_ratio=tuple(args.speed_ratio), t_cpa_s=tuple(args.t_cpa_s))
    except (ConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.intruder_controller:
        es = replace(es, intruder_controllers=tuple(dict.fromkeys(args.intruder_controller)))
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
              "engine": args.engine,
              "nmac_m": args.nmac_m, "faults": asdict(faults), "workers": args.workers, "results": {},
              "classification": {}, "by_angle_p_los": {}, "sweeps": {}, "equipped": {}}
    for pname, prof in profiles.items():
        prof = with_cruise_speed(prof, es.own_speed_m_s)
        cls = classify_set(es, prof, args.nmac_m, args.workers, args.scheduler)
        report["classification"][pname] = {"resolvable": int(cls["resolvable"].sum()),
                                           "never_seen": int(np.sum(~np.isfinite(cls["t_seen_s"])))}
        runs = run_jobs({n: Job(es, n, prof, faults, args.seed, args.engine) for n in names}, args.workers,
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
            what, levels, make = SWEEPS[key]
            sub = _subset(es, np.arange(min(args.sweep_n, len(es))))
            p_los, p_nmac = {}, {}
            sweep = run_jobs({f"{n}/{key}={lv}": Job(sub, n, prof, make(lv), args.seed, args.engine)
                              for n in args.sweep_controllers for lv in levels},
                             args.workers, args.scheduler, args.chunk, not args.quiet)
            for n in args.sweep_controllers:
                vals = [sweep[f"{n}/{key}={lv}"]["min_sep_m"] for lv in levels]
                p_los[n] = [float((v < prof.guidance.r_a_m).mean()) for v in vals]
                p_nmac[n] = [float((v < args.nmac_m).mean()) for v in vals]
            report["sweeps"][f"{pname}/{key}"] = {"what": what, "profile": pname, "levels": list(levels),
                                                  "encounters": len(sub), "p_los": p_los, "p_nmac": p_nmac}
    report["wall_time_s"] = time.perf_counter() - wall0
    (out / "montecarlo.json").write_text(json.dumps(report, indent=2) + "\n")
    write_report(out, report, not args.no_plot)
    print((out / "report.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Flying one chunk of encounters: the batched core (compiled or reference), equipped intruders, the truth bookkeeping."""
from __future__ import annotations

from dataclasses import fields, is_dataclass, replace
from typing import Sequence

import numpy as np

from uav_fuzzy_nav.resolution import make_controller
from uav_fuzzy_nav.guidance import CRUISE
from uav_fuzzy_nav.profile import Profile

from .. import encounters as enc
from ...sim.dynamics import UAVState, clamp_command
from ...sim.faults import FaultInjector, SensorFaults
from ...sim import compiled, engines
from ..fleet import VehicleBatch, step_agents
from ...sim.loop import FusedLoop, closed_loop_step, start_state
from ...sim.separation import centre_separation
from ...sim.world import World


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
    (``compiled.fly_encounters``) when it can (a stage with a fused kernel: the cascades and
    ``none``; no sensor faults, unequipped intruders), and every other case through ``closed_loop_step``'s compiled stages; ``reference``
    runs the numpy reference of every stage. The results are the same (a test checks it on a saved
    set). ``intruder_controller``: the intruders fly that controller (``_fly_equipped``) instead
    of straight lines; sensor faults then apply to the own-ship's sensing only."""
    loop_engine = engines.engine(engine)  # ValueError naming the choices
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
        if es.manoeuvres is not None:
            raise ValueError("manoeuvring intruders fly their manoeuvre; they cannot also be equipped")
        return _fly_equipped(es, state, world, ctrl, intruder_controller, profile, steps, truth, inject,
                             loop_engine)
    if loop_engine is engines.COMPILED and not faults.active and ctrl.compiled and es.manoeuvres is None:
        return _fly_compiled(es, state, world, ctrl, steps, f >= 0, route_tol_m)  # straight intruders, in the kernel
    for k in range(steps):
        p, v = enc.intruder_track(es, k * dt)
        pos = state.uav.position
        truth.before_step(pos, p)
        state, rec = closed_loop_step(state, world, ctrl, p, v, perceive=inject, engine=loop_engine)
        truth.after_step(k, pos, state, rec.command.mode != CRUISE)
    return truth.results(state.uav.x_m)


ENGINES = tuple(engines.ENGINES)  # compiled, reference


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


class MixedStackStage:
    """One resolution stage (a ``CONTROLLERS`` name) for B vehicles that differ in speed (equipped
    intruders), so that one ``fleet.VehicleBatch`` holds them all.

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
                raise ValueError("MixedStackStage stacks may differ only in v_min_m_s, v_max_m_s and cruise_speed_m_s")
        self.name = name
        self.profile = replace(first, vehicle=lim)
        self.groups = [(make_controller(name, prof), _index(idx)) for prof, idx in rows.items()]
        self.ranges: np.ndarray | None = None

    compiled = False  # several stacks: flown stage by stage, never as one fused kernel
    kernel = None

    def observe_scan(self, ranges: np.ndarray) -> None:
        self.ranges = ranges

    def warm_up(self) -> None:
        for ctrl, _ in self.groups:
            ctrl.warm_up()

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
            if self.ranges is not None:
                ctrl.observe_scan(self.ranges[r])
            fn = ctrl.step_reference if reference else ctrl.step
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
                  inject, loop_engine: engines.LoopEngine) -> dict[str, np.ndarray]:
    """The chunk with equipped intruders: the own-ship batch and each intruder index one
    ``fleet.VehicleBatch`` of B vehicles (the intruders flown by ``MixedStackStage(intruder, ...)``: each its
    ``encounters.intruder_vehicle`` and ``intruder_stack`` for its speed, its mission
    ``encounters.course_waypoints``), all stepped together by ``fleet.step_agents``. Every result
    comes from the true positions."""
    B, N = es.intruder_p0.shape[:2]
    speed = es.intruder_speed_m_s
    course = np.arctan2(es.intruder_v[..., 1], es.intruder_v[..., 0])
    goal = enc.course_waypoints(es)
    agents = [VehicleBatch("own", own_ctrl, own_state, inject)]
    for j in range(N):
        vehicles = [enc.intruder_vehicle(profile, s) for s in speed[:, j]]
        ctrl = MixedStackStage(intruder, [enc.intruder_stack(profile, s) for s in speed[:, j]],
                          np.array([[v.v_min_m_s for v in vehicles], [v.v_max_m_s for v in vehicles]]))
        uav = UAVState.make(es.intruder_p0[:, j, 0], es.intruder_p0[:, j, 1], course[:, j], speed[:, j])
        agents.append(VehicleBatch(f"intruder_{j}", ctrl, start_state(uav, goal[:, j, None, :], N)))
    dt = profile.vehicle.dt_s
    int_alerted = np.zeros(B, dtype=bool)
    int_dev = np.zeros(B)
    for k in range(steps):
        pos = agents[0].state.uav.position
        ip = np.stack([a.state.uav.position for a in agents[1:]], axis=1)  # (B, N, 2)
        truth.before_step(pos, ip)
        int_dev = np.maximum(int_dev, np.linalg.norm(ip - (es.intruder_p0 + es.intruder_v * (k * dt)), axis=-1)
                             .max(axis=1))
        records = step_agents(agents, world, engine=loop_engine)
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

"""Several own-ships in one world, each flown by its own avoidance stack and sensing the others
(no rclpy).

An :class:`VehicleBatch` is a batch of B vehicles flown by one controller: one vehicle of a multi-UAV
scenario (B = 1), or one side of B Monte Carlo encounters. :func:`step_agents` advances every
agent by one step *simultaneously*: each senses every other agent as it is now (true position
and velocity, as an intruder; its own field of regard and range decide what it sees, in
``perception.detect``), plus the straight-flying intruders of the world, then all move.

The multi-UAV scenario metrics (:func:`fleet_metrics`) are computed from the vehicles' states at
every step, the same function for the in-process runner and for the ROS graph (where the states
are the sim's ground truth): per vehicle (``metrics.build_metrics``, its separation to every
obstacle, intruder and other vehicle) and per pair (minimum separation, losses of separation,
collision).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from itertools import combinations
from typing import Any, Callable

import numpy as np

from uav_fuzzy_nav.resolution import make_controller

from ..sim.dynamics import UAVState
from ..sim.engines import COMPILED, LoopEngine
from ..sim.loop import LoopState, StepRecord, closed_loop_step, start_state
from .metrics import StepRow, Trace, build_metrics, check_expected, step_row
from ..sim.scenario import EXTERNAL, Scenario, VehicleSpec
from ..sim.separation import centre_separation, collided
from ..sim.world import World


@dataclass
class VehicleBatch:
    """B vehicles flown by one controller (any ``resolution.ResolutionStage``);
    ``perceive``: an optional sensor-fault model of this agent's sensing (``closed_loop_step``'s)."""

    name: str
    controller: object
    state: LoopState
    perceive: Callable | None = None


def traffic(agents: list[VehicleBatch], i: int, extra_p: np.ndarray | None = None,
            extra_v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """What agent ``i`` senses as intruders: every other agent's vehicle (in agent order), then
    the ``extra`` straight-flying intruders (B, M, 2). Returns positions and velocities (B, N, 2)."""
    others = [a.state.uav for j, a in enumerate(agents) if j != i]
    p = [u.position[:, None, :] for u in others]
    v = [u.velocity[:, None, :] for u in others]
    batch = len(agents[i].state.uav.x_m)
    if extra_p is not None and extra_p.shape[1]:
        p.append(np.broadcast_to(extra_p, (batch,) + extra_p.shape[1:]))
        v.append(np.broadcast_to(extra_v, (batch,) + extra_v.shape[1:]))
    if not p:
        return np.zeros((batch, 0, 2)), np.zeros((batch, 0, 2))
    return np.concatenate(p, axis=1), np.concatenate(v, axis=1)


def step_agents(agents: list[VehicleBatch], world: World, extra_p: np.ndarray | None = None,
                extra_v: np.ndarray | None = None, engine: LoopEngine = COMPILED) -> list[StepRecord]:
    """One simultaneous step of every agent (each senses the others before anyone moves);
    the agents' states are replaced. ``extra_p``/``extra_v``: (B or 1, M, 2) straight intruders;
    ``engine``: which implementation of the stages (``sim.engines``)."""
    new, records = [], []
    for i, a in enumerate(agents):
        p, v = traffic(agents, i, extra_p, extra_v)
        state, rec = closed_loop_step(a.state, world, a.controller, p, v, perceive=a.perceive, engine=engine)
        new.append(state)
        records.append(rec)
    for a, state in zip(agents, new):
        a.state = state
    return records


def vehicle_controller(vehicle: VehicleSpec):
    """The stage that flies ``vehicle`` in-process (``external``: its waypoints, no avoidance)."""
    return make_controller("none" if vehicle.controller == EXTERNAL else vehicle.controller, vehicle.profile)


def start_agents(scenario: Scenario) -> list[VehicleBatch]:
    n_traffic = len(scenario.vehicles) - 1 + len(scenario.world.intruders)
    agents = []
    for v in scenario.vehicles:
        uav = UAVState.make(v.start.x_m, v.start.y_m, np.radians(v.start.psi_deg), v.start.v_m_s)
        agents.append(VehicleBatch(v.name, vehicle_controller(v), start_state(uav, v.waypoints, n_traffic)))
    return agents


def traffic_names(scenario: Scenario, i: int) -> list[str]:
    """Names of what vehicle ``i`` senses, in ``traffic`` order (the ``intruder:<k>`` of its rows)."""
    return [v.name for j, v in enumerate(scenario.vehicles) if j != i] + [x.name for x in scenario.world.intruders]


def run_multi(scenario: Scenario) -> tuple[dict[str, Any], dict[str, Trace]]:
    """Every vehicle of a multi-UAV scenario in fast time, together; (metrics, trace per vehicle).
    The run ends at the first collision, when every mission is complete, or at the duration."""
    wall0 = time.perf_counter()
    agents = start_agents(scenario)
    dt = scenario.profile.vehicle.dt_s
    rows: dict[str, list[StepRow]] = {a.name: [] for a in agents}
    for n in range(int(round(scenario.duration_s / dt))):
        t = n * dt
        xy = np.stack([a.state.uav.position[0] for a in agents])
        collided = collisions(scenario, t, xy)
        p, v = scenario.world.intruder_states(t)
        before = [a.state for a in agents]
        records = step_agents(agents, scenario.world, p[None], v[None])
        for a, state, rec in zip(agents, before, records):
            rows[a.name].append(step_row(t, state, rec, a.state.mission))
        if collided.any() or all(bool(a.state.mission.done[0]) for a in agents):
            break
    return fleet_metrics(scenario, rows, "in_process", time.perf_counter() - wall0)


def collisions(scenario: Scenario, t_s: float, xy: np.ndarray) -> np.ndarray:
    """(V,) whether each vehicle at ``xy`` (V, 2) has collided at ``t_s``: inside an obstacle,
    within an intruder's radius, or within another vehicle's radius."""
    sep, radius = separations(scenario, np.array([t_s]), xy[None])
    return collided(static_separation(scenario, xy[None])[0][:, None], sep[0], radius[None, :])


def static_separation(scenario: Scenario, xy: np.ndarray) -> np.ndarray:
    """(T, V) each vehicle's separation to the nearest static obstacle (inf without any)."""
    w = scenario.world
    T, V = xy.shape[:2]
    if not (w.polygons or w.circles):
        return np.full((T, V), np.inf)
    return w.static_separation(xy.reshape(-1, 2)).min(axis=1).reshape(T, V)


def separations(scenario: Scenario, t: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, V, V + M) centre distances of each vehicle to every vehicle then every intruder (inf to
    itself) and the (V + M,) collision radii of those objects."""
    w = scenario.world
    others = xy
    radius = [v.radius_m for v in scenario.vehicles]
    if w.intruders:
        ip = np.stack([i.position(t) for i in w.intruders], axis=1)  # (T, M, 2)
        others = np.concatenate([xy, ip], axis=1)
        radius += [i.radius_m for i in w.intruders]
    d = centre_separation(xy, others[:, None])
    V = xy.shape[1]
    d[:, np.arange(V), np.arange(V)] = np.inf
    return d, np.array(radius)


def fleet_metrics(scenario: Scenario, rows: dict[str, list[StepRow]], runner: str,
                  wall_time_s: float) -> tuple[dict[str, Any], dict[str, Trace]]:
    """metrics.json of a multi-UAV run from each vehicle's rows (one per step, the same steps):
    ``vehicles`` (per vehicle, as ``build_metrics`` with its separation to everything), ``pairs``
    (per pair of vehicles) and the scenario-level outcome."""
    names = [v.name for v in scenario.vehicles]
    T = min(len(rows[n]) for n in names)
    t = np.array([r.t for r in rows[names[0]][:T]])
    xy = np.stack([np.array([[r.x, r.y] for r in rows[n][:T]]).reshape(-1, 2) for n in names], axis=1)  # (T, V, 2)
    d, radius = separations(scenario, t, xy)
    static = static_separation(scenario, xy)
    hit = (d < radius[None, None, :]).any(axis=2) | (static <= 0)
    per_vehicle, traces = {}, {}
    for i, v in enumerate(scenario.vehicles):
        view = replace(scenario, name=f"{scenario.name}/{v.name}", profile=v.profile, start=v.start,
                       waypoints=v.waypoints, expected=v.expected)
        sep_i = np.minimum(d[:, i].min(axis=1, initial=np.inf), static[:, i])
        m, trace = build_metrics(view, rows[v.name][:T], runner, wall_time_s, truth=(sep_i, hit[:, i]),
                                 intruder_names=traffic_names(scenario, i))
        m["controller"] = v.controller
        events = [e["t"] for e in m["events"] if e["event"] == "waypoint_reached" and e["index"] == len(v.waypoints) - 1]
        m["time_to_goal_s"] = events[0] if m["goal_reached"] and events else None
        per_vehicle[v.name], traces[v.name] = m, trace
    pairs = {}
    for i, j in combinations(range(len(names)), 2):
        r_a = max(scenario.vehicles[i].profile.guidance.r_a_m, scenario.vehicles[j].profile.guidance.r_a_m)
        dij = d[:, i, j]
        below = dij < r_a
        k = int(np.argmin(dij)) if T else 0
        pairs[f"{names[i]}-{names[j]}"] = {
            "min_separation_m": round(float(dij.min()) if T else float("inf"), 4), "t_min_s": round(float(t[k]), 3) if T else None,
            "losses_of_separation": int(np.sum(below[1:] & ~below[:-1]) + (below[0] if T else 0)),
            "los_steps": int(below.sum()),
            "collided": bool((dij < max(radius[i], radius[j])).any())}
    all_sep = min([m["min_separation_m"] for m in per_vehicle.values()], default=float("inf"))
    metrics = {
        "scenario": scenario.name, "runner": runner, "multi": True, "profile": scenario.profile.name,
        "vehicles_total": len(names), "sim_time_s": round(T * scenario.profile.vehicle.dt_s, 3), "steps": T,
        "wall_time_s": round(wall_time_s, 4),
        # an external vehicle's mission is its own stack's business (it reports no progress to us)
        "goal_reached": all(m["goal_reached"] for v, m in zip(scenario.vehicles, per_vehicle.values()) if v.equipped),
        "collided": bool(hit.any()),
        "min_separation_m": all_sep,
        "min_pair_separation_m": min([p["min_separation_m"] for p in pairs.values()], default=float("inf")),
        "losses_of_separation": sum(p["losses_of_separation"] for p in pairs.values()),
        "separation_violations": sum(m["separation_violations"] for m in per_vehicle.values()),
        "path_length_m": round(sum(m["path_length_m"] for m in per_vehicle.values()), 3),
        "waypoints_total": sum(m["waypoints_total"] for m in per_vehicle.values()),
        "waypoints_reached": sum(m["waypoints_reached"] for m in per_vehicle.values()),
        "waypoints_aborted": sum(m["waypoints_aborted"] for m in per_vehicle.values()),
        "aborted_waypoints": [],
        "resolutions": [dict(r, vehicle=n) for n, m in per_vehicle.items() for r in m["resolutions"]],
        "expected": scenario.expected, "vehicles": per_vehicle, "pairs": pairs,
    }
    return metrics, traces


def check_expected_multi(metrics: dict[str, Any]) -> list[str]:
    """The misses of a multi-UAV run: the scenario's ``expected`` (``collided``, ``goal_reached``:
    every vehicle, ``min_separation_gt_m``: every pair and every vehicle to everything,
    ``max_losses_of_separation``) and each vehicle's own (``metrics.check_expected``)."""
    exp, misses = metrics.get("expected") or {}, []
    for key in ("goal_reached", "collided"):
        if key in exp and metrics[key] != exp[key]:
            misses.append(f"{key} = {metrics[key]}, expected {exp[key]}")
    if "min_separation_gt_m" in exp and not metrics["min_separation_m"] > exp["min_separation_gt_m"]:
        misses.append(f"min_separation_m = {metrics['min_separation_m']}, expected > {exp['min_separation_gt_m']}")
    if "max_losses_of_separation" in exp and metrics["losses_of_separation"] > exp["max_losses_of_separation"]:
        misses.append(f"losses_of_separation = {metrics['losses_of_separation']}, expected <= "
                      f"{exp['max_losses_of_separation']}")
    for name, m in metrics["vehicles"].items():
        misses += [f"{name}: {x}" for x in check_expected(m)]
    return misses


def pair_table(metrics: dict[str, Any]) -> str:
    """Markdown: one row per vehicle, then one row per pair."""
    lines = ["| vehicle | controller | goal | time to goal s | min separation m | LOS (< r_a) | collided | path m "
             "| resolutions |", "|---|---|---|---|---|---|---|---|---|"]
    for name, m in metrics["vehicles"].items():
        res = ", ".join(f"{r['obstacle']}:{r['direction']}" for r in m["resolutions"]) or "-"
        ttg = f"{m['time_to_goal_s']:.1f}" if m.get("time_to_goal_s") is not None else "-"
        lines.append(f"| {name} | {m['controller']} | {'yes' if m['goal_reached'] else 'no'} | {ttg} "
                     f"| {m['min_separation_m']:.2f} | {m['separation_violations']} | {'YES' if m['collided'] else 'no'} "
                     f"| {m['path_length_m']:.1f} | {res} |")
    lines += ["", "| pair | min separation m | at t s | losses of separation | collided |", "|---|---|---|---|---|"]
    for name, p in metrics["pairs"].items():
        lines.append(f"| {name} | {p['min_separation_m']:.2f} | {p['t_min_s']} | {p['losses_of_separation']} "
                     f"| {'YES' if p['collided'] else 'no'} |")
    return "\n".join(lines) + "\n"

"""metrics.json from per-step rows, the same for the in-process runner and the ROS graph recorder.

A row is what one control step saw and decided: the state the command was computed from, the
mode, the critical object, the resolution direction, the command and the waypoint statuses.
Separation, collisions, resolutions, mode switches and waypoint events are derived here.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uav_fuzzy_nav import mission as ms
from uav_fuzzy_nav.conflict import direction_name
from uav_fuzzy_nav.guidance import INTRUDER, MODE_NAMES, STATIC

from ..sim.scenario import Scenario
from ..sim.separation import centre_separation, centre_separation_3d, inside_static, min_separation, within_radius


@dataclass
class StepRow:
    t: float
    x: float
    y: float
    psi: float
    v: float
    mode: str
    critical: str            # "none", "static" or "intruder:<id>"
    critical_xy: tuple[float, float] | None
    direction: str           # "cw", "acw" or "none"
    cmd_v: float
    cmd_omega: float
    reached: tuple[int, ...] = ()
    aborted: tuple[int, ...] = ()


@dataclass
class Trace:
    """Arrays for plotting (T steps)."""

    t: np.ndarray
    xy: np.ndarray
    psi: np.ndarray
    v: np.ndarray
    mode: list[str]
    cmd_v: np.ndarray
    cmd_omega: np.ndarray
    separation: np.ndarray
    intruder_xy: np.ndarray  # (T, N, 2)
    extra: dict[str, Any] = field(default_factory=dict)


def separation(scenario: Scenario, t: np.ndarray,
               xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per step: min separation, static-collision mask, intruder-collision mask, intruder positions (T, N, 2).
    An intruder off the own-ship's altitude counts its 3-D centre distance, as the sim's truth
    does; in fast time the own-ship holds its start altitude (``relative_altitudes``)."""
    w = scenario.world
    static = w.static_separation(xy) if (w.polygons or w.circles) else np.full((len(xy), 0), np.inf)
    if w.intruders:
        ip = np.stack([i.position(t) for i in w.intruders], axis=1)  # (T, N, 2)
        d_i = centre_separation(xy, ip)
        if not level_with_own_ship(scenario):
            d_i = centre_separation_3d(d_i, np.stack([i.altitude(t) for i in w.intruders], axis=1) - scenario.start.z_m)
        radius = np.array([i.radius_m for i in w.intruders])
    else:
        ip, d_i, radius = np.zeros((len(xy), 0, 2)), np.full((len(xy), 0), np.inf), np.zeros(0)
    return min_separation(static, d_i), inside_static(static), within_radius(d_i, radius), ip


def level_with_own_ship(scenario: Scenario) -> bool:
    """Every intruder flies level at the own-ship's start altitude: the planar case, every figure
    as before altitude, bit for bit."""
    return all(i.z0_m == scenario.start.z_m and i.vz_m_s == 0.0 for i in scenario.world.intruders)


def relative_altitudes(scenario: Scenario, t_s: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(dz, dvz) (1, N): the intruders' altitude and climb rate about the own-ship, which holds its
    start altitude in fast time (the controller's altitude hold, with nothing to disturb it);
    None when they are all level with it (``closed_loop_step`` is then planar)."""
    if level_with_own_ship(scenario):
        return None
    z, vz = scenario.world.intruder_altitudes(t_s)
    return (z - scenario.start.z_m)[None, :], vz[None, :]


def collided_at(scenario: Scenario, t_s: float, x: float, y: float) -> bool:
    """Whether the UAV at (x, y) at time t is inside an obstacle or an intruder's collision radius."""
    _, hit_static, hit_intruder, _ = separation(scenario, np.array([t_s]), np.array([[x, y]]))
    return bool(hit_static[0] or hit_intruder[0])


def build_metrics(scenario: Scenario, rows: list[StepRow], runner: str, wall_time_s: float,
                  seed: int = 0, truth: tuple[np.ndarray, np.ndarray] | None = None,
                  intruder_names: list[str] | None = None,
                  intruder_ids: list[int] | None = None) -> tuple[dict[str, Any], Trace]:
    """metrics.json content and the plotting trace from the step rows of one run.

    ``truth``: the simulator's own per-step (min separation, collided) for these rows (the ROS
    graph's sim logs them); without it they are computed here from the rows' positions.
    ``intruder_names``: what the rows' ``intruder:<k>`` refer to (default: the world's intruders;
    a multi-UAV vehicle also senses the other vehicles, ``fleet.traffic_names``); ``intruder_ids``:
    the track id each of them has on the wire (default its index; through a bridge, its ADS-B
    address).
    """
    prof = scenario.profile
    t = np.array([r.t for r in rows])
    xy = np.array([[r.x, r.y] for r in rows]).reshape(-1, 2)
    sep, hit_static, hit_intruder, ip = separation(scenario, t, xy)
    if truth is not None:
        sep, hit_static = np.asarray(truth[0], dtype=float), np.asarray(truth[1], dtype=bool)
        hit_intruder = np.zeros_like(hit_static)
    collided_steps = np.flatnonzero(hit_static | hit_intruder)
    below = sep < prof.guidance.r_a_m
    violations = int(np.sum(below[1:] & ~below[:-1]) + (below[0] if len(below) else 0))
    names = scenario.world.obstacle_names
    listed = intruder_names if intruder_names is not None else [it.name for it in scenario.world.intruders]
    int_names = {str(k): n for k, n in zip(intruder_ids if intruder_ids is not None else range(len(listed)), listed)}
    resolutions, switches, events = [], [], []
    prev_mode, prev_key = "CRUISE", ("none", "none")
    prev_reached, prev_aborted = set(), set()
    for r in rows:
        if r.mode != prev_mode and r.mode not in ("DONE", "NO_STATUS"):
            switches.append({"t": round(r.t, 3), "from": prev_mode, "to": r.mode})
        key = (r.critical, r.direction)
        if r.critical != "none" and key != prev_key and (r.critical != prev_key[0] or r.critical.startswith("intruder")):
            if r.critical == "static" and r.critical_xy is not None:
                sep_pt = scenario.world.static_separation(np.array([r.critical_xy]))[0]
                obstacle = names[int(np.argmin(sep_pt))] if names else "?"
            else:
                obstacle = int_names.get(r.critical.split(":", 1)[-1], r.critical)
            resolutions.append({"t": round(r.t, 3), "obstacle": obstacle, "direction": r.direction,
                                "kind": "static" if r.critical == "static" else "intruder"})
        for i in sorted(set(r.reached) - prev_reached):
            events.append({"t": round(r.t, 3), "event": "waypoint_reached", "index": i})
        for i in sorted(set(r.aborted) - prev_aborted):
            events.append({"t": round(r.t, 3), "event": "waypoint_aborted", "index": i})
        prev_mode = r.mode if r.mode not in ("DONE", "NO_STATUS") else prev_mode
        prev_key = key if r.critical != "none" else ("none", "none")
        prev_reached, prev_aborted = set(r.reached), set(r.aborted)
    last = rows[-1] if rows else None
    total = len(scenario.waypoints)
    reached = sorted(last.reached) if last else []
    aborted = sorted(last.aborted) if last else []
    dt = prof.vehicle.dt_s
    metrics = {
        "scenario": scenario.name,
        "runner": runner,
        "profile": prof.name,
        "seed": seed,
        "sim_time_s": round(len(rows) * dt, 3),
        "steps": len(rows),
        "wall_time_s": round(wall_time_s, 4),
        "waypoints_total": total,
        "waypoints_reached": len(reached),
        "waypoints_aborted": len(aborted),
        "aborted_waypoints": aborted,
        "goal_reached": bool((total - 1) in reached and len(reached) + len(aborted) == total),
        "min_separation_m": round(float(sep.min()) if len(sep) else float("inf"), 4),
        "separation_violations": violations,
        "collided": bool(len(collided_steps)),
        "path_length_m": round(float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()), 3),
        "resolutions": resolutions,
        "mode_switches": switches,
        "events": events,
        "expected": scenario.expected,
    }
    trace = Trace(t, xy, np.array([r.psi for r in rows]), np.array([r.v for r in rows]), [r.mode for r in rows],
                  np.array([r.cmd_v for r in rows]), np.array([r.cmd_omega for r in rows]), sep, ip)
    return metrics, trace


def write_trajectory_csv(trace: Trace, path) -> None:
    """One line per control step: t_s, x_m, y_m, psi_rad, v_m_s, mode, cmd_v_m_s, cmd_omega_rad_s (full precision)."""
    with open(path, "w", encoding="utf-8") as f:
        f.write("t_s,x_m,y_m,psi_rad,v_m_s,mode,cmd_v_m_s,cmd_omega_rad_s\n")
        for i in range(len(trace.t)):
            f.write(f"{trace.t[i]!r},{trace.xy[i, 0]!r},{trace.xy[i, 1]!r},{trace.psi[i]!r},{trace.v[i]!r},"
                    f"{trace.mode[i]},{trace.cmd_v[i]!r},{trace.cmd_omega[i]!r}\n")


def step_row(t: float, state, rec, mission_after) -> StepRow:
    """The StepRow of vehicle 0 for one closed-loop step."""
    cmd, det = rec.command, rec.detection
    kind = int(cmd.critical_kind[0])
    pos, psi = state.uav.position[0], float(state.uav.psi_rad[0])
    if kind == STATIC:
        rng, brg = float(det.static_range_m[0]), psi + float(det.static_bearing_rad[0])
        critical, point = "static", (pos[0] + rng * np.cos(brg), pos[1] + rng * np.sin(brg))
    elif kind == INTRUDER:
        critical, point = f"intruder:{int(cmd.critical_index[0])}", None
    else:
        critical, point = "none", None
    status = mission_after.status[0]
    return StepRow(t=t, x=float(pos[0]), y=float(pos[1]), psi=psi, v=float(state.uav.v_m_s[0]),
                   mode=MODE_NAMES[int(cmd.mode[0])], critical=critical, critical_xy=point,
                   direction=direction_name(int(cmd.direction[0])), cmd_v=float(cmd.v_m_s[0]),
                   cmd_omega=float(cmd.omega_rad_s[0]),
                   reached=tuple(int(i) for i in np.flatnonzero(status == ms.REACHED)),
                   aborted=tuple(int(i) for i in np.flatnonzero(status == ms.ABORTED)))


def check_expected(metrics: dict[str, Any]) -> list[str]:
    """Compare a run against the ``expected`` block of its scenario file; list the misses."""
    exp, misses = metrics.get("expected") or {}, []
    for key in ("goal_reached", "collided"):
        if key in exp and metrics[key] != exp[key]:
            misses.append(f"{key} = {metrics[key]}, expected {exp[key]}")
    if "all_waypoints_handled" in exp and exp["all_waypoints_handled"]:
        if metrics["waypoints_reached"] + metrics["waypoints_aborted"] != metrics["waypoints_total"]:
            misses.append("not every waypoint was reached or aborted")
    if "min_separation_gt_m" in exp and not metrics["min_separation_m"] > exp["min_separation_gt_m"]:
        misses.append(f"min_separation_m = {metrics['min_separation_m']}, expected > {exp['min_separation_gt_m']}")
    if "aborted_waypoints" in exp and metrics["aborted_waypoints"] != exp["aborted_waypoints"]:
        misses.append(f"aborted_waypoints = {metrics['aborted_waypoints']}, expected {exp['aborted_waypoints']}")
    if "intruder_resolutions" in exp:  # which intruders were resolved, each once, in order
        names = list(dict.fromkeys(r["obstacle"] for r in metrics["resolutions"] if r.get("kind") == "intruder"))
        if names != list(exp["intruder_resolutions"]):
            misses.append(f"intruders resolved {names}, expected {list(exp['intruder_resolutions'])}")
    if "resolution_direction" in exp:
        dirs = [r["direction"] for r in metrics["resolutions"] if r.get("kind") == "intruder"]
        if not dirs or dirs[0] != exp["resolution_direction"]:
            misses.append(f"intruder resolution {dirs[:1]}, expected {exp['resolution_direction']}")
    return misses

"""In-process fast-time runner (no ROS): ``python -m uav_fuzzy_sim.run --scenario NAME|all --out DIR``.

Writes ``DIR/<scenario>/metrics.json``, ``DIR/<scenario>/trajectory.png`` and
``DIR/summary.md``. The loop is deterministic: the same scenario, profile and seed give
the same result (the seed is recorded; nothing in the present models draws from it).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uav_fuzzy_nav.conflict import direction_name
from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.guidance import INTRUDER, MODE_NAMES, STATIC, CascadeController
from uav_fuzzy_nav import mission as ms

from .dynamics import UAVState
from .loop import closed_loop_step, start_state
from .scenario import Scenario, load_scenario, scenario_names


@dataclass
class Trace:
    """Per-step arrays of one run (B = 1)."""

    t: np.ndarray
    xy: np.ndarray
    psi: np.ndarray
    v: np.ndarray
    mode: np.ndarray
    cmd_v: np.ndarray
    cmd_omega: np.ndarray
    separation: np.ndarray  # (T,) min over everything
    intruder_xy: np.ndarray  # (T, N, 2)


def run_scenario(scenario: Scenario, controller: CascadeController | None = None,
                 seed: int = 0) -> tuple[dict[str, Any], Trace]:
    """Run one scenario in fast time; return (metrics, trace)."""
    wall0 = time.perf_counter()
    prof = scenario.profile
    controller = controller or CascadeController.from_config(prof)
    world = scenario.world
    s = scenario.start
    uav = UAVState.make(s.x_m, s.y_m, np.radians(s.psi_deg), s.v_m_s)
    state = start_state(uav, scenario.waypoints, len(world.intruders))
    names = world.obstacle_names
    int_names = [i.name for i in world.intruders]
    int_radius = np.array([i.radius_m for i in world.intruders])
    r_a = prof.guidance.r_a_m
    dt = prof.vehicle.dt_s
    n_max = int(round(scenario.duration_s / dt))
    rows: dict[str, list] = {k: [] for k in ("t", "xy", "psi", "v", "mode", "cmd_v", "cmd_omega", "sep", "ixy")}
    resolutions: list[dict[str, Any]] = []
    switches: list[dict[str, Any]] = []
    events: list[dict[str, Any]] = []
    prev_mode = "CRUISE"
    prev_kind, prev_dir_int = 0, np.zeros(len(int_names), dtype=int)
    collided = False
    violations, below = 0, False
    n = 0
    for n in range(n_max):
        t = n * dt
        pos = state.uav.position
        static_sep = world.static_separation(pos)[0]
        ip, _ = world.intruder_states(t)
        int_sep = np.linalg.norm(ip - pos[0], axis=-1) if len(ip) else np.zeros(0)
        sep = float(min(np.min(static_sep, initial=np.inf), np.min(int_sep, initial=np.inf)))
        if not below and sep < r_a:
            violations += 1
        below = sep < r_a
        if (static_sep <= 0).any() or (int_sep < int_radius).any():
            collided = True
        state_new, rec = closed_loop_step(state, world, controller)
        cmd = rec.command
        mode = MODE_NAMES[int(cmd.mode[0])]
        if mode != prev_mode:
            switches.append({"t": round(t, 3), "from": prev_mode, "to": mode})
        kind = int(cmd.critical_kind[0])
        if kind == STATIC and prev_kind != STATIC:
            rng = float(rec.detection.static_range_m[0])
            brg = float(state.uav.psi_rad[0] + rec.detection.static_bearing_rad[0])
            point = pos + rng * np.array([[np.cos(brg), np.sin(brg)]])
            obstacle = names[int(np.argmin(world.static_separation(point)[0]))] if names else "?"
            resolutions.append({"t": round(t, 3), "obstacle": obstacle,
                                "direction": direction_name(int(cmd.direction[0]))})
        dir_int = state_new.guidance.direction[0]
        for i in np.flatnonzero((dir_int != 0) & (prev_dir_int == 0)):
            resolutions.append({"t": round(t, 3), "obstacle": int_names[i], "direction": direction_name(int(dir_int[i]))})
        prev_mode, prev_kind, prev_dir_int = mode, kind, dir_int.copy()
        for i in np.flatnonzero(rec.reached):
            events.append({"t": round(t, 3), "event": "waypoint_reached", "index": int(state.mission.active[i])})
        for i in np.flatnonzero(rec.aborted):
            events.append({"t": round(t, 3), "event": "waypoint_aborted", "index": int(state.mission.active[i])})
        rows["t"].append(t)
        rows["xy"].append(pos[0])
        rows["psi"].append(state.uav.psi_rad[0])
        rows["v"].append(state.uav.v_m_s[0])
        rows["mode"].append(int(cmd.mode[0]))
        rows["cmd_v"].append(cmd.v_m_s[0])
        rows["cmd_omega"].append(cmd.omega_rad_s[0])
        rows["sep"].append(sep)
        rows["ixy"].append(ip)
        state = state_new
        if collided or state.mission.done[0]:
            break
    xy = np.array(rows["xy"])
    trace = Trace(np.array(rows["t"]), xy, np.array(rows["psi"]), np.array(rows["v"]), np.array(rows["mode"]),
                  np.array(rows["cmd_v"]), np.array(rows["cmd_omega"]), np.array(rows["sep"]),
                  np.array(rows["ixy"]).reshape(len(xy), len(int_names), 2))
    status = state.mission.status[0]
    metrics = {
        "scenario": scenario.name,
        "runner": "in_process",
        "profile": prof.name,
        "seed": seed,
        "sim_time_s": round(float((n + 1) * dt), 3),
        "steps": n + 1,
        "wall_time_s": round(time.perf_counter() - wall0, 4),
        "waypoints_total": int(len(status)),
        "waypoints_reached": int((status == ms.REACHED).sum()),
        "waypoints_aborted": int((status == ms.ABORTED).sum()),
        "aborted_waypoints": [int(i) for i in np.flatnonzero(status == ms.ABORTED)],
        "goal_reached": bool(state.mission.done[0] and status[-1] == ms.REACHED),
        "min_separation_m": round(float(trace.separation.min()), 4),
        "separation_violations": violations,
        "collided": collided,
        "path_length_m": round(float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()), 3),
        "resolutions": resolutions,
        "mode_switches": switches,
        "events": events,
        "expected": scenario.expected,
    }
    return metrics, trace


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
    if "resolution_direction" in exp:
        dirs = [r["direction"] for r in metrics["resolutions"] if r["obstacle"].startswith("intruder")]
        if not dirs or dirs[0] != exp["resolution_direction"]:
            misses.append(f"intruder resolution {dirs[:1]}, expected {exp['resolution_direction']}")
    return misses


def summary_table(all_metrics: list[dict[str, Any]]) -> str:
    """Markdown table, one row per run."""
    head = ("| scenario | runner | profile | goal | waypoints reached/aborted/total | min separation m "
            "| violations (< r_a) | collided | path m | sim s | resolutions | expected |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    lines = []
    for m in all_metrics:
        res = ", ".join(f"{r['obstacle']}:{r['direction']}" for r in m["resolutions"]) or "-"
        misses = check_expected(m)
        lines.append(
            f"| {m['scenario']} | {m['runner']} | {m['profile']} | {'yes' if m['goal_reached'] else 'no'} "
            f"| {m['waypoints_reached']}/{m['waypoints_aborted']}/{m['waypoints_total']} "
            f"| {m['min_separation_m']:.2f} | {m['separation_violations']} | {'YES' if m['collided'] else 'no'} "
            f"| {m['path_length_m']:.1f} | {m['sim_time_s']:.1f} | {res} "
            f"| {'met' if not misses else 'MISSED: ' + '; '.join(misses)} |")
    return head + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.run", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", required=True, help="scenario name in config/scenarios, a YAML path, or 'all'")
    parser.add_argument("--out", default="results", help="output directory (default: results)")
    parser.add_argument("--profile", default=None, help="override the scenario's profile (e.g. paper, agile)")
    parser.add_argument("--seed", type=int, default=0, help="recorded in metrics.json; the models are deterministic")
    parser.add_argument("--no-plot", action="store_true", help="skip trajectory.png")
    args = parser.parse_args(argv)
    try:
        names = scenario_names() if args.scenario == "all" else [args.scenario]
        scenarios = [load_scenario(n, args.profile) for n in names]
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    all_metrics = []
    for sc in scenarios:
        metrics, trace = run_scenario(sc, seed=args.seed)
        d = out / sc.name
        d.mkdir(parents=True, exist_ok=True)
        (d / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        if not args.no_plot:
            from .plots import plot_trajectory
            plot_trajectory(sc, trace, metrics, d / "trajectory.png")
        all_metrics.append(metrics)
        print(f"{sc.name}: goal={metrics['goal_reached']} min_sep={metrics['min_separation_m']:.2f} m "
              f"collided={metrics['collided']} -> {d}")
    out.mkdir(parents=True, exist_ok=True)
    table = summary_table(all_metrics)
    profiles = sorted({m["profile"] for m in all_metrics})
    (out / "summary.md").write_text(f"# Scenario summary (in-process runner, profile {', '.join(profiles)})\n\n" + table)
    return 0


if __name__ == "__main__":
    sys.exit(main())

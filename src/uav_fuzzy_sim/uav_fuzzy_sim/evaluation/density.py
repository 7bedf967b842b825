"""Dense traffic: N equipped UAVs in one airspace, and the figures conflict-resolution studies
report against traffic density (BlueSky's: conflicts, losses of separation, intrusion
prevention rate, path and time overhead). No rclpy.

Two families of scenarios, generated as scenario mappings (the multi-UAV YAML format, so that
the in-process runner and ``bringup`` fly them alike; the CLI writes each beside its results):

* :func:`circle_swap`: N UAVs evenly on a circle swap antipodal positions (all meet at the
  centre without avoidance);
* :func:`random_missions`: N UAVs start at seeded random points of a square and fly to random
  points of it, starts and goals at least ``min_gap_m`` apart.

The reference without resolution is the nominal flight: each UAV straight to its waypoint at
its start speed (every mission here is one waypoint, and each starts headed at it).
:func:`nominal_losses` gives the pairs that would lose separation so (the *conflicts*), in
closed form; :func:`density_row` sets the flown run's ground truth (``fleet_metrics``) against
it.
"""
from __future__ import annotations

import math
from itertools import combinations
from typing import Any

import numpy as np

#: the fleet's rule (m4's): every UAV runs the cascade with the reciprocity rule
PROFILE_OVERRIDES = {"guidance": {"resolution_sense": "cooperative"}}


def _vehicle(i: int, xy: np.ndarray, goal: np.ndarray, speed_m_s: float) -> dict[str, Any]:
    heading = math.degrees(math.atan2(goal[1] - xy[1], goal[0] - xy[0]))
    return {"name": f"uav{i + 1}", "start": {"x_m": round(float(xy[0]), 4), "y_m": round(float(xy[1]), 4),
                                            "psi_deg": round(float(heading), 4), "v_m_s": float(speed_m_s)},
            "waypoints": [[round(float(goal[0]), 4), round(float(goal[1]), 4)]]}


def circle_swap(n: int, radius_m: float, speed_m_s: float = 2.0, duration_s: float | None = None,
                profile: str = "agile") -> dict[str, Any]:
    """N UAVs evenly on a circle of ``radius_m`` swapping antipodal positions."""
    if n < 2:
        raise ValueError(f"circle_swap needs at least 2 UAVs, got {n}")
    a = 2 * np.pi * np.arange(n) / n
    xy = radius_m * np.column_stack([np.cos(a), np.sin(a)])
    straight_s = 2 * radius_m / speed_m_s
    return {"name": f"dense_circle_{n}", "profile": profile, "profile_overrides": PROFILE_OVERRIDES,
            "description": f"{n} equipped UAVs on a circle of radius {radius_m:g} m swap antipodal positions.",
            "paper": "Beyond the paper: traffic density (uav_fuzzy_sim.evaluation.density).",
            "duration_s": float(duration_s or round(3 * straight_s + 20, 1)),
            "vehicles": [_vehicle(i, xy[i], -xy[i], speed_m_s) for i in range(n)]}


def random_missions(n: int, side_m: float, seed: int, speed_m_s: float = 2.0, min_gap_m: float = 8.0,
                    min_leg_m: float | None = None, profile: str = "agile") -> dict[str, Any]:
    """N UAVs from seeded random points of a ``side_m`` square to random points of it; starts
    (and goals) at least ``min_gap_m`` apart, each leg at least ``min_leg_m`` (default half the side)."""
    rng = np.random.default_rng(seed)
    min_leg_m = side_m / 2 if min_leg_m is None else min_leg_m

    def spread(count: int) -> np.ndarray:
        pts: list[np.ndarray] = []
        for _ in range(20000):
            p = rng.uniform(-side_m / 2, side_m / 2, 2)
            if all(np.hypot(*(p - q)) >= min_gap_m for q in pts):
                pts.append(p)
                if len(pts) == count:
                    return np.array(pts)
        raise ValueError(f"cannot place {count} points {min_gap_m} m apart in a {side_m} m square")

    starts = spread(n)
    goals = np.empty_like(starts)
    for i in range(n):
        for _ in range(20000):
            g = rng.uniform(-side_m / 2, side_m / 2, 2)
            if np.hypot(*(g - starts[i])) >= min_leg_m and all(np.hypot(*(g - goals[j])) >= min_gap_m for j in range(i)):
                goals[i] = g
                break
        else:
            raise ValueError(f"cannot place goal {i} in a {side_m} m square")
    longest = max(np.hypot(*(goals - starts).T)) / speed_m_s
    return {"name": f"dense_random_{n}_s{seed}", "profile": profile, "profile_overrides": PROFILE_OVERRIDES,
            "description": f"{n} equipped UAVs on random missions in a {side_m:g} m square (seed {seed}).",
            "paper": "Beyond the paper: traffic density (uav_fuzzy_sim.evaluation.density).",
            "duration_s": float(round(3 * longest + 20, 1)),
            "vehicles": [_vehicle(i, starts[i], goals[i], speed_m_s) for i in range(n)]}


def nominal_losses(mapping: dict[str, Any], separation_m: float) -> list[tuple[str, str]]:
    """The pairs whose nominal flights (straight to the waypoint at the start speed, from t = 0
    until the earlier of the two arrives) come closer than ``separation_m``: the conflicts
    without resolution, in closed form (the closest point of approach of two constant velocities)."""
    vs = mapping["vehicles"]
    p = np.array([[v["start"]["x_m"], v["start"]["y_m"]] for v in vs], dtype=float)
    g = np.array([v["waypoints"][0] for v in vs], dtype=float)
    speed = np.array([v["start"]["v_m_s"] for v in vs], dtype=float)
    leg = np.hypot(*(g - p).T)
    vel = (g - p) / leg[:, None] * speed[:, None]
    arrive = leg / speed
    out = []
    for i, j in combinations(range(len(vs)), 2):
        dp, dv = p[j] - p[i], vel[j] - vel[i]
        t_end = min(arrive[i], arrive[j])
        t = 0.0 if not dv.any() else float(np.clip(-(dp @ dv) / (dv @ dv), 0.0, t_end))
        if np.hypot(*(dp + dv * t)) < separation_m:
            out.append((vs[i]["name"], vs[j]["name"]))
    return out


def path_to_goal_m(t_s: np.ndarray, xy: np.ndarray, t_goal_s: float | None) -> float | None:
    """Length of the path flown until the goal was reached (None if it was not)."""
    if t_goal_s is None:
        return None
    k = int(np.searchsorted(t_s, t_goal_s + 1e-9))
    return float(np.hypot(*np.diff(xy[:k], axis=0).T).sum())  # the points at t <= t_goal_s


def density_row(mapping: dict[str, Any], metrics: dict[str, Any], separation_m: float,
                paths_m: dict[str, float | None], waypoint_radius_m: float) -> dict[str, Any]:
    """One row of the density table from a flown run's ``fleet_metrics`` (the ground truth) and
    each UAV's path to its goal (``paths_m``, :func:`path_to_goal_m`): conflicts (nominal
    losses), losses of separation flown (pairs and events), the intrusion prevention rate
    1 - flown LoS pairs / nominal LoS pairs, path overhead (paths to goal over the straight
    legs to the capture circle, all UAVs that reached theirs) and time overhead (the mean over
    UAVs of time to goal over the straight time), goals and collisions."""
    conflicts = nominal_losses(mapping, separation_m)
    pairs = metrics["pairs"]
    los_pairs = [k for k, p in pairs.items() if p["losses_of_separation"] > 0]
    vs = {v["name"]: v for v in mapping["vehicles"]}
    straight = {n: math.dist((v["start"]["x_m"], v["start"]["y_m"]), v["waypoints"][0]) - waypoint_radius_m
                for n, v in vs.items()}
    flown = metrics["vehicles"]
    done = [n for n in vs if flown[n].get("time_to_goal_s") and paths_m.get(n) is not None]
    path_overhead = (sum(paths_m[n] for n in done) / sum(straight[n] for n in done) - 1.0) if done else None
    times = [flown[n]["time_to_goal_s"] / (straight[n] / vs[n]["start"]["v_m_s"]) - 1.0 for n in done]
    n = len(vs)
    return {"scenario": mapping["name"], "uavs": n, "pairs": n * (n - 1) // 2, "conflicts": len(conflicts),
            "los_pairs": len(los_pairs), "los_events": metrics["losses_of_separation"],
            "ipr": (1.0 - len(los_pairs) / len(conflicts)) if conflicts else None,
            "min_pair_separation_m": metrics["min_pair_separation_m"],
            "path_overhead": path_overhead, "time_overhead": float(np.mean(times)) if times else None,
            "goals": sum(bool(flown[k]["goal_reached"]) for k in vs), "collided": metrics["collided"],
            "steps": metrics["steps"], "sim_time_s": metrics["sim_time_s"], "wall_time_s": metrics["wall_time_s"],
            "runner": metrics["runner"]}


def table(rows: list[dict[str, Any]]) -> str:
    """The density table (markdown)."""
    def f(x, fmt):
        return "-" if x is None else format(x, fmt)
    out = ["| scenario | runner | UAVs | conflicts (nominal LoS pairs) | LoS pairs flown | LoS events | IPR "
           "| min pair separation m | path overhead | time overhead | goals | collided | steps | wall s | x real time |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        x_rt = r["sim_time_s"] / r["wall_time_s"] if r["wall_time_s"] else None
        out.append(f"| {r['scenario']} | {r['runner']} | {r['uavs']} | {r['conflicts']} | {r['los_pairs']} "
                   f"| {r['los_events']} | {f(r['ipr'], '.3f')} | {r['min_pair_separation_m']:.2f} "
                   f"| {f(r['path_overhead'], '+.3f')} | {f(r['time_overhead'], '+.3f')} | {r['goals']}/{r['uavs']} "
                   f"| {r['collided']} | {r['steps']} | {r['wall_time_s']:.1f} | {f(x_rt, '.1f')} |")
    return "\n".join(out) + "\n"


def circle_radius_m(n: int) -> float:
    """The circle of ``n`` UAVs with m4's spacing along it (8 on 20 m: 15.7 m apart)."""
    return max(20.0, 2.5 * n)


def main(argv: list[str] | None = None) -> int:
    """``python -m uav_fuzzy_sim.evaluation.density``: fly the density scenarios in-process (and,
    with ``--graph``, through ``bringup``), write ``density.md`` and ``density.json``."""
    import argparse
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    import yaml

    from ..sim.scenario import scenario_from_mapping
    from .fleet import run_multi

    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.evaluation.density", description=__doc__.splitlines()[0])
    parser.add_argument("--circle", type=int, nargs="*", default=[4, 8, 16, 32], help="circle swaps of these sizes")
    parser.add_argument("--random", type=int, nargs="*", default=[8, 16, 32], help="random missions of these sizes")
    parser.add_argument("--side-m", type=float, default=100.0, help="the random missions' square (m)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--graph", choices=["lockstep", "realtime"], help="also fly each through the ROS graph")
    parser.add_argument("--layout", default="single", help="bringup --layout for --graph (default single)")
    parser.add_argument("--out", default="results/density")
    args = parser.parse_args(argv)
    if any(n < 2 for n in args.circle + args.random):
        parser.error("every size must be at least 2")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mappings = [circle_swap(n, circle_radius_m(n)) for n in args.circle] + [
        random_missions(n, args.side_m, args.seed) for n in args.random]
    rows = []
    for m in mappings:
        path = out / f"{m['name']}.yaml"
        path.write_text(yaml.safe_dump(m, sort_keys=False))
        sc = scenario_from_mapping(m, path.name)
        r_a, wp_r = sc.profile.guidance.r_a_m, sc.profile.guidance.waypoint_radius_m
        metrics, traces = run_multi(sc)
        paths = {v: path_to_goal_m(tr.t, tr.xy, metrics["vehicles"][v]["time_to_goal_s"]) for v, tr in traces.items()}
        rows.append(density_row(m, metrics, r_a, paths, wp_r))
        print(f"{m['name']}: in-process {metrics['steps']} steps, {rows[-1]['los_pairs']} LoS pairs of "
              f"{rows[-1]['conflicts']} conflicts", flush=True)
        if args.graph:
            r = subprocess.run([sys.executable, "-m", "uav_fuzzy_sim.bringup", "--scenario", str(path), "--clock",
                                args.graph, "--layout", args.layout, "--out", str(out / "graph")],
                               capture_output=True, text=True, env=os.environ.copy())
            if r.returncode != 0:
                print(f"error: {m['name']} through the graph: {r.stderr[-2000:]}", file=sys.stderr)
                return 1
            d = out / "graph" / m["name"]
            gm = json.loads((d / "metrics.json").read_text())
            paths = {}
            for v in gm["vehicles"]:
                tr = np.genfromtxt(d / f"trajectory_{v}.csv", delimiter=",", names=True, usecols=(0, 1, 2))
                paths[v] = path_to_goal_m(tr["t_s"], np.column_stack([tr["x_m"], tr["y_m"]]),
                                          gm["vehicles"][v]["time_to_goal_s"])
            row = density_row(m, gm, r_a, paths, wp_r)
            row["runner"] = f"ros_graph ({args.graph}, {args.layout})"
            rows.append(row)
            print(f"{m['name']}: graph {gm['steps']} steps in {gm['wall_time_s']:.1f} s", flush=True)
    (out / "density.json").write_text(json.dumps(rows, indent=1))
    (out / "density.md").write_text(f"# Traffic density (separation r_a, {len(rows)} runs)\n\n" + table(rows))
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

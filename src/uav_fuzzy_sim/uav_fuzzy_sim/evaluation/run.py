"""In-process fast-time runner (no ROS): ``python -m uav_fuzzy_sim.run --scenario NAME|all --out DIR``.

Writes ``DIR/<scenario>/metrics.json``, ``trajectory.csv``, ``trajectory.png`` and
``DIR/summary.md``. The loop is deterministic: the same scenario, profile and seed give
the same result (the seed is recorded; nothing in the present models draws from it).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from uav_fuzzy_nav.configio import ConfigError
from uav_fuzzy_nav.resolution.registry import cascade_for
from uav_fuzzy_nav.resolution.stage import ResolutionStage

from ..sim.dynamics import UAVState
from ..sim.loop import closed_loop_step, start_state
from .metrics import StepRow, Trace, build_metrics, collided_at, relative_altitudes, write_trajectory_csv
from .metrics import check_expected, step_row  # noqa: F401  (their home is metrics; kept importable here)
from ..sim.scenario import Scenario, expand, load_scenario


def run_scenario(scenario: Scenario, controller: ResolutionStage | None = None,
                 seed: int = 0) -> tuple[dict[str, Any], Trace]:
    """Run one scenario in fast time; return (metrics, trace)."""
    wall0 = time.perf_counter()
    prof = scenario.profile
    controller = controller or cascade_for(prof)  # the profile's cascade (its static_resolution)
    world = scenario.world
    s = scenario.start
    uav = UAVState.make(s.x_m, s.y_m, np.radians(s.psi_deg), s.v_m_s)
    state = start_state(uav, scenario.waypoints, len(world.intruders))
    rows: list[StepRow] = []
    for n in range(int(round(scenario.duration_s / prof.vehicle.dt_s))):
        t = n * prof.vehicle.dt_s
        collided = collided_at(scenario, t, float(state.uav.x_m[0]), float(state.uav.y_m[0]))
        state_new, rec = closed_loop_step(state, world, controller, vertical=relative_altitudes(scenario, t))
        rows.append(step_row(t, state, rec, state_new.mission))
        state = state_new
        if collided or state.mission.done[0]:
            break
    return build_metrics(scenario, rows, "in_process", time.perf_counter() - wall0, seed)


def summary_table(all_metrics: list[dict[str, Any]]) -> str:
    """Markdown table, one row per run."""
    head = ("| scenario | runner | profile | goal | waypoints reached/aborted/total | min separation m "
            "| violations (< r_a) | collided | path m | sim s | resolutions | expected |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    lines = []
    for m in all_metrics:
        res = ", ".join(f"{r['obstacle']}:{r['direction']}" for r in m["resolutions"]) or "-"
        if m.get("multi"):  # one row for the scenario (every vehicle); fleet.pair_table has the detail
            from .fleet import check_expected_multi
            misses = check_expected_multi(m)
            res = ", ".join(f"{r['vehicle']}:{r['obstacle']}:{r['direction']}" for r in m["resolutions"][:8]) + (
                f" (+{len(m['resolutions']) - 8})" if len(m["resolutions"]) > 8 else "") or "-"
        else:
            misses = check_expected(m)
        lines.append(
            f"| {m['scenario']} | {m['runner']} | {m['profile']} | {'yes' if m['goal_reached'] else 'no'} "
            f"| {m['waypoints_reached']}/{m['waypoints_aborted']}/{m['waypoints_total']} "
            f"| {m['min_separation_m']:.2f} | {m['separation_violations']} | {'YES' if m['collided'] else 'no'} "
            f"| {m['path_length_m']:.1f} | {m['sim_time_s']:.1f} | {res} "
            f"| {'met' if not misses else 'MISSED: ' + '; '.join(misses)} |")
    return head + "\n".join(lines) + "\n"


def write_outputs(scenario: Scenario, metrics: dict[str, Any], trace, d: Path, plot: bool) -> None:
    """metrics.json, the trajectory CSV(s) (multi-UAV: trajectory_<vehicle>.csv, and pairs.md)
    and trajectory.png of one run into ``d`` (the in-process runner and bringup alike)."""
    (d / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    if metrics.get("multi"):
        from .fleet import pair_table
        for name, tr in trace.items():
            write_trajectory_csv(tr, d / f"trajectory_{name}.csv")
        (d / "pairs.md").write_text(f"# {scenario.name} ({metrics['runner']})\n\n" + pair_table(metrics))
        if plot:
            from .plots import plot_fleet
            plot_fleet(scenario, trace, metrics, d / "trajectory.png")
        return
    write_trajectory_csv(trace, d / "trajectory.csv")
    if plot:
        from .plots import plot_trajectory
        plot_trajectory(scenario, trace, metrics, d / "trajectory.png")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_sim.run", description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", required=True, help="scenario name in config/scenarios or config/multi, a YAML "
                        "path, 'all' (the six paper scenarios), 'multi' (the multi-UAV ones), 'vertical' (config/vertical: "
                        "with altitude) or 'manoeuvring' (config/manoeuvring: intruders that turn or change speed)")
    parser.add_argument("--out", default="results", help="output directory (default: results)")
    parser.add_argument("--profile", default=None, help="override the scenario's profile (e.g. paper, agile)")
    parser.add_argument("--seed", type=int, default=0, help="recorded in metrics.json; the models are deterministic")
    parser.add_argument("--no-plot", action="store_true", help="skip trajectory.png")
    args = parser.parse_args(argv)
    try:
        names = expand(args.scenario)
        scenarios = [load_scenario(n, args.profile) for n in names]
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    all_metrics = []
    for sc in scenarios:
        d = out / sc.name
        d.mkdir(parents=True, exist_ok=True)
        if sc.multi:
            from .fleet import run_multi
            metrics, traces = run_multi(sc)
            metrics["seed"] = args.seed
            write_outputs(sc, metrics, traces, d, not args.no_plot)
        else:
            metrics, trace = run_scenario(sc, seed=args.seed)
            write_outputs(sc, metrics, trace, d, not args.no_plot)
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

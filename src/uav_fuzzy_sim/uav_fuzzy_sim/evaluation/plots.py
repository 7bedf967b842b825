"""Trajectory plot in the style of the paper's Figs. 17-19: path coloured by mode, obstacles
with their r_a safety contour, waypoints (reached / aborted), intruder tracks."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle as CirclePatch, Polygon as PolygonPatch  # noqa: E402

MODE_COLOURS = {"CRUISE": "tab:blue", "AVOID": "tab:red", "TRACK": "tab:green", "FAILSAFE": "black"}


def draw_world(ax, world, pts: list[np.ndarray], margin_m: float, contours_m: tuple[float, ...]):
    """The obstacles (filled) and their separation contours at ``contours_m`` (the first dashed,
    the others dotted); returns the plot extent (lo, hi) around ``pts`` and the obstacles."""
    pts = list(pts)
    for p in world.polygons:
        ax.add_patch(PolygonPatch(p.vertices, closed=True, fc="0.55", ec="k", zorder=2))
        pts.append(p.vertices)
    for c in world.circles:
        ax.add_patch(CirclePatch(c.center, c.radius_m, fc="0.55", ec="k", zorder=2))
        pts.append(c.center[None] + c.radius_m * np.array([[1, 1], [-1, -1]]))
    allp = np.concatenate(pts)
    lo, hi = allp.min(0) - margin_m, allp.max(0) + margin_m
    if world.polygons or world.circles:
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 300), np.linspace(lo[1], hi[1], 300))
        sep = world.static_separation(np.stack([gx.ravel(), gy.ravel()], 1)).min(axis=1).reshape(gx.shape)
        for i, level in enumerate(contours_m):
            ax.contour(gx, gy, sep, levels=[level], colors="0.4" if i == 0 else "0.75",
                       linestyles="--" if i == 0 else ":", linewidths=0.8)
    return lo, hi


def plot_trajectory(scenario, trace, metrics: dict[str, Any], path: str | Path) -> None:
    """Write the trajectory figure of one run to ``path`` (PNG)."""
    world = scenario.world
    fig, ax = plt.subplots(figsize=(9, 6), dpi=110)
    r_a = scenario.profile.guidance.r_a_m
    lo, hi = draw_world(ax, world, [trace.xy, scenario.waypoints, np.array([[scenario.start.x_m, scenario.start.y_m]])],
                        5.0, (r_a, scenario.profile.guidance.safety_boundary_m))
    if len(trace.xy) > 1:
        seg = np.stack([trace.xy[:-1], trace.xy[1:]], axis=1)
        colours = [MODE_COLOURS.get(m, "tab:blue") for m in trace.mode[:-1]]
        ax.add_collection(LineCollection(seg, colors=colours, linewidths=2.0, zorder=4))
    for i, name in enumerate(i.name for i in world.intruders):
        tr = trace.intruder_xy[:, i]
        ax.plot(tr[:, 0], tr[:, 1], ls="--", c="tab:purple", lw=1.2, zorder=3)
        ax.plot(*tr[-1], marker=">", c="tab:purple")
        ax.annotate(name, tr[0], fontsize=7, color="tab:purple")
        k = int(np.argmin(np.linalg.norm(tr - trace.xy, axis=1)))
        ax.plot([trace.xy[k, 0], tr[k, 0]], [trace.xy[k, 1], tr[k, 1]], c="tab:purple", lw=0.6, ls=":")
    aborted = set(metrics.get("aborted_waypoints", []))
    for i, wp in enumerate(scenario.waypoints):
        ax.plot(*wp, marker="x" if i in aborted else "*", ms=10, c="tab:red" if i in aborted else "gold",
                mec="k", zorder=5)
        ax.annotate(f"WP{i + 1}{' (aborted)' if i in aborted else ''}", wp, xytext=(4, 4),
                    textcoords="offset points", fontsize=8)
    ax.plot(scenario.start.x_m, scenario.start.y_m, "ko", ms=5)
    for mode, colour in MODE_COLOURS.items():
        if mode != "FAILSAFE":
            ax.plot([], [], c=colour, lw=2, label=mode)
    ax.plot([], [], c="0.4", ls="--", label=f"r_a = {r_a} m")
    ax.plot([], [], c="0.75", ls=":", label="safety boundary")
    _finish(fig, ax, lo, hi, path, 7,
            f"{scenario.name} ({scenario.profile.name}): min sep {metrics['min_separation_m']:.2f} m, "
            f"goal {'reached' if metrics['goal_reached'] else 'not reached'}"
            f"{', COLLISION' if metrics['collided'] else ''}")


def plot_fleet(scenario, traces: dict, metrics: dict[str, Any], path: str | Path) -> None:
    """Every vehicle of a multi-UAV run in one figure: each path (solid, thick where it avoids),
    start (circle), goal (star), the position at the closest pair approach (joined by a dotted
    line), straight intruders (dashed), obstacles and their r_a contour."""
    world = scenario.world
    fig, ax = plt.subplots(figsize=(8, 7), dpi=110)
    lo, hi = draw_world(ax, world, [tr.xy for tr in traces.values() if len(tr.xy)] +
                        [v.waypoints for v in scenario.vehicles], 4.0, (scenario.profile.guidance.r_a_m,))
    colours = plt.get_cmap("tab10")
    for i, (v, (name, tr)) in enumerate(zip(scenario.vehicles, traces.items())):
        col = colours(i % 10)
        if len(tr.xy) > 1:
            seg = np.stack([tr.xy[:-1], tr.xy[1:]], axis=1)
            widths = [3.0 if m not in ("CRUISE", "DONE", "NO_STATUS") else 1.2 for m in tr.mode[:-1]]
            ax.add_collection(LineCollection(seg, colors=[col], linewidths=widths, zorder=4))
        ax.plot(v.start.x_m, v.start.y_m, "o", c=col, ms=6, mec="k", zorder=5)
        ax.plot(*v.waypoints[-1], "*", c=col, ms=11, mec="k", zorder=5)
        m = metrics["vehicles"].get(name, {})
        ax.plot([], [], c=col, lw=2, label=f"{name} ({v.controller}): min sep {m.get('min_separation_m', float('nan')):.2f} m")
    for i, intr in enumerate(world.intruders):
        tr0 = next(iter(traces.values()))
        path_i = intr.position(tr0.t)
        ax.plot(path_i[:, 0], path_i[:, 1], ls="--", c="tab:purple", lw=1.2, zorder=3)
        ax.annotate(intr.name, path_i[0], fontsize=7, color="tab:purple")
    if metrics.get("pairs"):
        name, p = min(metrics["pairs"].items(), key=lambda kv: kv[1]["min_separation_m"])
        a, b = name.split("-")
        if p["t_min_s"] is not None and a in traces and b in traces:
            k = int(np.argmin(np.abs(traces[a].t - p["t_min_s"])))
            pa, pb = traces[a].xy[k], traces[b].xy[k]
            ax.plot([pa[0], pb[0]], [pa[1], pb[1]], "k:", lw=1.0, zorder=6)
            ax.annotate(f"{name}: {p['min_separation_m']:.2f} m", (pa + pb) / 2, fontsize=7, xytext=(4, -10),
                        textcoords="offset points")
    ax.plot([], [], c="0.3", lw=3.0, label="thick: avoiding")
    _finish(fig, ax, lo, hi, path, 6,
            f"{scenario.name} ({metrics['runner']}): min pair sep {metrics['min_pair_separation_m']:.2f} m, "
            f"{metrics['losses_of_separation']} LOS, goal {'all' if metrics['goal_reached'] else 'NOT all'}"
            f"{', COLLISION' if metrics['collided'] else ''}")


def _finish(fig, ax, lo, hi, path: Path, legend_size: int, title: str) -> None:
    """Axes in metres east / north over the extent (lo, hi), legend and title; saved and closed."""
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=legend_size)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)

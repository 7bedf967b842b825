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


def plot_trajectory(scenario, trace, metrics: dict[str, Any], path: str | Path) -> None:
    """Write the trajectory figure of one run to ``path`` (PNG)."""
    world = scenario.world
    fig, ax = plt.subplots(figsize=(9, 6), dpi=110)
    pts = [trace.xy, scenario.waypoints, np.array([[scenario.start.x_m, scenario.start.y_m]])]
    for p in world.polygons:
        ax.add_patch(PolygonPatch(p.vertices, closed=True, fc="0.55", ec="k", zorder=2))
        pts.append(p.vertices)
    for c in world.circles:
        ax.add_patch(CirclePatch(c.center, c.radius_m, fc="0.55", ec="k", zorder=2))
        pts.append(c.center[None] + c.radius_m * np.array([[1, 1], [-1, -1]]))
    allp = np.concatenate(pts)
    lo, hi = allp.min(0) - 5, allp.max(0) + 5
    r_a = scenario.profile.guidance.r_a_m
    if world.polygons or world.circles:
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 300), np.linspace(lo[1], hi[1], 300))
        sep = world.static_separation(np.stack([gx.ravel(), gy.ravel()], 1)).min(axis=1).reshape(gx.shape)
        ax.contour(gx, gy, sep, levels=[r_a], colors="0.4", linestyles="--", linewidths=0.8)
        ax.contour(gx, gy, sep, levels=[scenario.profile.guidance.safety_boundary_m], colors="0.75",
                   linestyles=":", linewidths=0.8)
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
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=7)
    ax.set_title(f"{scenario.name} ({scenario.profile.name}): min sep {metrics['min_separation_m']:.2f} m, "
                 f"goal {'reached' if metrics['goal_reached'] else 'not reached'}"
                 f"{', COLLISION' if metrics['collided'] else ''}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)

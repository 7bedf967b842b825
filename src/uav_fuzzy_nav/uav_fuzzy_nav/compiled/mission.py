"""Waypoint sequencing (``mission.advance``) for one vehicle, compiled."""
from __future__ import annotations

import math

from . import kernel

PENDING, REACHED, ABORTED = 0, 1, 2


@kernel
def advance_row(waypoints, status, active, px, py, psi, angles, ranges, waypoint_radius, abort_radius):
    """Mark the active waypoint reached or aborted (at most one per call) and return the new
    active index. ``ranges`` (K,) are the scan at (px, py, psi); inf = no return."""
    n_wp = waypoints.shape[0]
    if active >= n_wp:
        return active
    wx, wy = waypoints[active, 0], waypoints[active, 1]
    dx, dy = px - wx, py - wy
    reached = math.sqrt(dx * dx + dy * dy) <= waypoint_radius
    near = math.inf
    if not reached:
        for k in range(ranges.shape[0]):
            r = ranges[k]
            if math.isfinite(r):
                a = psi + angles[k]
                ox = px + r * math.cos(a) - wx
                oy = py + r * math.sin(a) - wy
                d = math.sqrt(ox * ox + oy * oy)
                if d < near:
                    near = d
    if reached:
        status[active] = REACHED
        return active + 1
    if near <= abort_radius:
        status[active] = ABORTED
        return active + 1
    return active


@kernel
def advance_batch(waypoints, status, active, position, psi, angles, ranges, waypoint_radius, abort_radius,
                  reached, aborted):
    """advance_row over B vehicles, in place; ``reached`` / ``aborted`` (B,) flag this call's events."""
    for b in range(position.shape[0]):
        before = active[b]
        after = advance_row(waypoints[b], status[b], before, position[b, 0], position[b, 1], psi[b], angles,
                            ranges[b], waypoint_radius, abort_radius)
        active[b] = after
        reached[b] = after > before and status[b, before] == REACHED
        aborted[b] = after > before and status[b, before] == ABORTED

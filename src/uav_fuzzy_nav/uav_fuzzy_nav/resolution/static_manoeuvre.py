"""``fuzzy_manoeuvre_static``: ``fuzzy_manoeuvre`` with the static obstacles in its candidate check.

The paper's cascade passes a static obstacle with the OAFLC (Table 1), turning away from the one
critical return. In a concave cluster (the paper's scenario 4) that turn leads into the next
obstacle: 1.04 m from it against r_a = 1.7 m under every profile, ``fuzzy_manoeuvre`` included,
because the manoeuvre stage sees intruders only. This stage hands the manoeuvre stage the scan's
returns as stationary points instead (``perception.stationary_points``: along each obstacle's
returns its ends, its corners and one point per ``static_point_spacing_m``, ``static_points_max``
kept, each obstacle's nearest return first), after the intruders, each with the eq. 1-13 metrics of a body at rest
(``perception.detect``). An obstacle then engages as an intruder does, when the straight path's
closest approach to one of its points is within d_m inside the look-ahead (eq. 10), and every
candidate is flown against all points and all intruders. The OAFLC's static path is off: the
critical static return is not handed to the cascade. The mission still reads the whole scan
(a waypoint inside an obstacle's boundary is aborted as before).

A point has no identity from one scan to the next: its latched direction is kept per slot
(points nearest first), so a latch follows the nearest part of an obstacle. A step without a
scan (``observe_scan(None)``, or none observed) passes static obstacles by the OAFLC on the
detection's critical return, as the paper's cascade does. No fused kernel:
the loops and the Monte Carlo fly this stage stage by stage (the cascade inside is compiled).
"""
from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from ..guidance import CRUISE, INTRUDER, STATIC, Command, GuidanceState
from ..perception import Detection, detect, scan_angles, stationary_points
from ..profile import Profile, with_guidance
from .cascade import _manoeuvre


def _join(det: Detection, points: Detection) -> Detection:
    """The intruders of ``det`` followed by ``points`` (arrays (B, N + M, ...)); no critical
    static return (the OAFLC's static path off)."""
    def cat(a, b):
        if isinstance(a, np.ndarray):
            return np.concatenate([a, b], axis=1)
        return type(a)(**{f.name: cat(getattr(a, f.name), getattr(b, f.name)) for f in fields(a)})
    B = len(det.static_range_m)
    return replace(det, static_range_m=np.full(B, np.inf), static_bearing_rad=np.zeros(B),
                   static_side=np.zeros(B, dtype=det.static_side.dtype),
                   intruder_valid=cat(det.intruder_valid, points.intruder_valid),
                   intruder_metrics=cat(det.intruder_metrics, points.intruder_metrics),
                   intruder_resolution=cat(det.intruder_resolution, points.intruder_resolution),
                   intruder_rel_bearing_rad=cat(det.intruder_rel_bearing_rad, points.intruder_rel_bearing_rad),
                   intercept_rel_bearing_rad=cat(det.intercept_rel_bearing_rad, points.intercept_rel_bearing_rad),
                   intercept_distance_m=cat(det.intercept_distance_m, points.intercept_distance_m))


class StaticManoeuvre:
    """The ``fuzzy_manoeuvre`` cascade, its manoeuvre stage given the scan as stationary points."""

    name = "fuzzy_manoeuvre_static"
    compiled = False  # no fused kernel of its own (module docstring)
    kernel = None

    def __init__(self, profile: Profile, oaflc: str = "oaflc", ptflc: str = "ptflc"):
        self.cascade = _manoeuvre(profile, oaflc, ptflc)
        self.profile = with_guidance(self.cascade.profile, static_resolution="manoeuvre")
        self.angles = scan_angles(self.profile.sensing)
        self.ranges: np.ndarray | None = None
        self._point_direction: np.ndarray | None = None  # (B, M) latched directions per point slot

    def observe_scan(self, ranges: np.ndarray | None) -> None:
        """This step's scan (B, beams); None: no scan this step (the next ``step`` then passes static
        obstacles by the OAFLC on the detection's critical return, as the paper's cascade does)."""
        self.ranges = ranges

    def warm_up(self) -> None:
        self.cascade.warm_up()

    def _with_points(self, det: Detection, position, psi, v) -> Detection:
        g, B = self.profile.guidance, len(psi)
        ranges, self.ranges = self.ranges, None  # one scan, one step
        if ranges is None:
            return det  # no scan: the OAFLC's static path on the critical return the detection has
        if ranges.shape != (B, len(self.angles)):
            raise ValueError(f"{self.name}: a scan of shape {ranges.shape} for {B} vehicles of "
                             f"{len(self.angles)} beams")
        p, valid = stationary_points(ranges, self.angles, position, psi, g.static_point_spacing_m, g.static_points_max)
        velocity = v[:, None] * np.stack([np.cos(psi), np.sin(psi)], axis=-1)
        points = detect(position, velocity, psi, np.full_like(ranges, np.inf), self.angles, p, np.zeros_like(p),
                        self.profile.sensing, g)
        points = replace(points, intruder_valid=points.intruder_valid & valid)
        return _join(det, points)

    def _state(self, state: GuidanceState, B: int, M: int) -> GuidanceState:
        """The caller's state with the points' latches after its intruders'. A row in CRUISE has
        nothing engaged (a new run starts in CRUISE): its point latches start again from none."""
        if self._point_direction is None or self._point_direction.shape != (B, M):
            self._point_direction = np.zeros((B, M), dtype=state.direction.dtype)
        points = np.where((state.mode == CRUISE)[:, None], 0, self._point_direction)
        return replace(state, direction=np.concatenate([state.direction, points], axis=1))

    def _split(self, cmd: Command, state: GuidanceState, N: int) -> tuple[Command, GuidanceState]:
        """Back to the caller's N intruders: a point served is reported as the static obstacle."""
        self._point_direction = state.direction[:, N:]
        point = (cmd.critical_kind == INTRUDER) & (cmd.critical_index >= N)
        cmd = replace(cmd, critical_kind=np.where(point, STATIC, cmd.critical_kind),
                      critical_index=np.where(point, -1, cmd.critical_index))
        return cmd, replace(state, direction=state.direction[:, :N])

    def _run(self, step, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        N = det.intruder_valid.shape[1]
        joined = self._with_points(det, np.asarray(position, float), np.asarray(psi, float), np.asarray(v, float))
        if joined is det:  # no scan this step
            return step(det, position, psi, v, omega, waypoint, final, state)
        M = joined.intruder_valid.shape[1] - N
        cmd, new = step(joined, position, psi, v, omega, waypoint, final, self._state(state, len(psi), M))
        return self._split(cmd, new, N)

    def step(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        return self._run(self.cascade.step, det, position, psi, v, omega, waypoint, final, state)

    def step_reference(self, det: Detection, position, psi, v, omega, waypoint, final, state: GuidanceState):
        return self._run(self.cascade.step_reference, det, position, psi, v, omega, waypoint, final, state)

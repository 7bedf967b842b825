"""The one switch between the readable numpy reference and the compiled kernels.

A closed-loop step is sense -> mission -> detect -> resolution; each stage exists twice, as a
numpy reference that reads like the paper and as a numba kernel with the same results (tested
stage by stage). ``LoopEngine`` holds one implementation of every stage, chosen once by the
caller (``closed_loop_step(..., engine=REFERENCE)``, ``montecarlo --engine reference``), so no
stage decides again. ``COMPILED`` is the default; where numba is missing its stages fall back
to the reference themselves (the nodes call them directly).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from uav_fuzzy_nav import mission as ms
from uav_fuzzy_nav.perception import detect, detect_reference, scan_points
from uav_fuzzy_nav.resolution.stage import ResolutionStage

from .world import World


def _cast_reference(world: World, position: np.ndarray, headings: np.ndarray, range_m: float) -> np.ndarray:
    # float32 on the wire (sensor_msgs/LaserScan): quantized as the compiled cast does
    return world.cast_reference(position, headings, range_m).astype(np.float32).astype(np.float64)


def _cast_compiled(world: World, position: np.ndarray, headings: np.ndarray, range_m: float) -> np.ndarray:
    return world.cast(position, headings, range_m, quantize=True)


def _mission_reference(mission, position, psi, angles, ranges, waypoint_radius_m, abort_radius_m):
    return ms.advance(mission, position, scan_points(position, psi, angles, ranges), waypoint_radius_m, abort_radius_m)


@dataclass(frozen=True)
class LoopEngine:
    """One implementation of every stage of the closed-loop step."""

    name: str
    cast: Callable          # (world, position (B, 2), headings (B, K), range_m) -> ranges (B, K), float32-exact
    advance_mission: Callable  # ms.advance_scan's signature
    detect: Callable        # perception.detect's signature
    resolve: Callable[[ResolutionStage], Callable]  # the stage's step of this implementation


REFERENCE = LoopEngine("reference", _cast_reference, _mission_reference, detect_reference,
                       lambda stage: stage.step_reference)
COMPILED = LoopEngine("compiled", _cast_compiled, ms.advance_scan, detect, lambda stage: stage.step)
ENGINES = {e.name: e for e in (COMPILED, REFERENCE)}


def engine(name: str) -> LoopEngine:
    """The engine called ``name`` (``compiled`` or ``reference``); ValueError naming both otherwise."""
    if name not in ENGINES:
        raise ValueError(f"unknown engine {name!r}; choose from {', '.join(ENGINES)}")
    return ENGINES[name]

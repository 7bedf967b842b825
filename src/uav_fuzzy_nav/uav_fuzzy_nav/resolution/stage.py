"""What a resolution stage offers the loops, the nodes and the Monte Carlo (BlueSky asas's split:
detection hands every stage the same ``Detection``; the stage returns the command).

Every stage in ``registry.CONTROLLERS`` satisfies ``ResolutionStage``; the loops call these
members directly, with no probing for optional ones.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..guidance import Command, GuidanceState
from ..perception import Detection
from ..profile import Profile


@runtime_checkable
class ResolutionStage(Protocol):
    """A batched resolution stage: B vehicles per call, arrays of shape (B, ...)."""

    name: str
    profile: Profile

    def step(self, det: Detection, position: np.ndarray, psi: np.ndarray, v: np.ndarray, omega: np.ndarray,
             waypoint: np.ndarray, final: np.ndarray, state: GuidanceState) -> tuple[Command, GuidanceState]:
        """The command of this step (within the profile's vehicle limits) and the stage's new state."""
        ...

    def step_reference(self, det: Detection, position: np.ndarray, psi: np.ndarray, v: np.ndarray,
                       omega: np.ndarray, waypoint: np.ndarray, final: np.ndarray,
                       state: GuidanceState) -> tuple[Command, GuidanceState]:
        """``step`` through the readable numpy reference (the same results); ``step`` itself for a
        stage that has no compiled part."""
        ...

    def observe_scan(self, ranges: np.ndarray | None) -> None:
        """The whole scan of this step (B, beams), before ``step``: for the stages that use every
        return, not only the critical one ``detect`` picked (a no-op for the others). None: no
        scan this step."""
        ...

    def warm_up(self) -> None:
        """Compile (or load from the cache) whatever the stage runs, before the first real step."""
        ...

    @property
    def compiled(self) -> bool:
        """True when ``kernel`` holds the fused cascade kernel's arguments (the compiled loops)."""
        ...

    @property
    def kernel(self) -> tuple | None:
        """The fused kernel's parameter and table arrays (``FusedLoop``), None without one."""
        ...

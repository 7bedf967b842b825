"""The resolution stages by name: the one registry every runner, node and evaluation reads."""
from __future__ import annotations

from typing import Callable

from ..guidance import CascadeController
from ..profile import Profile
from .bands_heading import BandsResolution
from .cascade import _manoeuvre, _tuned
from .cruise_only import CruiseOnly
from .geometric import GeometricResolution
from .orca import Orca
from .potential_field import PotentialField
from .stage import ResolutionStage
from .velocity_obstacle import VelocityObstacle

CONTROLLERS: dict[str, Callable[[Profile], ResolutionStage]] = {
    "fuzzy": lambda p: CascadeController.from_config(p),
    "fuzzy_tuned": _tuned,
    "none": CruiseOnly,
    "geometric": GeometricResolution,
    "potential_field": PotentialField,
    "velocity_obstacle": VelocityObstacle,
    "orca": Orca,
    "fuzzy_bands": BandsResolution,
    "fuzzy_manoeuvre": _manoeuvre,
}


def make_controller(name: str, profile: Profile) -> ResolutionStage:
    """A resolution stage by name (``CONTROLLERS``); ValueError naming the choices otherwise."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    return CONTROLLERS[name](profile)

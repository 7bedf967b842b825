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
from .static_manoeuvre import StaticManoeuvre
from .velocity_obstacle import VelocityObstacle

def cascade_for(profile: Profile, oaflc: str = "oaflc", ptflc: str = "ptflc") -> ResolutionStage:
    """The profile's cascade as it asks to be flown: with ``static_resolution: manoeuvre`` the
    ``fuzzy_manoeuvre_static`` stage, else ``CascadeController`` (the nodes and ``fuzzy`` use this)."""
    if profile.guidance.static_resolution == "manoeuvre":
        return StaticManoeuvre(profile, oaflc, ptflc)
    return CascadeController.from_config(profile, oaflc, ptflc)


CONTROLLERS: dict[str, Callable[[Profile], ResolutionStage]] = {
    "fuzzy": cascade_for,
    "fuzzy_tuned": _tuned,
    "none": CruiseOnly,
    "geometric": GeometricResolution,
    "potential_field": PotentialField,
    "velocity_obstacle": VelocityObstacle,
    "orca": Orca,
    "fuzzy_bands": BandsResolution,
    "fuzzy_manoeuvre": lambda p: StaticManoeuvre(p) if p.guidance.static_resolution == "manoeuvre" else _manoeuvre(p),
    "fuzzy_manoeuvre_static": StaticManoeuvre,
}


def make_controller(name: str, profile: Profile) -> ResolutionStage:
    """A resolution stage by name (``CONTROLLERS``); ValueError naming the choices otherwise."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLERS)}")
    return CONTROLLERS[name](profile)

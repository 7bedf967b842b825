"""Scenarios as YAML (config/scenarios/*.yaml) -> World + mission + profile, validated.

Obstacle shapes: ``square`` (center, size_m, rotation_deg), ``triangle`` (equilateral:
center, size_m = side, rotation_deg; or explicit ``vertices``), ``polygon`` (vertices),
``circle`` (center, radius_m). Intruders: position at t = 0 and constant velocity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from uav_fuzzy_nav.configio import ConfigError, from_mapping, kind_dir, load_yaml, merge_sections, resolve
from uav_fuzzy_nav.profile import Profile, profile_mapping

from .intruder_motion import from_mapping as manoeuvre_from_mapping
from .world import Circle, Intruder, Polygon, World

SCENARIO_KEYS = {"name", "description", "paper", "profile", "profile_overrides", "duration_s",
                 "start", "waypoints", "obstacles", "intruders", "expected", "vehicles"}
VEHICLE_KEYS = {"name", "start", "waypoints", "profile", "profile_overrides", "controller", "radius_m", "expected"}
#: who flies a vehicle: our graph (``fuzzy``: detector + cascade), a Monte Carlo resolution stage
#: by name (in-process only), or ``external``: a foreign stack publishes its cmd_vel (the graph
#: waits for it; in-process it flies its waypoints with no avoidance, as ``none``)
EXTERNAL = "external"


@dataclass(frozen=True)
class Start:
    x_m: float = 0.0
    y_m: float = 0.0
    psi_deg: float = 0.0
    v_m_s: float = 1.0
    z_m: float = 0.0  # altitude (the paper's plane: 0)


@dataclass(frozen=True)
class VehicleSpec:
    """One own-ship of a multi-UAV scenario: its mission, its profile and who flies it."""

    name: str
    profile: Profile
    start: Start
    waypoints: np.ndarray  # (W, 2)
    controller: str = "fuzzy"  # ``fuzzy``, a resolution.CONTROLLERS name, or EXTERNAL
    radius_m: float = 0.5      # collision radius as seen by the others
    expected: dict[str, Any] = field(default_factory=dict)

    @property
    def equipped(self) -> bool:
        return self.controller != EXTERNAL


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    paper: str
    profile: Profile
    duration_s: float
    start: Start
    waypoints: np.ndarray  # (W, 2)
    world: World
    expected: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    #: the own-ships: one unnamed vehicle (start, waypoints, profile above) for a single-UAV
    #: scenario; for a multi-UAV one (``vehicles:`` in the file) every vehicle, the first also
    #: giving ``profile``, ``start`` and ``waypoints`` above
    vehicles: tuple[VehicleSpec, ...] = ()

    @property
    def multi(self) -> bool:
        return len(self.vehicles) > 1 or any(v.name for v in self.vehicles)


def _vec2(value: Any, where: str) -> np.ndarray:
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
        raise ConfigError(f"{where}: must be [x, y] with finite numbers, got {value!r}")
    return np.array(value, dtype=float)


def _number(d: Mapping, key: str, where: str, positive: bool = False, default: float | None = None) -> float:
    if key not in d:
        if default is not None:
            return default
        raise ConfigError(f"{where}.{key}: missing required key")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where}.{key}: must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise ConfigError(f"{where}.{key}: must be > 0, got {v}")
    return float(v)


def _rotate(points: np.ndarray, deg: float) -> np.ndarray:
    a = math.radians(deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return points @ rot.T


def _obstacle(d: Any, where: str) -> Polygon | Circle:
    if not isinstance(d, Mapping):
        raise ConfigError(f"{where}: must be a mapping")
    shape = d.get("shape")
    name = str(d.get("name", where.rsplit(".", 1)[-1]))
    allowed = {"square": {"center", "size_m", "rotation_deg"},
               "triangle": {"center", "size_m", "rotation_deg", "vertices"},
               "polygon": {"vertices"}, "circle": {"center", "radius_m"}}
    if shape not in allowed:
        raise ConfigError(f"{where}.shape: must be one of {', '.join(allowed)}, got {shape!r}")
    unknown = sorted(set(d) - allowed[shape] - {"shape", "name"})
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r} for a {shape}")
    if shape == "circle":
        return Circle(name, _vec2(d.get("center"), f"{where}.center"), _number(d, "radius_m", where, True))
    if "vertices" in d:
        verts = d["vertices"]
        if not isinstance(verts, list) or len(verts) < 3:
            raise ConfigError(f"{where}.vertices: needs at least 3 [x, y] points")
        pts = np.stack([_vec2(v, f"{where}.vertices[{i}]") for i, v in enumerate(verts)])
        return Polygon(name, pts)
    center = _vec2(d.get("center"), f"{where}.center")
    size = _number(d, "size_m", where, True)
    rot = _number(d, "rotation_deg", where, default=0.0)
    if shape == "square":
        base = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) * size
    else:  # equilateral triangle of side size, centroid at center, one vertex up (+y)
        r = size / math.sqrt(3.0)
        base = np.array([[r * math.cos(a), r * math.sin(a)] for a in np.radians([90, 210, 330])])
    return Polygon(name, center + _rotate(base, rot))


def scenario_from_mapping(data: Mapping[str, Any], source: str, profile_name: str | None = None) -> Scenario:
    """Validate a scenario mapping; ``profile_name`` overrides the file's ``profile``."""
    unknown = sorted(set(data) - SCENARIO_KEYS)
    if unknown:
        raise ConfigError(f"{source}: unknown key {unknown[0]!r} (known: {', '.join(sorted(SCENARIO_KEYS))})")
    for key in ("name", "profile", "duration_s") + (() if "vehicles" in data else ("start", "waypoints")):
        if key not in data:
            raise ConfigError(f"{source}: {key}: missing required key")
    if "vehicles" in data:
        return _multi_from_mapping(data, source, profile_name)
    profile = _profile(profile_name or data["profile"], data.get("profile_overrides"), source)
    duration = _number(data, "duration_s", source, True)
    start = from_mapping(Start, data["start"], f"{source}: start")
    waypoints = _waypoints(data["waypoints"], f"{source}: waypoints")
    world = _world(data, source)
    expected = data.get("expected") or {}
    if not isinstance(expected, Mapping):
        raise ConfigError(f"{source}: expected: must be a mapping")
    return Scenario(str(data["name"]), str(data.get("description", "")), str(data.get("paper", "")),
                    profile, duration, start, waypoints, world, dict(expected), source,
                    (VehicleSpec("", profile, start, waypoints),))


def _profile(name: str, overrides: Any, where: str) -> Profile:
    prof_data, prof_label = profile_mapping(name)
    overrides = overrides or {}
    if not isinstance(overrides, Mapping):
        raise ConfigError(f"{where}: profile_overrides: must be a mapping")
    return from_mapping(Profile, merge_sections(prof_data, overrides, f"{where}: profile_overrides"),
                        f"{prof_label} + {where} profile_overrides" if overrides else prof_label)


def _waypoints(wps: Any, where: str) -> np.ndarray:
    if not isinstance(wps, list) or not wps:
        raise ConfigError(f"{where}: must be a non-empty list of [x, y]")
    return np.stack([_vec2(w, f"{where}[{i}]") for i, w in enumerate(wps)])


def _multi_from_mapping(data: Mapping[str, Any], source: str, profile_name: str | None) -> Scenario:
    """A scenario with ``vehicles:``: several own-ships, each with its own mission and profile
    (the scenario's ``profile`` and ``profile_overrides`` unless the vehicle sets its own)."""
    from uav_fuzzy_nav.resolution import CONTROLLERS
    for key in ("start", "waypoints"):
        if key in data:
            raise ConfigError(f"{source}: {key}: not with vehicles: (each vehicle has its own)")
    items = data["vehicles"]
    if not isinstance(items, list) or not items:
        raise ConfigError(f"{source}: vehicles: must be a non-empty list")
    vehicles = []
    for i, d in enumerate(items):
        w = f"{source}: vehicles[{i}]"
        if not isinstance(d, Mapping):
            raise ConfigError(f"{w}: must be a mapping")
        unknown = sorted(set(d) - VEHICLE_KEYS)
        if unknown:
            raise ConfigError(f"{w}: unknown key {unknown[0]!r} (known: {', '.join(sorted(VEHICLE_KEYS))})")
        for key in ("name", "start", "waypoints"):
            if key not in d:
                raise ConfigError(f"{w}.{key}: missing required key")
        name = str(d["name"])
        if not name.isidentifier():  # it becomes a ROS namespace
            raise ConfigError(f"{w}.name: must be a plain name (letters, digits, _), got {name!r}")
        controller = str(d.get("controller", "fuzzy"))
        if controller != EXTERNAL and controller not in CONTROLLERS:
            raise ConfigError(f"{w}.controller: must be {EXTERNAL} or one of {', '.join(CONTROLLERS)}, got {controller!r}")
        overrides = d.get("profile_overrides", data.get("profile_overrides"))
        prof = _profile(profile_name or d.get("profile", data["profile"]), overrides, w)
        exp = d.get("expected") or {}
        if not isinstance(exp, Mapping):
            raise ConfigError(f"{w}.expected: must be a mapping")
        vehicles.append(VehicleSpec(name, prof, from_mapping(Start, d["start"], f"{w}.start"),
                                _waypoints(d["waypoints"], f"{w}.waypoints"), controller,
                                _number(d, "radius_m", w, True, 0.5), dict(exp)))
    world = _world(data, source)
    names = [v.name for v in vehicles] + world.obstacle_names + [i.name for i in world.intruders]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{source}: name {dup[0]!r} used twice (vehicles, obstacles and intruders share names)")
    dts = {v.profile.vehicle.dt_s for v in vehicles}
    if len(dts) > 1:
        raise ConfigError(f"{source}: vehicles: every profile must have the same dt_s (one sim step), got {sorted(dts)}")
    expected = data.get("expected") or {}
    if not isinstance(expected, Mapping):
        raise ConfigError(f"{source}: expected: must be a mapping")
    v0 = vehicles[0]
    return Scenario(str(data["name"]), str(data.get("description", "")), str(data.get("paper", "")), v0.profile,
                    _number(data, "duration_s", source, True), v0.start, v0.waypoints, world, dict(expected), source,
                    tuple(vehicles))


def _world(data: Mapping[str, Any], source: str) -> World:
    obstacles = [_obstacle(o, f"{source}: obstacles[{i}]") for i, o in enumerate(data.get("obstacles") or [])]
    intruders = []
    for i, d in enumerate(data.get("intruders") or []):
        w = f"{source}: intruders[{i}]"
        if not isinstance(d, Mapping):
            raise ConfigError(f"{w}: must be a mapping")
        unknown = sorted(set(d) - {"name", "position", "velocity", "radius_m", "altitude_m", "climb_m_s", "manoeuvre"})
        if unknown:
            raise ConfigError(f"{w}: unknown key {unknown[0]!r}")
        velocity = _vec2(d.get("velocity"), f"{w}.velocity")
        intruders.append(Intruder(str(d.get("name", f"intruder_{i}")), _vec2(d.get("position"), f"{w}.position"),
                                  velocity, _number(d, "radius_m", w, True, 0.5),
                                  _number(d, "altitude_m", w, default=0.0), _number(d, "climb_m_s", w, default=0.0),
                                  manoeuvre_from_mapping(d["manoeuvre"], f"{w}.manoeuvre", float(np.hypot(*velocity))) if "manoeuvre" in d else None))
    names = [o.name for o in obstacles] + [i.name for i in intruders]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{source}: obstacle/intruder name {dup[0]!r} used twice")
    return World(tuple(o for o in obstacles if isinstance(o, Polygon)),
                 tuple(o for o in obstacles if isinstance(o, Circle)), tuple(intruders))


def load_scenario(name_or_path: str, profile: str | None = None) -> Scenario:
    """Load ``config/scenarios/<name>.yaml``, ``config/multi/<name>.yaml`` (multi-UAV),
    ``config/vertical/<name>.yaml`` (with a vertical geometry), ``config/manoeuvring/<name>.yaml``
    (intruders that turn or change speed) or a path."""
    try:
        path = resolve("scenarios", name_or_path)
    except ConfigError:
        kind = next((k for k in GROUPS if k != "all" and (kind_dir(k) / f"{name_or_path}.yaml").is_file()), None)
        if kind is None:
            raise
        path = resolve(kind, name_or_path)
    return scenario_from_mapping(load_yaml(path), Path(path).name, profile)


def scenario_names() -> list[str]:
    """The single-UAV scenarios in config/scenarios (``all``), sorted."""
    return sorted(p.stem for p in kind_dir("scenarios").glob("*.yaml"))


def multi_names() -> list[str]:
    """The multi-UAV scenarios in config/multi (``multi``), sorted."""
    return sorted(p.stem for p in kind_dir("multi").glob("*.yaml"))


def vertical_names() -> list[str]:
    """The scenarios with a vertical geometry in config/vertical (``vertical``), sorted."""
    return sorted(p.stem for p in kind_dir("vertical").glob("*.yaml"))


def manoeuvring_names() -> list[str]:
    """The scenarios whose intruders manoeuvre, in config/manoeuvring (``manoeuvring``), sorted."""
    return sorted(p.stem for p in kind_dir("manoeuvring").glob("*.yaml"))


#: ``--scenario`` groups: the paper's six (config/scenarios) and the folders beside them
GROUPS = {"all": scenario_names, "multi": multi_names, "vertical": vertical_names, "manoeuvring": manoeuvring_names}


def expand(ref: str) -> list[str]:
    """A ``--scenario`` argument as scenario references: a group of ``GROUPS``, or itself."""
    return GROUPS[ref]() if ref in GROUPS else [ref]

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

from .world import Circle, Intruder, Polygon, World

SCENARIO_KEYS = {"name", "description", "paper", "profile", "profile_overrides", "duration_s",
                 "start", "waypoints", "obstacles", "intruders", "expected"}


@dataclass(frozen=True)
class Start:
    x_m: float = 0.0
    y_m: float = 0.0
    psi_deg: float = 0.0
    v_m_s: float = 1.0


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
    for key in ("name", "profile", "duration_s", "start", "waypoints"):
        if key not in data:
            raise ConfigError(f"{source}: {key}: missing required key")
    prof_name = profile_name or data["profile"]
    prof_data, prof_label = profile_mapping(prof_name)
    overrides = data.get("profile_overrides") or {}
    if not isinstance(overrides, Mapping):
        raise ConfigError(f"{source}: profile_overrides: must be a mapping")
    profile = from_mapping(Profile, merge_sections(prof_data, overrides, f"{source}: profile_overrides"),
                           f"{prof_label} + {source} profile_overrides" if overrides else prof_label)
    duration = _number(data, "duration_s", source, True)
    start = from_mapping(Start, data["start"], f"{source}: start")
    wps = data["waypoints"]
    if not isinstance(wps, list) or not wps:
        raise ConfigError(f"{source}: waypoints: must be a non-empty list of [x, y]")
    waypoints = np.stack([_vec2(w, f"{source}: waypoints[{i}]") for i, w in enumerate(wps)])
    obstacles = [_obstacle(o, f"{source}: obstacles[{i}]") for i, o in enumerate(data.get("obstacles") or [])]
    intruders = []
    for i, d in enumerate(data.get("intruders") or []):
        w = f"{source}: intruders[{i}]"
        if not isinstance(d, Mapping):
            raise ConfigError(f"{w}: must be a mapping")
        unknown = sorted(set(d) - {"name", "position", "velocity", "radius_m"})
        if unknown:
            raise ConfigError(f"{w}: unknown key {unknown[0]!r}")
        intruders.append(Intruder(str(d.get("name", f"intruder_{i}")), _vec2(d.get("position"), f"{w}.position"),
                                  _vec2(d.get("velocity"), f"{w}.velocity"), _number(d, "radius_m", w, True, 0.5)))
    names = [o.name for o in obstacles] + [i.name for i in intruders]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"{source}: obstacle/intruder name {dup[0]!r} used twice")
    world = World(tuple(o for o in obstacles if isinstance(o, Polygon)),
                  tuple(o for o in obstacles if isinstance(o, Circle)), tuple(intruders))
    expected = data.get("expected") or {}
    if not isinstance(expected, Mapping):
        raise ConfigError(f"{source}: expected: must be a mapping")
    return Scenario(str(data["name"]), str(data.get("description", "")), str(data.get("paper", "")),
                    profile, duration, start, waypoints, world, dict(expected), source)


def load_scenario(name_or_path: str, profile: str | None = None) -> Scenario:
    """Load ``config/scenarios/<name>.yaml`` (or a path)."""
    path = resolve("scenarios", name_or_path)
    return scenario_from_mapping(load_yaml(path), Path(path).name, profile)


def scenario_names() -> list[str]:
    """All scenarios in config/scenarios, sorted."""
    return sorted(p.stem for p in kind_dir("scenarios").glob("*.yaml"))

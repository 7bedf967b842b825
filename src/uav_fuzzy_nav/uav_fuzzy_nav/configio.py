"""Configuration as data: locating each package's ``config/``, loading YAML, validating it into
frozen dataclasses.

Every error names the file and the dotted key (``ConfigError: agile.yaml: omega_max_deg_s:
must be > 0, got -1``) so that a wrong value can be found without reading code.

Each package owns its configuration (docs/architecture.md, "Configuration lives in the package that uses it"): ``uav_fuzzy_nav`` the fuzzy
systems (``fuzzy/``), the profiles (``profiles/``) and the detector's and controller's
parameter files (``params/``); ``uav_fuzzy_sim`` the scenarios (``scenarios/``), the fault
campaign (``faults/``) and the sim's parameter file. A package's ``config/`` is found by the
first match of:

1. the environment variable ``UAV_FUZZY_NAV_CONFIG`` (one directory holding every kind's
   sub-folder, for both packages);
2. ``share/<package>/config`` of the installed package, through the ament index
   (``colcon build`` installs it there from ``src/<package>/config``);
3. ``src/<package>/config`` of the source tree this module lives in.

So two packages copied alone into any workspace find their configuration once built.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import os
import typing
from pathlib import Path
from typing import Any, Mapping, TypeVar

import yaml

T = TypeVar("T")

ENV_CONFIG_DIR = "UAV_FUZZY_NAV_CONFIG"


class ConfigError(ValueError):
    """A configuration file or value is invalid; the message names file and key."""


#: which package's share directory holds each kind of configuration
KIND_PACKAGE = {"fuzzy": "uav_fuzzy_nav", "profiles": "uav_fuzzy_nav", "scenarios": "uav_fuzzy_sim",
                "multi": "uav_fuzzy_sim", "vertical": "uav_fuzzy_sim", "manoeuvring": "uav_fuzzy_sim",
                "faults": "uav_fuzzy_sim"}
#: which package holds each node's parameter file (``params/<node>.yaml``)
NODE_PACKAGE = {"conflict_detector": "uav_fuzzy_nav", "fuzzy_controller": "uav_fuzzy_nav",
                "uav_sim": "uav_fuzzy_sim"}


def config_dir(package: str = "uav_fuzzy_nav") -> Path:
    """Return ``package``'s configuration directory by the documented search rule."""
    env = os.environ.get(ENV_CONFIG_DIR)
    if env:
        path = Path(env)
        if not path.is_dir():
            raise ConfigError(f"{ENV_CONFIG_DIR}={env}: not a directory")
        return path
    try:
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory(package)) / "config"
        if share.is_dir():
            return share
    except Exception:  # noqa: BLE001 - not installed through colcon; fall through
        pass
    source = Path(__file__).resolve().parents[2] / package / "config"
    if source.is_dir():
        return source
    raise ConfigError(
        f"cannot find the config/ of package {package}: set {ENV_CONFIG_DIR} or build the workspace with colcon"
    )


def kind_dir(kind: str) -> Path:
    """The directory of one kind of configuration (``fuzzy``, ``profiles``, ``scenarios``, ``faults``)."""
    return config_dir(KIND_PACKAGE[kind]) / kind


def params_file(node: str) -> Path:
    """The parameter file of one of our nodes (``params/<node>.yaml`` of its package)."""
    return config_dir(NODE_PACKAGE[node]) / "params" / f"{node}.yaml"


def resolve(kind: str, name_or_path: str | os.PathLike[str]) -> Path:
    """Resolve ``name_or_path`` to a YAML file: a path if it exists, else ``config/<kind>/<name>.yaml``."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        return path
    candidate = kind_dir(kind) / f"{name_or_path}.yaml"
    if candidate.is_file():
        return candidate
    available = sorted(p.stem for p in kind_dir(kind).glob("*.yaml"))
    raise ConfigError(f"no {kind} named {str(name_or_path)!r}; available: {', '.join(available)}")


#: PyYAML's safe loader on libyaml where the wheel has it (8 times faster on our files: every
#: node and tool reads several at start), else the pure-Python one; the same documents either way
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_yaml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Load a YAML mapping, turning every failure into a ConfigError naming the file."""
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as handle:
            data = yaml.load(handle, Loader=SAFE_LOADER)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return data


def finite_number(d: Any, key: str, where: str) -> float:
    """The required finite number ``d[key]``; ConfigError naming ``where.key`` otherwise."""
    if not isinstance(d, Mapping) or key not in d:
        raise ConfigError(f"{where}.{key}: missing required key")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where}.{key}: must be a finite number, got {v!r}")
    return float(v)


def bounded(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
            hi_open: bool = False, doc: str = "") -> dict[str, Any]:
    """Field metadata for a numeric range check (use as ``field(metadata=bounded(...))``)."""
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "doc": doc}


def _check_number(value: Any, where: str, meta: Mapping[str, Any], integer: bool) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: must be a number, got {value!r}")
    if integer and not isinstance(value, int):
        raise ConfigError(f"{where}: must be an integer, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{where}: must be finite, got {value!r}")
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        raise ConfigError(f"{where}: must be {'>' if meta.get('lo_open') else '>='} {lo}, got {value}")
    if hi is not None and (value > hi or (meta.get("hi_open") and value == hi)):
        raise ConfigError(f"{where}: must be {'<' if meta.get('hi_open') else '<='} {hi}, got {value}")
    return int(value) if integer else float(value)


def _convert(value: Any, hint: Any, where: str, meta: Mapping[str, Any]) -> Any:
    origin = typing.get_origin(hint)
    if hint is float:
        return _check_number(value, where, meta, integer=False)
    if hint is int:
        return _check_number(value, where, meta, integer=True)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: must be true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: must be a string, got {value!r}")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ConfigError(f"{where}: must be one of {', '.join(choices)}, got {value!r}")
        return value
    if dataclasses.is_dataclass(hint):
        return from_mapping(hint, value, where)
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: must be a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]", meta) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: must have {len(args)} items, got {len(value)}")
        return tuple(_convert(v, a, f"{where}[{i}]", meta) for i, (v, a) in enumerate(zip(value, args)))
    if origin is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, args[0], where, meta)
    if hint is Any:
        return value
    raise TypeError(f"unsupported field type {hint!r} at {where}")


def from_mapping(cls: type[T], data: Any, where: str) -> T:
    """Build the frozen dataclass ``cls`` from a mapping, refusing unknown and missing keys.

    Fields with defaults may be omitted. ``where`` prefixes every error (file name and key path).
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(fields))})")
    kwargs = {}
    for name, field in fields.items():
        key_where = f"{where}.{name}" if where else name
        if name not in data:
            if field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{key_where}: missing required key")
            continue
        kwargs[name] = _convert(data[name], hints[name], key_where, field.metadata)
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{where}: {exc}") from exc


def merge_sections(base: Mapping[str, Any], over: Mapping[str, Any], where: str) -> dict[str, Any]:
    """``base`` with ``over`` laid on it, section by section (a profile's ``base:``, a scenario's
    ``profile_overrides``); a mapping where ``base`` has none is refused naming the key."""
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping):
            if not isinstance(out.get(k), dict):
                raise ConfigError(f"{where}.{k}: not a section of the base")
            out[k] = merge_sections(out[k], v, f"{where}.{k}")
        else:
            out[k] = v
    return out

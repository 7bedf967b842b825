"""Parameter declarations from one spec list: descriptors with description, range, read-only,
and choices; a bad value at start raises ``ParameterError`` naming the parameter; a bad
update at run time is refused with a reason by the set-parameters callback."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node


class ParameterError(ValueError):
    """A node parameter is invalid (message names it)."""


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        if self.choices:
            d.additional_constraints = "one of: " + ", ".join(self.choices)
        if isinstance(self.default, bool):
            return d
        if isinstance(self.default, float) and self.lo is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi), step=0.0)]
        elif isinstance(self.default, int) and self.lo is not None:
            d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=1)]
        return d

    def check(self, value: Any) -> str | None:
        """Reason the value is refused, or None."""
        if self.choices:
            values = value if isinstance(value, (list, tuple)) else [value]
            bad = [v for v in values if v not in self.choices]
            if bad:
                return f"{self.name}: {bad[0]!r} is not one of {', '.join(self.choices)}"
        if self.lo is not None and not isinstance(value, bool) and isinstance(value, (int, float)):
            if not self.lo <= value <= self.hi:
                return f"{self.name}: {value} is outside [{self.lo}, {self.hi}]"
        return None


def declare(node: Node, specs: list[ParamSpec]) -> dict[str, Any]:
    """Declare every parameter (values from --params-file or -p override) and return their values
    (already declared ones, on a managed node's second configure, are read back)."""
    values = {}
    for spec in specs:
        try:
            if node.has_parameter(spec.name):  # a managed node configured again: re-read and re-check
                value = node.get_parameter(spec.name).value
            else:
                value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
        except ParameterException as exc:  # wrong type or out of range in the params file
            raise ParameterError(f"parameter {spec.name}: {exc}") from exc
        if isinstance(spec.default, str) and not isinstance(value, str):
            raise ParameterError(f"parameter {spec.name}: must be a string, got {value!r}")
        reason = spec.check(value)
        if reason:
            raise ParameterError(f"parameter {reason}")
        values[spec.name] = value
    return values


def on_set(specs: list[ParamSpec], apply: Callable[[dict[str, Any]], None]) -> Callable:
    """A set-parameters callback that refuses bad updates with a reason and applies good ones."""
    by_name = {s.name: s for s in specs}

    def callback(params) -> SetParametersResult:
        updates = {}
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue  # use_sim_time and other rclpy parameters
            reason = spec.check(p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            updates[p.name] = p.value
        try:
            apply(updates)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    return callback


def timing_specs() -> list[ParamSpec]:
    """The step-timing parameters both the detector and the controller take (docs/ros-interface.md, "Freshness and FAILSAFE")."""
    return [
        ParamSpec("rate_hz", 20.0, "control rate: the odometry rate the deadlines are expressed in (Hz)", 0.5, 1000.0,
                  read_only=True),
        ParamSpec("sync_wait_periods", 0.5, "real time: wait this long for inputs carrying the step's stamp (periods)",
                  0.0, 10.0, read_only=True),
        ParamSpec("input_deadline_periods", 2.0, "an input is usable while its newest message is at most this many "
                  "periods older than the step", 0.0, 100.0, read_only=True),
        ParamSpec("lockstep", False, "lockstep: wait for every input of each stamp, whatever the wall clock",
                  read_only=True),
        ParamSpec("liveness_s", 2.0, "lockstep: a step waiting longer than this for its inputs is reported as a "
                  "fault (s)", 0.1, 600.0),
    ]


def track_specs() -> list[ParamSpec]:
    """The intruder-track parameters both nodes take (the controller's tracks serve its degraded mode)."""
    return [
        ParamSpec("intruder_topics", ["intruders"], "intruder sources, one topic each (source = index in this list); "
                  "the first is the one the detector's sync_inputs waits for", read_only=True),
        ParamSpec("intruder_timeout_s", 1.0, "an intruder track not heard of for this long is dropped (s, node clock)",
                  0.05, 60.0),
        ParamSpec("track_gate_m", 2.0, "a report of a known id farther than this from its track's prediction starts "
                  "a second track (m)", 0.01, 1000.0, read_only=True),
    ]


def frame_specs(odom: bool = True) -> list[ParamSpec]:
    """The frame parameters (docs/ros-interface.md, "Frames"); the sim, which publishes in one world frame, takes
    no ``odom_frame``."""
    specs = [ParamSpec("map_frame", "map", "world frame of positions (odometry pose, intruders, conflicts, "
                       "mission); namespaced names welcome (uav1/map)", read_only=True)]
    if odom:
        specs.append(ParamSpec("odom_frame", "odom", "REP 105 odometry frame, accepted as the world frame too "
                               "(every position input must then be in it: no tf here)", read_only=True))
    specs.append(ParamSpec("base_frame", "base_link", "body frame of the scan and the odometry twist "
                           "(uav1/base_link under a namespace)", read_only=True))
    if odom:
        specs.append(ParamSpec("scan_frame", "", "the scan's frame if not base_frame (e.g. laser): taken as "
                               "mounted at base_frame's origin, aligned with it (no tf here); '' = base_frame",
                               read_only=True))
    return specs


def frames_of(values: dict[str, Any]):
    """The ``convert.Frames`` of a node's frame parameters."""
    from .convert import Frames
    return Frames(values["map_frame"], values.get("odom_frame", "odom"), values["base_frame"],
                  values.get("scan_frame", ""))


def check_topics(key: str, names) -> tuple[str, ...]:
    """Topic names of a list parameter, each valid for ROS (else ValueError naming it)."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name
    names = tuple(names)
    if not names or any(not t for t in names):
        raise ValueError(f"{key}: at least one non-empty topic name")
    for t in names:
        try:
            validate_topic_name(t)
        except InvalidTopicNameException as exc:
            raise ValueError(f"{key}: {t!r} is not a valid topic name ({exc})") from exc
    return names

"""The ArduPilot bridge's parameters (one ``ParamSpec`` each, docs/ardupilot.md "Parameters") and
the frozen config they are gathered into."""
from __future__ import annotations

import dataclasses

from .params import ParamSpec, check_topics
from .spin import executor_spec

PARAMS = [
    executor_spec(),
    ParamSpec("ap_prefix", "/ap", "where ArduPilot's topics are (AP_DDS: /ap)", read_only=True),
    ParamSpec("map_frame", "map", "frame_id of the odometry pose (ArduPilot's pose is ENU about home)", read_only=True),
    ParamSpec("base_frame", "base_link", "child_frame_id of the odometry (its twist is in this body frame)",
              read_only=True),
    ParamSpec("max_pair_dt_s", 0.1, "a pose is published as odometry with the newest twist at most this far from "
              "its stamp (s)", 0.0, 10.0),
    ParamSpec("origin_jump_m", 5.0, "the origin (home) is published again when it moves by more than this (m): "
              "ArduPilot resets home at arming", 0.1, 1.0e6),
]


@dataclasses.dataclass(frozen=True)
class ArduPilotBridgeConfig:
    ap_prefix: str
    map_frame: str
    base_frame: str
    max_pair_dt_s: float
    origin_jump_m: float

    def ap(self, name: str) -> str:
        return f"{self.ap_prefix.rstrip('/')}/{name}"


def make_config(values: dict) -> ArduPilotBridgeConfig:
    prefix = values["ap_prefix"]
    check_topics("ap_prefix", [f"{prefix.rstrip('/')}/x"])
    return ArduPilotBridgeConfig(prefix, values["map_frame"], values["base_frame"], values["max_pair_dt_s"],
                                 values["origin_jump_m"])

"""The MAVLink bridge's parameters (one ``ParamSpec`` each, docs/mavlink.md "Parameters") and the
frozen config they are gathered into."""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from .params import ParamSpec
from .spin import executor_spec

PARAMS = [
    executor_spec(),
    ParamSpec("url", "udpin:0.0.0.0:14540", "pymavlink connection string of the autopilot link (PX4 SITL's "
              "offboard port 14540; ArduPilot: udpin:0.0.0.0:14550, tcp:host:5762, /dev/ttyACM0,115200)",
              read_only=True),
    ParamSpec("source_system", 1, "our MAVLink system id (the vehicle's: a companion computer shares it)", 1, 255,
              read_only=True),
    ParamSpec("source_component", 191, "our MAVLink component id (191: MAV_COMP_ID_ONBOARD_COMPUTER)", 1, 255,
              read_only=True),
    ParamSpec("target_system", 0, "the autopilot's system id (0: the first autopilot heard)", 0, 255, read_only=True),
    ParamSpec("setpoint_rate_hz", 10.0, "setpoints sent per second while the autopilot flies them (PX4 leaves "
              "OFFBOARD below 2 Hz)", 2.0, 100.0, read_only=True),
    ParamSpec("cmd_timeout_s", 0.5, "a cmd_vel older than this is not sent on: the autopilot's own failsafe "
              "takes over (s)", 0.05, 10.0),
    ParamSpec("link_timeout_s", 3.0, "no HEARTBEAT from the autopilot for this long: link lost (s)", 0.5, 60.0),
    ParamSpec("max_pair_dt_s", 0.2, "LOCAL_POSITION_NED is published as odometry with the newest ATTITUDE at most "
              "this much older (s, on arrival)", 0.0, 10.0),
    ParamSpec("signing_key_file", "", "MAVLink 2 signing: a file holding the 32-byte secret as 64 hex digits (a "
              "file, not a parameter: parameters can be read by anyone on the domain); empty = no signing",
              read_only=True),
    ParamSpec("allow_unsigned", False, "with a signing key: accept unsigned messages too (counted); off = reject "
              "them", read_only=True),
    ParamSpec("px4_prestream", False, "PX4 only: stream setpoints outside OFFBOARD too (PX4 ignores them there, but "
              "enters OFFBOARD only while they already arrive); off: no setpoint outside OFFBOARD / GUIDED",
              read_only=True),
    ParamSpec("stamp_source", "arrival", "the odometry's stamp: arrival (the node's clock when LOCAL_POSITION_NED "
              "arrives) or time_boot_ms (the autopilot's boot time: for a simulator whose boot clock is the ROS sim "
              "time, where arrival stamps of 50 ms sim time would collide)", read_only=True,
              choices=("arrival", "time_boot_ms")),
    ParamSpec("map_frame", "map", "frame_id of the odometry (ENU about the autopilot's EKF origin)", read_only=True),
    ParamSpec("base_frame", "base_link", "child_frame_id of the odometry (FLU)", read_only=True),
]


@dataclasses.dataclass(frozen=True)
class MavlinkBridgeConfig:
    url: str
    source_system: int
    source_component: int
    target_system: int
    setpoint_rate_hz: float
    cmd_timeout_s: float
    link_timeout_s: float
    max_pair_dt_s: float
    signing_key: bytes | None
    allow_unsigned: bool
    px4_prestream: bool
    map_frame: str
    base_frame: str
    stamp_source: str = "arrival"


def signing_key(path: str) -> bytes | None:
    """The 32-byte secret in ``path`` (64 hex digits); None for no path; ValueError naming the file."""
    if not path.strip():
        return None
    try:
        text = Path(path).read_text().strip()
    except OSError as exc:
        raise ValueError(f"signing_key_file {path!r}: {exc.strerror or exc}") from None
    if not re.fullmatch(r"[0-9a-fA-F]{64}", text):
        raise ValueError(f"signing_key_file {path!r} must hold 64 hex digits (a 32-byte secret), e.g. from "
                         "`openssl rand -hex 32`")
    return bytes.fromhex(text)


def make_config(values: dict) -> MavlinkBridgeConfig:
    if not values["url"].strip():
        raise ValueError("url must not be empty")
    return MavlinkBridgeConfig(values["url"], values["source_system"], values["source_component"],
                               values["target_system"], values["setpoint_rate_hz"], values["cmd_timeout_s"],
                               values["link_timeout_s"], values["max_pair_dt_s"], signing_key(values["signing_key_file"]),
                               values["allow_unsigned"], values["px4_prestream"], values["map_frame"],
                               values["base_frame"], values["stamp_source"])

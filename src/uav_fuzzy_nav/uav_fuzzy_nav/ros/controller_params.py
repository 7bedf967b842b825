"""The fuzzy controller node's parameters (one ``ParamSpec`` each, docs/ros-interface.md
"Parameters") and the frozen ``ControllerConfig`` they are gathered into, validated once."""
from __future__ import annotations

import dataclasses

from .. import command_policy as policy
from ..profile import Profile, load_profile
from .params import ParameterError, ParamSpec, check_topics, frame_specs, timing_specs, track_specs
from .spin import executor_spec

PARAMS = [
    executor_spec(),
    ParamSpec("profile", "agile", "vehicle/sensing/guidance profile (config/profiles)", read_only=True),
    ParamSpec("oaflc", "oaflc", "obstacle-avoidance FLC definition (config/fuzzy)", read_only=True),
    ParamSpec("ptflc", "ptflc", "path-tracking FLC definition (config/fuzzy)", read_only=True),
    ParamSpec("cmd_vel_stamped", False, "publish geometry_msgs/TwistStamped instead of Twist", read_only=True),
    ParamSpec("sync_inputs", ["scan"], "inputs a step waits for besides conflicts ([none]: no scan expected)",
              choices=("scan", "none"), read_only=True),
    ParamSpec("odom_deadline_periods", 2.5, "FAILSAFE (loiter) when no odometry was accepted for this long "
              "(periods)", 1.0, 100.0, read_only=True),
    ParamSpec("failsafe_turn_fraction", policy.DEFAULT_TURN_FRACTION, "loiter turn rate as a fraction of omega_max "
              "(left turn)", 0.0, 1.0),
    ParamSpec("standby", False, "hot standby: compute every step but publish cmd_vel only while the primary "
              "controller's nav_status (read on primary_status) is older than takeover_periods", read_only=True),
    ParamSpec("takeover_periods", policy.DEFAULT_TAKEOVER_PERIODS, "a standby publishes once the primary's last "
              "status is this many periods old", 1.0, 100.0, read_only=True),
    *timing_specs(),
    *track_specs(),
    *frame_specs(),
]


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Everything the node hands to the core or uses itself, from its parameters."""

    profile: Profile
    oaflc: str
    ptflc: str
    cmd_vel_stamped: bool
    sync_inputs: tuple[str, ...]
    rate_hz: float
    sync_wait_periods: float
    input_deadline_periods: float
    odom_deadline_periods: float
    lockstep: bool
    liveness_s: float
    failsafe_turn_fraction: float
    intruder_topics: tuple[str, ...]
    intruder_timeout_s: float
    track_gate_m: float
    standby: bool = False
    takeover_periods: float = policy.DEFAULT_TAKEOVER_PERIODS

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


def make_config(values: dict) -> ControllerConfig:
    profile = load_profile(values["profile"])
    if profile.guidance.static_resolution == "manoeuvre" and "scan" not in values["sync_inputs"]:
        # the stage sees static obstacles only in the node's own scan, and the OAFLC's static path is off
        raise ParameterError(f"parameter sync_inputs: profile {profile.name} passes static obstacles by the scan's returns "
                         "(static_resolution: manoeuvre); it needs the scan (sync_inputs: [scan])")
    return ControllerConfig(profile, values["oaflc"], values["ptflc"],
                            values["cmd_vel_stamped"], tuple(values["sync_inputs"]), values["rate_hz"],
                            values["sync_wait_periods"], values["input_deadline_periods"],
                            values["odom_deadline_periods"], values["lockstep"], values["liveness_s"],
                            values["failsafe_turn_fraction"], check_topics("intruder_topics", values["intruder_topics"]),
                            values["intruder_timeout_s"], values["track_gate_m"], values["standby"],
                            values["takeover_periods"])

"""The traffic node's parameters (one ``ParamSpec`` each, docs/traffic.md "Parameters") and the
frozen ``TrafficNodeConfig`` they are gathered into, validated once."""
from __future__ import annotations

import dataclasses

from ..traffic import LocalOrigin, TrafficConfig
from .params import ParamSpec
from .spin import executor_spec

PARAMS = [
    executor_spec(),
    ParamSpec("origin_source", "first_fix", "the local origin: first_fix (the first valid sensor_msgs/NavSatFix "
              "on fix: a vehicle whose odometry starts where it first had a fix), topic (every message on fix is "
              "the origin itself, e.g. the ArduPilot bridge's origin: home), parameters (origin_*)",
              read_only=True, choices=("first_fix", "topic", "parameters")),
    ParamSpec("origin_lat_deg", 0.0, "origin latitude with origin_source parameters (deg, WGS84)", -90.0, 90.0,
              read_only=True),
    ParamSpec("origin_lon_deg", 0.0, "origin longitude with origin_source parameters (deg, WGS84)", -180.0, 180.0,
              read_only=True),
    ParamSpec("origin_alt_m", 0.0, "origin altitude above mean sea level with origin_source parameters (m)",
              -1000.0, 100000.0, read_only=True),
    ParamSpec("geoid_separation_m", 0.0, "geoid height above the WGS84 ellipsoid at the origin (m): a fix gives "
              "ellipsoid height, traffic gives altitude above mean sea level", -200.0, 200.0, read_only=True),
    ParamSpec("mavlink_url", "", "pymavlink connection to read ADSB_VEHICLE from, e.g. udpin:0.0.0.0:14550 "
              "('' = none)", read_only=True),
    ParamSpec("stale_after_s", TrafficConfig.stale_after_s, "a track whose last contact (receipt - tslc) is "
              "older than this is dropped (s; ArduPilot's AP_ADSB: 5)", 0.1, 120.0),
    ParamSpec("intruder_radius_m", 5.0, "radius given to every traffic intruder on the intruders cloud (m)",
              0.0, 1000.0),
]


@dataclasses.dataclass(frozen=True)
class TrafficNodeConfig:
    origin_source: str
    origin: LocalOrigin | None  # the origin_* parameters' (origin_source parameters), else None
    geoid_separation_m: float
    mavlink_url: str
    tracker: TrafficConfig
    intruder_radius_m: float


def make_config(values: dict) -> TrafficNodeConfig:
    origin = LocalOrigin(values["origin_lat_deg"], values["origin_lon_deg"], values["origin_alt_m"]) \
        if values["origin_source"] == "parameters" else None
    return TrafficNodeConfig(values["origin_source"], origin, values["geoid_separation_m"], values["mavlink_url"],
                             TrafficConfig(values["stale_after_s"]), values["intruder_radius_m"])

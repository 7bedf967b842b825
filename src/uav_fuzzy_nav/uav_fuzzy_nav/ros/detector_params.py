"""The conflict detector node's parameters (one ``ParamSpec`` each, docs/ros-interface.md
"Parameters") and the frozen ``DetectorConfig`` they are gathered into, validated once."""
from __future__ import annotations

import dataclasses

from ..profile import Profile, load_profile
from .params import ParamSpec, check_topics, frame_specs, timing_specs, track_specs
from .spin import executor_spec

PARAMS = [
    executor_spec(),
    ParamSpec("profile", "agile", "vehicle/sensing/guidance profile (config/profiles)", read_only=True),
    ParamSpec("d_m_m", 0.0, "minimum separation of the conflict test, eq. 10 (m; 0 = the profile's, its one "
              "home: the controller's degraded mode uses the profile's too)", 0.0, 50.0),
    ParamSpec("lookahead_s", 0.0, "look-ahead time T of eq. 10 (s; 0 = the profile's)", 0.0, 120.0),
    ParamSpec("h_m_m", 0.0, "vertical separation of the conflict test: a conflict needs eq. 10 and |dz| below this "
              "at a common time (m; 0 = the profile's, 10 m)", 0.0, 1.0e4),
    ParamSpec("sum_z", 0.0, "sensor uncertainty mitigation: each intruder's d_m widens to d_m + z (sigma_p + "
              "sigma_v clip(tau, 0, T)) in eq. 10, eq. 11 and the alert levels (z-score; 0 = the profile's, off in every "
              "shipped profile)", 0.0, 5.0),
    ParamSpec("sum_position_sigma_m", 0.0, "SUM: standard deviation of an intruder's position per axis "
              "(m; 0 = the profile's)", 0.0, 100.0),
    ParamSpec("sum_velocity_sigma_m_s", 0.0, "SUM: standard deviation of an intruder's velocity per axis "
              "(m/s; 0 = the profile's)", 0.0, 100.0),
    ParamSpec("sync_inputs", ["scan", "intruders"], "inputs a conflicts message needs, fresh ([none]: odometry "
              "alone, e.g. a foreign vehicle without scan or traffic)", choices=("scan", "intruders", "none"),
              read_only=True),
    *timing_specs(),
    *track_specs(),
    *frame_specs(),
    ParamSpec("publish_markers", True, "publish conflict_markers (and bands_markers) for RViz / Foxglove"),
    ParamSpec("markers_period_s", 0.1, "least wall time between two conflict_markers messages (s; 0 = every cycle)",
              0.0, 10.0),
    ParamSpec("publish_bands", True, "publish the own-ship's kinematic bands (bands) with every conflicts message, "
              "and bands_markers (throttled as conflict_markers)"),
]


@dataclasses.dataclass(frozen=True)
class DetectorConfig:
    profile: Profile
    sync_inputs: tuple[str, ...]
    rate_hz: float
    sync_wait_periods: float
    input_deadline_periods: float
    lockstep: bool
    liveness_s: float
    intruder_topics: tuple[str, ...]
    intruder_timeout_s: float
    track_gate_m: float
    publish_markers: bool
    markers_period_s: float
    publish_bands: bool = True

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


def make_config(values: dict) -> DetectorConfig:
    prof = load_profile(values["profile"])
    g = dataclasses.replace(prof.guidance, d_m_m=values["d_m_m"] or prof.guidance.d_m_m,
                            lookahead_s=values["lookahead_s"] or prof.guidance.lookahead_s,
                            h_m_m=values["h_m_m"] or prof.guidance.h_m_m,
                            sum_z=values["sum_z"] or prof.guidance.sum_z,
                            sum_position_sigma_m=values["sum_position_sigma_m"] or prof.guidance.sum_position_sigma_m,
                            sum_velocity_sigma_m_s=values["sum_velocity_sigma_m_s"] or prof.guidance.sum_velocity_sigma_m_s)
    topics = check_topics("intruder_topics", values["intruder_topics"])
    return DetectorConfig(dataclasses.replace(prof, guidance=g), tuple(values["sync_inputs"]), values["rate_hz"],
                          values["sync_wait_periods"], values["input_deadline_periods"], values["lockstep"],
                          values["liveness_s"], topics, values["intruder_timeout_s"], values["track_gate_m"],
                          values["publish_markers"], values["markers_period_s"],
                          publish_bands=values["publish_bands"])

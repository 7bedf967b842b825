"""Vehicle, sensing and guidance settings: one frozen object per profile (config/profiles/*.yaml).

Units are in the names; angles are degrees in the files (as the paper's Table 3) and
exposed in radians through properties for the core.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from .conflict import RESOLUTION_SENSES
from .configio import ConfigError, bounded, from_mapping, load_yaml, merge_sections, resolve


@dataclass(frozen=True)
class VehicleLimits:
    """Point-mass UAV of Table 3: limits and first-order lags."""

    v_min_m_s: float = field(default=1.0, metadata=bounded(0.0, doc="Table 3 min ground speed"))
    v_max_m_s: float = field(default=2.0, metadata=bounded(0.0, lo_open=True, doc="Table 3 max ground speed"))
    a_max_m_s2: float = field(default=0.6, metadata=bounded(0.0, lo_open=True))
    omega_max_deg_s: float = field(default=5.0, metadata=bounded(0.0, 720.0, lo_open=True))
    tau_v_s: float = field(default=3.0, metadata=bounded(0.0, lo_open=True, doc="speed lag"))
    tau_theta_s: float = field(default=0.3, metadata=bounded(0.0, lo_open=True, doc="turn-rate lag"))
    dt_s: float = field(default=0.05, metadata=bounded(0.0, 1.0, lo_open=True, doc="Table 3 sampling"))
    #: the vertical channel (our addition; Table 3 is planar): the own-ship holds its altitude
    #: through a climb-rate command with this limit and first-order lag
    vz_max_m_s: float = field(default=1.0, metadata=bounded(0.0, 50.0, lo_open=True, doc="climb-rate limit"))
    tau_z_s: float = field(default=1.0, metadata=bounded(0.0, 60.0, lo_open=True, doc="climb-rate lag"))

    def __post_init__(self) -> None:
        if self.v_min_m_s > self.v_max_m_s:
            raise ValueError(f"v_min_m_s ({self.v_min_m_s}) must be <= v_max_m_s ({self.v_max_m_s})")

    @property
    def omega_max_rad_s(self) -> float:
        return math.radians(self.omega_max_deg_s)


@dataclass(frozen=True)
class SensingConfig:
    """Obstacle sensor of section 2.2 / Table 3: 270 deg field of regard, range r_s."""

    range_m: float = field(default=10.0, metadata=bounded(0.0, lo_open=True, doc="Table 3 r_s"))
    field_of_regard_deg: float = field(default=270.0, metadata=bounded(0.0, 360.0, lo_open=True))
    beams: int = field(default=271, metadata=bounded(3, 100000))

    @property
    def half_for_rad(self) -> float:
        return math.radians(self.field_of_regard_deg) / 2.0


INTRUDER_RESOLUTIONS = ("virtual_obstacle", "heading", "manoeuvre")
#: issue 13's options of the ``manoeuvre`` resolution (docs/evaluation.md "Beating ORCA"), each one named
RESOLUTION_SPEEDS = ("hold", "when_needed", "always")   #: speed as a resolution dimension
MANOEUVRE_SENSES = ("rule", "least_cost")     #: which side the manoeuvre may take
STATIC_RESOLUTIONS = ("oaflc", "manoeuvre")  #: GuidanceConfig.static_resolution
MANOEUVRE_PREFERENCES = ("current", "waypoint")  #: the free heading nearest which
RELEASE_RULES = ("d_c", "clear_path")         #: when an intruder conflict is released


@dataclass(frozen=True)
class GuidanceConfig:
    """Switching, detection and mission settings of the cascade (our choices; docs/algorithm.md)."""

    r_a_m: float = field(default=1.7, metadata=bounded(0.0, lo_open=True, doc="Table 3 minimum separation"))
    safety_boundary_m: float = field(default=5.0, metadata=bounded(0.0, lo_open=True, doc="compromising distance: U_F engages inside it"))
    eta_band_m: float = field(default=1.0, metadata=bounded(0.0, doc="eta ramps 0 -> 1 over this band outside the boundary"))
    d_m_m: float = field(default=3.0, metadata=bounded(0.0, lo_open=True, doc="eq. 10 minimum separation for intruders"))
    lookahead_s: float = field(default=10.0, metadata=bounded(0.0, lo_open=True, doc="eq. 10 look-ahead T"))
    #: the vertical half of the conflict test (conflict.vertical_conflict, DAIDALUS's cylinder H):
    #: 10 m covers the altitude error of two small aircraft's GNSS / barometric sources
    h_m_m: float = field(default=10.0, metadata=bounded(0.0, 1.0e4, lo_open=True, doc=(
        "vertical separation of the conflict test: a conflict needs eq. 10 and |dz| < this at a common time")))
    intruder_radius_m: float = field(default=0.0, metadata=bounded(0.0, doc="subtracted from intruder range for d_o"))
    tie_break_angle_deg: float = field(default=15.0, metadata=bounded(0.0, 90.0, doc="|theta_o1| floor once a side is chosen (core of NS/PS)"))
    side_hold_deg: float = field(default=45.0, metadata=bounded(0.0, 180.0, doc="latched side held while the obstacle is within this angle of the nose"))
    track_angle_deg: float = field(default=90.0, metadata=bounded(0.0, 180.0, doc="OAFLC -> PTFLC hand-over angle"))
    track_hysteresis_deg: float = field(default=10.0, metadata=bounded(0.0, 45.0, doc="TRACK -> AVOID only below track_angle - this"))
    waypoint_radius_m: float = field(default=1.0, metadata=bounded(0.0, lo_open=True, doc="waypoint reached within"))
    abort_radius_m: float = field(default=2.5, metadata=bounded(0.0, doc="waypoint aborted if an obstacle point is this close to it"))
    altitude_gain_1_s: float = field(default=0.5, metadata=bounded(0.0, 10.0, lo_open=True, doc=(
        "altitude hold: climb-rate command per metre of altitude error (1/s)")))
    heading_gain_1_s: float = field(default=1.5, metadata=bounded(0.0, lo_open=True, doc="U_I heading-error gain"))
    speed_gain_1_s: float = field(default=1.0, metadata=bounded(0.0, lo_open=True, doc="U_I speed-error gain"))
    cruise_speed_m_s: float = field(default=2.0, metadata=bounded(0.0, lo_open=True))
    approach_slowdown_m: float = field(default=4.0, metadata=bounded(0.0, doc="U_I slows to v_min over this distance to the final waypoint"))
    #: how an intruder conflict reaches the fuzzy cascade: ``virtual_obstacle`` (the default: the
    #: eq. 4-6 intercept point presented to the OAFLC) or ``heading`` (the tuned variant: the
    #: PTFLC steers onto the eq. 11-13 resolution heading; docs/evaluation.md "Safety")
    intruder_resolution: str = "virtual_obstacle"
    #: the reciprocity rule (``conflict.sense_code``): ``smaller_turn`` (the default: the solution
    #: needing the smaller heading change), ``right`` (cw whenever feasible), ``miss_side`` (the
    #: sense that widens the miss the encounter already has) or ``cooperative`` (the sense the
    #: other UAV is held to if it can take only one, else the miss side: two equipped UAVs agree
    #: on it unless each is held to a different one; the multi-UAV scenarios use it)
    resolution_sense: str = "smaller_turn"
    #: ``heading`` and ``manoeuvre``: input scaling factor on theta_w (the classic fuzzy-controller
    #: tuning knob: it scales every theta_w membership breakpoint of the PTFLC by its inverse)
    intruder_heading_gain: float = field(default=1.0, metadata=bounded(0.0, 10.0, lo_open=True))
    #: an intruder conflict is held until d_c >= release_factor d_m (the latch of eq. 10)
    release_factor: float = field(default=1.2, metadata=bounded(1.0, 5.0, doc="release at d_c >= this x d_m"))
    #: ``d_c``: release by the latch above alone; ``clear_path``: also hold the resolution until the
    #: manoeuvre back to the waypoint (its bearing, cruise speed) is predicted free of d_m over the
    #: horizon, so that the return does not re-enter the conflict (``manoeuvre.py``)
    release_rule: str = "d_c"
    #: ``manoeuvre`` only (``manoeuvre.py``, issue 13): ``hold`` keeps the speed (eq. 12-13's gamma);
    #: ``when_needed`` adds v_min and v_max to the candidates when no heading at the present speed is free;
    #: ``always`` weighs them against the heading change every time (``manoeuvre_speed_cost``)
    resolution_speed: str = "hold"
    #: ``rule``: candidates on the side of ``resolution_sense``'s latched direction (and straight on);
    #: ``least_cost``: either side, the smaller deviation wins
    manoeuvre_sense: str = "rule"
    #: the free candidate heading nearest the present heading, or nearest the waypoint's bearing
    manoeuvre_prefer: str = "current"
    #: ``always``: the heading change (rad) that a speed change of 1 m/s is worth
    manoeuvre_speed_cost: float = field(default=0.5, metadata=bounded(0.0, 100.0, doc="rad per m/s"))
    manoeuvre_heading_step_deg: float = field(default=10.0, metadata=bounded(
        1.0, 90.0, doc="spacing of the candidate heading offsets over +-180 deg"))
    manoeuvre_step_s: float = field(default=0.25, metadata=bounded(0.01, 2.0, doc="prediction step of a candidate"))
    manoeuvre_horizon_s: float = field(default=0.0, metadata=bounded(
        0.0, 120.0, doc="how far a candidate is flown; 0 = lookahead_s"))
    #: sensor uncertainty mitigation (SUM, in the spirit of DAIDALUS's; conflict.protected_distance):
    #: with intruder states known to within these standard deviations (per axis), each intruder's
    #: eq. 10 separation and eq. 11 cone widen to d_m + z (sigma_p + sigma_v clip(tau, 0, T)).
    #: z = 0 (the default) is the paper's test exactly
    sum_z: float = field(default=0.0, metadata=bounded(0.0, 5.0, doc="SUM z-score (0 = off)"))
    sum_position_sigma_m: float = field(default=0.0, metadata=bounded(
        0.0, 100.0, doc="SUM: standard deviation of an intruder's position, per axis (m)"))
    sum_velocity_sigma_m_s: float = field(default=0.0, metadata=bounded(
        0.0, 100.0, doc="SUM: standard deviation of an intruder's velocity, per axis (m/s)"))
    #: blind-sector memory (``perception.remember``): an intruder that leaves the field of regard
    #: stays in play for this long, coasted on the state it was last seen with, while its coasted
    #: position is within the sensing range. 0 (the default) is the paper's memoryless detection
    intruder_memory_s: float = field(default=0.0, metadata=bounded(
        0.0, 120.0, doc="how long an intruder out of view stays in play, coasted (s; 0 = off)"))
    #: how a static obstacle is passed: ``oaflc`` (the paper: the OAFLC on the critical return) or
    #: ``manoeuvre`` (``resolution/static_manoeuvre.py``; needs ``intruder_resolution: manoeuvre``):
    #: the scan's returns become stationary points in the manoeuvre stage's candidate check, one per
    #: ``static_point_spacing_m`` of an obstacle's outline (and its two ends), the nearest
    #: ``static_points_max`` of them
    static_resolution: str = "oaflc"
    static_point_spacing_m: float = field(default=1.0, metadata=bounded(
        0.05, 10.0, doc="fuzzy_manoeuvre_static: spacing of the stationary points along an obstacle's outline"))
    static_points_max: int = field(default=24, metadata=bounded(
        1, 1000, doc="fuzzy_manoeuvre_static: how many stationary points (the nearest)"))

    @property
    def sum_widening(self) -> tuple[float, float]:
        """SUM's (z sigma_p in m, z sigma_v in m/s): conflict.protected_distance's widening."""
        return self.sum_z * self.sum_position_sigma_m, self.sum_z * self.sum_velocity_sigma_m_s

    def __post_init__(self) -> None:
        for key, value, choices in (("release_rule", self.release_rule, RELEASE_RULES),
                                    ("resolution_speed", self.resolution_speed, RESOLUTION_SPEEDS),
                                    ("manoeuvre_sense", self.manoeuvre_sense, MANOEUVRE_SENSES),
                                    ("manoeuvre_prefer", self.manoeuvre_prefer, MANOEUVRE_PREFERENCES)):
            if value not in choices:
                raise ValueError(f"{key} must be one of {', '.join(choices)}, got {value!r}")
        if self.resolution_sense not in RESOLUTION_SENSES:
            raise ValueError(f"resolution_sense must be one of {', '.join(RESOLUTION_SENSES)}, "
                             f"got {self.resolution_sense!r}")
        if self.intruder_resolution not in INTRUDER_RESOLUTIONS:
            raise ValueError(f"intruder_resolution must be one of {', '.join(INTRUDER_RESOLUTIONS)}, "
                             f"got {self.intruder_resolution!r}")
        if self.static_resolution not in STATIC_RESOLUTIONS:
            raise ValueError(f"static_resolution must be one of {', '.join(STATIC_RESOLUTIONS)}, "
                             f"got {self.static_resolution!r}")
        if self.static_resolution == "manoeuvre" and self.intruder_resolution != "manoeuvre":
            raise ValueError("static_resolution: manoeuvre needs intruder_resolution: manoeuvre (the candidate "
                             f"check it extends), got {self.intruder_resolution!r}")


ALERT_LEVELS = ("preventive", "corrective", "warning")  #: the alert levels 1..3, lowest first (alerting.py)


@dataclass(frozen=True)
class AlertThresholds:
    """One alert level's volume (DAIDALUS-like): an intruder is inside it when its predicted miss
    distance d_c (eq. 7) is below ``d_c_m`` with the closest approach ahead within ``tau_s``
    (0 <= tau < tau_s, eq. 9), or when it is nearer than ``range_m`` whatever its motion."""

    d_c_m: float = field(default=0.0, metadata=bounded(0.0, 1.0e3, doc="d_c below this (0 = eq. 10's d_m)"))
    tau_s: float = field(default=0.0, metadata=bounded(0.0, 1.0e3, doc="tau below this (0 = eq. 10's T)"))
    range_m: float = field(default=0.0, metadata=bounded(0.0, 1.0e3, doc="near range, any tau (0 = none)"))


@dataclass(frozen=True)
class AlertConfig:
    """Alert levels of the conflicts stream and /diagnostics (our addition; docs/algorithm.md "Alert levels").

    The defaults are the ``paper`` profile's; ``0`` for a d_c or tau threshold means eq. 10's
    d_m or T (the guidance's, or the detector's override), so the corrective level *is* the eq. 10
    conflict the cascade manoeuvres on. A level is raised at once and lowered only after the
    metrics have been outside its volume widened by the release margins for ``hold_s``."""

    preventive: AlertThresholds = field(default_factory=lambda: AlertThresholds(d_c_m=6.0, range_m=3.0))
    corrective: AlertThresholds = field(default_factory=AlertThresholds)
    warning: AlertThresholds = field(default_factory=lambda: AlertThresholds(tau_s=6.2))
    hold_s: float = field(default=1.0, metadata=bounded(0.0, 60.0, doc="a level is lowered after this long outside"))
    release_margin_m: float = field(default=0.6, metadata=bounded(0.0, 1.0e3, doc="d_c, range widened by this to stay"))
    release_margin_s: float = field(default=0.5, metadata=bounded(0.0, 1.0e3, doc="tau widened by this to stay"))

    def resolve(self, d_m_m: float, lookahead_s: float) -> tuple[tuple[float, float, float], ...]:
        """(d_c_m, tau_s, range_m) of each level, lowest first, with 0 replaced by eq. 10's d_m and T;
        refuses levels that are not nested (each level's volume within the one below it)."""
        levels = tuple((t.d_c_m or d_m_m, t.tau_s or lookahead_s, t.range_m)
                       for t in (self.preventive, self.corrective, self.warning))
        for i, key in enumerate(("d_c_m", "tau_s", "range_m")):
            for lo in (0, 1):
                if levels[lo + 1][i] > levels[lo][i]:
                    raise ValueError(f"{self._describe(lo + 1, key, levels)} must be <= "
                                     f"{self._describe(lo, key, levels)}: each alert level lies within the one below")
        return levels

    def _describe(self, level: int, key: str, levels: tuple[tuple[float, float, float], ...]) -> str:
        """``alerts.<level>.<key> (value)``, saying when the value is eq. 10's (a 0 in the file)."""
        value = levels[level][("d_c_m", "tau_s", "range_m").index(key)]
        implied = "" if getattr(getattr(self, ALERT_LEVELS[level]), key) or key == "range_m" else \
            {"d_c_m": " = eq. 10's d_m", "tau_s": " = eq. 10's T"}[key]
        return f"alerts.{ALERT_LEVELS[level]}.{key} ({value:g}{implied})"


@dataclass(frozen=True)
class BandsConfig:
    """Kinematic bands (``bands.py``, DAIDALUS-style): the candidate grids and the prediction step.

    The look-ahead and the separation are the guidance's (``lookahead_s``, ``d_m_m``), the
    manoeuvre limits the vehicle's: one home each."""

    heading_resolution_deg: float = field(default=5.0, metadata=bounded(
        0.5, 90.0, doc="spacing of the candidate headings over 360 deg"))
    speed_resolution_m_s: float = field(default=0.1, metadata=bounded(
        0.01, 10.0, doc="largest spacing of the candidate speeds over [v_min, v_max]"))
    time_step_s: float = field(default=0.0, metadata=bounded(
        0.0, 1.0, doc="prediction step; 0 = vehicle.dt_s (the vehicle's own discretisation)"))
    #: ``bound``: d_m widens by the bound of how far the prediction's discretisation can stray from
    #: the continuous-time vehicle (``bands.continuous_margin``); ``none``: the discrete model alone
    continuous_margin: str = "bound"

    def __post_init__(self) -> None:
        if self.continuous_margin not in CONTINUOUS_MARGINS:
            raise ValueError(f"continuous_margin must be one of {', '.join(CONTINUOUS_MARGINS)}, "
                             f"got {self.continuous_margin!r}")


CONTINUOUS_MARGINS = ("bound", "none")  #: BandsConfig.continuous_margin


@dataclass(frozen=True)
class Profile:
    """Everything a run needs besides the fuzzy systems and the scenario."""

    name: str
    description: str = ""
    vehicle: VehicleLimits = field(default_factory=VehicleLimits)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)
    alerts: AlertConfig = field(default_factory=AlertConfig)
    bands: BandsConfig = field(default_factory=BandsConfig)

    def __post_init__(self) -> None:
        if self.guidance.safety_boundary_m > self.sensing.range_m:
            raise ValueError(
                f"guidance.safety_boundary_m ({self.guidance.safety_boundary_m}) must be <= "
                f"sensing.range_m ({self.sensing.range_m})"
            )
        self.alerts.resolve(self.guidance.d_m_m, self.guidance.lookahead_s)  # nested levels, or ValueError


def profile_mapping(name_or_path: str, _seen: tuple[str, ...] = ()) -> tuple[dict, str]:
    """The profile file as a mapping with its ``base:`` chain applied, and a label naming the files.

    ``base: agile`` makes a profile the named one with this file's keys laid over it, section by
    section (``name`` and ``description`` are this file's own), so a variant states only what it
    changes and every other value keeps one home."""
    path = resolve("profiles", name_or_path)
    label = Path(path).name
    data = load_yaml(path)
    base = data.pop("base", None)
    if base is None:
        return data, label
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{label}: base: must be a profile name, got {base!r}")
    if label in _seen:
        raise ConfigError(f"{label}: base: cycle through {' -> '.join(_seen + (label,))}")
    try:
        base_data, base_label = profile_mapping(base, _seen + (label,))
    except ConfigError as exc:
        raise ConfigError(f"{label}: base: {exc}") from exc
    base_data.pop("description", None)
    return merge_sections(base_data, data, label), f"{label} (base {base_label})"


def load_profile(name_or_path: str) -> Profile:
    """Load ``config/profiles/<name>.yaml`` (or a path), validated; errors name file and key."""
    data, label = profile_mapping(name_or_path)
    return from_mapping(Profile, data, label)


def with_guidance(profile: Profile, **changes) -> Profile:
    """The profile with these guidance fields changed (validated as at load): the one way a runner
    overrides guidance, for example an encounter set's own-ship cruise speed."""
    return replace(profile, guidance=replace(profile.guidance, **changes))


def with_cruise_speed(profile: Profile, cruise_speed_m_s: float) -> Profile:
    """The profile cruising at ``cruise_speed_m_s`` (U_I's speed)."""
    return with_guidance(profile, cruise_speed_m_s=cruise_speed_m_s)


__all__ = ["VehicleLimits", "SensingConfig", "GuidanceConfig", "AlertThresholds", "AlertConfig", "BandsConfig",
           "Profile", "load_profile", "profile_mapping", "with_guidance", "with_cruise_speed", "ConfigError"]


def profile_to_mapping(profile: Profile) -> dict:
    """The profile as a plain mapping (the file format), e.g. to hand an effective profile to nodes."""
    from dataclasses import asdict

    return asdict(profile)

"""The paper's cascade and its variants as stages: ``fuzzy``, ``fuzzy_tuned`` (heading mode),
``fuzzy_manoeuvre`` (the study's guidance)."""
from __future__ import annotations

from dataclasses import replace
from ..guidance import CascadeController
from ..profile import Profile, with_cruise_speed, with_guidance


TUNED_HEADING_GAIN = 3.0


def _tuned(profile: Profile) -> CascadeController:
    return CascadeController.from_config(with_guidance(profile, intruder_resolution="heading",
                                                       intruder_heading_gain=TUNED_HEADING_GAIN))


#: ``fuzzy_manoeuvre``'s profiles: ``<profile>_manoeuvre`` (config/profiles), the guidance chosen by
#: ``python -m uav_fuzzy_sim.study`` for that profile (docs/evaluation.md "Beating ORCA")
MANOEUVRE_SUFFIX = "_manoeuvre"


def _manoeuvre(profile: Profile, oaflc: str = "oaflc", ptflc: str = "ptflc") -> CascadeController:
    """``fuzzy_manoeuvre``: the cascade with the ``manoeuvre`` resolution and the guidance the study
    chose for this profile (``<name>_manoeuvre.yaml``); a profile that already selects the
    ``manoeuvre`` resolution (or is a ``*_manoeuvre`` profile) is flown as it is. The cruise speed
    and SUM's uncertainties stay the given profile's (the Monte Carlo sets the speed to the
    encounter set's), and so does its blind-sector memory if it sets one."""
    if profile.guidance.intruder_resolution == "manoeuvre" or profile.name.endswith(MANOEUVRE_SUFFIX):
        return CascadeController.from_config(profile, oaflc, ptflc)
    from ..profile import load_profile
    tuned = load_profile(profile.name + MANOEUVRE_SUFFIX)
    # the turn and lag limits and the sensor the guidance was tuned for (the speed range may differ:
    # an equipped intruder's stack has its own, encounters.intruder_stack)
    keys = ("omega_max_deg_s", "tau_v_s", "tau_theta_s", "a_max_m_s2", "dt_s")
    if any(getattr(tuned.vehicle, k) != getattr(profile.vehicle, k) for k in keys) or tuned.sensing != profile.sensing:
        raise ValueError(f"fuzzy_manoeuvre: {profile.name}{MANOEUVRE_SUFFIX} has another turn rate, lag or sensor "
                         f"than {profile.name}: its guidance was tuned for those")
    # SUM's uncertainties describe the sensor, not the tuned guidance: they stay the given profile's
    g = profile.guidance
    guidance = replace(tuned.guidance, sum_z=g.sum_z, sum_position_sigma_m=g.sum_position_sigma_m,
                       sum_velocity_sigma_m_s=g.sum_velocity_sigma_m_s,
                       # the blind-sector memory: the given profile's if it sets one, else the tuned one's
                       intruder_memory_s=g.intruder_memory_s or tuned.guidance.intruder_memory_s)
    own = with_cruise_speed(replace(profile, guidance=guidance, alerts=tuned.alerts), g.cruise_speed_m_s)
    return CascadeController.from_config(own, oaflc, ptflc)

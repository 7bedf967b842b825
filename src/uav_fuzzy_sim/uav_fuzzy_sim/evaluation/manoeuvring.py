"""Manoeuvring intruders in encounter sets: each intruder's manoeuvre near its CPA (drawn by
``draw_manoeuvres``, or read from a saved set), and the true track every runner flies
(``intruder_track``; closed form, ``sim.intruder_motion``)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uav_fuzzy_nav.configio import finite_number as _num

from ..sim.intruder_motion import from_mapping, track


@dataclass(frozen=True)
class IntruderManoeuvres:
    """(E, N) arrays: each intruder's manoeuvre (``sim.intruder_motion.Manoeuvre``'s fields; a
    zero duration is straight flight)."""

    start_s: np.ndarray
    duration_s: np.ndarray
    turn_rad_s: np.ndarray
    accel_m_s2: np.ndarray

    def take(self, idx) -> "IntruderManoeuvres":
        return IntruderManoeuvres(self.start_s[idx], self.duration_s[idx], self.turn_rad_s[idx], self.accel_m_s2[idx])


def intruder_track(es, t_s) -> tuple[np.ndarray, np.ndarray]:
    """True intruder positions and velocities of ``es`` (an ``encounters.EncounterSet``; not
    imported here, which it imports) at ``t_s``: (E, N, 2) each for a scalar time,
    (T, E, N, 2) for times shaped (T, 1, 1). Straight lines without manoeuvres."""
    t = np.asarray(t_s, dtype=float)
    if es.manoeuvres is None:
        p = es.intruder_p0 + es.intruder_v * t[..., None]
        return p, np.broadcast_to(es.intruder_v, p.shape)
    m = es.manoeuvres
    return track(es.intruder_p0, es.intruder_v, t, m.start_s, m.duration_s, m.turn_rad_s, m.accel_m_s2)


#: ``generate(manoeuvring=True)``: each manoeuvre starts this long before the intruder's CPA (s),
#: lasts this long (s), and is a turn (half the draws) at this fraction of the vehicle's omega_max,
#: either way, for at most MAX_TURN_DEG, or a speed change to this fraction of its speed
MANOEUVRE_LEAD_S = (1.0, 6.0)
MANOEUVRE_DURATION_S = (2.0, 8.0)
MANOEUVRE_TURN_FRACTION = (0.5, 1.0)
MAX_TURN_DEG = 90.0
MANOEUVRE_SPEED_FACTOR = (0.5, 1.5)


def draw_manoeuvres(rng: np.random.Generator, t_cpa_s: np.ndarray, speed_m_s: np.ndarray,
                    omega_max_rad_s: float) -> IntruderManoeuvres:
    """One manoeuvre per intruder, placed so that it matters near its CPA (the constants above)."""
    shape = t_cpa_s.shape
    start = np.maximum(t_cpa_s - rng.uniform(*MANOEUVRE_LEAD_S, shape), 0.0)
    duration = rng.uniform(*MANOEUVRE_DURATION_S, shape)
    turn = rng.random(shape) < 0.5
    rate = rng.choice([-1.0, 1.0], shape) * rng.uniform(*MANOEUVRE_TURN_FRACTION, shape) * omega_max_rad_s
    factor = rng.uniform(*MANOEUVRE_SPEED_FACTOR, shape)
    duration = np.where(turn, np.minimum(duration, np.radians(MAX_TURN_DEG) / np.abs(rate)), duration)
    accel = np.where(turn, 0.0, (factor - 1.0) * speed_m_s / duration)
    return IntruderManoeuvres(start, duration, np.where(turn, rate, 0.0), accel)


def manoeuvre_doc(m: IntruderManoeuvres | None, e: int, j: int) -> dict:
    """An intruder's ``manoeuvre`` key in a saved set (the scenario files' form), if it has one."""
    if m is None or m.duration_s[e, j] <= 0:
        return {}
    doc = {"start_s": float(m.start_s[e, j]), "duration_s": float(m.duration_s[e, j])}
    if m.turn_rad_s[e, j]:
        doc["turn_deg_s"] = float(np.degrees(m.turn_rad_s[e, j]))
    else:
        doc["accel_m_s2"] = float(m.accel_m_s2[e, j])
    return {"manoeuvre": doc}


def load_manoeuvre(intruder: dict, where: str, own_speed_m_s: float) -> tuple[float, float, float, float]:
    """An intruder's optional ``manoeuvre`` (the scenario files' form, ``intruder_motion.from_mapping``)
    as (start, duration, rate, accel); zeros (straight flight) without one."""
    if "manoeuvre" not in intruder:
        return (0.0, 0.0, 0.0, 0.0)
    m = from_mapping(intruder["manoeuvre"], f"{where}.manoeuvre", _num(intruder, "speed_ratio", where) * own_speed_m_s)
    return (m.start_s, m.duration_s, m.turn_rad_s, m.accel_m_s2)

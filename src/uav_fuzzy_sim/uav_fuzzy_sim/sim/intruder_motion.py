"""Manoeuvring intruders: straight flight, one manoeuvre, straight flight again, in closed form.

The paper's intruders fly straight at constant speed (section 2.2), which is exactly what the
detector predicts (CPA, eq. 1-6). Real traffic manoeuvres. An intruder here may fly one
manoeuvre in a window ``[start_s, start_s + duration_s]``: either a **turn** at a constant rate
(constant speed, a circular arc) or a **speed change** at a constant acceleration (straight),
then fly straight on at its new course and speed. Positions and velocities at any time are
closed-form (no integration, no state), so every runner, batched or not, sees the same track.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from uav_fuzzy_nav.configio import ConfigError, finite_number

#: the keys of a ``manoeuvre`` mapping (scenario files and saved encounter sets)
KEYS = {"start_s", "duration_s", "turn_deg_s", "accel_m_s2"}


@dataclass(frozen=True)
class Manoeuvre:
    """One intruder's manoeuvre: from ``start_s`` for ``duration_s``, a turn at ``turn_rad_s``
    (positive left, counter-clockwise) or a speed change at ``accel_m_s2``, not both."""

    start_s: float
    duration_s: float
    turn_rad_s: float = 0.0
    accel_m_s2: float = 0.0

    def __post_init__(self):
        problems = validate(self.start_s, self.duration_s, self.turn_rad_s, self.accel_m_s2)
        if problems:
            raise ValueError(problems[0])


def validate(start_s, duration_s, turn_rad_s, accel_m_s2, speed_m_s=None) -> list[str]:
    """What is wrong with a manoeuvre (empty if nothing): start >= 0, duration > 0, a turn or a
    speed change but not both, and (given the speed) a speed that stays above zero."""
    values = (start_s, duration_s, turn_rad_s, accel_m_s2)
    if not all(np.isfinite(v) for v in values):
        return ["every manoeuvre value must be finite"]
    out = []
    if start_s < 0:
        out.append(f"start_s must be >= 0, got {start_s}")
    if duration_s <= 0:
        out.append(f"duration_s must be > 0, got {duration_s}")
    if turn_rad_s != 0 and accel_m_s2 != 0:
        out.append("a manoeuvre is a turn or a speed change, not both")
    if speed_m_s is not None and speed_m_s + accel_m_s2 * duration_s <= 0:
        out.append(f"the speed change ends at {speed_m_s + accel_m_s2 * duration_s:.3g} m/s (must stay > 0)")
    return out


def from_mapping(d: Any, where: str, speed_m_s: float) -> Manoeuvre:
    """A ``manoeuvre: {start_s, duration_s, turn_deg_s | accel_m_s2}`` mapping (one of the two)
    of an intruder flying at ``speed_m_s``; ConfigError naming ``where`` and the key otherwise."""
    if not isinstance(d, Mapping):
        raise ConfigError(f"{where}: must be a mapping")
    unknown = sorted(set(d) - KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}")
    if ("turn_deg_s" in d) == ("accel_m_s2" in d):
        raise ConfigError(f"{where}: give turn_deg_s (a turn) or accel_m_s2 (a speed change), one of the two")
    duration = finite_number(d, "duration_s", where)
    if duration <= 0:
        raise ConfigError(f"{where}.duration_s: must be > 0, got {duration}")
    values = (finite_number(d, "start_s", where), duration,
              math.radians(finite_number(d, "turn_deg_s", where)) if "turn_deg_s" in d else 0.0,
              finite_number(d, "accel_m_s2", where) if "accel_m_s2" in d else 0.0)
    problems = validate(*values, speed_m_s=speed_m_s)
    if problems:
        raise ConfigError(f"{where}: {problems[0]}")
    return Manoeuvre(*values)


def track(p0: np.ndarray, v0: np.ndarray, t_s, start_s, duration_s, turn_rad_s, accel_m_s2
          ) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity at ``t_s`` (>= 0) of intruders at ``p0`` with velocity ``v0`` at
    t = 0 (``(..., 2)``), each with one manoeuvre (parameters ``(...)``; a zero duration, or
    zero rate and acceleration, is straight flight). ``t_s`` broadcasts against the parameters
    (a scalar, or e.g. ``(T, 1, 1)`` against ``(E, N)``). Returns ``(..., 2)`` arrays."""
    p0, v0 = np.asarray(p0, dtype=float), np.asarray(v0, dtype=float)
    t = np.asarray(t_s, dtype=float)
    start, dur = np.asarray(start_s, dtype=float), np.asarray(duration_s, dtype=float)
    w, a = np.asarray(turn_rad_s, dtype=float), np.asarray(accel_m_s2, dtype=float)
    speed = np.hypot(v0[..., 0], v0[..., 1])
    h0 = np.arctan2(v0[..., 1], v0[..., 0])
    before = np.minimum(t, start)              # straight, before the manoeuvre
    s = np.clip(t - start, 0.0, dur)           # into the manoeuvre
    after = np.maximum(t - start - dur, 0.0)   # straight again, after it
    turning = w != 0.0
    w_safe = np.where(turning, w, 1.0)
    # turn: a circular arc at constant speed; heading h0 + w s
    h = h0 + np.where(turning, w, 0.0) * s
    arc = np.stack([np.where(turning, speed / w_safe * (np.sin(h) - np.sin(h0)), 0.0),
                    np.where(turning, speed / w_safe * (np.cos(h0) - np.cos(h)), 0.0)], -1)
    # speed change (or straight flight): along the initial heading
    v_now = np.where(turning, speed, speed + a * s)
    along = np.where(turning, 0.0, speed * s + 0.5 * a * s * s)
    u0 = np.stack([np.cos(h0), np.sin(h0)], -1)
    u = np.stack([np.cos(h), np.sin(h)], -1)
    v = v_now[..., None] * u
    p = p0 + v0 * before[..., None] + arc + along[..., None] * u0 + v * after[..., None]
    return p, v

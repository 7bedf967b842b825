"""Sensor faults applied to what the avoidance stack sees (not to the truth): Gaussian noise on
intruder states and scan ranges, dropped updates and delayed updates. Batched over B vehicles
and seeded; the in-process Monte Carlo and the sim node use the same model."""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class SensorFaults:
    intruder_pos_sigma_m: float = 0.0    # std of the noise on each intruder position axis (m)
    intruder_vel_sigma_m_s: float = 0.0  # std of the noise on each intruder velocity axis (m/s)
    range_sigma_m: float = 0.0           # std of the noise on each scan range (m)
    drop_rate: float = 0.0               # probability that a step's sensor update is lost (held last)
    delay_steps: int = 0                 # sensor updates arrive this many steps late

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"{f.name}: must be finite and >= 0, got {v!r}")
        if self.drop_rate > 1:
            raise ValueError(f"drop_rate: must be in [0, 1], got {self.drop_rate!r}")

    @property
    def active(self) -> bool:
        return any(getattr(self, f.name) for f in fields(self))


class FaultInjector:
    """Stateful per run: ``(ranges, intruder_p, intruder_v) -> the same, as perceived``."""

    def __init__(self, faults: SensorFaults, seed: int, range_max_m: float):
        self.faults = faults
        self.rng = np.random.default_rng(seed)
        self.range_max = range_max_m
        self.history: deque = deque(maxlen=faults.delay_steps + 1)
        self.last: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def __call__(self, ranges: np.ndarray, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        f = self.faults
        if not f.active:
            return ranges, p, v
        if f.range_sigma_m:
            noisy = ranges + self.rng.normal(0.0, f.range_sigma_m, ranges.shape)
            ranges = np.where(np.isfinite(ranges), np.clip(noisy, 0.01, self.range_max), np.inf)
        if f.intruder_pos_sigma_m:
            p = p + self.rng.normal(0.0, f.intruder_pos_sigma_m, p.shape)
        if f.intruder_vel_sigma_m_s:
            v = v + self.rng.normal(0.0, f.intruder_vel_sigma_m_s, v.shape)
        self.history.append((ranges, p, v))
        ranges, p, v = self.history[0]  # delay_steps late (or the oldest while filling)
        if f.drop_rate and self.last is not None:
            lost = self.rng.random(len(ranges)) < f.drop_rate
            ranges = np.where(lost[:, None], self.last[0], ranges)
            p = np.where(lost[:, None, None], self.last[1], p)
            v = np.where(lost[:, None, None], self.last[2], v)
        self.last = (ranges, p, v)
        return ranges, p, v

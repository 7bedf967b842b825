"""DAIDALUS-style alert levels with hysteresis (no rclpy, no messages; docs/algorithm.md "Alert levels").

Each intruder gets a level NONE < PREVENTIVE < CORRECTIVE < WARNING from the CPA metrics of
``conflict.py``: a level is *satisfied* when d_c (eq. 7) is below its d_c threshold with the
closest approach ahead within its time threshold (0 <= tau < tau threshold, eq. 9: the same
test as eq. 10's ``in_conflict``), or when the range is below its near-range threshold; the
highest satisfied level is the *raw* level. The thresholds come from the profile's ``alerts``
section (``profile.AlertConfig``); with the defaults CORRECTIVE is eq. 10's conflict itself.

Hysteresis: raising is immediate. A level that is shown stays shown while the metrics are
inside its volume widened by the release margins (d_c and range by ``release_margin_m``, tau
by ``release_margin_s``), and for ``hold_s`` after they last were; only then is it lowered
(level by level, each on its own clock). The state is keyed by track (``tracks.TrackTable``'s
track numbers): a track absent from an update (out of view, expired) is dropped with its
state. Time going backwards (a restarted sim, a replayed bag) clears the tracks.

``satisfied`` / ``raw_levels`` / ``step_levels`` work on arrays of any shape (intruders, a
batch of vehicles x intruders, fixed slots); ``update`` is the track-keyed form the detector uses.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .conflict import in_conflict, protected_distance, vertical_conflict
from .profile import AlertConfig, Profile

NONE, PREVENTIVE, CORRECTIVE, WARNING = 0, 1, 2, 3
LEVEL_NAMES = ("NONE", "PREVENTIVE", "CORRECTIVE", "WARNING")
_LEVELS = np.arange(1, 4)  # PREVENTIVE..WARNING: the last axis of every per-level array


@dataclass(frozen=True)
class AlertVolumes:
    """The resolved thresholds: arrays (3,) for PREVENTIVE, CORRECTIVE, WARNING (nested, checked
    by ``AlertConfig.resolve``), the release margins and the hold time."""

    d_c_m: np.ndarray
    tau_s: np.ndarray
    range_m: np.ndarray
    release_margin_m: float
    release_margin_s: float
    hold_s: float
    h_m_m: float = np.inf  # the vertical threshold of every level (the guidance's, conflict.vertical_conflict)
    #: sensor uncertainty mitigation (``conflict.protected_distance``): each level's d_c threshold
    #: widens by z sigma_p + z sigma_v clip(tau, 0, lookahead_s), its near range by z sigma_p
    widen_p_m: float = 0.0
    widen_v_m_s: float = 0.0
    lookahead_s: float = 0.0

    @classmethod
    def of(cls, config: AlertConfig, d_m_m: float, lookahead_s: float, h_m_m: float = np.inf,
           sum_widening: tuple[float, float] = (0.0, 0.0)) -> "AlertVolumes":
        """From the ``alerts`` settings and eq. 10's d_m and T (what a 0 threshold stands for), with
        SUM's (z sigma_p, z sigma_v) (``GuidanceConfig.sum_widening``; zeros: none)."""
        d_c, tau, rng = (np.array(col, dtype=float) for col in zip(*config.resolve(d_m_m, lookahead_s)))
        return cls(d_c, tau, rng, config.release_margin_m, config.release_margin_s, config.hold_s, float(h_m_m),
                   float(sum_widening[0]), float(sum_widening[1]), float(lookahead_s))

    @classmethod
    def of_profile(cls, profile: Profile) -> "AlertVolumes":
        g = profile.guidance
        return cls.of(profile.alerts, g.d_m_m, g.lookahead_s, g.h_m_m, g.sum_widening)


Vertical = tuple  #: (v_r_m_s, dz_m, dvz_m_s) arrays like d_c: |v_r| (eq. 3) and the vertical geometry


def satisfied(d_c_m: np.ndarray, tau_s: np.ndarray, range_m: np.ndarray, volumes: AlertVolumes,
              widened: bool = False, vertical: Vertical | None = None) -> np.ndarray:
    """(..., 3) bool: inside each level's volume (``widened``: grown by the release margins).
    NaN metrics satisfy nothing; tau = inf (no relative motion) only a near range. With
    ``vertical``, the same cylinder rule as the conflict (``conflict.vertical_conflict`` with each
    level's d_c and tau thresholds and ``volumes.h_m_m``; a near range needs |dz| < h_m now)."""
    d_c, tau, rng = (np.asarray(a, dtype=float)[..., None] for a in (d_c_m, tau_s, range_m))
    dm, ds = (volumes.release_margin_m, volumes.release_margin_s) if widened else (0.0, 0.0)
    near = np.where(volumes.range_m > 0.0, volumes.range_m + dm + volumes.widen_p_m, 0.0)  # 0: no near-range test
    d_c_max = volumes.d_c_m + dm
    if volumes.widen_p_m or volumes.widen_v_m_s:  # SUM: each intruder's thresholds by its own tau
        d_c_max = protected_distance(d_c_max, tau, volumes.lookahead_s, volumes.widen_p_m, volumes.widen_v_m_s)
    cpa = in_conflict(d_c, tau, d_c_max, volumes.tau_s + ds)
    close = rng < near
    if vertical is not None:
        v_r, dz, dvz = (np.asarray(a, dtype=float)[..., None] for a in vertical)
        cpa &= vertical_conflict(d_c, tau, v_r, dz, dvz, d_c_max, volumes.h_m_m, volumes.tau_s + ds)
        close &= np.abs(dz) < volumes.h_m_m
    return cpa | close


def highest(inside: np.ndarray) -> np.ndarray:
    """(...,) int8: the highest level whose entry in ``inside`` (..., 3) is true, NONE if none."""
    return np.max(np.where(inside, _LEVELS, NONE), axis=-1).astype(np.int8)


def raw_levels(d_c_m: np.ndarray, tau_s: np.ndarray, range_m: np.ndarray, volumes: AlertVolumes,
               vertical: Vertical | None = None) -> np.ndarray:
    """(...,) int8: the highest level satisfied, without hysteresis."""
    return highest(satisfied(d_c_m, tau_s, range_m, volumes, vertical=vertical))


def step_levels(level: np.ndarray, held_s: np.ndarray, d_c_m: np.ndarray, tau_s: np.ndarray,
                range_m: np.ndarray, t_s: float, volumes: AlertVolumes,
                vertical: Vertical | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One hysteresis step over fixed slots: (levels (...,) int8, held_s (..., 3)).

    ``level`` is each slot's shown level before the step (NONE for a new one) and ``held_s`` the
    last time each level was raised or kept (-inf: never). A level is kept while the metrics
    are inside its widened volume and it was shown; it stays shown ``hold_s`` after that."""
    shown_before = np.asarray(level)[..., None] >= _LEVELS
    active = satisfied(d_c_m, tau_s, range_m, volumes, vertical=vertical)
    if shown_before.any():  # (the widened test only matters for a level already shown)
        active |= shown_before & satisfied(d_c_m, tau_s, range_m, volumes, widened=True, vertical=vertical)
    held = np.where(active, t_s, held_s)
    return highest(active | (t_s - held < volumes.hold_s)), held


@dataclass(frozen=True)
class AlertState:
    """Hysteresis state of one vehicle, by track: ``track`` (M,) sorted, the shown ``level`` (M,)
    and ``held_s`` (M, 3) of each; ``t_s`` of the last update; ``raised`` counts, over the run,
    how often a track's level rose to each of PREVENTIVE, CORRECTIVE, WARNING or above from
    below it (kept when tracks are dropped or cleared)."""

    track: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    level: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))
    held_s: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    t_s: float = -np.inf
    raised: tuple[int, int, int] = (0, 0, 0)

    def cleared(self) -> "AlertState":
        """No tracks (time went backwards); the counts are kept."""
        return AlertState(raised=self.raised)


def update(state: AlertState, track_ids: np.ndarray, d_c_m: np.ndarray, tau_s: np.ndarray, range_m: np.ndarray,
           t_s: float, volumes: AlertVolumes, vertical: Vertical | None = None) -> tuple[np.ndarray, AlertState]:
    """The shown level of each intruder (N,) and the new state, keyed by ``track_ids`` (N,) (unique;
    a repeated id takes its first row's state). Tracks not in ``track_ids`` are dropped; a ``t_s``
    older than the last update's clears the state first (time went backwards). ``t_s`` must be finite."""
    if not np.isfinite(t_s):
        raise ValueError(f"t_s must be finite, got {t_s!r}")
    track_ids = np.asarray(track_ids, dtype=np.int64).reshape(-1)
    if t_s < state.t_s:
        state = state.cleared()
    pos = np.searchsorted(state.track, track_ids)
    known = pos < len(state.track)
    known[known] = state.track[pos[known]] == track_ids[known]
    level = np.zeros(len(track_ids), dtype=np.int8)
    held = np.full((len(track_ids), 3), -np.inf)
    level[known], held[known] = state.level[pos[known]], state.held_s[pos[known]]
    levels, held = step_levels(level, held, d_c_m, tau_s, range_m, t_s, volumes, vertical)
    raised = state.raised
    if (levels > level).any():
        rose = (levels[:, None] >= _LEVELS) & (level[:, None] < _LEVELS)
        raised = tuple(int(a + b) for a, b in zip(state.raised, rose.sum(axis=0)))
    if len(track_ids) > 1 and not (np.diff(track_ids) > 0).all():  # (the detector's rows come sorted)
        track_ids, first = np.unique(track_ids, return_index=True)
        return levels, AlertState(track_ids, levels[first], held[first], float(t_s), raised)
    return levels, AlertState(track_ids, levels, held, float(t_s), raised)


def most_severe(levels: np.ndarray, track_ids: np.ndarray, range_m: np.ndarray) -> tuple[int, int]:
    """(level, track) of the most severe intruder: the highest level, the nearest among equals;
    (NONE, -1) when there is none above NONE."""
    levels = np.asarray(levels)
    if not len(levels) or levels.max() == NONE:
        return NONE, -1
    top = np.flatnonzero(levels == levels.max())
    near = np.asarray(range_m, dtype=float)[top]
    i = top[np.argmin(np.where(np.isnan(near), np.inf, near))]
    return int(levels[i]), int(track_ids[i])

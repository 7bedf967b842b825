"""The conflicts stream: a ``Detection`` (one vehicle) <-> rows of ``convert.CONFLICT_FIELDS``.

Rows, in order: the critical static point (kind 0, critical 1) if any; the nearest point of
every obstacle in the scan (kind 0, critical 0); every intruder inside the field of regard
and range (kind 1), in the order of the intruder list. The controller rebuilds exactly the
arrays the in-process loop hands to the guidance. ``alert`` is 0 in the rows ``conflict_table``
builds; ``with_alerts`` fills in the intruders' levels (the detector's hysteresis state).
"""
from __future__ import annotations

import numpy as np

from . import alerting
from . import conflict as cf
from .perception import (Detection, IntruderMemory, StaticView, describe_static, detect, relative_altitude, remember,
                         static_objects, take_rows, with_memory, with_vertical)
from .profile import Profile
from .wire import CONFLICT_FIELDS

F = {name: i for i, name in enumerate(CONFLICT_FIELDS)}
STATIC, INTRUDER = 0.0, 1.0


def _rows(n: int) -> np.ndarray:
    return np.zeros((n, len(CONFLICT_FIELDS)))


def static_rows(view: StaticView, critical_index: int | None, side: int) -> np.ndarray:
    """Rows for the static points of ``view``; ``critical_index`` (into view) gets critical=1 and ``side``."""
    rows = _rows(len(view.beams))
    m, res = view.metrics, view.resolution
    rows[:, F["kind"]] = STATIC
    rows[:, F["id"]] = view.beams
    rows[:, F["x"]], rows[:, F["y"]] = view.points[:, 0], view.points[:, 1]
    rows[:, F["range"]] = m.range_m
    rows[:, F["bearing"]] = view.rel_bearing_rad
    rows[:, F["d_c"]], rows[:, F["d_p"]], rows[:, F["tau"]] = m.d_c_m, m.d_p_m, m.tau_s
    rows[:, F["conflict"]] = m.conflict
    rows[:, F["heading"]] = res.heading_rad
    rows[:, F["intercept_bearing"]] = view.rel_bearing_rad
    rows[:, F["intercept_distance"]] = m.range_m
    if critical_index is not None:
        rows[critical_index, F["critical"]] = 1.0
        rows[critical_index, F["direction"]] = side
    return rows


def intruder_rows(det: Detection, meta: np.ndarray, positions: np.ndarray, velocities: np.ndarray,
                  dz: np.ndarray | None = None, dvz: np.ndarray | None = None) -> np.ndarray:
    """Rows for the intruders of vehicle 0 that are inside the field of regard and range;
    ``meta`` (N, 3): id, source, track of each intruder; dz, dvz (N,) their vertical geometry."""
    keep = np.flatnonzero(det.intruder_valid[0])
    rows = _rows(len(keep))
    m, res = det.intruder_metrics, det.intruder_resolution
    meta = np.asarray(meta, dtype=float).reshape(-1, 3)
    rows[:, F["kind"]] = INTRUDER
    rows[:, F["id"]], rows[:, F["source"]], rows[:, F["track"]] = meta[keep, 0], meta[keep, 1], meta[keep, 2]
    rows[:, F["x"]], rows[:, F["y"]] = positions[keep, 0], positions[keep, 1]
    rows[:, F["vx"]], rows[:, F["vy"]] = velocities[keep, 0], velocities[keep, 1]
    rows[:, F["range"]] = m.range_m[0, keep]
    rows[:, F["bearing"]] = det.intruder_rel_bearing_rad[0, keep]
    rows[:, F["d_c"]], rows[:, F["d_p"]], rows[:, F["tau"]] = m.d_c_m[0, keep], m.d_p_m[0, keep], m.tau_s[0, keep]
    rows[:, F["conflict"]] = m.conflict[0, keep]
    rows[:, F["direction"]] = res.direction[0, keep]
    rows[:, F["heading"]] = res.heading_rad[0, keep]
    rows[:, F["intercept_bearing"]] = det.intercept_rel_bearing_rad[0, keep]
    rows[:, F["intercept_distance"]] = det.intercept_distance_m[0, keep]
    if dz is not None:
        rows[:, F["dz"]], rows[:, F["dvz"]] = np.asarray(dz)[keep], np.asarray(dvz)[keep]
    return rows


def detection_from_rows(rows: np.ndarray, psi: float, v: float) -> tuple[Detection, np.ndarray, np.ndarray]:
    """Rebuild the Detection (B = 1) the guidance needs, the intruder ids and their track
    numbers, in row order. v_r (eq. 3) is the own velocity (speed ``v`` along ``psi``) minus
    each row's intruder velocity (vx, vy): the ``manoeuvre`` resolution flies against it."""
    rows = np.asarray(rows, dtype=float).reshape(-1, len(CONFLICT_FIELDS))
    crit = rows[(rows[:, F["kind"]] == STATIC) & (rows[:, F["critical"]] == 1.0)]
    if len(crit):
        s_range, s_bearing, s_side = crit[0, F["range"]], crit[0, F["bearing"]], int(crit[0, F["direction"]])
    else:
        s_range, s_bearing, s_side = np.inf, 0.0, 0
    it = rows[rows[:, F["kind"]] == INTRUDER]
    col = lambda name: it[:, F[name]][None, :]  # noqa: E731
    n = len(it)
    metrics = cf.ConflictMetrics(
        range_m=col("range"), bearing_rad=col("bearing") + psi, theta_rad=np.arctan2(col("d_c"), col("d_p")),
        d_c_m=col("d_c"), d_p_m=col("d_p"), tau_s=col("tau"), conflict=col("conflict") != 0.0,
        v_r=(v * np.array([np.cos(psi), np.sin(psi)]) - it[:, [F["vx"], F["vy"]]])[None],
    )
    direction = col("direction").astype(int)
    res = cf.Resolution(heading_cw_rad=col("heading"), heading_acw_rad=col("heading"),
                        feasible_cw=direction == cf.CW, feasible_acw=direction == cf.ACW,
                        direction=direction, heading_rad=col("heading"))
    det = Detection(np.array([s_range]), np.array([s_bearing]), np.array([s_side]), np.ones((1, n), bool),
                    metrics, res, col("bearing"), col("intercept_bearing"), col("intercept_distance"))
    return det, it[:, F["id"]].astype(int), it[:, F["track"]].astype(np.int64)


class TrackMemory:
    """The detector's blind-sector memory (``perception.remember``) keyed by track number: a track
    is in view at a cycle when it was reported in that cycle's step and is inside the field of
    regard and the sensing range (``valid``); one out of view that was in view within the memory
    is coasted from the state it was last in view with. Tracks that are gone are forgotten."""

    def __init__(self) -> None:
        self._seen: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}

    def apply(self, track_ids: np.ndarray, rows: np.ndarray, stamp_ns: np.ndarray, now_ns: int,
              valid: np.ndarray, memory_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(rows with the coasted positions and velocities, coasting (N,)) for the tracks of ``rows``."""
        rows = np.asarray(rows, dtype=float)
        ids = [int(t) for t in track_ids]
        n = len(ids)
        t_seen, p_seen, v_seen = np.full((1, n), -np.inf), np.zeros((1, n, 2)), np.zeros((1, n, 2))
        for k, track in enumerate(ids):
            if track in self._seen:
                t_seen[0, k], p_seen[0, k], v_seen[0, k] = self._seen[track]
        in_view = np.asarray(valid, dtype=bool) & (np.asarray(stamp_ns, dtype=np.int64) >= now_ns)
        memory, p, v, coasting = remember(IntruderMemory(t_seen, p_seen, v_seen), now_ns / 1e9, in_view[None],
                                          rows[None, :, 0:2], rows[None, :, 2:4], memory_s)
        self._seen = {track: (float(memory.t_s[0, k]), memory.p[0, k].copy(), memory.v[0, k].copy())
                      for k, track in enumerate(ids)}
        out = rows.copy()
        out[:, 0:2], out[:, 2:4] = p[0], v[0]
        return out, coasting[0]


def remembered(memory: TrackMemory, position: np.ndarray, velocity: np.ndarray, psi: float, ranges: np.ndarray,
               angles: np.ndarray, intruder_meta: np.ndarray, intruders: np.ndarray, stamp_ns: np.ndarray,
               now_ns: int, profile: Profile) -> tuple[np.ndarray, np.ndarray]:
    """The tracks for ``conflict_table`` under the blind-sector memory: which are in view now
    (``detect``'s field of regard and range on the reported states), then ``memory.apply``.
    Returns (rows, coasting); the rows as given when the profile has no memory."""
    memory_s = profile.guidance.intruder_memory_s
    if not memory_s > 0.0 or not len(intruders):
        return intruders, np.zeros(len(intruders), dtype=bool)
    seen = detect(position[None], velocity[None], np.array([psi]), ranges[None], angles, intruders[None, :, 0:2],
                  intruders[None, :, 2:4], profile.sensing, profile.guidance).intruder_valid[0]
    return memory.apply(np.asarray(intruder_meta)[:, 2], intruders, stamp_ns, now_ns, seen, memory_s)


def conflict_table(position: np.ndarray, velocity: np.ndarray, psi: float, ranges: np.ndarray, angles: np.ndarray,
                   intruder_meta: np.ndarray, intruders: np.ndarray, profile: Profile, own_z_m: float = 0.0,
                   own_vz_m_s: float = 0.0, coasting: np.ndarray | None = None) -> tuple[Detection, np.ndarray]:
    """One detector cycle for one vehicle: ``detect``, the vertical test (``with_vertical``) and
    the rows of the conflicts stream.

    Parameters
    ----------
    position, velocity : ndarray (2,), map frame (m, m/s)
    psi : heading (rad, ENU)
    ranges : ndarray (K,) scan ranges on ``angles`` (inf = no return)
    intruder_meta : ndarray (N, 3) id, source, track; intruders : ndarray (N, >= 4) rows x, y, vx, vy, radius,
        id, z, vz (``wire.INTRUDER_FIELDS``; without z, or z NaN, an intruder is co-altitude)
    own_z_m, own_vz_m_s : the own-ship's altitude and climb rate (odometry's frame)
    coasting : (N,) the intruders ``TrackMemory`` coasted: in play within the sensing range
    """
    det = detect(position[None], velocity[None], np.array([psi]), ranges[None], angles,
                 intruders[None, :, 0:2], intruders[None, :, 2:4], profile.sensing, profile.guidance)
    if coasting is not None and np.any(coasting):
        det = with_memory(det, np.asarray(coasting, dtype=bool)[None], profile.sensing)
    dz, dvz, _ = relative_altitude(intruders, own_z_m, own_vz_m_s)
    det = with_vertical(det, dz[None], dvz[None], profile.guidance)
    # static rows: the critical point first, then the nearest point of every obstacle
    beams = static_objects(ranges[None], angles)[0]
    rows = []
    critical = np.isfinite(det.static_range_m[0])
    if critical or len(beams):  # one describe_static for the critical point and every obstacle
        chosen = np.concatenate([det.static_beam[:1] if critical else np.zeros(0, dtype=int), beams])
        view = describe_static(position, velocity, psi, ranges, angles, chosen, profile.guidance)
        if critical:
            rows.append(static_rows(take_rows(view, slice(0, 1)), 0, int(det.static_side[0])))
        if len(beams):
            rows.append(static_rows(take_rows(view, slice(1 if critical else 0, None)), None, 0))
    rows.append(intruder_rows(det, intruder_meta, intruders[:, 0:2], intruders[:, 2:4], dz, dvz))
    return det, np.concatenate(rows)



def with_alerts(table: np.ndarray, state: alerting.AlertState, t_s: float, volumes: alerting.AlertVolumes,
                own_velocity: np.ndarray) -> tuple[np.ndarray, alerting.AlertState]:
    """The table with every intruder row's ``alert`` (``alerting.update``, keyed by its track, at
    time ``t_s``, with the rows' vertical geometry dz, dvz and the horizontal relative speed of
    ``own_velocity`` (2,) against each row's) and the new state; static rows keep 0."""
    table = np.array(table, dtype=float)
    it = table[:, F["kind"]] == INTRUDER
    rows = table[it]
    v_r = np.hypot(own_velocity[0] - rows[:, F["vx"]], own_velocity[1] - rows[:, F["vy"]])
    levels, state = alerting.update(state, rows[:, F["track"]].astype(np.int64), rows[:, F["d_c"]],
                                    rows[:, F["tau"]], rows[:, F["range"]], t_s, volumes,
                                    vertical=(v_r, rows[:, F["dz"]], rows[:, F["dvz"]]))
    table[it, F["alert"]] = levels
    return table, state


def top_alert(table: np.ndarray) -> tuple[int, int]:
    """(level, track) of the most severe intruder row (``alerting.most_severe``); (0, -1) if none."""
    it = np.asarray(table, dtype=float).reshape(-1, len(CONFLICT_FIELDS))
    it = it[it[:, F["kind"]] == INTRUDER]
    return alerting.most_severe(it[:, F["alert"]].astype(int), it[:, F["track"]].astype(np.int64), it[:, F["range"]])

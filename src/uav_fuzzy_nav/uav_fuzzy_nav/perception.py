"""Sensing model and the detection stage: field of regard, scan -> obstacle points, intruders in
view, conflict metrics and resolution per object, and the most critical object.

Batched: B vehicles/encounters, K scan beams, N intruders. A scan mirrors
``sensor_msgs/LaserScan``: beam angles are relative to the UAV heading (``base_link``),
ranges are metres with ``inf`` for no return within range.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, is_dataclass, replace

import numpy as np

from . import compiled
from . import conflict as cf
from .compiled.detection import detect_batch
from .profile import GuidanceConfig, SensingConfig


def take_rows(obj, index):
    """The same dataclass (Detection, StaticView, ConflictMetrics, ...) with every array indexed
    by ``index`` along its first axis (None stays None); nested dataclasses likewise."""
    if is_dataclass(obj):
        return type(obj)(**{f.name: take_rows(getattr(obj, f.name), index) for f in fields(obj)})
    return None if obj is None else np.asarray(obj)[index]


def scan_angles(sensing: SensingConfig) -> np.ndarray:
    """Beam angles relative to the heading, evenly over the field of regard: (K,)."""
    return np.linspace(-sensing.half_for_rad, sensing.half_for_rad, sensing.beams)


def in_field_of_regard(rel_bearing_rad: np.ndarray, range_m: np.ndarray, sensing: SensingConfig) -> np.ndarray:
    """True where an object is inside the 270 deg field of regard and the sensing range r_s."""
    return (np.abs(cf.wrap_angle(rel_bearing_rad)) <= sensing.half_for_rad + 1e-12) & (range_m <= sensing.range_m)


def scan_points(position: np.ndarray, psi: np.ndarray, angles: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """World-frame points of the beams (B, K, 2); NaN where a beam has no return."""
    a = psi[:, None] + angles[None, :]
    r = np.where(np.isfinite(ranges), ranges, np.nan)
    return position[:, None, :] + r[..., None] * np.stack([np.cos(a), np.sin(a)], axis=-1)


@dataclass(frozen=True)
class Detection:
    """Output of the detection + resolution stages for B vehicles (all arrays)."""

    static_range_m: np.ndarray        # (B,) range of the critical static point (inf if none)
    static_bearing_rad: np.ndarray    # (B,) its bearing relative to the heading
    static_side: np.ndarray           # (B,) cf.CW / cf.ACW: shorter way around its obstacle (0: tie)
    intruder_valid: np.ndarray        # (B, N) inside field of regard and range
    intruder_metrics: cf.ConflictMetrics  # arrays (B, N)
    intruder_resolution: cf.Resolution    # arrays (B, N)
    intruder_rel_bearing_rad: np.ndarray  # (B, N)
    intercept_rel_bearing_rad: np.ndarray  # (B, N) collision heading (eq. 4-6) minus heading
    intercept_distance_m: np.ndarray       # (B, N) s_u, UAV distance to the intercept point I (inf if none)
    static_beam: np.ndarray | None = None  # (B,) scan beam of the critical static point (None if not from a scan)


def critical_static_point(ranges: np.ndarray, angles: np.ndarray,
                          ahead_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The most critical static point of each scan (B, K) -> (range, bearing, beam index) per row.

    Rule: the nearest return ahead of the beam (|bearing| <= ``ahead_rad``, normally 90 deg);
    only if there is none, the nearest return behind the beam. An obstacle being left
    behind therefore never masks one ahead.
    """
    ahead = np.abs(angles) <= ahead_rad
    r_ahead = np.where(ahead[None, :], ranges, np.inf)
    r_behind = np.where(~ahead[None, :], ranges, np.inf)
    k_a = np.argmin(r_ahead, axis=1)
    k_b = np.argmin(r_behind, axis=1)
    rows = np.arange(len(ranges))
    use_a = np.isfinite(r_ahead[rows, k_a])
    k = np.where(use_a, k_a, k_b)
    rng = ranges[rows, k]
    return rng, np.where(np.isfinite(rng), angles[k], 0.0), k


def scan_runs(ranges: np.ndarray, angles: np.ndarray, jump_m: float = 0.5) -> np.ndarray:
    """Label each beam (B, K) with its obstacle: runs of adjacent returns without a range jump
    above ``jump_m`` plus three beam spacings of arc. 0 = no return; runs are numbered from 1."""
    hit = np.isfinite(ranges)
    step = np.abs(np.diff(angles))
    r_prev, r_next = ranges[:, :-1], ranges[:, 1:]
    with np.errstate(invalid="ignore"):
        jump = np.abs(r_next - r_prev) > jump_m + np.where(np.isfinite(r_prev), r_prev, 0.0) * step * 3.0
    brk = np.concatenate([np.ones((len(ranges), 1), bool), (hit[:, 1:] != hit[:, :-1]) | jump], axis=1)
    return np.where(hit, np.cumsum(brk & hit, axis=1), 0)


def stationary_points(ranges: np.ndarray, angles: np.ndarray, position: np.ndarray, psi: np.ndarray,
                      spacing_m: float, max_objects: int, corner_deg: float = 30.0) -> tuple[np.ndarray, np.ndarray]:
    """The static obstacles in a scan as stationary points: along each obstacle's returns
    (``scan_runs``) its two ends, its corners (the outline turning by more than ``corner_deg``
    between neighbouring beams) and one point per ``spacing_m`` of outline. (positions (B, M, 2)
    in the map frame, valid (B, M)); unused slots are not valid and lie at the vehicle.
    ``max_objects`` are kept, each obstacle's nearest return first, then the ends and corners,
    then the rest, each class nearest first: so that no obstacle in view is left out while there
    are slots. Points ``s`` apart on a straight outline let no path that keeps d from each come
    nearer the outline than sqrt(d^2 - s^2 / 4)."""
    B, K = ranges.shape
    runs = scan_runs(ranges, angles)
    pts = scan_points(position, psi, angles, ranges)  # (B, K, 2), NaN without a return
    same = (runs[:, 1:] == runs[:, :-1]) & (runs[:, 1:] > 0)  # beam k+1 continues beam k's run
    step = np.diff(np.nan_to_num(pts), axis=1)  # (B, K-1, 2)
    chord = np.where(same, np.linalg.norm(step, axis=-1), 0.0)
    s = np.concatenate([np.zeros((B, 1)), np.cumsum(chord, axis=1)], axis=1)  # outline length so far
    start = np.concatenate([np.ones((B, 1), bool), ~same], axis=1)
    s_run = s - np.maximum.accumulate(np.where(start, s, -np.inf), axis=1)  # along this run
    bucket = np.floor(s_run / spacing_m)
    end = np.concatenate([~same, np.ones((B, 1), bool)], axis=1)
    new_bucket = np.concatenate([np.ones((B, 1), bool), bucket[:, 1:] != bucket[:, :-1]], axis=1)
    # a corner: the chords before and after beam k (both in its run) differ by more than corner_deg
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = step / np.linalg.norm(step, axis=-1, keepdims=True)
    turn = np.einsum("bkc,bkc->bk", unit[:, :-1], unit[:, 1:])  # cos of the turn at beams 1..K-2
    corner = np.zeros((B, K), bool)
    corner[:, 1:-1] = same[:, :-1] & same[:, 1:] & (turn < np.cos(np.radians(corner_deg)))
    hit = runs > 0
    keep = hit & (start | end | new_bucket | corner)
    # each run's nearest return (a segmented minimum over the flattened runs)
    flat_r, flat_start = ranges.reshape(-1), start.reshape(-1)
    seg = np.flatnonzero(flat_start)
    seg_min = np.minimum.reduceat(np.where(np.isfinite(flat_r), flat_r, np.inf), seg)
    nearest = hit & (ranges == np.repeat(seg_min, np.diff(np.append(seg, flat_r.size))).reshape(B, K))
    keep |= nearest
    rank = np.where(nearest, 0.0, np.where(start | end | corner, 1.0, 2.0)) * 1e6 + np.nan_to_num(ranges, posinf=0.0)
    order = np.argsort(np.where(keep, rank, np.inf), axis=1, kind="stable")[:, :max_objects]
    rows = np.arange(B)[:, None]
    valid = keep[rows, order]
    p = np.where(valid[..., None], pts[rows, order], position[:, None, :])
    if p.shape[1] < max_objects:  # fewer beams than slots
        pad = max_objects - p.shape[1]
        p = np.concatenate([p, np.repeat(position[:, None, :], pad, axis=1)], axis=1)
        valid = np.concatenate([valid, np.zeros((B, pad), bool)], axis=1)
    return p, valid


def free_side(ranges: np.ndarray, angles: np.ndarray, k_crit: np.ndarray) -> np.ndarray:
    """Resolution direction for a static obstacle: the shorter way around it.

    The obstacle is the run of returns (``scan_runs``) that contains the critical beam
    ``k_crit``. Passing it on the left (acw, turn left) needs a heading change of about its
    left edge angle; on the right (cw) about minus its right edge angle; the smaller wins.
    Returns (B,) of cf.CW / cf.ACW, and 0 for an exact tie (the guidance then takes the side
    of the waypoint) or no return.
    """
    runs = scan_runs(ranges, angles)
    rows = np.arange(len(ranges))
    same = (runs == runs[rows, k_crit][:, None]) & (runs > 0)
    left = np.where(same, angles[None, :], -np.inf).max(axis=1)
    right = np.where(same, angles[None, :], np.inf).min(axis=1)
    any_hit = same.any(axis=1)
    tie = np.isclose(left, -right) | ~any_hit
    return np.where(tie, 0, np.where(left < -right, cf.ACW, cf.CW))


def static_objects(ranges: np.ndarray, angles: np.ndarray) -> list[np.ndarray]:
    """Nearest beam of each obstacle (scan run) per row: a list of index arrays, in beam order."""
    runs = scan_runs(ranges, angles)
    out = []
    for b in range(len(ranges)):
        idx = []
        for label in range(1, int(runs[b].max(initial=0)) + 1):
            beams = np.flatnonzero(runs[b] == label)
            idx.append(beams[np.argmin(ranges[b, beams])])
        out.append(np.array(idx, dtype=int))
    return out


def detect(position: np.ndarray, velocity: np.ndarray, psi: np.ndarray, ranges: np.ndarray,
           angles: np.ndarray, intruder_p: np.ndarray, intruder_v: np.ndarray,
           sensing: SensingConfig, guidance: GuidanceConfig) -> Detection:
    """Detection (eq. 1-10) and resolution geometry (eq. 11-13) for everything in view, by the
    compiled kernel ``compiled.detection`` (``detect_reference`` is the numpy original).

    Parameters
    ----------
    position, velocity : ndarray (B, 2)
    psi : ndarray (B,)
    ranges : ndarray (B, K) scan ranges (inf = no return); ``angles`` (K,) relative beams
    intruder_p, intruder_v : ndarray (B, N, 2) intruder states (all intruders; those outside
        the field of regard or range are masked out here)
    """
    if not compiled.AVAILABLE:  # pragma: no cover
        return detect_reference(position, velocity, psi, ranges, angles, intruder_p, intruder_v, sensing, guidance)
    f64 = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
    position, velocity, psi, ranges, angles = (f64(a) for a in (position, velocity, psi, ranges, angles))
    intruder_p, intruder_v = f64(intruder_p), f64(intruder_v)
    B, N = intruder_p.shape[:2]
    f = lambda: np.empty((B, N))  # noqa: E731
    b_ = lambda: np.empty((B, N), dtype=bool)  # noqa: E731
    s_range, s_bearing = np.empty(B), np.empty(B)
    s_side, s_beam = np.empty(B, dtype=np.int64), np.empty(B, dtype=np.int64)
    outs = (f(), f(), f(), f(), f(), f(), b_(), np.empty((B, N, 2)), f(), f(), b_(), b_(),
            np.empty((B, N), dtype=np.int64), f(), b_(), f(), f(), f())
    widen_p, widen_v = guidance.sum_widening
    detect_batch(position, velocity, psi, ranges, angles, intruder_p, intruder_v, sensing.half_for_rad,
                 float(sensing.range_m), float(guidance.d_m_m), float(widen_p), float(widen_v),
                 float(guidance.lookahead_s),
                 np.radians(guidance.track_angle_deg), cf.sense_code(guidance.resolution_sense), s_range,
                 s_bearing, s_side, s_beam, *outs)
    (rng, bearing, theta, d_c, d_p, tau, conflict, v_r, h_cw, h_acw, f_cw, f_acw, direction, heading, valid,
     rel, i_rel, s_u) = outs
    metrics = cf.ConflictMetrics(rng, bearing, theta, d_c, d_p, tau, conflict, v_r)
    res = cf.Resolution(h_cw, h_acw, f_cw, f_acw, direction, heading)
    return Detection(s_range, s_bearing, s_side, valid, metrics, res, rel, i_rel, s_u, s_beam)


def detect_reference(position: np.ndarray, velocity: np.ndarray, psi: np.ndarray, ranges: np.ndarray,
           angles: np.ndarray, intruder_p: np.ndarray, intruder_v: np.ndarray,
           sensing: SensingConfig, guidance: GuidanceConfig) -> Detection:
    """Detection (eq. 1-10) and resolution geometry (eq. 11-13) for everything in view: the
    readable numpy reference of ``detect`` (same arguments, same result)."""
    s_range, s_bearing, k_crit = critical_static_point(ranges, angles, np.radians(guidance.track_angle_deg))
    side = free_side(ranges, angles, k_crit)
    speed = np.linalg.norm(velocity, axis=-1)
    metrics = cf.conflict_metrics(position[:, None, :], velocity[:, None, :], intruder_p, intruder_v,
                                  guidance.d_m_m, guidance.lookahead_s, *guidance.sum_widening)
    rel = cf.wrap_angle(metrics.bearing_rad - psi[:, None])
    valid = in_field_of_regard(rel, metrics.range_m, sensing)
    d_m = cf.protected_distance(guidance.d_m_m, metrics.tau_s, guidance.lookahead_s, *guidance.sum_widening)
    res = cf.resolve(metrics, intruder_v, speed[:, None], psi[:, None], d_m, guidance.resolution_sense)
    psi_i, s_u, _ = cf.collision_heading(intruder_p - position[:, None, :], intruder_v, speed[:, None])
    return Detection(s_range, s_bearing, side, valid, metrics, res, rel, cf.wrap_angle(psi_i - psi[:, None]), s_u,
                     k_crit)


@dataclass(frozen=True)
class IntruderMemory:
    """Blind-sector memory of B vehicles for N intruders: when each was last in view (``t_s``,
    -inf never) and the position and velocity it had then (B, N, 2)."""

    t_s: np.ndarray
    p: np.ndarray
    v: np.ndarray

    @classmethod
    def start(cls, batch: int, intruders: int) -> "IntruderMemory":
        return cls(np.full((batch, intruders), -np.inf), np.zeros((batch, intruders, 2)), np.zeros((batch, intruders, 2)))


def remember(memory: IntruderMemory, t_s: float, in_view: np.ndarray, intruder_p: np.ndarray,
             intruder_v: np.ndarray, memory_s: float) -> tuple[IntruderMemory, np.ndarray, np.ndarray, np.ndarray]:
    """Blind-sector memory (``GuidanceConfig.intruder_memory_s``; ours, the paper's detection has
    none): an intruder in view now is remembered with its state; one out of view that was in view
    within ``memory_s`` is *coasted*, its position predicted on the velocity it was last seen with,
    p + v (t - t_seen). Returns (the new memory, the states to detect on (B, N, 2) each: the
    coasted ones where coasting, the given ones elsewhere, and ``coasting`` (B, N)). The caller
    keeps a coasted intruder in play only while its coasted range is within the sensing range
    (``with_memory``). The simulator's fused step mirrors both, operation for operation; the
    detector node keeps the same memory by track (``detection_rows.TrackMemory``)."""
    in_view = np.asarray(in_view, dtype=bool)
    t_seen = np.where(in_view, t_s, memory.t_s)
    p_seen = np.where(in_view[..., None], intruder_p, memory.p)
    v_seen = np.where(in_view[..., None], intruder_v, memory.v)
    coasting = ~in_view & (t_s - t_seen <= memory_s)
    with np.errstate(invalid="ignore", over="ignore"):  # never seen: t - t_seen = inf, not used
        coasted = p_seen + v_seen * (t_s - t_seen)[..., None]
    p = np.where(coasting[..., None], coasted, intruder_p)
    v = np.where(coasting[..., None], v_seen, intruder_v)
    return IntruderMemory(t_seen, p_seen, v_seen), p, v, coasting


def with_memory(det: Detection, coasting: np.ndarray, sensing: SensingConfig) -> Detection:
    """``det`` (detected on ``remember``'s states) with each coasted intruder in play while its
    coasted range is within the sensing range."""
    keep = np.asarray(coasting, dtype=bool) & (det.intruder_metrics.range_m <= sensing.range_m)
    return replace(det, intruder_valid=det.intruder_valid | keep)


def relative_altitude(intruders: np.ndarray, own_z_m: float, own_vz_m_s: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dz, dvz, unknown) of intruder rows (N, 8: ``wire.INTRUDER_FIELDS``; planar rows of 6
    columns have no altitude): intruder minus own altitude (m) and its rate (m/s). An unknown
    altitude (NaN, or no column) is read as co-altitude, dz = dvz = 0: the conservative reading."""
    intruders = np.asarray(intruders, dtype=float)
    n = len(intruders)
    z = intruders[:, 6] if intruders.ndim == 2 and intruders.shape[1] > 6 else np.full(n, np.nan)
    vz = intruders[:, 7] if intruders.ndim == 2 and intruders.shape[1] > 7 else np.zeros(n)
    unknown = ~np.isfinite(z)
    dz = np.where(unknown, 0.0, z - own_z_m)
    dvz = np.where(unknown | ~np.isfinite(vz), 0.0, vz - own_vz_m_s)
    return dz, dvz, unknown


def with_vertical(det: Detection, dz_m: np.ndarray, dvz_m_s: np.ndarray, guidance: GuidanceConfig) -> Detection:
    """``det`` with each intruder's eq. 10 conflict kept only where the vertical test holds too
    (``conflict.vertical_conflict`` with the guidance's h_m: the cylinder rule). dz, dvz (B, N)."""
    m = det.intruder_metrics
    d_m = cf.protected_distance(guidance.d_m_m, m.tau_s, guidance.lookahead_s, *guidance.sum_widening)
    vertical = cf.vertical_conflict(m.d_c_m, m.tau_s, np.linalg.norm(m.v_r, axis=-1), dz_m, dvz_m_s,
                                    d_m, guidance.h_m_m, guidance.lookahead_s)
    return replace(det, intruder_metrics=replace(m, conflict=m.conflict & vertical))


@dataclass(frozen=True)
class StaticView:
    """Conflict metrics (eq. 7-10) and resolution (eq. 11-13, v_a = 0) of chosen scan beams (one vehicle)."""

    beams: np.ndarray          # (M,) beam indices
    points: np.ndarray         # (M, 2) world points
    rel_bearing_rad: np.ndarray
    metrics: cf.ConflictMetrics
    resolution: cf.Resolution


def describe_static(position: np.ndarray, velocity: np.ndarray, psi: float, ranges: np.ndarray,
                    angles: np.ndarray, beams: np.ndarray, guidance: GuidanceConfig) -> StaticView:
    """Metrics of the static points at ``beams`` of one scan (K,), for reporting them one by one."""
    beams = np.asarray(beams, dtype=int)
    pts = scan_points(position[None], np.array([psi]), angles[beams], ranges[None, beams])[0]
    if not compiled.AVAILABLE:  # pragma: no cover
        return describe_static_reference(position, velocity, psi, pts, angles[beams], beams, guidance)
    # the intruder kernel of ``detect`` with zero velocities is exactly eq. 7-13 for static points
    # (measured by the scan: SUM's intruder uncertainties do not apply)
    det = detect(np.asarray(position, float)[None], np.asarray(velocity, float)[None], np.array([float(psi)]),
                 np.full((1, 1), np.inf), np.zeros(1), pts[None], np.zeros((1,) + pts.shape),
                 SensingConfig(), replace(guidance, sum_z=0.0))
    return StaticView(beams, pts, angles[beams], take_rows(det.intruder_metrics, 0),
                      take_rows(det.intruder_resolution, 0))


def describe_static_reference(position: np.ndarray, velocity: np.ndarray, psi: float, pts: np.ndarray,
                              rel_bearing: np.ndarray, beams: np.ndarray, guidance: GuidanceConfig) -> StaticView:
    """``describe_static`` in numpy (the reference), from the points already computed."""
    zeros = np.zeros_like(pts)
    m = cf.conflict_metrics(position[None], velocity[None], pts, zeros, guidance.d_m_m, guidance.lookahead_s)
    res = cf.resolve(m, zeros, np.full(len(beams), np.linalg.norm(velocity)), np.full(len(beams), psi), guidance.d_m_m)
    return StaticView(beams, pts, rel_bearing, m, res)

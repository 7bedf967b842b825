"""Kinematic bands (DAIDALUS-style): which headings and which speeds lose separation with an
intruder in view within the look-ahead, if the UAV manoeuvred onto them now.

Batched over B vehicles and N intruders; no ROS. The separation ``d_m`` and the look-ahead ``T``
are the guidance's (``d_m_m``, ``lookahead_s``), the limits and lags the vehicle's (Table 3),
the grids and the prediction step the profile's ``bands`` section (``BandsConfig``).

**The manoeuvre** (one per candidate). The UAV is flown forward from its present state
(position, heading psi_0, speed v_0, turn rate omega_0) by the discretisation of
``uav_fuzzy_sim.dynamics.step`` at the prediction step h (``time_step_s``, 0 = the vehicle's
dt): the turn rate follows the command through the first-order lag tau_theta (exact over h,
clipped to +-omega_max), the speed through tau_v with |dv| <= a_max h and v in [v_min, v_max],
the heading by the trapezoid of the turn rates, the position along the mid-step heading at
the mean speed. The commands, held over each step:

* turn rate ``u_k = clip((psi_target - psi_k - tau_theta omega_k) / h, -omega_max, omega_max)``,
  psi_k unwrapped. ``psi_k + tau_theta omega_k`` is where the heading would settle if the
  command went to 0 now (the lag's overshoot, omega tau_theta), and it moves by u h per step.
  So the UAV turns at the rate limit (the lag included, and the present turn rate omega_0 with
  it) until the settling heading reaches the target, the last step of the turn takes the
  fraction that lands it there (a deadbeat capture), then the command decays to 0 and the UAV
  flies straight on the target heading;
* speed ``v_cmd`` constant.

*Heading band* of candidate psi_c: ``psi_target = psi_0 + wrap(psi_c - psi_0)`` (the shorter
way round; exactly opposite, both ways round, and the candidate is the better of the two turns:
free if either clears, else the later loss, as DAIDALUS counts it) and ``v_cmd = v_0`` (clipped to the
limits, as the vehicle clips a command). *Speed band* of candidate v_c: ``psi_target = psi_0``
(hold the present heading, the present turn rate cancelled) and ``v_cmd = v_c``: the speed
approaches v_c through the lag and the acceleration limit.

**Conflict**: intruders fly straight at constant velocity; a candidate is in conflict when the
distance to any intruder in view falls below d_m at some t in [0, T], measured along the
straight chord the UAV flies over each step (the exact closest approach per step, so a loss
between samples is found). d_m is widened by ``continuous_margin`` (unless the profile's
``bands.continuous_margin`` is ``none``): the bound of how far the discrete prediction may stray
from the continuous-time vehicle, so that a candidate read free keeps d_m in continuous time
too (6 mm at Table 3's lag, 0.19 m with a lag near 0). With sensor uncertainty mitigation on (``GuidanceConfig.sum_z``),
d_m widens as the detector's eq. 10 does, d_m + z sigma_p + z sigma_v t, with t the chord's end
(``Manoeuvre.chord_separation``). ``time_to_los_s`` is the first such t (inf if none),
``min_separation_m`` the least distance over [0, T] (inf with nothing in view). The end point
(where the manoeuvre puts the UAV after ceil(T / h) steps) is returned for display (the fan).
An intruder out of view (``valid`` False: outside the 270 deg field of regard or the sensing
range, ``perception.Detection.intruder_valid``) is not considered. With altitude, a loss needs the
vertical half of the conflict rule too (``conflict.vertical_conflict``): the own-ship holds its
altitude through every candidate, so each intruder has one vertical window
(``conflict.vertical_window``, ``vertical_windows`` here) and only a horizontal loss inside it
counts, as does only the separation inside it (co-altitude: the window is all of time).

``compute_bands`` runs the compiled kernel ``compiled.bands``; ``compute_bands_reference`` is
the readable numpy original (the same result; tested).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import compiled
from . import conflict as cf
from .perception import in_field_of_regard
from .profile import Profile

HEADING, SPEED = 0, 1  # the two kinds of band


@dataclass(frozen=True)
class Bands:
    """Bands of B vehicles: per candidate, conflict, time of the first loss and end point."""

    headings_rad: np.ndarray            # (H,) candidate headings, world frame (ENU, from +x), [-pi, pi)
    heading_conflict: np.ndarray        # (B, H) bool
    heading_time_to_los_s: np.ndarray   # (B, H) first loss of separation (s), inf if none
    heading_min_separation_m: np.ndarray  # (B, H) least distance to an intruder in view within T (inf: none)
    heading_end_m: np.ndarray           # (B, H, 2) position at the end of the look-ahead
    speeds_m_s: np.ndarray              # (S,) candidate speeds over [v_min, v_max]
    speed_conflict: np.ndarray          # (B, S) bool
    speed_time_to_los_s: np.ndarray     # (B, S)
    speed_min_separation_m: np.ndarray  # (B, S)
    speed_end_m: np.ndarray             # (B, S, 2)
    #: (B,) the heading candidate exactly opposite the present heading is reached by the left
    #: (anticlockwise) turn: its results are that turn's (``opposite_candidate``; else the right's)
    opposite_left: np.ndarray | None = None


@dataclass(frozen=True)
class Manoeuvre:
    """The numbers of the manoeuvre model, from a profile (SI units)."""

    step_s: float          # h
    steps: int             # K = ceil(T / h)
    lookahead_s: float     # T
    d_m_m: float
    tau_theta_s: float
    omega_max_rad_s: float
    v_min_m_s: float
    v_max_m_s: float
    lag_theta: float       # 1 - exp(-h / tau_theta)
    lag_v: float           # 1 - exp(-h / tau_v)
    dv_max_m_s: float      # a_max h
    widen_p_m: float = 0.0    # SUM: z sigma_p (GuidanceConfig.sum_widening; 0: none)
    widen_v_m_s: float = 0.0  # SUM: z sigma_v
    margin_m: float = 0.0     # continuous_margin: what the discretisation may stray from continuous time

    @classmethod
    def of(cls, profile: Profile) -> "Manoeuvre":
        lim, g = profile.vehicle, profile.guidance
        h = profile.bands.time_step_s or lim.dt_s
        margin = continuous_margin(h, lim.tau_theta_s, lim.omega_max_rad_s, lim.v_max_m_s)
        return cls(h, max(1, math.ceil(g.lookahead_s / h - 1e-9)), g.lookahead_s, g.d_m_m, lim.tau_theta_s,
                   lim.omega_max_rad_s, lim.v_min_m_s, lim.v_max_m_s, 1.0 - math.exp(-h / lim.tau_theta_s),
                   1.0 - math.exp(-h / lim.tau_v_s), lim.a_max_m_s2 * h, *g.sum_widening,
                   margin if profile.bands.continuous_margin == "bound" else 0.0)

    def vector(self) -> np.ndarray:
        """As ``compiled.bands``' parameter vector."""
        from .compiled import bands as k
        p = np.zeros(k.N_PARAMS)
        p[[k.P_H, k.P_T, k.P_DM, k.P_TAU_TH, k.P_W_MAX, k.P_V_MIN, k.P_V_MAX, k.P_LAG_TH, k.P_LAG_V, k.P_DV_MAX,
           k.P_WIDEN_P, k.P_WIDEN_V]] = (
            self.step_s, self.lookahead_s, self.d_m_m + self.margin_m, self.tau_theta_s, self.omega_max_rad_s,
            self.v_min_m_s, self.v_max_m_s, self.lag_theta, self.lag_v, self.dv_max_m_s, self.widen_p_m,
            self.widen_v_m_s)
        return p

    def chord_separation(self, t_end_s: np.ndarray) -> np.ndarray:
        """The separation a chord ending at ``t_end_s`` must keep: d_m, widened by SUM as the
        detector widens eq. 10 (``conflict.protected_distance``) with the chord's end as the
        prediction time, so that the widening over the chord is never less than the uncertainty
        grown by then (conservative by at most z sigma_v h)."""
        return cf.protected_distance(self.d_m_m + self.margin_m, t_end_s, self.lookahead_s, self.widen_p_m,
                                     self.widen_v_m_s)


def continuous_margin(h_s: float, tau_theta_s: float, omega_max_rad_s: float, v_max_m_s: float) -> float:
    """How far (m) the manoeuvre flown at the prediction step h may stray from the same manoeuvre
    flown by the continuous-time vehicle (the lag exact, the heading the exact integral of the
    turn rate), a bound the bands add to d_m (``BandsConfig.continuous_margin``).

    Over one step the trapezoid heading misses the exact integral of the lagged turn rate by
    (omega - u) c, c = tau lambda - h (1 - lambda / 2), lambda = 1 - exp(-h / tau); the
    differences decay by (1 - lambda) per step, so a turn-rate change of at most 2 omega_max
    lags (or leads) the continuous heading by at most 2 omega_max |c| / lambda, the turn in
    time by delta = 2 |c| / lambda, and a path delayed by delta strays at most 2 v delta from
    the undelayed one. Add the chord's sagitta over a step at the rate limit, v h (omega_max h) / 8.
    Tau 0.3 s, h 0.05 s, v 2 m/s: 5.9 mm at 30 deg/s (5.6 at 5 deg/s); a lag near 0: 0.19 m (the half-step delay of the
    trapezoid). Measured against a 2 ms continuous-time flight: within this bound (tested)."""
    lam = 1.0 - math.exp(-h_s / tau_theta_s)
    c = tau_theta_s * lam - h_s * (1.0 - lam / 2.0)
    return 4.0 * v_max_m_s * abs(c) / lam + v_max_m_s * h_s * (omega_max_rad_s * h_s) / 8.0


def candidate_headings(profile: Profile) -> np.ndarray:
    """(H,) headings -pi + 2 pi k / H, H = round(360 / heading_resolution_deg)."""
    n = max(1, int(round(360.0 / profile.bands.heading_resolution_deg)))
    return -np.pi + 2.0 * np.pi * np.arange(n) / n


def candidate_speeds(profile: Profile) -> np.ndarray:
    """(S,) speeds evenly from v_min to v_max, spaced at most ``speed_resolution_m_s``."""
    lim = profile.vehicle
    span = lim.v_max_m_s - lim.v_min_m_s
    n = int(math.ceil(span / profile.bands.speed_resolution_m_s - 1e-9)) + 1
    return np.linspace(lim.v_min_m_s, lim.v_max_m_s, n)


def intruders_in_view(position: np.ndarray, psi: np.ndarray, intruder_p: np.ndarray, profile: Profile) -> np.ndarray:
    """(B, N) the intruders inside the field of regard and the sensing range (``Detection.intruder_valid``)."""
    rel = intruder_p - position[:, None, :]
    bearing = np.arctan2(rel[..., 1], rel[..., 0])
    return in_field_of_regard(cf.wrap_angle(bearing - psi[:, None]), np.hypot(rel[..., 0], rel[..., 1]),
                              profile.sensing)


#: a heading candidate this close to exactly opposite the present heading is flown both ways round
OPPOSITE_TOL_RAD = 1e-9


def opposite_candidate(psi: np.ndarray, headings: np.ndarray) -> np.ndarray:
    """(B,) the index of the heading candidate exactly opposite psi (within ``OPPOSITE_TOL_RAD``), -1 if none."""
    opp = np.abs(np.abs(cf.wrap_angle(headings[None, :] - psi[:, None])) - np.pi) <= OPPOSITE_TOL_RAD
    return np.where(opp.any(axis=1), np.argmax(opp, axis=1), -1)


def _targets(psi: np.ndarray, v: np.ndarray, headings: np.ndarray, speeds: np.ndarray, m: Manoeuvre):
    """Per candidate (B, H + S + 1): the unwrapped target heading and the speed command. The last
    column is the left turn to the candidate exactly opposite (``opposite_candidate``; the
    heading column turns right), flown so that the heading counts free if either turn clears."""
    B = len(psi)
    t_head = psi[:, None] + cf.wrap_angle(headings[None, :] - psi[:, None])
    j = opposite_candidate(psi, headings)
    rows = np.flatnonzero(j >= 0)
    t_head[rows, j[rows]] = psi[rows] - np.pi  # the right turn (wrap may land just below +pi: a left one)
    t_speed = np.repeat(psi[:, None], len(speeds), axis=1)
    v_head = np.repeat(np.clip(v, m.v_min_m_s, m.v_max_m_s)[:, None], len(headings), axis=1)
    v_speed = np.broadcast_to(speeds, (B, len(speeds)))
    return (np.concatenate([t_head, t_speed, (psi + np.pi)[:, None]], axis=1),
            np.concatenate([v_head, v_speed, v_head[:, :1]], axis=1))


def _split(headings, speeds, t_los, d_min, end, unknown, psi) -> Bands:
    """The (B, H + S + 1) results as Bands (the opposite candidate the better of its two turns);
    a row whose inputs are not all finite (``unknown``) is lost at once on every candidate
    (separation 0): a state that cannot be predicted never reads free."""
    H = len(headings)
    j = opposite_candidate(psi, headings)
    rows = np.flatnonzero(j >= 0)
    left = np.zeros(len(psi), dtype=bool)
    if rows.size:  # the left turn where it does better: free where the right turn is not, or a later loss
        left_better = t_los[rows, -1] > t_los[rows, j[rows]]
        take = rows[left_better]
        left[take] = True
        for a in (t_los, d_min, end):
            a[take, j[take]] = a[take, -1]
    t_los, d_min, end = t_los[:, :-1], d_min[:, :-1], end[:, :-1]
    bad = unknown[:, None] | np.isnan(t_los) | np.isnan(d_min)
    t_los, d_min = np.where(bad, 0.0, t_los), np.where(bad, 0.0, d_min)
    return Bands(headings, t_los[:, :H] < np.inf, t_los[:, :H], d_min[:, :H], end[:, :H], speeds,
                 t_los[:, H:] < np.inf, t_los[:, H:], d_min[:, H:], end[:, H:], left)


def _unknown(position, psi, v, omega, intruder_p, intruder_v, valid) -> np.ndarray:
    """(B,) rows with a non-finite own state or a non-finite intruder in view."""
    own = np.isfinite(position).all(axis=1) & np.isfinite(psi) & np.isfinite(v) & np.isfinite(omega)
    intr = np.isfinite(intruder_p).all(axis=2) & np.isfinite(intruder_v).all(axis=2)
    return ~own | (valid & ~intr).any(axis=1)


def vertical_windows(dz_m: np.ndarray, dvz_m_s: np.ndarray, profile: Profile) -> tuple[np.ndarray, np.ndarray]:
    """(t_in, t_out) of each intruder (dz, dvz: ``perception.relative_altitude``), the guidance's h_m."""
    return cf.vertical_window(dz_m, dvz_m_s, profile.guidance.h_m_m)


def _all_time(valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    shape = np.shape(valid)
    return np.full(shape, -np.inf), np.full(shape, np.inf)


def compute_bands(position: np.ndarray, psi: np.ndarray, v: np.ndarray, omega: np.ndarray,
                  intruder_p: np.ndarray, intruder_v: np.ndarray, valid: np.ndarray, profile: Profile,
                  vertical: tuple[np.ndarray, np.ndarray] | None = None) -> Bands:
    """Heading and speed bands of B vehicles (module docstring), by the compiled kernel.

    position (B, 2) m; psi (B,) rad (world frame); v (B,) m/s; omega (B,) rad/s; intruder_p,
    intruder_v (B, N, 2) m, m/s; valid (B, N) intruders in view; ``vertical`` (t_in, t_out) (B, N)
    each intruder's vertical window (``vertical_windows``; None: all co-altitude). A row with a
    non-finite input has every candidate in conflict at t = 0."""
    if not compiled.AVAILABLE:  # pragma: no cover
        return compute_bands_reference(position, psi, v, omega, intruder_p, intruder_v, valid, profile, vertical)
    v_in, v_out = _all_time(valid) if vertical is None else vertical
    from .compiled.bands import bands_batch
    m = Manoeuvre.of(profile)
    headings, speeds = candidate_headings(profile), candidate_speeds(profile)
    f64 = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
    psi, v, omega = f64(psi), f64(v), f64(omega)
    target, v_cmd = _targets(psi, v, headings, speeds, m)
    B, C = target.shape
    t_los, d_min, end = np.empty((B, C)), np.empty((B, C)), np.empty((B, C, 2))
    bands_batch(f64(position), psi, v, omega, f64(target), f64(v_cmd), f64(intruder_p), f64(intruder_v),
                np.ascontiguousarray(valid, dtype=bool), f64(np.broadcast_to(v_in, np.shape(valid))),
                f64(np.broadcast_to(v_out, np.shape(valid))), m.steps, m.vector(), t_los, d_min, end)
    return _split(headings, speeds, t_los, d_min, end,
                  _unknown(position, psi, v, omega, intruder_p, intruder_v, valid), psi)


def propagate(position: np.ndarray, psi: np.ndarray, v: np.ndarray, omega: np.ndarray, target: np.ndarray,
              v_cmd: np.ndarray, m: Manoeuvre) -> np.ndarray:
    """Positions (B, C, K + 1, 2) of the manoeuvres toward ``target`` (B, C, unwrapped headings)
    at ``v_cmd`` (B, C), in numpy (module docstring)."""
    B, C = target.shape
    x = np.repeat(position[:, None, 0], C, axis=1)
    y = np.repeat(position[:, None, 1], C, axis=1)
    phi = np.repeat(psi[:, None], C, axis=1)
    s = np.repeat(v[:, None], C, axis=1)
    w = np.repeat(omega[:, None], C, axis=1)
    v_c = np.clip(v_cmd, m.v_min_m_s, m.v_max_m_s)
    out = np.empty((B, C, m.steps + 1, 2))
    out[:, :, 0, 0], out[:, :, 0, 1] = x, y
    for k in range(m.steps):
        u = np.clip((target - phi - m.tau_theta_s * w) / m.step_s, -m.omega_max_rad_s, m.omega_max_rad_s)
        dv = np.clip((v_c - s) * m.lag_v, -m.dv_max_m_s, m.dv_max_m_s)
        s_new = np.clip(s + dv, m.v_min_m_s, m.v_max_m_s)
        w_new = np.clip(w + (u - w) * m.lag_theta, -m.omega_max_rad_s, m.omega_max_rad_s)
        phi_mid = phi + 0.25 * m.step_s * (w + w_new)
        phi = phi + 0.5 * m.step_s * (w + w_new)
        v_mid = 0.5 * (s + s_new)
        x = x + m.step_s * v_mid * np.cos(phi_mid)
        y = y + m.step_s * v_mid * np.sin(phi_mid)
        s, w = s_new, w_new
        out[:, :, k + 1, 0], out[:, :, k + 1, 1] = x, y
    return out


def first_loss(path: np.ndarray, intruder_p: np.ndarray, intruder_v: np.ndarray, valid: np.ndarray,
               m: Manoeuvre, vertical: tuple[np.ndarray, np.ndarray] | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """(B, C) first time the distance to an intruder in view falls below d_m within [0, T] (and
    its vertical window) along the chords of ``path`` (B, C, K + 1, 2), inf if never; and (B, C)
    the least distance within [0, T] and the window, inf with nothing in view (numpy)."""
    K = path.shape[2] - 1
    t = m.step_s * np.arange(K)                                                   # segment starts (K,)
    v_in, v_out = _all_time(valid) if vertical is None else (np.broadcast_to(a, np.shape(valid)) for a in vertical)
    v_in, v_out = np.asarray(v_in, float)[:, None, :, None], np.asarray(v_out, float)[:, None, :, None]
    windowed = np.isfinite(v_in) | np.isfinite(v_out)                              # (B, 1, N, 1)
    q = intruder_p[:, None, :, None, :] + intruder_v[:, None, :, None, :] * t[:, None]  # (B, 1, N, K, 2)
    r = path[:, :, None, :-1, :] - q                                              # (B, C, N, K, 2)
    w = (path[:, :, None, 1:, :] - path[:, :, None, :-1, :]) / m.step_s - intruder_v[:, None, :, None, :]
    d_k = m.chord_separation(t + m.step_s)                                        # (K,) SUM-widened d_m
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # non-finite rows: _unknown
        c = np.sum(r * r, -1) - d_k ** 2
        a = np.sum(w * w, -1)
        b = np.sum(r * w, -1)
        disc = b * b - a * c
        s = c / (-b + np.sqrt(np.maximum(disc, 0.0)))  # the entry root, cancellation-free
        s_end = np.minimum(m.step_s, m.lookahead_s - t)
        lo_v, hi_v = np.maximum(v_in - t, 0.0), np.minimum(v_out - t, s_end)  # the chord's share of the window
        seen = valid[:, None, :, None] & (lo_v <= hi_v)
        s_cpa = np.where(a > 0.0, np.minimum(np.maximum(-b / a, lo_v), hi_v), lo_v)  # closest approach on the chord
        cpa = r + w * s_cpa[..., None]
        d2 = np.where(seen, np.sum(cpa * cpa, -1), np.inf)
        entry = np.where(c < 0.0, 0.0, np.where((b < 0.0) & (disc > 0.0) & (s <= m.step_s), s, np.inf))
        s_out = np.where(a > 0.0, (-b + np.sqrt(np.maximum(disc, 0.0))) / np.where(a > 0.0, a, 1.0), np.inf)
        e = np.maximum(entry, v_in - t)
        entry = np.where(windowed & (entry < np.inf),
                         np.where((e <= np.minimum(s_out, v_out - t)) & (e <= m.step_s), e, np.inf), entry)
    t_los = t + entry
    t_los = np.where(seen & (t_los <= m.lookahead_s), t_los, np.inf)
    if not t_los.shape[2]:
        return np.full(path.shape[:2], np.inf), np.full(path.shape[:2], np.inf)
    return t_los.min(axis=(2, 3)), np.sqrt(d2.min(axis=(2, 3)))


def compute_bands_reference(position: np.ndarray, psi: np.ndarray, v: np.ndarray, omega: np.ndarray,
                            intruder_p: np.ndarray, intruder_v: np.ndarray, valid: np.ndarray,
                            profile: Profile, vertical: tuple[np.ndarray, np.ndarray] | None = None) -> Bands:
    """``compute_bands`` in numpy: propagate every candidate, then the chord-by-chord loss test."""
    m = Manoeuvre.of(profile)
    headings, speeds = candidate_headings(profile), candidate_speeds(profile)
    position, psi, v, omega = (np.asarray(a, dtype=float) for a in (position, psi, v, omega))
    target, v_cmd = _targets(psi, v, headings, speeds, m)
    path = propagate(position, psi, v, omega, target, v_cmd, m)
    t_los, d_min = first_loss(path, np.asarray(intruder_p, float), np.asarray(intruder_v, float),
                              np.asarray(valid, bool), m, vertical)
    return _split(headings, speeds, t_los, d_min, path[:, :, -1, :].copy(),
                  _unknown(position, psi, v, omega, intruder_p, intruder_v, np.asarray(valid, bool)), psi)


def contiguous_bands(values: np.ndarray, conflict: np.ndarray, circular: bool = False
                     ) -> list[tuple[float, float, bool]]:
    """One row of bands (H,) or (S,) as runs of equal ``conflict``: [(lo, hi, conflict)], lo and
    hi the first and last candidate of the run, in candidate order. ``circular`` (headings): a
    run through the end of the grid continues at its start; it is returned last, with lo > hi
    (it crosses +-pi)."""
    values, conflict = np.asarray(values, dtype=float), np.asarray(conflict, dtype=bool)
    if not len(values):
        return []
    cuts = np.flatnonzero(conflict[1:] != conflict[:-1]) + 1
    starts, ends = np.concatenate([[0], cuts]), np.concatenate([cuts, [len(values)]]) - 1
    runs = [(float(values[s]), float(values[e]), bool(conflict[s])) for s, e in zip(starts, ends)]
    if circular and len(runs) > 1 and runs[0][2] == runs[-1][2]:
        first, last = runs.pop(0), runs.pop()
        runs.append((last[0], first[1], first[2]))
    return runs


#: how ``choose`` picks a candidate when none is free: the one whose loss of separation comes
#: latest, or the one with the largest minimum separation (DAIDALUS's recovery idea)
FALLBACKS = ("latest_loss", "max_separation")


@dataclass(frozen=True)
class Choice:
    """A resolution read off the bands, per vehicle (B,)."""

    heading_rad: np.ndarray     # the heading to steer onto
    heading_free: np.ndarray    # bool: it is conflict-free (else: the fallback's pick)
    speed_m_s: np.ndarray       # a free speed nearest the present one, else the fallback's pick
    speed_free: np.ndarray      # bool


def choose(b: Bands, reference_heading: np.ndarray, v: np.ndarray, fallback: str = "latest_loss") -> Choice:
    """The conflict-free candidate heading nearest ``reference_heading`` (B,); with none free,
    by ``fallback``: the heading whose loss comes latest, or the one with the largest minimum
    separation (of equals, the nearest). Speeds likewise, nearest ``v``. Ties go to the earlier
    candidate of the grid."""
    if fallback not in FALLBACKS:
        raise ValueError(f"fallback must be one of {', '.join(FALLBACKS)}, got {fallback!r}")

    def pick(values, conflict, t_los, d_min, ref, circular):
        delta = values[None, :] - ref[:, None]
        dist = np.abs(cf.wrap_angle(delta) if circular else delta)
        free = ~conflict
        any_free = free.any(axis=1)
        nearest_free = np.argmin(np.where(free, dist, np.inf), axis=1)
        score = t_los if fallback == "latest_loss" else d_min
        best = np.max(score, axis=1, keepdims=True)
        best_near = np.argmin(np.where(score == best, dist, np.inf), axis=1)
        return values[np.where(any_free, nearest_free, best_near)], any_free
    h, h_free = pick(b.headings_rad, b.heading_conflict, b.heading_time_to_los_s, b.heading_min_separation_m,
                     np.asarray(reference_heading), True)
    s, s_free = pick(b.speeds_m_s, b.speed_conflict, b.speed_time_to_los_s, b.speed_min_separation_m,
                     np.asarray(v), False)
    return Choice(h, h_free, s, s_free)

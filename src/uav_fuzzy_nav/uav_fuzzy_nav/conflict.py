"""Collision kinematics, conflict detection and resolution geometry (paper sections 2.3-2.5).

Every function works on numpy arrays with any leading shape (obstacles, intruders,
encounters); vectors have a trailing axis of 2 (x east, y north; ENU, REP 103).
Angles are radians here, positive anticlockwise; headings are measured from +x.

Sign convention for the resolution direction (eq. 11). The paper measures angles
clockwise (aviation); in ENU the same geometry reads

* ``cw``  : theta_m = theta_s - theta_d, the relative velocity is rotated clockwise off the
  sightline, the intruder passes on the UAV's left, the UAV deviates to the right;
* ``acw`` : theta_m = theta_s + theta_d, rotated anticlockwise, the UAV deviates to the left.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_EPS = 1e-9
CW, ACW = -1, +1  # sign of the rotation of v_r off the sightline; also the sign of the turn


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def heading_vector(psi: np.ndarray | float) -> np.ndarray:
    """Unit tangent t = (cos psi, sin psi), shape (..., 2)."""
    psi = np.asarray(psi, dtype=float)
    return np.stack([np.cos(psi), np.sin(psi)], axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def range_vector(p_u: np.ndarray, p_a: np.ndarray) -> np.ndarray:
    """Sightline range vector r = r_a - r_u (eq. 1), from the UAV to the obstacle."""
    return np.asarray(p_a, dtype=float) - np.asarray(p_u, dtype=float)


def sightline_rates(r: np.ndarray, v_u: np.ndarray, v_a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Range rate and sightline rate from eq. 2: r_dot t_s + r theta_s_dot n_s = v_a t_a - v_u t_u.

    Returns
    -------
    r_dot : ndarray
        d|r|/dt, m/s (negative while closing).
    theta_s_dot : ndarray
        Sightline turn rate, rad/s (0 where r = 0).
    """
    rel = np.asarray(v_a, dtype=float) - np.asarray(v_u, dtype=float)
    rng = np.linalg.norm(r, axis=-1)
    safe = np.maximum(rng, _EPS)
    t_s = r / safe[..., None]
    r_dot = _dot(rel, t_s)
    theta_s_dot = np.where(rng > _EPS, _cross(t_s, rel) / safe, 0.0)
    return r_dot, theta_s_dot


def relative_velocity(v_u: np.ndarray, v_a: np.ndarray) -> np.ndarray:
    """Relative velocity of the UAV with respect to the obstacle, v_r = v_u - v_a (eq. 3)."""
    return np.asarray(v_u, dtype=float) - np.asarray(v_a, dtype=float)


def speed_ratio(v_u: np.ndarray, v_a: np.ndarray) -> np.ndarray:
    """gamma = v_u / v_a = s_u / s_a (eq. 5); +inf for a static obstacle (v_a = 0)."""
    v_u, v_a = np.asarray(v_u, dtype=float), np.asarray(v_a, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(v_a > _EPS, v_u / np.maximum(v_a, _EPS), np.inf)


def law_of_cosines_ratio(cos_angle: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roots x of x^2 + 2 cos(angle) x - (gamma^2 - 1) = 0 (eq. 6 and eq. 13).

    Returns the two roots (larger first) and whether each is a positive real number,
    i.e. a feasible side ratio r/s_a (eq. 6) or d_r/s_a (eq. 13). For gamma = inf
    (static obstacle) the ratio is infinite and feasible.
    """
    c = np.asarray(cos_angle, dtype=float)
    g = np.asarray(gamma, dtype=float)
    finite = np.isfinite(g)
    gf = np.where(finite, g, 1.0)
    disc = c * c + gf * gf - 1.0
    sq = np.sqrt(np.maximum(disc, 0.0))
    hi, lo = -c + sq, -c - sq
    real = disc >= 0.0
    ok_hi = (real & (hi > _EPS)) | ~finite
    ok_lo = real & (lo > _EPS) & finite
    return np.where(finite, hi, np.inf), np.where(finite, lo, np.inf), ok_hi, ok_lo


def collision_heading(r: np.ndarray, v_a: np.ndarray, speed_u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """UAV heading that closes the intercept triangle AIU: matching condition (eq. 4) with the
    kinematic condition (eq. 6).

    t_u = (1/gamma) ((r/s_a) t_s + t_a), where r/s_a solves eq. 6 with theta_as the angle
    between t_a and t_s. Returns the heading (rad), the UAV's distance to the intercept point
    I, s_u = gamma s_a = gamma r / (r/s_a) (m), and whether an intercept exists. For a static
    obstacle the collision heading is the sightline itself and s_u = r.
    """
    r = np.asarray(r, dtype=float)
    v_a = np.asarray(v_a, dtype=float)
    rng = np.maximum(np.linalg.norm(r, axis=-1), _EPS)
    t_s = r / rng[..., None]
    va = np.linalg.norm(v_a, axis=-1)
    t_a = v_a / np.maximum(va, _EPS)[..., None]
    gamma = speed_ratio(speed_u, va)
    x_hi, _, ok_hi, _ = law_of_cosines_ratio(_dot(t_a, t_s), gamma)
    static = ~np.isfinite(gamma)
    g = np.where(static, 1.0, gamma)
    x = np.where(static, 0.0, x_hi)
    t_u = np.where(static[..., None], t_s, (x[..., None] * t_s + t_a) / g[..., None])
    with np.errstate(divide="ignore", invalid="ignore"):
        s_u = np.where(static, rng, g * rng / np.where(x > _EPS, x, np.nan))
    s_u = np.where(ok_hi & np.isfinite(s_u), s_u, np.inf)
    return np.arctan2(t_u[..., 1], t_u[..., 0]), s_u, ok_hi


@dataclass(frozen=True)
class ConflictMetrics:
    """Conflict metrics of section 2.4 for N obstacles (arrays of shape (...,))."""

    range_m: np.ndarray       # |r|
    bearing_rad: np.ndarray   # sightline angle theta_s, world frame
    theta_rad: np.ndarray     # angle from the sightline to v_r (signed)
    d_c_m: np.ndarray         # closest distance of approach, eq. 7 (>= 0)
    d_p_m: np.ndarray         # distance to the closest point of approach along v_r, eq. 8
    tau_s: np.ndarray         # time to closest point of approach, eq. 9 (inf if v_r = 0)
    conflict: np.ndarray      # eq. 10
    v_r: np.ndarray           # relative velocity (..., 2), eq. 3


def sightline_angle(r: np.ndarray, v_r: np.ndarray) -> np.ndarray:
    """theta: signed angle from the sightline r to the relative velocity v_r (0 if v_r = 0)."""
    return np.arctan2(_cross(r, v_r), _dot(r, v_r))


def closest_approach_distance(range_m: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """d_c = r sin(theta) (eq. 7), taken as a magnitude."""
    return np.abs(range_m * np.sin(theta))


def closest_approach_along(range_m: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """d_p = r cos(theta) (eq. 8): positive while approaching, negative when diverging."""
    return range_m * np.cos(theta)


def time_to_closest_approach(d_p: np.ndarray, v_r_norm: np.ndarray) -> np.ndarray:
    """tau = d_p / |v_r| (eq. 9); +inf where the relative velocity is zero."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(v_r_norm > _EPS, d_p / np.maximum(v_r_norm, _EPS), np.inf)


def in_conflict(d_c: np.ndarray, tau: np.ndarray, d_m: np.ndarray | float, lookahead_s: float) -> np.ndarray:
    """Conflict test of eq. 10: d_c < d_m and tau in [0, T)."""
    return (d_c < d_m) & (tau >= 0.0) & (tau < lookahead_s)


def protected_distance(d_m: float, tau: np.ndarray, lookahead_s: float, widen_p_m: float = 0.0,
                       widen_v_m_s: float = 0.0) -> np.ndarray:
    """Sensor uncertainty mitigation (SUM; our addition, in the spirit of DAIDALUS's): the
    separation of eq. 10 and eq. 11 for each intruder, d_m + z sigma_p + z sigma_v clip(tau, 0, T).

    An intruder's position known to sigma_p per axis moves its predicted miss d_c by about
    sigma_p; its velocity known to sigma_v moves the miss by sigma_v t after t seconds, so by
    sigma_v tau at the closest approach (tau clipped to the look-ahead: a CPA behind or beyond
    it is judged at its end). ``widen_p_m``, ``widen_v_m_s`` are z sigma_p and z sigma_v
    (``GuidanceConfig.sum_widening``); both 0 give d_m, the paper's test exactly."""
    tau = np.asarray(tau, dtype=float)
    return d_m + widen_p_m + widen_v_m_s * np.clip(tau, 0.0, lookahead_s)


# --- the vertical half of the conflict test (our addition: the paper is planar) ------------------
#
# eq. 10 is a horizontal test. With altitude, a conflict needs both dimensions at once, as in
# DAIDALUS's conflict-detection cylinder (Munoz et al., "DAIDALUS: Detect and Avoid Alerting
# Logic for Unmanned Systems", DASC 2015; CD3D in its sources): the intruder is predicted inside
# the horizontal disc of radius D *and* within H vertically at some common time t in [0, T].
# Both motions are straight lines (the CPA model of eq. 1-9), so each dimension gives one time
# interval and the test is that the two intervals overlap inside [0, T]. With every altitude
# equal (dz = dvz = 0) the vertical interval is all of time and the test is eq. 10 exactly.


def horizontal_window(d_c: np.ndarray, tau: np.ndarray, v_r_norm: np.ndarray, d_m: np.ndarray | float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """[t_in, t_out]: the times the horizontal range is below ``d_m`` on the straight-line CPA
    model, tau -/+ sqrt(d_m^2 - d_c^2) / |v_r| (eq. 7-9). Empty (t_in = +inf > t_out = -inf)
    where d_c >= d_m; all of time where there is no relative motion and the range is below d_m."""
    d_c, tau, v = (np.asarray(a, dtype=float) for a in (d_c, tau, v_r_norm))
    d_m = np.asarray(d_m, dtype=float)
    inside = d_c < d_m
    moving = v > _EPS
    with np.errstate(invalid="ignore", divide="ignore"):
        half = np.sqrt(np.maximum(d_m * d_m - d_c * d_c, 0.0)) / np.where(moving, v, 1.0)
        t_in = np.where(inside, np.where(moving, tau - half, -np.inf), np.inf)
        t_out = np.where(inside, np.where(moving, tau + half, np.inf), -np.inf)
    return t_in, t_out


def vertical_window(dz_m: np.ndarray, dvz_m_s: np.ndarray, h_m: float) -> tuple[np.ndarray, np.ndarray]:
    """[t_in, t_out]: the times |dz + dvz t| < ``h_m`` (dz = intruder minus own altitude, dvz its
    rate). All of time for level flight within h_m; empty (+inf, -inf) for level flight beyond it."""
    dz, dvz = np.asarray(dz_m, dtype=float), np.asarray(dvz_m_s, dtype=float)
    level = np.abs(dvz) <= _EPS
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(level, 1.0, dvz)
        a, b = (-h_m - dz) / rate, (h_m - dz) / rate
        within = np.abs(dz) < h_m
        t_in = np.where(level, np.where(within, -np.inf, np.inf), np.minimum(a, b))
        t_out = np.where(level, np.where(within, np.inf, -np.inf), np.maximum(a, b))
    return t_in, t_out


def windows_overlap(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray],
                    lookahead_s: np.ndarray | float) -> np.ndarray:
    """True where the intervals ``a`` and ``b`` share a time in [0, T] (NaN: never)."""
    lo = np.maximum(np.maximum(a[0], b[0]), 0.0)
    hi = np.minimum(np.minimum(a[1], b[1]), lookahead_s)
    return lo <= hi


def vertical_conflict(d_c: np.ndarray, tau: np.ndarray, v_r_norm: np.ndarray, dz_m: np.ndarray,
                      dvz_m_s: np.ndarray, d_m: np.ndarray | float, h_m: float,
                      lookahead_s: np.ndarray | float) -> np.ndarray:
    """The vertical half of the 3-D conflict: within eq. 10's horizontal conflict interval, cut to
    [0, T], the vertical separation is below ``h_m`` (the cylinder rule above). True wherever
    dz = dvz = 0 and eq. 10 holds, so a planar encounter is decided by eq. 10 alone."""
    return windows_overlap(horizontal_window(d_c, tau, v_r_norm, d_m), vertical_window(dz_m, dvz_m_s, h_m),
                           lookahead_s)


def conflict_metrics(p_u: np.ndarray, v_u: np.ndarray, p_a: np.ndarray, v_a: np.ndarray,
                     d_m: float, lookahead_s: float, widen_p_m: float = 0.0,
                     widen_v_m_s: float = 0.0) -> ConflictMetrics:
    """Eq. 1-10 for every obstacle at once.

    Parameters
    ----------
    p_u, v_u : ndarray (..., 2)
        UAV position (m) and velocity (m/s), broadcast against the obstacles.
    p_a, v_a : ndarray (..., 2)
        Obstacle positions and velocities (zero for static points).
    d_m : float
        Minimum separation used by the conflict test, m.
    lookahead_s : float
        Look-ahead time T, s.
    widen_p_m, widen_v_m_s : float
        SUM's widening of d_m per intruder (``protected_distance``); 0 = none.

    Zero relative velocity gives theta = 0, d_c = r, d_p = r cos 0 = r but tau = inf, so it is
    never a conflict by eq. 10 (a loss of separation is reported separately by callers).
    """
    r = range_vector(p_u, p_a)
    v_r = relative_velocity(v_u, v_a)
    rng = np.linalg.norm(r, axis=-1)
    theta = sightline_angle(r, v_r)
    d_c = closest_approach_distance(rng, theta)
    d_p = closest_approach_along(rng, theta)
    tau = time_to_closest_approach(d_p, np.linalg.norm(v_r, axis=-1))
    return ConflictMetrics(
        range_m=rng, bearing_rad=np.arctan2(r[..., 1], r[..., 0]), theta_rad=theta,
        d_c_m=d_c, d_p_m=d_p, tau_s=tau, v_r=v_r,
        conflict=in_conflict(d_c, tau, protected_distance(d_m, tau, lookahead_s, widen_p_m, widen_v_m_s), lookahead_s),
    )


def resolution_angle(theta_s: np.ndarray, range_m: np.ndarray, d_m: np.ndarray | float, direction: int) -> np.ndarray:
    """Required direction of the relative velocity, theta_m = theta_s -/+ theta_d (eq. 11, ENU).

    theta_d = asin(d_m / r) is the half-angle of the cone of the d_m circle seen from the
    UAV (90 deg once inside it). ``direction`` is CW (-1) or ACW (+1).
    """
    theta_d = np.arcsin(np.clip(d_m / np.maximum(range_m, _EPS), 0.0, 1.0))
    return theta_s + direction * theta_d


@dataclass(frozen=True)
class Resolution:
    """Resolution geometry of section 2.5 for N obstacles."""

    heading_cw_rad: np.ndarray
    heading_acw_rad: np.ndarray
    feasible_cw: np.ndarray
    feasible_acw: np.ndarray
    direction: np.ndarray  # chosen: CW (-1), ACW (+1), or 0 when neither is feasible
    heading_rad: np.ndarray  # heading of the chosen solution (current heading if none)


def resolution_heading(theta_m: np.ndarray, v_a: np.ndarray, speed_u: np.ndarray,
                       psi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """UAV heading that puts v_r along theta_m: matching condition eq. 12 with kinematic
    condition eq. 13, t_u = (1/gamma) ((d_r/s_a) t_m + t_a).

    For gamma < 1 eq. 13 may have two positive roots; the heading nearer ``psi`` is taken.
    For a static obstacle (v_a = 0) t_u = t_m. Returns (heading, feasible).
    """
    v_a = np.asarray(v_a, dtype=float)
    va = np.linalg.norm(v_a, axis=-1)
    t_a = v_a / np.maximum(va, _EPS)[..., None]
    t_m = heading_vector(theta_m)
    gamma = speed_ratio(speed_u, va)
    x_hi, x_lo, ok_hi, ok_lo = law_of_cosines_ratio(_dot(t_a, t_m), gamma)
    static = ~np.isfinite(gamma)
    g = np.where(static, 1.0, gamma)[..., None]

    def heading(x: np.ndarray) -> np.ndarray:
        t_u = np.where(static[..., None], t_m, (np.where(static, 0.0, x)[..., None] * t_m + t_a) / g)
        return np.arctan2(t_u[..., 1], t_u[..., 0])

    h_hi, h_lo = heading(x_hi), heading(x_lo)
    use_lo = ok_lo & (~ok_hi | (np.abs(wrap_angle(h_lo - psi)) < np.abs(wrap_angle(h_hi - psi))))
    return np.where(use_lo, h_lo, h_hi), ok_hi | ok_lo


def resolve(metrics: ConflictMetrics, v_a: np.ndarray, speed_u: np.ndarray, psi: np.ndarray,
            d_m: np.ndarray | float, sense: str = "smaller_turn") -> Resolution:
    """Both resolution solutions (eq. 11-13), their feasibility, and the chosen direction.
    ``d_m``: eq. 11's separation, one for all or per obstacle (SUM's ``protected_distance``).

    Rule (``sense``, see ``sense_code``): by default ``smaller_turn`` takes, of the feasible
    solutions, the one needing the smaller heading change from the current heading ``psi``,
    ties to ``cw``; with v_u < v_a only the solution that passes behind the intruder is
    feasible, with v_u > v_a both are and the smaller turn wins. ``right`` and ``miss_side``
    are the reciprocity rules for equipped pairs.
    """
    out = {}
    for name, sign in (("cw", CW), ("acw", ACW)):
        theta_m = resolution_angle(metrics.bearing_rad, metrics.range_m, d_m, sign)
        out[name] = resolution_heading(theta_m, v_a, speed_u, psi)
    (h_cw, f_cw), (h_acw, f_acw) = out["cw"], out["acw"]
    turn_cw = np.abs(wrap_angle(h_cw - psi))
    turn_acw = np.abs(wrap_angle(h_acw - psi))
    code = sense_code(sense)
    if code == 0:
        prefer_cw = turn_cw <= turn_acw
    elif code == 1:
        prefer_cw = np.ones_like(f_cw)
    elif code == 2:
        prefer_cw = miss_side_is_cw(metrics)
    else:
        prefer_cw = shared_sense_is_cw(metrics, v_a, d_m)
    pick_cw = f_cw & (~f_acw | prefer_cw)
    pick_acw = f_acw & ~pick_cw
    direction = np.where(pick_cw, CW, np.where(pick_acw, ACW, 0))
    heading = np.where(pick_cw, h_cw, np.where(pick_acw, h_acw, psi))
    return Resolution(h_cw, h_acw, f_cw, f_acw, direction, heading)


#: how the resolution sense is chosen (``resolve``, ``sense_code``): the reciprocity rule
RESOLUTION_SENSES = ("smaller_turn", "right", "miss_side", "cooperative")
#: ``miss_side``, ``cooperative``: a predicted miss below this (m) is a tie (exactly on a collision course), which
#: goes to cw; two UAVs compute the same miss to far better than this
MISS_TIE_M = 1e-3


def miss_side_is_cw(metrics: ConflictMetrics) -> np.ndarray:
    """``miss_side``: the side the relative velocity already passes on (theta < 0: cw), cw on a
    collision course (``MISS_TIE_M``): the same for both UAVs of a pair."""
    return (metrics.d_c_m < MISS_TIE_M) | (metrics.theta_rad < 0.0)


def shared_sense_is_cw(metrics: ConflictMetrics, v_a: np.ndarray, d_m: float) -> np.ndarray:
    """``cooperative``'s choice, the same for both UAVs of a pair (each sees both velocities): the
    sense the other UAV is held to if it can take only one (eq. 12-13 for it against us: a
    slower UAV can only pass behind; its cw is our cw), else ``miss_side_is_cw``."""
    v_u = metrics.v_r + np.asarray(v_a, dtype=float)  # eq. 3 read backwards: our velocity
    s_a = np.linalg.norm(v_a, axis=-1)
    psi_a = np.arctan2(np.asarray(v_a)[..., 1], np.asarray(v_a)[..., 0])
    back = metrics.bearing_rad + np.pi  # the sightline seen from the other UAV
    _, g_cw = resolution_heading(resolution_angle(back, metrics.range_m, d_m, CW), v_u, s_a, psi_a)
    _, g_acw = resolution_heading(resolution_angle(back, metrics.range_m, d_m, ACW), v_u, s_a, psi_a)
    held = (s_a > _EPS) & (g_cw != g_acw)
    return np.where(held, g_cw, miss_side_is_cw(metrics))


def sense_code(sense: str) -> int:
    """The rule choosing between the two resolution senses of eq. 11-13 (0, 1, 2 in the kernels):

    * ``smaller_turn`` (0): the solution needing the smaller heading change from the present
      heading, ties to cw;
    * ``right`` (1): cw (deviate right, as the rules of the air ask) whenever it is feasible;
    * ``miss_side`` (2): the sense that widens the miss the encounter already has: cw when the
      relative velocity v_r lies clockwise of the sightline (theta < 0), acw when anticlockwise,
      cw on a collision course (|d_c| < ``MISS_TIE_M``);
    * ``cooperative`` (3): the sense the other UAV is held to when it can take only one (a
      slower UAV can only pass behind; ``shared_sense_is_cw``), else ``miss_side``'s;

    in every rule the other sense only where the preferred one is infeasible for this UAV.

    Why ``right``, ``miss_side`` and ``cooperative`` cannot mirror into a dance between two equipped UAVs: cw
    rotates v_r clockwise off the sightline (eq. 11). For the other UAV both the sightline and
    v_r are negated, so its theta is the same angle and *its* cw rotates the same v_r the same
    way: both UAVs taking cw (``right``), or both taking the sense both compute from the same
    pair of velocities (``miss_side``, ``cooperative``), share one deviation; mixed senses would
    cancel. They can still differ where one UAV is held to the other sense (``right``,
    ``miss_side``) or, with ``cooperative``, only where each is held to a different one. ``smaller_turn`` compares
    each UAV's own heading changes, which differ when speeds or headings differ, so two UAVs can
    pick opposite senses (measured: the four- and eight-UAV swaps collide with it)."""
    if sense not in RESOLUTION_SENSES:
        raise ValueError(f"resolution sense must be one of {', '.join(RESOLUTION_SENSES)}, got {sense!r}")
    return RESOLUTION_SENSES.index(sense)


def direction_name(direction: int) -> str:
    """'cw', 'acw' or 'none'."""
    return {CW: "cw", ACW: "acw"}.get(int(direction), "none")

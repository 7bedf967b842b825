"""Guidance: the inverse-dynamics cruise controller U_I, the cascaded OAFLC -> PTFLC fuzzy
controller U_F, the switching of eq. 14 and the mode machine (paper sections 2.6, 3).

Batched over B vehicles/encounters; pure functions plus one class that holds the two
compiled fuzzy systems (built once) and the profile.

Modes (``MODE_NAMES``):

* ``CRUISE`` (eta = 1): no obstacle within the safety boundary (compromising distance) and
  no intruder in conflict: U = U_I toward the active waypoint.
* ``AVOID`` (eta < 1): the critical object is a static obstacle ahead of the beam
  (|theta_o| <= 90 deg) inside the boundary, or an intruder in conflict (eq. 10): U_F = OAFLC.
* ``TRACK`` (eta < 1): the critical static obstacle has passed the beam (|theta_o| > 90 deg):
  U_F = PTFLC, steering back to the waypoint while the obstacle is left behind.
* ``FAILSAFE``: reserved for stale data (the ROS controller; not entered by the core loop).

eta (eq. 14): 0 inside the safety boundary, rising linearly to 1 over ``eta_band_m`` beyond
it, so that U is continuous when an obstacle enters or leaves the boundary; 0 while an
intruder is in conflict.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import compiled
from . import conflict as cf
from . import manoeuvre as mv
from .compiled.cascade import cascade_batch
from .fuzzy import FuzzySystem
from .fuzzy.engine import make_scratch
from .perception import Detection
from .profile import Profile

CRUISE, AVOID, TRACK, FAILSAFE = 0, 1, 2, 3
MODE_NAMES = ("CRUISE", "AVOID", "TRACK", "FAILSAFE")
NONE, STATIC, INTRUDER = 0, 1, 2
_T_RESPONSE_OMEGA_S = 0.15  # U_I: desired response time of the turn-rate loop
_T_RESPONSE_V_S = 1.0       # U_I: desired response time of the speed loop


@dataclass(frozen=True)
class GuidanceState:
    """Memory of the cascade between steps: mode (B,), latched direction per intruder (B, N),
    latched side around the static obstacle of the current engagement (B,)."""

    mode: np.ndarray
    direction: np.ndarray
    static_direction: np.ndarray

    @classmethod
    def start(cls, batch: int, intruders: int) -> "GuidanceState":
        return cls(np.full(batch, CRUISE), np.zeros((batch, intruders), dtype=int), np.zeros(batch, dtype=int))


@dataclass(frozen=True)
class Command:
    """One control step's output for B vehicles (SI units)."""

    v_m_s: np.ndarray
    omega_rad_s: np.ndarray
    mode: np.ndarray
    eta: np.ndarray
    critical_kind: np.ndarray   # NONE, STATIC or INTRUDER
    critical_index: np.ndarray  # intruder index (-1 otherwise)
    direction: np.ndarray       # cf.CW / cf.ACW of the engaged intruder, or turn side for static


def inverse_dynamics_cruise(position: np.ndarray, psi: np.ndarray, v: np.ndarray, omega: np.ndarray,
                            waypoint: np.ndarray, final: np.ndarray, profile: Profile) -> tuple[np.ndarray, np.ndarray]:
    """U_I: the inverse-dynamics cruise controller to the active waypoint (section 2.6).

    The desired turn rate is ``heading_gain * heading error``; the command inverts the
    first-order turn-rate lag, omega_c = omega + (tau_theta / t_r)(omega_d - omega), so the
    vehicle reaches omega_d in about t_r instead of tau_theta. Speed likewise inverts the
    speed lag toward the cruise speed, slowing to v_min near the final waypoint.
    """
    g, lim = profile.guidance, profile.vehicle
    delta = waypoint - position
    e = cf.wrap_angle(np.arctan2(delta[..., 1], delta[..., 0]) - psi)
    omega_d = np.clip(g.heading_gain_1_s * e, -lim.omega_max_rad_s, lim.omega_max_rad_s)
    omega_c = omega + (lim.tau_theta_s / _T_RESPONSE_OMEGA_S) * (omega_d - omega)
    dist = np.linalg.norm(delta, axis=-1)
    v_d = np.full_like(dist, g.cruise_speed_m_s)
    if g.approach_slowdown_m > 0:
        ramp = lim.v_min_m_s + (g.cruise_speed_m_s - lim.v_min_m_s) * np.clip(dist / g.approach_slowdown_m, 0, 1)
        v_d = np.where(final, ramp, v_d)
    v_c = v + (lim.tau_v_s / _T_RESPONSE_V_S) * (v_d - v)
    return (np.clip(v_c, lim.v_min_m_s, lim.v_max_m_s),
            np.clip(omega_c, -lim.omega_max_rad_s, lim.omega_max_rad_s))


def switching_eta(d_o: np.ndarray, safety_boundary_m: float, band_m: float) -> np.ndarray:
    """eta of eq. 14 for a static obstacle at distance d_o: 0 inside the boundary, 1 beyond
    boundary + band, linear between (1 where there is no obstacle, d_o = inf)."""
    if band_m <= 0:
        return np.where(d_o > safety_boundary_m, 1.0, 0.0)
    return np.clip((d_o - safety_boundary_m) / band_m, 0.0, 1.0)


def blend(eta: np.ndarray, u_i: np.ndarray, u_f: np.ndarray) -> np.ndarray:
    """Eq. 14: U = eta U_I + (1 - eta) U_F."""
    return eta * u_i + (1.0 - eta) * u_f


def eq20_error_angle(theta_o_deg: np.ndarray) -> np.ndarray:
    """Eq. 20: theta_e = (90 deg - |theta_o|) sign(theta_o), degrees."""
    return (90.0 - np.abs(theta_o_deg)) * np.sign(theta_o_deg)


def intercept_obstacle(intercept_rel_rad: np.ndarray, intercept_distance_m: np.ndarray, range_m: np.ndarray,
                       direction: np.ndarray, tie_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """OAFLC inputs (d_o in m, theta_o1 in deg) for an intruder in conflict.

    The intruder is presented as a virtual static obstacle at the intercept point I of the
    intercept triangle AIU (eq. 4-6): distance s_u (or the range where no intercept
    exists) and the bearing of the collision heading, so that a collision course reads as
    an obstacle dead ahead. Its side is set by the resolution direction of eq. 11-13: the
    obstacle is shown on the side opposite to ``direction`` (CW -1 / ACW +1), at least
    ``tie_deg`` off the nose, so the OAFLC turns the chosen way.
    """
    d_o = np.where(np.isfinite(intercept_distance_m), np.minimum(intercept_distance_m, range_m), range_m)
    theta = np.degrees(np.abs(intercept_rel_rad))
    return d_o, -direction * np.maximum(theta, tie_deg)


def resolution_or_turn_away(heading_cw: np.ndarray, heading_acw: np.ndarray, feasible_cw: np.ndarray,
                            feasible_acw: np.ndarray, direction: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """The eq. 11-13 heading of ``direction`` (cf.CW / cf.ACW) where feasible, else 90 deg off the
    current heading to that side (cw = right = heading decreasing in ENU)."""
    heading = np.where(direction == cf.CW, heading_cw, heading_acw)
    feasible = np.where(direction == cf.CW, feasible_cw, feasible_acw)
    return np.where(feasible, heading, psi + direction * (np.pi / 2))


class CascadeController:
    """The paper's autopilot: U_I, OAFLC and PTFLC in cascade, eq. 14. Built once, stepped often."""

    name = "fuzzy"  # its variants (fuzzy_tuned, fuzzy_manoeuvre) are the same stage under other guidance

    def __init__(self, oaflc: FuzzySystem, ptflc: FuzzySystem, profile: Profile):
        self.oaflc, self.ptflc, self.profile = oaflc, ptflc, profile
        lim = profile.vehicle
        # Map the fuzzy outputs (Table 3 units: m/s, deg/s) onto this vehicle's limits: the
        # centroids of the extreme terms (exactly the Table 3 limits) map to the limits.
        self._maps = {}
        for name, fis in (("oaflc", oaflc), ("ptflc", ptflc)):
            v_lo, v_hi = _extreme_centroids(fis, "v")
            _, w_hi = _extreme_centroids(fis, "omega")
            self._maps[name] = (v_lo, v_hi, np.radians(lim.omega_max_deg_s) / w_hi)
        self._kernel = None  # the compiled step, where both systems have compiled tables
        tables = [getattr(f, "tables", None) for f in (oaflc, ptflc)]
        if compiled.AVAILABLE and all(t is not None for t in tables):
            self._kernel = (self.kernel_params(), tables[0], make_scratch(tables[0]), tables[1],
                            make_scratch(tables[1]))

    def kernel_params(self) -> np.ndarray:
        """The profile, the release rule and the fuzzy output maps as ``compiled.cascade``'s vector."""
        from .compiled import cascade as k
        g, lim = self.profile.guidance, self.profile.vehicle
        p = np.zeros(k.N_PARAMS)
        p[[k.P_V_MIN, k.P_V_MAX, k.P_W_MAX, k.P_TAU_V, k.P_TAU_TH]] = (
            lim.v_min_m_s, lim.v_max_m_s, lim.omega_max_rad_s, lim.tau_v_s, lim.tau_theta_s)
        p[[k.P_HEADING_GAIN, k.P_CRUISE_SPEED, k.P_SLOWDOWN, k.P_RELEASE_DM, k.P_LOOKAHEAD, k.P_INTRUDER_RADIUS]] = (
            g.heading_gain_1_s, g.cruise_speed_m_s, g.approach_slowdown_m, g.release_factor * g.d_m_m, g.lookahead_s,
            g.intruder_radius_m)
        p[[k.P_SB, k.P_BAND, k.P_TIE, k.P_SIDE_HOLD, k.P_TRACK, k.P_HYST, k.P_RANGE]] = (
            g.safety_boundary_m, g.eta_band_m, g.tie_break_angle_deg, g.side_hold_deg, g.track_angle_deg,
            g.track_hysteresis_deg, self.profile.sensing.range_m)
        p[k.P_HEADING_MODE] = {"virtual_obstacle": 0.0, "heading": k.HEADING,
                               "manoeuvre": k.MANOEUVRE}[g.intruder_resolution]
        p[k.P_RELEASE_CLEAR] = 1.0 if g.release_rule == "clear_path" else 0.0
        p[k.P_PLAN0:] = mv.plan_vector(self.profile)
        p[k.P_RES_GAIN] = g.intruder_heading_gain
        p[[k.P_OA_VLO, k.P_OA_VHI, k.P_OA_WS]] = self._maps["oaflc"]
        p[[k.P_PT_VLO, k.P_PT_VHI, k.P_PT_WS]] = self._maps["ptflc"]
        p[[k.P_T_W, k.P_T_V]] = _T_RESPONSE_OMEGA_S, _T_RESPONSE_V_S
        return p

    @property
    def compiled(self) -> bool:
        """Whether ``step`` runs the compiled kernel (both fuzzy systems compiled, numba present)."""
        return self._kernel is not None

    @property
    def kernel(self) -> tuple | None:
        """(parameter vector, OAFLC tables, scratch, PTFLC tables, scratch) for the fused kernels, or None."""
        return self._kernel

    def observe_scan(self, ranges: np.ndarray | None) -> None:
        """The cascade reads the scan through ``detect`` only: nothing to keep."""

    @classmethod
    def from_config(cls, profile: Profile, oaflc: str = "oaflc", ptflc: str = "ptflc") -> "CascadeController":
        return cls(FuzzySystem.load(oaflc), FuzzySystem.load(ptflc), profile)

    def warm_up(self) -> None:
        """Run every stage once on synthetic inputs (a wall ahead, then an intruder head-on, then
        open air) so that compiled code is loaded before the first real control period; the
        nodes call this at start-up. Results are discarded; no state is kept."""
        from .perception import detect, scan_angles
        prof = self.profile
        angles = scan_angles(prof.sensing)
        wall = np.where(np.abs(angles) < 0.5, 0.5 * prof.sensing.range_m, np.inf)[None]
        for ranges in (wall, np.full_like(wall, np.inf)):
            det = detect(np.zeros((1, 2)), np.array([[1.0, 0.0]]), np.zeros(1), ranges, angles,
                         np.array([[[5.0, 0.0]]]), np.array([[[-1.0, 0.0]]]), prof.sensing, prof.guidance)
            self.step(det, np.zeros((1, 2)), np.zeros(1), np.ones(1), np.zeros(1), np.array([[20.0, 0.0]]),
                      np.zeros(1, dtype=bool), GuidanceState.start(1, 1))
        for fis in (self.oaflc, self.ptflc):
            fis(**{v.name: 0.5 * sum(v.universe) for v in fis.definition.inputs})

    def _fuzzy(self, name: str, out: dict) -> tuple[np.ndarray, np.ndarray]:
        v_lo, v_hi, w_scale = self._maps[name]
        lim = self.profile.vehicle
        v = lim.v_min_m_s + (np.asarray(out["v"]) - v_lo) / (v_hi - v_lo) * (lim.v_max_m_s - lim.v_min_m_s)
        return v, np.asarray(out["omega"]) * w_scale  # deg/s of the FIS -> rad/s of this vehicle

    def step(self, det: Detection, position: np.ndarray, psi: np.ndarray, v: np.ndarray, omega: np.ndarray,
             waypoint: np.ndarray, final: np.ndarray, state: GuidanceState) -> tuple[Command, GuidanceState]:
        """One control step for B vehicles (``step_reference``'s rule), by the compiled kernel
        ``compiled.cascade`` when available; inputs that are not finite go to the reference,
        which raises the fuzzy engine's ValueError naming them."""
        if self._kernel is None:
            return self.step_reference(det, position, psi, v, omega, waypoint, final, state)
        f64 = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        position, psi, v, omega, waypoint = (f64(a) for a in (position, psi, v, omega, waypoint))
        m, res = det.intruder_metrics, det.intruder_resolution
        if not (np.isfinite(position).all() and np.isfinite(psi).all() and np.isfinite(v).all()
                and np.isfinite(omega).all() and np.isfinite(waypoint).all()) or any(
                np.isnan(a).any() for a in (det.static_range_m, det.static_bearing_rad, m.range_m, m.d_c_m, m.tau_s,
                                            det.intruder_rel_bearing_rad, det.intercept_rel_bearing_rad,
                                            det.intercept_distance_m, res.heading_cw_rad, res.heading_acw_rad,
                                            m.v_r)):
            # (e.g. a vehicle at zero speed has no intercept heading): the reference names it
            return self.step_reference(det, position, psi, v, omega, waypoint, final, state)
        B, N = det.intruder_valid.shape
        i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
        b_ = lambda a: np.ascontiguousarray(a, dtype=bool)  # noqa: E731
        v_c, w_c, eta = np.empty(B), np.empty(B), np.empty(B)
        mode, kind, index, direction, keep = (np.empty(B, dtype=np.int64) for _ in range(5))
        dir_out = np.empty((B, N), dtype=np.int64)
        prm, oa, oa_work, pt, pt_work = self._kernel
        cascade_batch(position, psi, v, omega, waypoint, b_(np.broadcast_to(final, (B,))),
                      f64(det.static_range_m), f64(det.static_bearing_rad), i64(det.static_side), b_(det.intruder_valid),
                      f64(m.range_m), f64(m.d_c_m), f64(m.tau_s), b_(m.conflict), i64(res.direction),
                      f64(res.heading_cw_rad), f64(res.heading_acw_rad), b_(res.feasible_cw), b_(res.feasible_acw),
                      f64(det.intruder_rel_bearing_rad), f64(det.intercept_rel_bearing_rad),
                      f64(det.intercept_distance_m), f64(m.v_r), i64(state.mode), i64(state.direction),
                      i64(state.static_direction), prm, oa, oa_work, pt, pt_work,
                      v_c, w_c, mode, eta, kind, index, direction, keep, dir_out)
        cmd = Command(v_m_s=v_c, omega_rad_s=w_c, mode=mode, eta=eta, critical_kind=kind, critical_index=index,
                      direction=direction)
        return cmd, GuidanceState(mode=mode, direction=dir_out, static_direction=keep)

    def step_reference(self, det: Detection, position: np.ndarray, psi: np.ndarray, v: np.ndarray,
                       omega: np.ndarray, waypoint: np.ndarray, final: np.ndarray,
                       state: GuidanceState) -> tuple[Command, GuidanceState]:
        """One control step for B vehicles in numpy (the readable reference): choose the critical
        object, run the cascade, blend.

        Critical object rule: the nearer of (a) the critical static point (see
        ``perception.critical_static_point``) if within the safety boundary plus the eta band,
        and (b) the nearest intruder in conflict (eq. 10) inside the field of regard, its
        distance taken as range minus ``intruder_radius_m``.
        """
        g, lim = self.profile.guidance, self.profile.vehicle
        B = len(psi)
        m = det.intruder_metrics
        eng = self._engage_intruders(det, position, psi, v, omega, waypoint, state)
        k, d_int, direction = eng.k, eng.d_int, eng.direction
        has_int = np.isfinite(d_int)
        # --- static obstacle
        d_s, th_s = det.static_range_m, det.static_bearing_rad
        has_static = d_s <= g.safety_boundary_m + g.eta_band_m
        use_int = has_int & (~has_static | (d_int <= d_s))
        use_static = has_static & ~use_int
        # --- fuzzy inputs for every row (rows not using a stage get harmless in-universe values)
        if direction.shape[1]:
            rows = np.arange(B)
            dir_k = direction[rows, k]
            d_virtual, th_virtual = intercept_obstacle(det.intercept_rel_bearing_rad[rows, k],
                                                       det.intercept_distance_m[rows, k], m.range_m[rows, k],
                                                       dir_k, g.tie_break_angle_deg)
        else:
            dir_k, d_virtual, th_virtual = np.zeros(B, dtype=int), np.full(B, np.inf), np.full(B, 90.0)
        th_s_deg = np.degrees(th_s)
        wp_delta = waypoint - position
        th_w = np.degrees(cf.wrap_angle(np.arctan2(wp_delta[..., 1], wp_delta[..., 0]) - psi))
        s_dir, th_static = self._static_side(det, th_s_deg, th_w, use_static, state)
        d_o = np.where(use_int, np.minimum(d_virtual, self.profile.sensing.range_m),
                       np.where(use_static, d_s, self.profile.sensing.range_m))
        th_o1 = np.where(use_int, th_virtual, np.where(use_static, th_static, 90.0))
        v_oa, w_oa = self._fuzzy("oaflc", self.oaflc(d_o=np.maximum(d_o, 0.0), theta_o1=th_o1))
        v_pt, w_pt = self._fuzzy("ptflc", self.ptflc(theta_w=th_w, theta_o2=np.abs(th_s_deg)))
        # Hand-over OAFLC -> PTFLC once the obstacle passes the beam (section 3.2); back to the
        # OAFLC only when it comes track_hysteresis_deg ahead of the beam again (no chatter).
        threshold = np.where(state.mode == TRACK, g.track_angle_deg - g.track_hysteresis_deg, g.track_angle_deg)
        behind = np.abs(th_s_deg) > threshold
        track = use_static & behind
        # The resolution geometry (eq. 12-13) holds the UAV speed fixed (gamma = v_u / v_a):
        # while resolving an intruder the speed is held and only the OAFLC turn is used.
        v_f = np.where(track, v_pt, np.where(use_int, v, v_oa))
        w_f = np.where(track, w_pt, w_oa)
        side_k = dir_k
        if g.intruder_resolution in ("heading", "manoeuvre") and direction.shape[1]:
            v_res, w_res, side_k = self._intruder_turn(det, position, psi, v, omega, waypoint, eng, dir_k, use_int)
            v_f, w_f = np.where(use_int, v_res, v_f), np.where(use_int, w_res, w_f)
        # --- eq. 14
        eta = np.where(use_int, 0.0, np.where(use_static, switching_eta(d_s, g.safety_boundary_m, g.eta_band_m), 1.0))
        v_i, w_i = inverse_dynamics_cruise(position, psi, v, omega, waypoint, final, self.profile)
        v_c = np.clip(blend(eta, v_i, v_f), lim.v_min_m_s, lim.v_max_m_s)
        w_c = np.clip(blend(eta, w_i, w_f), -lim.omega_max_rad_s, lim.omega_max_rad_s)
        mode = np.where(eta >= 1.0, CRUISE, np.where(track, TRACK, AVOID))
        kind = np.where(use_int, INTRUDER, np.where(use_static & (eta < 1.0), STATIC, NONE))
        cmd = Command(
            v_m_s=v_c, omega_rad_s=w_c, mode=mode, eta=eta, critical_kind=kind,
            critical_index=np.where(use_int, k, -1),
            direction=np.where(use_int, side_k, np.where(kind == STATIC, s_dir, 0)),
        )
        keep = np.where(mode == CRUISE, 0, np.where(use_static, s_dir, state.static_direction))
        return cmd, GuidanceState(mode=mode, direction=direction, static_direction=keep)

    def _engage_intruders(self, det: Detection, position, psi, v, omega, waypoint,
                          state: GuidanceState) -> "_Engagement":
        """Intruders: engage on conflict (eq. 10), latch the resolution direction until released
        (``release_factor`` of d_m, or with ``clear_path`` until the way back to the waypoint is
        free); the nearest engaged intruder, its distance less ``intruder_radius_m``."""
        g = self.profile.guidance
        B = len(psi)
        m, res = det.intruder_metrics, det.intruder_resolution
        latched = state.direction != 0
        holding = latched & (m.d_c_m < g.release_factor * g.d_m_m) & (m.tau_s >= 0) & (m.tau_s < g.lookahead_s)
        ip = iv = None
        if g.intruder_resolution == "manoeuvre" or g.release_rule == "clear_path":
            if not np.isfinite(m.v_r[det.intruder_valid]).all():
                raise ValueError("intruder relative velocity v_r is not finite: the manoeuvre resolution cannot "
                                 "predict that intruder")
            ip, iv = mv.intruder_states(position, psi, v, det.intruder_valid, m.range_m,
                                        det.intruder_rel_bearing_rad, m.v_r)
        if g.release_rule == "clear_path" and holding.shape[1]:
            # hold until the way back to the waypoint is free (manoeuvre.path_clear_reference)
            ask = latched & ~holding & det.intruder_valid
            r = np.flatnonzero(ask.any(axis=1))  # only where the latch alone would release
            clear = np.ones(B, dtype=bool)
            if r.size:
                clear[r] = mv.path_clear_reference(position[r], psi[r], v[r], omega[r], waypoint[r],
                                                   det.intruder_valid[r], ip[r], iv[r], self.profile)
            holding = holding | (ask & ~clear[:, None])
        engaged = det.intruder_valid & (m.conflict | holding)
        fallback = np.where(det.intruder_rel_bearing_rad > 0, cf.CW, cf.ACW)  # turn away if neither feasible
        fresh = np.where(res.direction != 0, res.direction, fallback)
        direction = np.where(engaged, np.where(latched, state.direction, fresh), 0)
        d_i = np.where(engaged, m.range_m - g.intruder_radius_m, np.inf)
        if d_i.shape[1]:
            k = np.argmin(d_i, axis=1)
            d_int = d_i[np.arange(B), k]
        else:
            k, d_int = np.zeros(B, dtype=int), np.full(B, np.inf)
        return _Engagement(direction=direction, k=k, d_int=d_int, ip=ip, iv=iv)

    def _static_side(self, det: Detection, th_s_deg, th_w, use_static, state: GuidanceState):
        """The side a static obstacle is passed on, and the bearing presented to the OAFLC.

        Table 1 has no zero column: an obstacle within +-tie of dead ahead has no dominant side
        (the paper's left-right confusion). There the side is the one latched for this
        engagement, first chosen as the shorter way around (perception.free_side), and the
        obstacle is presented at |theta_o1| = tie on the side opposite to it. Outside the tie
        zone the measured side is used and becomes the latched one."""
        g = self.profile.guidance
        decisive = np.abs(th_s_deg) >= max(g.tie_break_angle_deg, g.side_hold_deg)
        measured = np.where(th_s_deg > 0, cf.CW, cf.ACW)  # obstacle on the left -> pass it turning right
        side = np.where(det.static_side != 0, det.static_side, np.where(th_w >= 0, cf.ACW, cf.CW))  # tie: waypoint side
        s_dir = np.where(state.static_direction != 0, state.static_direction, side)
        s_dir = np.where(use_static, np.where(decisive, measured, s_dir), 0)
        th_static = np.where(decisive, th_s_deg, -s_dir * np.maximum(np.abs(th_s_deg), g.tie_break_angle_deg))
        return s_dir, th_static

    def _intruder_turn(self, det: Detection, position, psi, v, omega, waypoint, eng: "_Engagement", dir_k,
                       use_int):
        """The tuned resolutions (``intruder_resolution`` heading or manoeuvre): the speed, turn
        and side to fly for the served intruder, the turn by the PTFLC onto the resolution heading."""
        g = self.profile.guidance
        B = len(psi)
        v_res = v
        if g.intruder_resolution == "manoeuvre":
            # the candidate manoeuvre taken (manoeuvre.py): its heading, and its speed
            off, v_res = np.zeros(B), v.astype(float).copy()
            r = np.flatnonzero(use_int)  # planned only where an intruder is served
            if r.size:
                off[r], v_res[r], _ = mv.plan_reference(position[r], psi[r], v[r], omega[r], waypoint[r],
                                                        det.intruder_valid[r], eng.ip[r], eng.iv[r], dir_k[r],
                                                        self.profile)
            psi_res = psi + off
            side_k = np.where(off > 0, cf.ACW, np.where(off < 0, cf.CW, dir_k))
        else:
            # Tuned variant: the PTFLC (obstacle far behind: its strongest turning row) steers onto
            # the eq. 11-13 heading of the chosen direction; when that solution is infeasible it
            # steers 90 deg off the current heading to that side (a turn at the limit).
            res, rows, k = det.intruder_resolution, np.arange(B), eng.k
            psi_res = resolution_or_turn_away(res.heading_cw_rad[rows, k], res.heading_acw_rad[rows, k],
                                              res.feasible_cw[rows, k], res.feasible_acw[rows, k], dir_k, psi)
            side_k = dir_k
        th_res = np.clip(g.intruder_heading_gain * np.degrees(cf.wrap_angle(psi_res - psi)), -180.0, 180.0)
        _, w_res = self._fuzzy("ptflc", self.ptflc(theta_w=th_res, theta_o2=np.full(B, 180.0)))
        return v_res, w_res, side_k


@dataclass(frozen=True)
class _Engagement:
    """The intruders engaged this step (``_engage_intruders``): the latched directions (B, N), the
    nearest engaged one and its distance (B,), and, for the planning rules, the intruders' states."""
    direction: np.ndarray
    k: np.ndarray
    d_int: np.ndarray
    ip: np.ndarray | None
    iv: np.ndarray | None


def _extreme_centroids(fis: FuzzySystem, output: str) -> tuple[float, float]:
    """Centroids of the first and last term of an output alone (the reachable extremes)."""
    var = fis.definition.variable(output)
    grid = np.linspace(*var.universe, fis.definition.resolution)
    vals = []
    for _, mf in (var.terms[0], var.terms[-1]):
        mu = mf(grid)
        vals.append(float(np.sum(grid * mu) / np.sum(mu)))
    return vals[0], vals[1]

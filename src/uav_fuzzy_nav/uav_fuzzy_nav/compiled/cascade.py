"""The cascade of ``guidance.CascadeController.step`` for one vehicle, compiled: critical object,
OAFLC (Table 1) / PTFLC (Table 2), U_I, eq. 14 and the mode machine, in the same operations and
order as the numpy reference. A fuzzy system is evaluated only where its output is used (the
reference evaluates both for every row and multiplies the unused one by zero)."""
from __future__ import annotations

import math

import numpy as np

from ..fuzzy.engine import infer_row
from . import kernel
from .detection import ACW, CW, wrap
from .manoeuvre import N_PLAN, intruder_states, path_clear, plan_row

CRUISE, AVOID, TRACK = 0, 1, 2  # guidance.CRUISE, AVOID, TRACK
NONE, STATIC, INTRUDER = 0, 1, 2
RAD2DEG = 180.0 / math.pi

# indices into the parameter vector built by ``guidance.CascadeController`` (``_kernel_params``)
(P_V_MIN, P_V_MAX, P_W_MAX, P_TAU_V, P_TAU_TH, P_HEADING_GAIN, P_CRUISE_SPEED, P_SLOWDOWN, P_RELEASE_DM,
 P_LOOKAHEAD, P_INTRUDER_RADIUS, P_SB, P_BAND, P_TIE, P_SIDE_HOLD, P_TRACK, P_HYST, P_RANGE, P_HEADING_MODE,
 P_RES_GAIN, P_OA_VLO, P_OA_VHI, P_OA_WS, P_PT_VLO, P_PT_VHI, P_PT_WS, P_T_W, P_T_V, P_RELEASE_CLEAR,
 P_CRUISE_ONLY, P_PLAN0) = range(31)
# P_CRUISE_ONLY: 1 for the ``none`` stage (U_I alone), which the fused loop flies without detection
N_PARAMS = P_PLAN0 + N_PLAN  # the manoeuvre resolution's vector (compiled.manoeuvre) from P_PLAN0 on
HEADING, MANOEUVRE = 1, 2    # P_HEADING_MODE: 0 virtual obstacle, 1 the eq. 11-13 heading, 2 manoeuvre.py


@kernel(inline=True)
def cruise(px, py, psi, v, omega, wx, wy, final, prm):
    """guidance.inverse_dynamics_cruise (U_I) for one vehicle: (v_c, omega_c)."""
    dx, dy = wx - px, wy - py
    e = wrap(math.atan2(dy, dx) - psi)
    w_max = prm[P_W_MAX]
    omega_d = min(max(prm[P_HEADING_GAIN] * e, -w_max), w_max)
    omega_c = omega + (prm[P_TAU_TH] / prm[P_T_W]) * (omega_d - omega)
    dist = math.sqrt(dx * dx + dy * dy)
    v_d = prm[P_CRUISE_SPEED]
    if prm[P_SLOWDOWN] > 0 and final:
        v_min = prm[P_V_MIN]
        v_d = v_min + (prm[P_CRUISE_SPEED] - v_min) * min(max(dist / prm[P_SLOWDOWN], 0.0), 1.0)
    v_c = v + (prm[P_TAU_V] / prm[P_T_V]) * (v_d - v)
    return min(max(v_c, prm[P_V_MIN]), prm[P_V_MAX]), min(max(omega_c, -w_max), w_max)


@kernel(inline=True)
def _fuzzy_map(out, v_lo, v_hi, w_scale, prm):
    """CascadeController._fuzzy: FIS outputs (Table 3 units) -> this vehicle's (m/s, rad/s)."""
    v = prm[P_V_MIN] + (out[0] - v_lo) / (v_hi - v_lo) * (prm[P_V_MAX] - prm[P_V_MIN])
    return v, out[1] * w_scale


@kernel(inline=True)
def _engage(px, py, psi, v, omega, wx, wy, valid, rng, d_c, tau, conflict, res_dir, rel_bearing, dir_in, prm,
            clear_rule, ip, iv, q, dir_out):
    """CascadeController._engage_intruders for one vehicle: engage on conflict, latch the
    resolution direction until released (into ``dir_out``); (k, d_int) of the nearest engaged."""
    clear = -1  # the clear_path release test, computed once when first needed
    k, d_int = 0, np.inf
    for n in range(rng.shape[0]):
        latched = dir_in[n] != 0
        holding = latched and (d_c[n] < prm[P_RELEASE_DM]) and (tau[n] >= 0) and (tau[n] < prm[P_LOOKAHEAD])
        if latched and not holding and clear_rule and valid[n]:
            if clear < 0:
                clear = 1 if path_clear(px, py, psi, v, omega, wx, wy, valid, ip, iv, q) else 0
            holding = clear == 0
        engaged = valid[n] and (conflict[n] or holding)
        if engaged:
            fallback = CW if rel_bearing[n] > 0 else ACW
            fresh = res_dir[n] if res_dir[n] != 0 else fallback
            dir_out[n] = dir_in[n] if latched else fresh
            d_i = rng[n] - prm[P_INTRUDER_RADIUS]
        else:
            dir_out[n] = 0
            d_i = np.inf
        if d_i < d_int:
            k, d_int = n, d_i
    return k, d_int


@kernel(inline=True)
def _static_side(th_s_deg, th_w, s_side, sdir_in, use_static, tie, prm):
    """CascadeController._static_side for one vehicle: (side passed, bearing shown to the OAFLC)."""
    decisive = abs(th_s_deg) >= max(tie, prm[P_SIDE_HOLD])
    measured = CW if th_s_deg > 0 else ACW
    side = s_side if s_side != 0 else (ACW if th_w >= 0 else CW)
    s_dir = sdir_in if sdir_in != 0 else side
    if use_static:
        s_dir = measured if decisive else s_dir
    else:
        s_dir = 0
    th_static = th_s_deg if decisive else -s_dir * max(abs(th_s_deg), tie)
    return s_dir, th_static


@kernel(inline=True)
def cascade_row(px, py, psi, v, omega, wx, wy, final,
                s_range, s_bearing, s_side, valid, rng, d_c, tau, conflict, res_dir,
                resolution, rel_bearing, i_rel, s_u, v_r,
                mode_in, dir_in, sdir_in, prm, fis, fis_out, dir_out):
    """One control step of one vehicle. Writes the new latched directions into ``dir_out`` (N,)
    and returns (v_c, omega_c, mode, eta, kind, index, direction, static_direction).
    ``resolution`` = (h_cw, h_acw, f_cw, f_acw) of eq. 11-13; ``fis`` = (oa, oa_work, pt, pt_work).

    Inlined into its callers, as ``loop_row`` is (its docstring says why): at most 30 arguments."""
    h_cw, h_acw, f_cw, f_acw = resolution
    oa, oa_work, pt, pt_work = fis
    n_int = rng.shape[0]
    q = prm[P_PLAN0:]
    res_mode = int(prm[P_HEADING_MODE])
    clear_rule = prm[P_RELEASE_CLEAR] > 0
    ip, iv = np.empty((n_int, 2)), np.empty((n_int, 2))
    if n_int > 0 and (res_mode == MANOEUVRE or clear_rule):
        intruder_states(px, py, psi, v, valid, rng, rel_bearing, v_r, ip, iv)
    k, d_int = _engage(px, py, psi, v, omega, wx, wy, valid, rng, d_c, tau, conflict, res_dir, rel_bearing,
                       dir_in, prm, clear_rule, ip, iv, q, dir_out)
    has_int = math.isfinite(d_int)
    # --- static obstacle
    d_s, th_s = s_range, s_bearing
    has_static = d_s <= prm[P_SB] + prm[P_BAND]
    use_int = has_int and ((not has_static) or d_int <= d_s)
    use_static = has_static and not use_int
    tie = prm[P_TIE]
    if n_int > 0:
        dir_k = dir_out[k]
        d_virtual = min(s_u[k], rng[k]) if math.isfinite(s_u[k]) else rng[k]  # guidance.intercept_obstacle
        th_virtual = -dir_k * max(abs(i_rel[k]) * RAD2DEG, tie)
    else:
        dir_k, d_virtual, th_virtual = 0, np.inf, 90.0
    th_s_deg = th_s * RAD2DEG
    th_w = wrap(math.atan2(wy - py, wx - px) - psi) * RAD2DEG
    s_dir, th_static = _static_side(th_s_deg, th_w, s_side, sdir_in, use_static, tie, prm)
    if use_int:
        d_o, th_o1 = min(d_virtual, prm[P_RANGE]), th_virtual
    elif use_static:
        d_o, th_o1 = d_s, th_static
    else:
        d_o, th_o1 = prm[P_RANGE], 90.0
    threshold = prm[P_TRACK] - prm[P_HYST] if mode_in == TRACK else prm[P_TRACK]
    track = use_static and abs(th_s_deg) > threshold
    # --- eq. 14 weight; the fuzzy stage only where 1 - eta > 0
    if use_int:
        eta = 0.0
    elif use_static:
        band = prm[P_BAND]
        if band <= 0:
            eta = 1.0 if d_s > prm[P_SB] else 0.0
        else:
            eta = min(max((d_s - prm[P_SB]) / band, 0.0), 1.0)
    else:
        eta = 1.0
    heading_mode = prm[P_HEADING_MODE] > 0 and n_int > 0
    res_side = dir_k  # the side reported: the latched direction, or the manoeuvre's side
    v_f, w_f = 0.0, 0.0
    if eta < 1.0:
        if track:
            infer_row(th_w, abs(th_s_deg), pt, pt_work, fis_out)
            v_f, w_f = _fuzzy_map(fis_out, prm[P_PT_VLO], prm[P_PT_VHI], prm[P_PT_WS], prm)
        elif not (use_int and heading_mode):
            infer_row(max(d_o, 0.0), th_o1, oa, oa_work, fis_out)
            v_oa, w_f = _fuzzy_map(fis_out, prm[P_OA_VLO], prm[P_OA_VHI], prm[P_OA_WS], prm)
            v_f = v if use_int else v_oa
        else:
            v_f = v
        if heading_mode and use_int:
            if res_mode == MANOEUVRE:  # manoeuvre.plan_reference: the candidate taken, its speed
                off, v_f, _ = plan_row(px, py, psi, v, omega, wx, wy, valid, ip, iv, dir_k, q)
                psi_res = psi + off
                res_side = ACW if off > 0 else (CW if off < 0 else dir_k)
            else:  # guidance.resolution_or_turn_away, then the PTFLC onto that heading
                feasible = f_cw[k] if dir_k == CW else f_acw[k]
                psi_res = (h_cw[k] if dir_k == CW else h_acw[k]) if feasible else psi + dir_k * (math.pi / 2)
            th_res = min(max(prm[P_RES_GAIN] * (wrap(psi_res - psi) * RAD2DEG), -180.0), 180.0)
            infer_row(th_res, 180.0, pt, pt_work, fis_out)
            _, w_f = _fuzzy_map(fis_out, prm[P_PT_VLO], prm[P_PT_VHI], prm[P_PT_WS], prm)
    v_i, w_i = cruise(px, py, psi, v, omega, wx, wy, final, prm)
    v_c = min(max(eta * v_i + (1.0 - eta) * v_f, prm[P_V_MIN]), prm[P_V_MAX])
    w_c = min(max(eta * w_i + (1.0 - eta) * w_f, -prm[P_W_MAX]), prm[P_W_MAX])
    mode = CRUISE if eta >= 1.0 else (TRACK if track else AVOID)
    kind = INTRUDER if use_int else (STATIC if (use_static and eta < 1.0) else NONE)
    index = k if use_int else -1
    direction = res_side if use_int else (s_dir if kind == STATIC else 0)
    keep = 0 if mode == CRUISE else (s_dir if use_static else sdir_in)
    return v_c, w_c, mode, eta, kind, index, direction, keep


@kernel
def cascade_batch(position, psi, v, omega, waypoint, final, s_range, s_bearing, s_side, valid, rng, d_c, tau,
                  conflict, res_dir, h_cw, h_acw, f_cw, f_acw, rel_bearing, i_rel, s_u, v_r, mode_in, dir_in, sdir_in,
                  prm, oa, oa_work, pt, pt_work, v_c, w_c, mode, eta, kind, index, direction, keep, dir_out):
    """cascade_row over B vehicles into preallocated outputs."""
    fis_out = np.empty(2)
    for b in range(psi.shape[0]):
        (v_c[b], w_c[b], mode[b], eta[b], kind[b], index[b], direction[b], keep[b]) = cascade_row(
            position[b, 0], position[b, 1], psi[b], v[b], omega[b], waypoint[b, 0], waypoint[b, 1], final[b],
            s_range[b], s_bearing[b], s_side[b], valid[b], rng[b], d_c[b], tau[b], conflict[b], res_dir[b],
            (h_cw[b], h_acw[b], f_cw[b], f_acw[b]), rel_bearing[b], i_rel[b], s_u[b], v_r[b],
            mode_in[b], dir_in[b], sdir_in[b], prm, (oa, oa_work, pt, pt_work), fis_out, dir_out[b])

"""Detection (eq. 1-13) for one vehicle and every intruder, and the critical static point of its
scan, compiled: the row form of ``perception.detect`` (same operations, same order)."""
from __future__ import annotations

import math

import numpy as np

from . import kernel

EPS = 1e-9  # conflict._EPS
PI = math.pi
TWO_PI = 2.0 * math.pi
CW, ACW = -1, 1
MISS_TIE_M = 1e-3  # conflict.MISS_TIE_M


@kernel(inline=True)
def wrap(a):
    """conflict.wrap_angle: [-pi, pi)."""
    return (a + PI) % TWO_PI - PI


@kernel(inline=True)
def law_hi_lo(c, gamma):
    """conflict.law_of_cosines_ratio for one pair: (hi, lo, ok_hi, ok_lo)."""
    finite = math.isfinite(gamma)
    gf = gamma if finite else 1.0
    disc = c * c + gf * gf - 1.0
    sq = math.sqrt(max(disc, 0.0))
    hi, lo = -c + sq, -c - sq
    real = disc >= 0.0
    ok_hi = (real and hi > EPS) or not finite
    ok_lo = real and lo > EPS and finite
    return (hi if finite else np.inf), (lo if finite else np.inf), ok_hi, ok_lo


@kernel(inline=True)
def resolution_heading(theta_m, vax, vay, speed_u, psi):
    """conflict.resolution_heading (eq. 12-13) for one intruder: (heading, feasible)."""
    va = math.sqrt(vax * vax + vay * vay)
    den = max(va, EPS)
    tax, tay = vax / den, vay / den
    tmx, tmy = math.cos(theta_m), math.sin(theta_m)
    gamma = speed_u / max(va, EPS) if va > EPS else np.inf
    x_hi, x_lo, ok_hi, ok_lo = law_hi_lo(tax * tmx + tay * tmy, gamma)
    static = not math.isfinite(gamma)
    g = 1.0 if static else gamma
    if static:
        h_hi = math.atan2(tmy, tmx)
        h_lo = h_hi
    else:
        h_hi = math.atan2((x_hi * tmy + tay) / g, (x_hi * tmx + tax) / g)
        h_lo = math.atan2((x_lo * tmy + tay) / g, (x_lo * tmx + tax) / g)
    use_lo = ok_lo and ((not ok_hi) or abs(wrap(h_lo - psi)) < abs(wrap(h_hi - psi)))
    return (h_lo if use_lo else h_hi), (ok_hi or ok_lo)


@kernel
def detect_intruders(px, py, vx, vy, psi, ip, iv, half_for, range_max, d_m_0, widen_p, widen_v, lookahead, sense,
                     rng_o, bearing_o, theta_o, d_c_o, d_p_o, tau_o, conflict_o, v_r_o,
                     h_cw_o, h_acw_o, f_cw_o, f_acw_o, dir_o, heading_o, valid_o, rel_o, i_rel_o, s_u_o):
    """Eq. 1-13 for every intruder of one vehicle (``ip``, ``iv``: (N, 2)); outputs (N,) / (N, 2).
    Each intruder's d_m is conflict.protected_distance(d_m_0, tau, T, widen_p, widen_v) (SUM)."""
    speed = math.sqrt(vx * vx + vy * vy)
    for n in range(ip.shape[0]):
        rx, ry = ip[n, 0] - px, ip[n, 1] - py
        vax, vay = iv[n, 0], iv[n, 1]
        vrx, vry = vx - vax, vy - vay
        rng = math.sqrt(rx * rx + ry * ry)
        theta = math.atan2(rx * vry - ry * vrx, rx * vrx + ry * vry)
        d_c = abs(rng * math.sin(theta))
        d_p = rng * math.cos(theta)
        vrn = math.sqrt(vrx * vrx + vry * vry)
        tau = d_p / max(vrn, EPS) if vrn > EPS else np.inf
        d_m = d_m_0 + widen_p + widen_v * min(max(tau, 0.0), lookahead)  # conflict.protected_distance
        bearing = math.atan2(ry, rx)
        rng_o[n], bearing_o[n], theta_o[n] = rng, bearing, theta
        d_c_o[n], d_p_o[n], tau_o[n] = d_c, d_p, tau
        conflict_o[n] = (d_c < d_m) and (tau >= 0.0) and (tau < lookahead)
        v_r_o[n, 0], v_r_o[n, 1] = vrx, vry
        rel = wrap(bearing - psi)
        rel_o[n] = rel
        valid_o[n] = (abs(wrap(rel)) <= half_for + 1e-12) and (rng <= range_max)
        # eq. 11-13, both senses; which one: conflict.sense_code (0 smaller turn, ties to cw;
        # 1 cw when feasible; 2 the side of theta, cw on a collision course; 3 cooperative)
        theta_d = math.asin(min(max(d_m / max(rng, EPS), 0.0), 1.0))
        h_cw, f_cw = resolution_heading(bearing + CW * theta_d, vax, vay, speed, psi)
        h_acw, f_acw = resolution_heading(bearing + ACW * theta_d, vax, vay, speed, psi)
        if sense == 0:
            prefer_cw = abs(wrap(h_cw - psi)) <= abs(wrap(h_acw - psi))
        elif sense == 1:
            prefer_cw = True
        else:  # 2 conflict.miss_side_is_cw; 3 shared_sense_is_cw: the other's sense if it is held to one
            prefer_cw = d_c < MISS_TIE_M or theta < 0.0
            va_ = math.sqrt(vax * vax + vay * vay)
            if sense == 3 and va_ > EPS:
                psi_a = math.atan2(vay, vax)
                _, g_cw = resolution_heading(bearing + PI + CW * theta_d, vx, vy, va_, psi_a)
                _, g_acw = resolution_heading(bearing + PI + ACW * theta_d, vx, vy, va_, psi_a)
                if g_cw != g_acw:
                    prefer_cw = g_cw
        pick_cw = f_cw and ((not f_acw) or prefer_cw)
        pick_acw = f_acw and not pick_cw
        h_cw_o[n], h_acw_o[n], f_cw_o[n], f_acw_o[n] = h_cw, h_acw, f_cw, f_acw
        dir_o[n] = CW if pick_cw else (ACW if pick_acw else 0)
        heading_o[n] = h_cw if pick_cw else (h_acw if pick_acw else psi)
        # eq. 4-6: collision heading and the distance to the intercept point
        rr = max(rng, EPS)
        tsx, tsy = rx / rr, ry / rr
        va = math.sqrt(vax * vax + vay * vay)
        den = max(va, EPS)
        tax, tay = vax / den, vay / den
        gamma = speed / max(va, EPS) if va > EPS else np.inf
        x_hi, _, ok_hi, _ = law_hi_lo(tax * tsx + tay * tsy, gamma)
        if not math.isfinite(gamma):
            psi_i = math.atan2(tsy, tsx)
            s_u = rr
        else:
            psi_i = math.atan2((x_hi * tsy + tay) / gamma, (x_hi * tsx + tax) / gamma)
            s_u = gamma * rr / x_hi if x_hi > EPS else np.nan
        s_u_o[n] = s_u if (ok_hi and math.isfinite(s_u)) else np.inf
        i_rel_o[n] = wrap(psi_i - psi)


@kernel
def critical_static(ranges, angles, ahead_rad):
    """perception.critical_static_point for one scan: (range, bearing, beam)."""
    k_a, r_a, k_b, r_b = 0, np.inf, 0, np.inf
    for k in range(ranges.shape[0]):
        r = ranges[k]
        if abs(angles[k]) <= ahead_rad:
            if r < r_a:
                k_a, r_a = k, r
        elif r < r_b:
            k_b, r_b = k, r
    k = k_a if math.isfinite(r_a) else k_b
    r = ranges[k]
    return r, (angles[k] if math.isfinite(r) else 0.0), k


@kernel
def free_side(ranges, angles, k_crit, jump_m):
    """perception.free_side for one scan: the shorter way around the run of returns holding
    ``k_crit`` (scan_runs' breaks: a change of hit/no hit, or a range jump)."""
    if not math.isfinite(ranges[k_crit]):
        return 0
    lo = k_crit
    while lo > 0 and not _breaks(ranges, angles, lo, jump_m):
        lo -= 1
    hi = k_crit
    while hi + 1 < ranges.shape[0] and not _breaks(ranges, angles, hi + 1, jump_m):
        hi += 1
    left, right = -np.inf, np.inf
    for k in range(lo, hi + 1):
        left = max(left, angles[k])
        right = min(right, angles[k])
    if abs(left - (-right)) <= 1e-8 + 1e-5 * abs(-right):  # np.isclose
        return 0
    return ACW if left < -right else CW


@kernel(inline=True)
def _breaks(ranges, angles, i, jump_m):
    """Whether beam ``i`` (a return) starts a new run after beam ``i - 1``."""
    r_prev, r_next = ranges[i - 1], ranges[i]
    if math.isfinite(r_prev) != math.isfinite(r_next):
        return True
    step = abs(angles[i] - angles[i - 1])
    return abs(r_next - r_prev) > jump_m + (r_prev if math.isfinite(r_prev) else 0.0) * step * 3.0


@kernel
def detect_batch(position, velocity, psi, ranges, angles, intruder_p, intruder_v, half_for, range_max,
                 d_m, widen_p, widen_v, lookahead, ahead_rad, sense, s_range, s_bearing, s_side, s_beam, *outs):
    """perception.detect over B vehicles into preallocated outputs (see ``perception.detect``)."""
    (rng_o, bearing_o, theta_o, d_c_o, d_p_o, tau_o, conflict_o, v_r_o, h_cw_o, h_acw_o, f_cw_o, f_acw_o,
     dir_o, heading_o, valid_o, rel_o, i_rel_o, s_u_o) = outs
    for b in range(position.shape[0]):
        r, brg, k = critical_static(ranges[b], angles, ahead_rad)
        s_range[b], s_bearing[b], s_beam[b] = r, brg, k
        s_side[b] = free_side(ranges[b], angles, k, 0.5)
        detect_intruders(position[b, 0], position[b, 1], velocity[b, 0], velocity[b, 1], psi[b],
                         intruder_p[b], intruder_v[b], half_for, range_max, d_m, widen_p, widen_v, lookahead, sense,
                         rng_o[b], bearing_o[b], theta_o[b], d_c_o[b], d_p_o[b], tau_o[b], conflict_o[b],
                         v_r_o[b], h_cw_o[b], h_acw_o[b], f_cw_o[b], f_acw_o[b], dir_o[b], heading_o[b],
                         valid_o[b], rel_o[b], i_rel_o[b], s_u_o[b])

"""The closed loop compiled: the ray cast (``World.cast``), the Table 3 dynamics (``dynamics.step``),
the static separation of the metrics, the classification's manoeuvre search, and the whole
step -- sense, mission, detect (eq. 1-13), the cascade (Tables 1-2, eq. 14), dynamics -- fused into one kernel per vehicle, plus a kernel
that flies whole Monte Carlo encounters with the bookkeeping of ``montecarlo.run_chunk``.

Each function mirrors the numpy reference operation for operation (the tests compare them on
recorded states of every scenario and on random batches). No Python runs inside a step.
"""
from __future__ import annotations

import math

import numpy as np

from uav_fuzzy_nav.compiled import kernel
from uav_fuzzy_nav.compiled.cascade import CRUISE, P_CRUISE_ONLY, cascade_row, cruise
from uav_fuzzy_nav.compiled.detection import critical_static, detect_intruders, free_side
from uav_fuzzy_nav.compiled.mission import advance_row

_EPS = 1e-12  # world._EPS
_SKIP_MARGIN_M = 1e-6  # bounding-circle tests keep this much slack (the u tolerance is 1e-9 of an edge)

# dynamics parameter vector (``dynamics_params``)
D_V_MIN, D_V_MAX, D_A_MAX, D_W_MAX, D_DT, D_KV, D_KW = range(7)


def dynamics_params(limits) -> np.ndarray:
    """Table 3 limits as the kernel's vector; the lag factors computed as the reference does."""
    dt = limits.dt_s
    return np.array([limits.v_min_m_s, limits.v_max_m_s, limits.a_max_m_s2, limits.omega_max_rad_s, dt,
                     1.0 - np.exp(-dt / limits.tau_v_s), 1.0 - np.exp(-dt / limits.tau_theta_s)])


@kernel
def cast_row(ox, oy, psi, rel, edges, e_vec, poly_off, poly_bound, circles, range_max, quantize, out):
    """World.cast for one vehicle over the beams ``rel`` (relative angles); with ``quantize``
    float32-rounded as the LaserScan (and ``loop.sense``) is. Polygons whose bounding circle is out of range, or
    that a beam misses, are skipped: they cannot change the result."""
    n_poly = poly_bound.shape[0]
    near = np.zeros(n_poly, dtype=np.bool_)
    any_poly = False
    for p in range(n_poly):
        cx, cy, rad = poly_bound[p, 0], poly_bound[p, 1], poly_bound[p, 2]
        near[p] = math.sqrt((cx - ox) ** 2 + (cy - oy) ** 2) - rad <= range_max + _SKIP_MARGIN_M
        any_poly = any_poly or near[p]
    any_circle = False
    for c in range(circles.shape[0]):
        cx, cy = circles[c, 0] - ox, circles[c, 1] - oy
        any_circle = any_circle or math.sqrt(cx * cx + cy * cy) - circles[c, 2] <= range_max + _SKIP_MARGIN_M
    if not (any_poly or any_circle):  # nothing within range: no beam can return
        for k in range(rel.shape[0]):
            out[k] = np.inf
        return
    for k in range(rel.shape[0]):
        a = psi + rel[k]
        dx, dy = math.cos(a), math.sin(a)
        best = np.inf
        if any_poly:
            for p in range(n_poly):
                if not near[p]:
                    continue
                wx, wy = poly_bound[p, 0] - ox, poly_bound[p, 1] - oy
                reach = poly_bound[p, 2] + _SKIP_MARGIN_M
                if abs(dx * wy - dy * wx) > reach or dx * wx + dy * wy < -reach:
                    continue
                for j in range(poly_off[p], poly_off[p + 1]):
                    opx, opy = edges[j, 0, 0] - ox, edges[j, 0, 1] - oy
                    ex, ey = e_vec[j, 0], e_vec[j, 1]
                    denom = dx * ey - dy * ex
                    t = (opx * ey - opy * ex) / denom
                    u = (opx * dy - opy * dx) / denom
                    if abs(denom) > _EPS and t >= 0.0 and u >= -1e-9 and u <= 1.0 + 1e-9 and t < best:
                        best = t
        for c in range(circles.shape[0]):
            ocx, ocy = ox - circles[c, 0], oy - circles[c, 1]
            b = dx * ocx + dy * ocy
            cc = (ocx * ocx + ocy * ocy) - circles[c, 2] ** 2
            disc = b * b - cc
            root = math.sqrt(max(disc, 0.0))
            t = 0.0 if cc <= 0.0 else -b - root
            if disc >= 0.0 and t >= 0.0 and t < best:
                best = t
        if best <= range_max:
            out[k] = np.float64(np.float32(best)) if quantize else best
        else:
            out[k] = np.inf


@kernel
def cast_batch(origin, angles, edges, e_vec, poly_off, poly_bound, circles, range_max, quantize, out):
    """cast_row over B vehicles; ``angles`` (B, K) world-frame ray directions (World.cast's)."""
    for b in range(origin.shape[0]):
        cast_row(origin[b, 0], origin[b, 1], 0.0, angles[b], edges, e_vec, poly_off, poly_bound, circles,
                 range_max, quantize, out[b])


@kernel(inline=True)
def dynamics_row(x, y, psi, v, w, v_c, w_c, dp):
    """dynamics.step for one vehicle: (x, y, psi, v, omega) after one dt."""
    v_min, v_max, w_max, dt = dp[D_V_MIN], dp[D_V_MAX], dp[D_W_MAX], dp[D_DT]
    v_c = v_c if math.isfinite(v_c) else v_min
    w_c = w_c if math.isfinite(w_c) else 0.0
    v_c = min(max(v_c, v_min), v_max)
    w_c = min(max(w_c, -w_max), w_max)
    dv = (v_c - v) * dp[D_KV]
    dv = min(max(dv, -dp[D_A_MAX] * dt), dp[D_A_MAX] * dt)
    v_new = min(max(v + dv, v_min), v_max)
    w_new = w + (w_c - w) * dp[D_KW]
    w_new = min(max(w_new, -w_max), w_max)
    psi_mid = psi + 0.25 * dt * (w + w_new)
    psi_new = psi + 0.5 * dt * (w + w_new)
    v_mid = 0.5 * (v + v_new)
    psi_new = (psi_new + math.pi) % (2.0 * math.pi) - math.pi
    return x + dt * v_mid * math.cos(psi_mid), y + dt * v_mid * math.sin(psi_mid), psi_new, v_new, w_new


@kernel
def resolving_manoeuvre(t, start, t_last, own_speed, track, fam, threshold, dp):
    """classification.classify's search: per encounter e, the first of the manoeuvres ``fam``
    (M, 3: turn rate, turn duration, speed command) that keeps every intruder (``track``
    (T, E, N, 2), their true positions at ``t``) at >= ``threshold`` until ``t_last[e]``, the
    own-ship starting at the origin eastbound at ``own_speed`` and flying the manoeuvre from
    ``start[e]`` (inf: never); -1 if none does. A manoeuvre is abandoned at its first step
    closer than ``threshold``."""
    n_e, n_m, n_int = start.shape[0], fam.shape[0], track.shape[2]
    found = np.full(n_e, -1, np.int64)
    for e in range(n_e):
        for m in range(n_m):
            rate, dur, v_cmd = fam[m, 0], fam[m, 1], fam[m, 2]
            x, y, psi, v, w = 0.0, 0.0, 0.0, own_speed, 0.0
            clear = True
            for k in range(t.shape[0]):
                tk = t[k]
                if tk > t_last[e]:
                    break
                for n in range(n_int):
                    dx, dy = track[k, e, n, 0] - x, track[k, e, n, 1] - y
                    if math.sqrt(dx * dx + dy * dy) < threshold:
                        clear = False
                if not clear:
                    break
                after = tk >= start[e]
                turning = after and tk < start[e] + dur
                x, y, psi, v, w = dynamics_row(x, y, psi, v, w, v_cmd if after else own_speed,
                                               rate if turning else 0.0, dp)
            if clear:
                found[e] = m
                break
    return found


@kernel
def static_separation_row(px, py, edges, e_vec, poly_off, circles):
    """min over obstacles of World.static_separation for one point (negative inside)."""
    best = np.inf
    for p in range(poly_off.shape[0] - 1):
        d_min = np.inf
        crossings = 0
        for j in range(poly_off[p], poly_off[p + 1]):
            x0, y0 = edges[j, 0, 0], edges[j, 0, 1]
            x1, y1 = edges[j, 1, 0], edges[j, 1, 1]
            ex, ey = e_vec[j, 0], e_vec[j, 1]
            wx, wy = px - x0, py - y0
            s = min(max((wx * ex + wy * ey) / max(ex * ex + ey * ey, _EPS), 0.0), 1.0)
            qx, qy = wx - s * ex, wy - s * ey
            d = math.sqrt(qx * qx + qy * qy)
            d_min = min(d_min, d)
            if (y0 > py) != (y1 > py):
                xint = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
                if px < xint:
                    crossings += 1
        best = min(best, -d_min if crossings % 2 == 1 else d_min)
    for c in range(circles.shape[0]):
        dx, dy = px - circles[c, 0], py - circles[c, 1]
        best = min(best, math.sqrt(dx * dx + dy * dy) - circles[c, 2])
    return best


@kernel(inline=True)
def loop_row(b, x, y, psi, v, w, waypoints, status, active, g_mode, g_dir, g_sdir, ip, iv,
             rel, edges, e_vec, poly_off, poly_bound, circles, sensing, prm, dp, oa, oa_work, pt, pt_work,
             scratch, cmd):
    """One closed-loop step of vehicle ``b``, in place; ``cmd[b]`` gets (v_c, omega_c, mode, eta,
    kind, index, direction). ``sensing`` = (half field of regard, range, d_m, look-ahead, ahead
    angle, waypoint radius, abort radius, the resolution sense rule (``conflict.sense_code``), SUM's
    widening z sigma_p and z sigma_v (``GuidanceConfig.sum_widening``), the blind-sector memory
    ``intruder_memory_s``); ``scratch`` = (ranges, the detection's work arrays, fis_out, memory), memory
    = (t_seen (B, N), p_seen (B, N, 2), v_seen (B, N, 2), the coasted states (N, 2) twice, coasting (N,),
    the clock (1,): this step's time, as ``closed_loop_step``'s ``t_s``) (``perception.remember``).
    A stage whose ``prm`` says cruise only (the ``none`` stage) flies U_I alone: no detection,
    mode CRUISE, as its ``step`` commands.

    Inlined into its two callers: every array crossing a compiled call costs a reference-count
    increment and decrement (about 15 ns each, measured), and this call carries some 90 arrays
    per vehicle per step -- 2.4 us of a step as a call. Its arguments stay at 30 or fewer
    (``scratch`` is one tuple) because numba cannot inline a call that CPython compiles with
    ``*args``, as it does past 30 positional arguments."""
    ranges, det, fis_out, memory = scratch
    half_for, range_max, d_m, lookahead, ahead = sensing[0], sensing[1], sensing[2], sensing[3], sensing[4]
    px, py, hd, sp, om = x[b], y[b], psi[b], v[b], w[b]
    cast_row(px, py, hd, rel, edges, e_vec, poly_off, poly_bound, circles, range_max, True, ranges)
    n_wp = waypoints.shape[1]
    act = advance_row(waypoints[b], status[b], active[b], px, py, hd, rel, ranges, sensing[5], sensing[6])
    active[b] = act
    i_wp = min(act, n_wp - 1)
    if prm[P_CRUISE_ONLY] > 0:  # the unequipped reference: U_I to the waypoint, nothing detected
        v_c, w_c = cruise(px, py, hd, sp, om, waypoints[b, i_wp, 0], waypoints[b, i_wp, 1], act >= n_wp - 1, prm)
        cmd[b, 0], cmd[b, 1], cmd[b, 2], cmd[b, 3] = v_c, w_c, CRUISE, 1.0
        cmd[b, 4], cmd[b, 5], cmd[b, 6] = 0, -1, 0
        if act >= n_wp:
            v_c, w_c = dp[D_V_MIN], 0.0
        x[b], y[b], psi[b], v[b], w[b] = dynamics_row(px, py, hd, sp, om, v_c, w_c, dp)
        return
    vx, vy = sp * math.cos(hd), sp * math.sin(hd)
    s_range, s_bearing, k_crit = critical_static(ranges, rel, ahead)
    s_side = free_side(ranges, rel, k_crit, 0.5)
    (rng, bearing, theta, d_c, d_p, tau, conflict, v_r, h_cw, h_acw, f_cw, f_acw, res_dir, heading, valid,
     rel_b, i_rel, s_u, dir_new) = det
    detect_intruders(px, py, vx, vy, hd, ip[b], iv[b], half_for, range_max, d_m, sensing[8], sensing[9],
                     lookahead, int(sensing[7]),
                     rng, bearing, theta, d_c, d_p, tau, conflict, v_r, h_cw, h_acw, f_cw, f_acw, res_dir,
                     heading, valid, rel_b, i_rel, s_u)
    if sensing[10] > 0.0:  # blind-sector memory: perception.remember, then in play within range
        seen_t, seen_p, seen_v, ip_eff, iv_eff, coast, clock = memory
        t = clock[0]
        any_coast = False
        for n in range(ip.shape[1]):
            if valid[n]:
                seen_t[b, n] = t
                seen_p[b, n, 0], seen_p[b, n, 1] = ip[b, n, 0], ip[b, n, 1]
                seen_v[b, n, 0], seen_v[b, n, 1] = iv[b, n, 0], iv[b, n, 1]
            c = (not valid[n]) and (t - seen_t[b, n] <= sensing[10])
            coast[n] = c
            if c:
                dt_seen = t - seen_t[b, n]
                ip_eff[n, 0] = seen_p[b, n, 0] + seen_v[b, n, 0] * dt_seen
                ip_eff[n, 1] = seen_p[b, n, 1] + seen_v[b, n, 1] * dt_seen
                iv_eff[n, 0], iv_eff[n, 1] = seen_v[b, n, 0], seen_v[b, n, 1]
                any_coast = True
            else:
                ip_eff[n, 0], ip_eff[n, 1] = ip[b, n, 0], ip[b, n, 1]
                iv_eff[n, 0], iv_eff[n, 1] = iv[b, n, 0], iv[b, n, 1]
        if any_coast:
            detect_intruders(px, py, vx, vy, hd, ip_eff, iv_eff, half_for, range_max, d_m, sensing[8], sensing[9],
                             lookahead, int(sensing[7]),
                             rng, bearing, theta, d_c, d_p, tau, conflict, v_r, h_cw, h_acw, f_cw, f_acw, res_dir,
                             heading, valid, rel_b, i_rel, s_u)
            for n in range(ip.shape[1]):
                if coast[n] and rng[n] <= range_max:
                    valid[n] = True
    v_c, w_c, mode, eta, kind, index, direction, keep = cascade_row(
        px, py, hd, sp, om, waypoints[b, i_wp, 0], waypoints[b, i_wp, 1], act >= n_wp - 1,
        s_range, s_bearing, s_side, valid, rng, d_c, tau, conflict, res_dir, (h_cw, h_acw, f_cw, f_acw),
        rel_b, i_rel, s_u, v_r, g_mode[b], g_dir[b], g_sdir[b], prm, (oa, oa_work, pt, pt_work), fis_out, dir_new)
    g_mode[b] = mode
    g_sdir[b] = keep
    for n in range(dir_new.shape[0]):
        g_dir[b, n] = dir_new[n]
    cmd[b, 0], cmd[b, 1], cmd[b, 2], cmd[b, 3] = v_c, w_c, mode, eta
    cmd[b, 4], cmd[b, 5], cmd[b, 6] = kind, index, direction
    if act >= n_wp:  # mission complete: v_min and straight flight
        v_c, w_c = dp[D_V_MIN], 0.0
    x[b], y[b], psi[b], v[b], w[b] = dynamics_row(px, py, hd, sp, om, v_c, w_c, dp)


def memory_scratch(seen_t: np.ndarray, seen_p: np.ndarray, seen_v: np.ndarray):
    """``loop_row``'s memory tuple over the given (B, N) memory arrays (C-contiguous, updated in place)."""
    n = seen_t.shape[1]
    return (seen_t, seen_p, seen_v, np.empty((n, 2)), np.empty((n, 2)), np.zeros(n, np.bool_), np.zeros(1))


def detection_scratch(n: int):
    """The per-vehicle work arrays of ``loop_row`` for N intruders."""
    f = [np.empty(n) for _ in range(6)]
    return (*f, np.empty(n, np.bool_), np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n, np.bool_),
            np.empty(n, np.bool_), np.empty(n, np.int64), np.empty(n), np.empty(n, np.bool_), np.empty(n),
            np.empty(n), np.empty(n), np.empty(n, np.int64))


@kernel
def step_batch(x, y, psi, v, w, waypoints, status, active, g_mode, g_dir, g_sdir, ip, iv,
               rel, edges, e_vec, poly_off, poly_bound, circles, sensing, prm, dp, oa, oa_work, pt, pt_work,
               ranges, det, fis_out, memory, cmd):
    """loop_row over every vehicle (one step)."""
    for b in range(x.shape[0]):
        loop_row(b, x, y, psi, v, w, waypoints, status, active, g_mode, g_dir, g_sdir, ip, iv,
                 rel, edges, e_vec, poly_off, poly_bound, circles, sensing, prm, dp, oa, oa_work, pt, pt_work,
                 (ranges, det, fis_out, memory), cmd)


@kernel
def fly_encounters(steps, x, y, psi, v, w, waypoints, status, active, g_mode, g_dir, g_sdir, p0, iv,
                   rel, edges, e_vec, poly_off, poly_bound, circles, sensing, prm, dp, oa, oa_work, pt, pt_work,
                   ranges, det, fis_out, memory, cmd, ip, has_static, route_tol, psi_tol,
                   min_sep, min_static, alerted, path, last_alert, rejoined):
    """Every encounter for ``steps`` steps with montecarlo.run_chunk's ground-truth bookkeeping
    (separation measured from the simulator's state before each step)."""
    dt = dp[D_DT]
    n_int = p0.shape[1]
    scratch = (ranges, det, fis_out, memory)
    clock = memory[6]
    for b in range(x.shape[0]):
        clock[0] = 0.0  # as closed_loop_step's t_s: 0 + dt + dt ..., the memory's clock
        for k in range(steps):
            t = k * dt
            px, py = x[b], y[b]
            for n in range(n_int):
                ip[b, n, 0] = p0[b, n, 0] + iv[b, n, 0] * t
                ip[b, n, 1] = p0[b, n, 1] + iv[b, n, 1] * t
                dx, dy = ip[b, n, 0] - px, ip[b, n, 1] - py
                min_sep[b] = min(min_sep[b], math.sqrt(dx * dx + dy * dy))
            if has_static:
                min_static[b] = min(min_static[b], static_separation_row(px, py, edges, e_vec, poly_off, circles))
            loop_row(b, x, y, psi, v, w, waypoints, status, active, g_mode, g_dir, g_sdir, ip, iv,
                     rel, edges, e_vec, poly_off, poly_bound, circles, sensing, prm, dp, oa, oa_work, pt, pt_work,
                     scratch, cmd)
            alert = cmd[b, 2] != CRUISE
            if alert:
                alerted[b] = True
                last_alert[b] = k
            ddx, ddy = x[b] - px, y[b] - py
            path[b] += math.sqrt(ddx * ddx + ddy * ddy)
            on_route = abs(y[b]) < route_tol and abs(psi[b]) < psi_tol
            if alert:
                rejoined[b] = -1
            elif rejoined[b] < 0 and last_alert[b] >= 0 and on_route:
                rejoined[b] = k
            clock[0] = clock[0] + dt

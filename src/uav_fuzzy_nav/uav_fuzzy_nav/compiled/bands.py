"""Kinematic bands for B vehicles and C candidate manoeuvres, compiled: the row form of
``bands.compute_bands_reference`` (``bands.propagate`` + ``bands.first_loss``), the same
operations in the same order (the entry test skipped on the chords after the first loss)."""
from __future__ import annotations

import math

import numpy as np

from . import kernel

# indices into ``bands.Manoeuvre.vector``
(P_H, P_T, P_DM, P_TAU_TH, P_W_MAX, P_V_MIN, P_V_MAX, P_LAG_TH, P_LAG_V, P_DV_MAX, P_WIDEN_P, P_WIDEN_V,
 N_PARAMS) = range(13)


@kernel(inline=True)
def _clip(a, lo, hi):
    return min(max(a, lo), hi)


#: no vertical windows: every intruder co-altitude (``fly_row``)
_CO_ALTITUDE = np.zeros(0)


@kernel
def fly_row(x, y, phi, v, w, target, v_cmd, ip, iv, valid, steps, prm):
    """``fly_row_windowed`` with every intruder co-altitude (the planar world)."""
    return fly_row_windowed(x, y, phi, v, w, target, v_cmd, ip, iv, valid, _CO_ALTITUDE, _CO_ALTITUDE, steps, prm)


@kernel
def fly_row_windowed(x, y, phi, v, w, target, v_cmd, ip, iv, valid, v_in, v_out, steps, prm):
    """One manoeuvre of one vehicle: (first loss time or inf, minimum separation (m, inf with
    nothing in view), end x, end y). ``v_in``, ``v_out`` (N,): each intruder's vertical window
    (``conflict.vertical_window``), the only times a horizontal loss counts; empty: all co-altitude.
    The separation of a chord is ``bands.chord_separation`` (d_m, widened by SUM at the chord's end)."""
    windowed = v_in.shape[0] > 0
    h, lookahead = prm[P_H], prm[P_T]
    tau, w_max, v_min, v_max = prm[P_TAU_TH], prm[P_W_MAX], prm[P_V_MIN], prm[P_V_MAX]
    v_c = _clip(v_cmd, v_min, v_max)
    t_los, d2_min = np.inf, np.inf
    for k in range(steps):
        u = _clip((target - phi - tau * w) / h, -w_max, w_max)
        dv = _clip((v_c - v) * prm[P_LAG_V], -prm[P_DV_MAX], prm[P_DV_MAX])
        v_new = _clip(v + dv, v_min, v_max)
        w_new = _clip(w + (u - w) * prm[P_LAG_TH], -w_max, w_max)
        phi_mid = phi + 0.25 * h * (w + w_new)
        phi = phi + 0.5 * h * (w + w_new)
        v_mid = 0.5 * (v + v_new)
        x_new = x + h * v_mid * math.cos(phi_mid)
        y_new = y + h * v_mid * math.sin(phi_mid)
        t0 = h * k
        d_k = prm[P_DM] + prm[P_WIDEN_P] + prm[P_WIDEN_V] * min(max(t0 + h, 0.0), lookahead)  # chord_separation
        d2 = d_k * d_k
        for n in range(ip.shape[0]):
            if not valid[n]:
                continue
            # this chord's share of the vertical window (all of it when co-altitude: +-inf)
            s_end = min(h, lookahead - t0)
            lo_v, hi_v = 0.0, s_end
            if windowed:
                lo_v, hi_v = max(v_in[n] - t0, 0.0), min(v_out[n] - t0, s_end)
                if lo_v > hi_v:
                    continue
            rx, ry = x - (ip[n, 0] + iv[n, 0] * t0), y - (ip[n, 1] + iv[n, 1] * t0)
            wx, wy = (x_new - x) / h - iv[n, 0], (y_new - y) / h - iv[n, 1]
            r2 = rx * rx + ry * ry
            c = r2 - d2
            a = wx * wx + wy * wy
            b = rx * wx + ry * wy
            # closest approach on this chord, within the look-ahead (and the vertical window)
            s = min(max(-b / a, lo_v), hi_v) if a > 0.0 else lo_v
            cx, cy = rx + wx * s, ry + wy * s
            if cx * cx + cy * cy < d2_min:
                d2_min = cx * cx + cy * cy
            if t0 < t_los:  # a loss found on this chord may still come earlier for another intruder
                disc = b * b - a * c
                if c < 0.0:
                    entry = 0.0
                elif b < 0.0 and disc > 0.0:
                    entry = c / (-b + math.sqrt(disc))
                    if not entry <= h:
                        entry = np.inf
                else:
                    entry = np.inf
                if windowed and entry < np.inf and (v_in[n] > -np.inf or v_out[n] < np.inf):  # disc and window
                    s_out = (-b + math.sqrt(max(disc, 0.0))) / a if a > 0.0 else np.inf
                    e = max(entry, v_in[n] - t0)
                    entry = e if e <= min(s_out, v_out[n] - t0) and e <= h else np.inf
                t = t0 + entry
                if t <= lookahead and t < t_los:
                    t_los = t
        x, y, v, w = x_new, y_new, v_new, w_new
    return t_los, math.sqrt(d2_min), x, y


@kernel
def bands_batch(position, psi, v, omega, target, v_cmd, ip, iv, valid, v_in, v_out, steps, prm, t_los, d_min, end):
    """fly_row for every vehicle b and candidate c (``target``, ``v_cmd``: (B, C)) into
    ``t_los``, ``d_min`` (B, C) and ``end`` (B, C, 2)."""
    for b in range(target.shape[0]):
        for c in range(target.shape[1]):
            t_los[b, c], d_min[b, c], end[b, c, 0], end[b, c, 1] = fly_row_windowed(
                position[b, 0], position[b, 1], psi[b], v[b], omega[b], target[b, c], v_cmd[b, c], ip[b], iv[b],
                valid[b], v_in[b], v_out[b], steps, prm)

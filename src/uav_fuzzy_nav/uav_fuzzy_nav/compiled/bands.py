"""Kinematic bands for B vehicles and C candidate manoeuvres, compiled: the row form of
``bands.compute_bands_reference`` (``bands.propagate`` + ``bands.first_loss``), the same
operations in the same order (the entry test skipped once a loss is found)."""
from __future__ import annotations

import math

import numpy as np

from . import kernel

# indices into ``bands.Manoeuvre.vector``
(P_H, P_T, P_DM, P_TAU_TH, P_W_MAX, P_V_MIN, P_V_MAX, P_LAG_TH, P_LAG_V, P_DV_MAX, N_PARAMS) = range(11)


@kernel(inline=True)
def _clip(a, lo, hi):
    return min(max(a, lo), hi)


@kernel
def fly_row(x, y, phi, v, w, target, v_cmd, ip, iv, valid, steps, prm):
    """One manoeuvre of one vehicle: (first loss time or inf, minimum separation (m, inf with
    nothing in view), end x, end y)."""
    h, lookahead, d2 = prm[P_H], prm[P_T], prm[P_DM] * prm[P_DM]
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
        for n in range(ip.shape[0]):
            if not valid[n]:
                continue
            rx, ry = x - (ip[n, 0] + iv[n, 0] * t0), y - (ip[n, 1] + iv[n, 1] * t0)
            wx, wy = (x_new - x) / h - iv[n, 0], (y_new - y) / h - iv[n, 1]
            r2 = rx * rx + ry * ry
            c = r2 - d2
            a = wx * wx + wy * wy
            b = rx * wx + ry * wy
            # closest approach on this chord, within the look-ahead
            s_end = min(h, lookahead - t0)
            s = min(max(-b / a, 0.0), s_end) if a > 0.0 else 0.0
            cx, cy = rx + wx * s, ry + wy * s
            if cx * cx + cy * cy < d2_min:
                d2_min = cx * cx + cy * cy
            if t_los == np.inf:
                disc = b * b - a * c
                if c < 0.0:
                    entry = 0.0
                elif b < 0.0 and disc > 0.0:
                    entry = c / (-b + math.sqrt(disc))
                    if not entry <= h:
                        entry = np.inf
                else:
                    entry = np.inf
                t = t0 + entry
                if t <= lookahead and t < t_los:
                    t_los = t
        x, y, v, w = x_new, y_new, v_new, w_new
    return t_los, math.sqrt(d2_min), x, y


@kernel
def bands_batch(position, psi, v, omega, target, v_cmd, ip, iv, valid, steps, prm, t_los, d_min, end):
    """fly_row for every vehicle b and candidate c (``target``, ``v_cmd``: (B, C)) into
    ``t_los``, ``d_min`` (B, C) and ``end`` (B, C, 2)."""
    for b in range(target.shape[0]):
        for c in range(target.shape[1]):
            t_los[b, c], d_min[b, c], end[b, c, 0], end[b, c, 1] = fly_row(
                position[b, 0], position[b, 1], psi[b], v[b], omega[b], target[b, c], v_cmd[b, c], ip[b], iv[b],
                valid[b], steps, prm)

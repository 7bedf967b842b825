"""The candidate-heading CPA search of the ``velocity_obstacle`` baseline, compiled (the numpy
original is ``resolution.VelocityObstacle.worst_cpa_reference``)."""
from __future__ import annotations

import math

import numpy as np

from . import kernel


@kernel
def worst_cpa(v_c, rel, v_obj, ok, sep, lookahead, out):
    """out[b, c] = min over objects j in view of the CPA distance within the look-ahead of
    candidate velocity ``v_c[b, c]`` against object j (relative position ``rel[b, j]``,
    velocity ``v_obj[b, j]``), minus ``sep``; inf where no object is in view."""
    for b in range(v_c.shape[0]):
        for c in range(v_c.shape[1]):
            best = np.inf
            for j in range(rel.shape[1]):
                if not ok[b, j]:
                    continue
                vrx, vry = v_c[b, c, 0] - v_obj[b, j, 0], v_c[b, c, 1] - v_obj[b, j, 1]
                rx, ry = rel[b, j, 0], rel[b, j, 1]
                vv = vrx * vrx + vry * vry
                t = min(max((rx * vrx + ry * vry) / max(vv, 1e-12), 0.0), lookahead)
                dx, dy = rx - vrx * t, ry - vry * t
                d = math.sqrt(dx * dx + dy * dy) - sep
                if d < best:
                    best = d
            out[b, c] = best

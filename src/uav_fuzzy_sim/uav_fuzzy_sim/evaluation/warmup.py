"""Compile every kernel into numba's on-disk cache: ``python -m uav_fuzzy_sim.warmup`` (``make
build`` runs it once; ``python -m uav_fuzzy_sim.compiled`` is the same command).

It flies a few steps of every compiled path (the cascade, the fused Monte Carlo loop and the
stage loop, the static description, the bands), so that no node or Monte Carlo worker compiles
at its first step. A module of its own: it needs the evaluation (``montecarlo``), which the
kernels must not import.
"""
from __future__ import annotations

import time

import numpy as np

from uav_fuzzy_nav.bands import compute_bands
from uav_fuzzy_nav.resolution import make_controller
from uav_fuzzy_nav.perception import describe_static, scan_angles
from uav_fuzzy_nav.profile import load_profile

from . import classification
from . import encounters as enc
from . import montecarlo as mc


def warm() -> float:
    """Compile every kernel into numba's on-disk cache (``make build`` runs this once), so that
    no node or Monte Carlo worker compiles at its first step. Returns the seconds it took."""
    t0 = time.perf_counter()
    prof = load_profile("agile")
    make_controller("fuzzy", prof).warm_up()
    es = enc.generate(4, 0, prof, fields=1)
    for engine_ctrl in ("fuzzy", "velocity_obstacle"):
        mc.run_set(es.take(slice(0, 2)), engine_ctrl, prof, progress=False)  # fused path, stage path
    classification.classify(es.take(slice(0, 2)), prof, 0.5)  # the manoeuvre search
    angles = scan_angles(prof.sensing)
    describe_static(np.zeros(2), np.array([1.0, 0.0]), 0.0, np.full(len(angles), 5.0), angles, np.arange(3),
                    prof.guidance)
    compute_bands(np.zeros((1, 2)), np.zeros(1), np.ones(1), np.zeros(1), np.array([[[5.0, 0.0]]]),
                  np.array([[[-1.0, 0.0]]]), np.ones((1, 1), bool), prof)
    return time.perf_counter() - t0


def main() -> int:
    print(f"compiled kernels cached in {warm():.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

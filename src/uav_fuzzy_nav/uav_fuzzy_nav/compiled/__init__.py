"""Compiled (numba) kernels of the core, one file per stage, row by row over the batch.

Each kernel mirrors a numpy function of the readable reference (``perception.detect``,
``guidance.CascadeController.step``, ``mission.advance``; the simulator's ray cast and
dynamics live in ``uav_fuzzy_sim.compiled``) operation for operation, so that the two agree to
rounding and the discrete outputs are identical; the tests check exactly that. Kernels are
serial (no numba threads): parallelism is across processes, which stays fork-safe.

Without numba, ``AVAILABLE`` is False and every caller uses the numpy reference.
"""
from __future__ import annotations

try:
    import numba
except ImportError:  # pragma: no cover
    numba = None

AVAILABLE = numba is not None


def kernel(fn=None, *, inline: bool = False):
    """``numba.njit`` with numpy's float semantics (x / 0 -> inf, no exception) and the on-disk
    cache; the identity without numba."""
    def wrap(f):
        if numba is None:  # pragma: no cover
            return f
        return numba.njit(cache=True, error_model="numpy", inline="always" if inline else "never")(f)
    return wrap(fn) if fn is not None else wrap

"""Compiled (numba) kernels of the core, one file per stage, row by row over the batch.

Each kernel mirrors a numpy function of the readable reference (``perception.detect``,
``guidance.CascadeController.step``, ``mission.advance``; the simulator's ray cast and
dynamics live in ``uav_fuzzy_sim.compiled``) operation for operation, so that the two agree to
rounding and the discrete outputs are identical; the tests check exactly that. Kernels are
serial (no numba threads): parallelism is across processes, which stays fork-safe.

Without numba, ``AVAILABLE`` is False and every caller uses the numpy reference. ``kernel`` and
the cache configuration live in ``uav_fuzzy_nav.jit``.
"""
from __future__ import annotations

from ..jit import AVAILABLE, kernel, numba  # noqa: F401  (re-exported: the kernels' decorator)

"""numba, configured once for every kernel of both packages: the ``kernel`` decorator and the
on-disk cache keyed by the kernels' sources (``cache``). Every module that compiles a kernel
takes ``numba`` or ``kernel`` from here, so the cache is configured before its first kernel.

Without numba, ``AVAILABLE`` is False, ``kernel`` is the identity and every caller uses the
numpy reference.
"""
from __future__ import annotations

try:
    import numba
except ImportError:  # pragma: no cover
    numba = None

AVAILABLE = numba is not None


def _load_numba_arraymath_without_its_blas_probe() -> None:
    """numba's ``numba.np.arraymath`` asks at import whether BLAS is there by importing
    ``scipy.linalg`` (0.4 s of CPU, in every process that loads a kernel: each node). Its answer
    only picks ``np.vdot``'s implementation; ``np.dot`` and ``np.linalg`` check BLAS again when
    a kernel using them is compiled, and none of ours does. So the probe is told no, once."""
    import sys
    probe = "scipy.linalg.cython_blas"
    if probe in sys.modules or os.environ.get("UAV_FUZZY_BLAS_PROBE"):
        return
    sys.modules[probe] = None  # `import` of a None entry fails at once, without importing scipy.linalg
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        if sys.modules.get(probe, 0) is None:
            del sys.modules[probe]


if numba is not None:
    import os

    _load_numba_arraymath_without_its_blas_probe()
    from . import cache

    #: where this process's kernels are cached (``cache.configure``)
    CACHE_DIR = cache.configure()


def kernel(fn=None, *, inline: bool = False):
    """``numba.njit`` with numpy's float semantics (x / 0 -> inf, no exception) and the on-disk
    cache; the identity without numba."""
    def wrap(f):
        if numba is None:  # pragma: no cover
            return f
        return numba.njit(cache=True, error_model="numpy", inline="always" if inline else "never")(f)
    return wrap(fn) if fn is not None else wrap

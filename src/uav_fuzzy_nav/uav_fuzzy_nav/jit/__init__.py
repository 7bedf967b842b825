"""numba, configured once for every kernel of both packages: the ``kernel`` decorator and the
on-disk cache keyed by the kernels' sources (``cache``). Every module that compiles a kernel
takes ``numba`` or ``kernel`` from here, so the cache is configured before its first kernel.

Without numba, ``AVAILABLE`` is False, ``kernel`` is the identity and every caller uses the
numpy reference.
"""
from __future__ import annotations

import os
import sys
from contextlib import contextmanager

#: modules numba imports only to ask a question whose answer we know, each blocked while numba
#: is imported (unless already imported, or ``UAV_FUZZY_NUMBA_PROBES=1``), together about 0.35 s
#: of CPU in every process that loads a kernel (each node):
#: - ``coverage``: numba's JIT line coverage, which works only if coverage started first, and
#:   then it is already imported (pytest-cov, ``COVERAGE_PROCESS_START``);
#: - ``scipy.linalg.cython_blas``: ``numba.np.arraymath``'s import-time BLAS check imports
#:   ``scipy.linalg``; its answer only picks ``np.vdot``'s implementation, while ``np.dot`` and
#:   ``np.linalg`` check BLAS again when a kernel using them compiles (none of ours does).
PROBES = ("coverage", "scipy.linalg.cython_blas")


@contextmanager
def _probes_answered_no():
    blocked = [] if os.environ.get("UAV_FUZZY_NUMBA_PROBES") else [m for m in PROBES if m not in sys.modules]
    for name in blocked:
        sys.modules[name] = None  # `import` of a None entry fails at once, importing nothing
    try:
        yield
    finally:
        for name in blocked:
            if name in sys.modules and sys.modules[name] is None:
                del sys.modules[name]  # later imports of them work as usual


with _probes_answered_no():
    try:
        import numba
        import numba.np.arraymath  # noqa: F401  (its BLAS check runs here, not at the first kernel)
    except ImportError:  # pragma: no cover
        numba = None

AVAILABLE = numba is not None

if numba is not None:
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

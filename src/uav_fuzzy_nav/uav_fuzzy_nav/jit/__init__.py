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

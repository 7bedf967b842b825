"""numba's on-disk cache follows the kernels' sources (jit/cache.py): after an edit to a
kernel that another module's kernel calls, the caller runs the new code, where numba's own cache
keeps running the old one."""
import os
import subprocess
import sys
import textwrap

import pytest

from uav_fuzzy_nav.jit import AVAILABLE, cache

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="numba not installed")

CALLER = """
from kpkg.callee import value
from uav_fuzzy_nav.jit import kernel


@kernel
def twice():
    return 2.0 * value()
"""
CALLEE = """
from uav_fuzzy_nav.jit import kernel


@kernel
def value():
    return {v}
"""
#: the first run compiles and caches; the second must load from the cache (or recompile)
RUN = """
import sys
import numba
from uav_fuzzy_nav.jit import cache
mode, root, base = sys.argv[1:]
if mode == "keyed":
    cache.configure([__import__("pathlib").Path(root) / "kpkg"], base=__import__("pathlib").Path(base))
else:  # numba's own cache in one fixed directory
    numba.config.CACHE_DIR = base
from kpkg.caller import twice
print(twice())
"""


def _package(root):
    pkg = root / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(textwrap.dedent(CALLER))
    (pkg / "callee.py").write_text(textwrap.dedent(CALLEE.format(v="1.5")))
    (root / "run.py").write_text(textwrap.dedent(RUN))
    return pkg


def _run(root, mode, base) -> float:
    env = {**os.environ, "PYTHONPATH": f"{root}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.run([sys.executable, str(root / "run.py"), mode, str(root), str(base)], capture_output=True,
                          text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return float(proc.stdout.split()[-1])


@pytest.mark.parametrize("mode, after_edit", [("keyed", 5.0), ("numba", 3.0)])
def test_an_edit_to_a_called_kernel_reaches_its_caller(tmp_path, mode, after_edit):
    """``keyed`` (ours): 2 x the edited value. ``numba`` (its plain cache, the control): the
    caller's file did not change, so its stale cached code still returns 2 x the old value."""
    pkg = _package(tmp_path)
    base = tmp_path / "cache"
    assert _run(tmp_path, mode, base) == 3.0
    (pkg / "callee.py").write_text(textwrap.dedent(CALLEE.format(v="2.5")))  # same size, new code
    assert _run(tmp_path, mode, base) == after_edit


def test_the_key_covers_kernel_modules_and_what_they_import_and_nothing_else(tmp_path):
    pkg = _package(tmp_path)
    (pkg / "plain.py").write_text("X = 1\n")
    dirs = [pkg]
    assert [p.name for p in cache.kernel_sources(dirs)] == ["callee.py", "caller.py"]
    key = cache.source_key(cache.kernel_sources(dirs), dirs)
    (pkg / "plain.py").write_text("X = 2\n")  # imported by no kernel module: same key
    assert cache.source_key(cache.kernel_sources(dirs), dirs) == key
    (pkg / "callee.py").write_text((pkg / "callee.py").read_text() + "\n")
    assert cache.source_key(cache.kernel_sources(dirs), dirs) != key


def test_this_process_caches_under_the_key_of_the_shipped_kernels():
    import numba

    from uav_fuzzy_nav import jit
    dirs = cache.package_dirs()
    files = cache.kernel_sources(dirs)
    assert {"cascade.py", "engine.py", "compiled.py"} <= {p.name for p in files}
    assert numba.config.CACHE_DIR == str(jit.CACHE_DIR)
    assert jit.CACHE_DIR.name == cache.source_key(files, dirs)


def test_numba_starts_without_importing_coverage_or_scipy_linalg_and_both_still_work():
    """jit/__init__ answers numba's import-time probes for coverage and BLAS without importing
    them (about 0.35 s of CPU per node process); afterwards both import, and a kernel that uses
    BLAS (np.dot) compiles and runs."""
    code = textwrap.dedent("""
        import sys
        import numpy as np
        import uav_fuzzy_nav.jit
        from numba.core.registry import cpu_target
        cpu_target.target_context.refresh()  # what loading the first kernel does
        for name in ("scipy.linalg", "coverage"):
            assert name not in sys.modules, f"numba's probe imported {name}"
        assert not [m for m in uav_fuzzy_nav.jit.PROBES if m in sys.modules], "a probe's block was left behind"
        import coverage  # noqa: F401
        import numba
        print(numba.njit(lambda a, b: np.dot(a, b))(np.arange(3.0), np.ones(3)))
    """)
    env = {k: v for k, v in os.environ.items() if k != "UAV_FUZZY_NUMBA_PROBES"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "3.0"

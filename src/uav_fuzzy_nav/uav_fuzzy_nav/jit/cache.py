"""numba's on-disk cache, keyed by the kernels' sources so that an edit can never run stale code.

numba checks a cached kernel against the modification time and size of the file that defines
it, not of the files whose kernels (or constants) it uses: after an edit to a kernel in
``bands.py``, the cascade kernel in ``cascade.py`` that calls it kept running the old code
from its cache. Here every cached kernel lives in a directory named by a hash of the sources
of every module that defines a kernel and of every module of ours those import (transitively),
and of the numba and Python versions: any edit to any of them is a new directory, compiled
afresh. ``configure`` runs once, in ``jit/__init__``, before any kernel is decorated.
"""
from __future__ import annotations

import ast
import hashlib
import importlib.util
import os
import re
import sys
from pathlib import Path
from typing import Iterable

#: a module that defines kernels says so by one of these
_KERNEL_MARK = re.compile(r"@kernel\b|numba\.njit|@njit\b")
#: the packages whose modules may define or feed kernels
PACKAGES = ("uav_fuzzy_nav", "uav_fuzzy_sim")


def package_dirs(names: Iterable[str] = PACKAGES) -> list[Path]:
    """The source directories of the installed ``names`` (found without importing them)."""
    dirs = []
    for name in names:
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.submodule_search_locations:
            dirs.append(Path(next(iter(spec.submodule_search_locations))).resolve())
    return dirs


def _module_file(module: str, roots: dict[str, Path]) -> Path | None:
    """The file of dotted ``module`` inside one of ``roots`` (name -> package dir); a name that is
    an attribute of a package (``from . import kernel``) resolves to that package's module."""
    parts = module.split(".")
    if parts[0] not in roots:
        return None
    while parts:
        base = roots[parts[0]].joinpath(*parts[1:])
        if len(parts) > 1 and base.with_suffix(".py").is_file():
            return base.with_suffix(".py")
        if (base / "__init__.py").is_file():
            return base / "__init__.py"
        parts = parts[:-1]
    return None


def _dotted(path: Path, roots: dict[str, Path]) -> str:
    for name, root in roots.items():
        if path.is_relative_to(root):
            rel = path.relative_to(root).with_suffix("").parts
            return ".".join((name, *(rel[:-1] if rel[-1] == "__init__" else rel)))
    raise ValueError(path)


def _module_level(tree: ast.AST):
    """The statements a module runs on import (not inside a function or class body): only those
    can bind a global that a kernel reads when it is compiled."""
    for node in ast.iter_child_nodes(tree):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            yield node
            yield from _module_level(node)


def _imports(path: Path, roots: dict[str, Path]) -> set[Path]:
    """The files of ours that ``path`` imports on import (absolute and relative imports)."""
    here = _dotted(path, roots).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    found = set()
    for node in _module_level(ast.parse(path.read_text(), str(path))):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[: len(package) - node.level + 1]) if node.level else ""
            mod = ".".join(p for p in (base, node.module or "") if p)
            names = [mod] + [f"{mod}.{a.name}" for a in node.names]
        for name in names:
            f = _module_file(name, roots)
            if f is not None and f != path:
                found.add(f)
    return found


def kernel_sources(dirs: Iterable[Path]) -> list[Path]:
    """Every module under ``dirs`` that defines a kernel, and every module of ours those import."""
    roots = {d.name: d for d in dirs}
    todo = [p for d in roots.values() for p in sorted(d.rglob("*.py")) if _KERNEL_MARK.search(p.read_text())]
    seen: set[Path] = set()
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(_imports(p, roots) - seen)
    return sorted(seen)


def source_key(files: Iterable[Path], dirs: Iterable[Path]) -> str:
    """A short hash of the files' names (within their package) and contents, numba and Python."""
    import numba

    roots = {d.name: d for d in dirs}
    h = hashlib.sha256(f"numba {numba.__version__} python {sys.version}".encode())
    for f in files:
        h.update(_dotted(f, roots).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def default_base() -> Path:
    """``$NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME`` (or ``~/.cache``)/uav_fuzzy_nav/numba."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "uav_fuzzy_nav" / "numba"


#: (package name -> source dir, source key) of the last ``configure``: what ``_PackageLocator`` serves
_CONFIGURED: tuple[dict[str, Path], str] | None = None


def configure(dirs: Iterable[Path] | None = None, base: Path | None = None) -> Path:
    """Point numba's cache at ``base/<source key>`` for every kernel decorated from now on."""
    import numba

    global _CONFIGURED
    dirs = list(dirs) if dirs is not None else package_dirs()
    key = source_key(kernel_sources(dirs), dirs)
    path = (base or default_base()) / key
    numba.config.CACHE_DIR = str(path)
    _CONFIGURED = ({d.name: d for d in dirs}, key)
    _install_locator()
    return path


def _install_locator() -> None:
    """Put ``_PackageLocator`` first among numba's cache locators (once)."""
    from numba.core import caching

    global _PackageLocator
    if _PackageLocator is not None:
        return

    class PackageLocator(caching.UserProvidedCacheLocator):
        """A kernel of the configured packages is cached under its module's name within the
        package (not the absolute path numba uses) and stamped with the source key (not the
        file's mtime and size): the key already names these exact sources, so the same sources
        installed anywhere (a vendored copy, a second workspace, a CI checkout) share one
        compiled cache."""

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            roots, _ = _CONFIGURED
            self._cache_path = os.path.join(caching.config.CACHE_DIR, _dotted(Path(py_file).resolve(), roots))

        def get_source_stamp(self):
            return _CONFIGURED[1]

        @classmethod
        def from_function(cls, py_func, py_file):
            if _CONFIGURED is None or not caching.config.CACHE_DIR:
                return None
            path = Path(py_file).resolve()
            if not any(path.is_relative_to(root) for root in _CONFIGURED[0].values()):
                return None
            return super().from_function(py_func, py_file)

    _PackageLocator = PackageLocator
    caching.CacheImpl._locator_classes.insert(0, PackageLocator)


_PackageLocator = None

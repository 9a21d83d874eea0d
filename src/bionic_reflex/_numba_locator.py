"""numba's cache, keyed also on every module of the package that a kernel's module imports.

numba checks a cached kernel against its own source file only (a hash of its content), so an
edit to a module the kernel calls or inlines (a law under ``control/``,
``model/finger_kernels.py``, ...) leaves the stale machine code in use. :class:`SourceTreeLocator`
puts numba's cache files where numba would, but adds to their source stamp a digest of the
kernel's file and of every file of the package it imports, directly or through others (found by
reading their ``import`` statements, lazy ones included). An edit to any of them makes the index
stale: numba then compiles afresh and overwrites the old files in place. An edit elsewhere (the
CLI, a study module) leaves the kernel's cache valid. A function may name more files of its
inputs in its attribute ``bionic_reflex_sources`` (the loop compiled with a replaced controller
step names the step's module).

What is not seen: a kernel's dependence on code outside the package (numba's own version is in
numba's key), on a module imported by a name built at run time (``importlib``), or on a function
passed to it as an argument (numba keys those on the argument's type).

numba imports this module itself, at its first cached function, because
:func:`bionic_reflex._numba_cache.configure` names :class:`SourceTreeLocator` in
``NUMBA_CACHE_LOCATOR_CLASSES``; the import then puts the class first in numba's own list and
removes the variable again, so that other programs started from this one are not given it.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path
from typing import Any

from numba.core import caching

PACKAGE = "bionic_reflex"
_PACKAGE_DIR = Path(__file__).resolve().parent
# The value of NUMBA_CACHE_LOCATOR_CLASSES that names this locator.
LOCATOR_SETTING = f"{__name__}.SourceTreeLocator"

# `from bionic_reflex.x import (a, b)` / `import bionic_reflex.x as y`, at any indentation.
_FROM = re.compile(
    rf"^[ \t]*from[ \t]+({PACKAGE}(?:\.\w+)*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.MULTILINE
)
_IMPORT = re.compile(rf"^[ \t]*import[ \t]+({PACKAGE}(?:\.\w+)*)", re.MULTILINE)

# Per file: (mtime_ns, size) -> (sha256 of the content, the package modules it names).
_scanned: dict[Path, tuple[tuple[int, int], str, frozenset[str]]] = {}


# Per process: module name -> its file; a set of files -> (their stamps, digest).
_paths: dict[tuple[str, Path], Path | None] = {}
_digests: dict[tuple[Path, ...], tuple[list[tuple[Path, tuple[int, int]]], str]] = {}


def _stamp(path: Path) -> tuple[int, int]:
    st = path.stat()
    return st.st_mtime_ns, st.st_size


def module_path(module: str, package_dir: Path = _PACKAGE_DIR) -> Path | None:
    """The source file of the package's module ``module`` (dotted), or None if it has none."""
    key = (module, package_dir)
    if key in _paths:
        return _paths[key]
    parts = module.split(".")
    found = None
    if parts[0] == PACKAGE:
        base = package_dir.joinpath(*parts[1:])
        for candidate in (base.with_suffix(".py"), base / "__init__.py"):
            if candidate.is_file():
                found = candidate.resolve()
                break
    _paths[key] = found
    return found


def _scan(path: Path) -> tuple[str, frozenset[str]]:
    """``(content digest, package modules imported)`` of ``path``, read again if it changed."""
    stamp = _stamp(path)
    known = _scanned.get(path)
    if known is not None and known[0] == stamp:
        return known[1], known[2]
    data = path.read_bytes()
    text = data.decode("utf-8", errors="replace")
    names: set[str] = {m.group(1) for m in _IMPORT.finditer(text)}
    for match in _FROM.finditer(text):
        module = match.group(1)
        names.add(module)
        for item in match.group(2).strip("()").split(","):
            item = item.split("#")[0].split(" as ")[0].strip()
            if item.isidentifier():
                names.add(f"{module}.{item}")  # a submodule, if one has that name
    digest = hashlib.sha256(data).hexdigest()
    _scanned[path] = (stamp, digest, frozenset(names))
    return digest, frozenset(names)


def dependencies(paths: tuple[Path, ...], package_dir: Path = _PACKAGE_DIR) -> list[Path]:
    """``paths`` and every file of the package they import, directly or not; sorted."""
    seen: set[Path] = set()
    todo = [p.resolve() for p in paths]
    while todo:
        path = todo.pop()
        if path in seen or not path.is_file():
            continue
        seen.add(path)
        for name in _scan(path)[1]:
            found = module_path(name, package_dir)
            if found is not None and found not in seen:
                todo.append(found)
    return sorted(seen)


def source_digest(paths: tuple[Path, ...], package_dir: Path = _PACKAGE_DIR) -> str:
    """A digest of the content of ``paths`` and of the package files they depend on.

    Kept per process while none of the files changes (each kernel's cache asks for one).
    """
    known = _digests.get(paths)
    if known is not None:
        try:
            if all(_stamp(path) == stamp for path, stamp in known[0]):
                return known[1]
        except OSError:
            pass
    files = dependencies(paths, package_dir)
    h = hashlib.sha256()
    for path in files:
        try:
            name = path.relative_to(package_dir).as_posix()
        except ValueError:  # a file outside the package (another module's step)
            name = path.as_posix()
        h.update(f"{name}\0{_scan(path)[0]}\n".encode())
    digest = h.hexdigest()
    _digests[paths] = ([(path, _scanned[path][0]) for path in files], digest)
    return digest


def _in_package(py_file: str) -> bool:
    try:
        Path(py_file).resolve().relative_to(_PACKAGE_DIR)
    except (ValueError, OSError):
        return False
    return True


# numba's own locators, in its order (before this one is put first).
_STOCK: list[Any] = [
    c for c in caching.CacheImpl._locator_classes if c.__name__ != "SourceTreeLocator"
]


class SourceTreeLocator(caching._CacheLocator):
    """numba's choice of cache directory, with the package's sources in the source stamp.

    For a function outside the package, :meth:`from_function` returns numba's own locator.
    """

    def __init__(self, inner: Any, py_func: Any, py_file: str) -> None:
        self._inner = inner
        self._py_file = py_file  # read by numba's warnings
        self._lineno = py_func.__code__.co_firstlineno
        extra = getattr(py_func, "bionic_reflex_sources", ())
        self._sources = (Path(py_file), *(Path(p) for p in extra))

    def ensure_cache_path(self) -> None:
        self._inner.ensure_cache_path()

    def get_cache_path(self) -> str:
        return str(self._inner.get_cache_path())

    def get_source_stamp(self) -> tuple[Any, str]:
        return self._inner.get_source_stamp(), source_digest(self._sources)

    def get_disambiguator(self) -> str:
        return str(self._inner.get_disambiguator())

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        for stock in _STOCK:
            inner = stock.from_function(py_func, py_file)
            if inner is not None:
                break
        else:
            return None
        return cls(inner, py_func, py_file) if _in_package(py_file) else inner


def install() -> None:
    """Put :class:`SourceTreeLocator` first in numba's list; drop our environment setting."""
    classes: list[Any] = list(caching.CacheImpl._locator_classes)
    if not any(c.__name__ == "SourceTreeLocator" for c in classes):
        first: list[Any] = [SourceTreeLocator, *classes]
        caching.CacheImpl._locator_classes = first
    if os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES") == LOCATOR_SETTING:
        del os.environ["NUMBA_CACHE_LOCATOR_CLASSES"]


install()

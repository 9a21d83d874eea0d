"""Test configuration: deterministic property-based tests on CI; numba's cache safe to share.

The suite runs in parallel (pytest-xdist, ``-n auto`` in pyproject): several worker processes
then compile the same ``cache=True`` kernels at once on a first run. numba writes each cache
file atomically, but its index update is a read-modify-write: two processes adding different
signatures of one kernel at once can pair a signature with the other's machine code. Each
index-and-data update (and each read) is therefore made under an exclusive lock on a file in
the cache directory, held only for the file operations.

A fresh tree has no machine code cached, and the workers' first tests compile the same kernels
at once: each compilation of a cached kernel therefore holds a lock of that kernel's (a file of
its own in the kernel's cache directory, never the file-operation lock above), and a worker that
waited for it loads what the other compiled from the cache instead of compiling it again. The
lock files live and go with the cache, so a deleted checkout leaves none in the temporary
directory. Kernels compiled at
run time without a cache (the loop with a replaced controller step) take no lock.

The slowest tests (marker ``slow``) are queued first, so that no worker starts one of them
while the other has nothing left to do (pyproject: ``--dist loadgroup`` without reordering).
"""

import contextlib
import functools
import hashlib
import os

from hypothesis import settings

import bionic_reflex  # noqa: F401 (first: sets numba's cache directory before numba is imported)

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: numba's own behaviour
    fcntl = None

from numba.core import caching
from numba.core.compiler_lock import global_compiler_lock
from numba.core.dispatcher import Dispatcher

LOCK_NAME = "bionic-reflex-cache.lock"


def compile_lock_path(dispatcher) -> str:
    """The compile lock of one kernel: a file in the kernel's cache directory (which numba has
    made by now), so each checkout, and each cache, has its own."""
    func = dispatcher.py_func
    key = f"{func.__module__}.{func.__qualname__}"
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    return os.path.join(dispatcher._cache._cache_path, f"compile-{digest}.lock")

# On CI (CI=true) hypothesis draws the same examples every run, so a red build is reproducible
# and never the luck of a new draw; locally it explores new examples each run.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@contextlib.contextmanager
def _file_lock(path: str):
    """An exclusive lock on the file ``path`` (none if it cannot be made)."""
    try:
        handle = open(path, "a")
    except OSError:
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield  # closing the file releases the lock


def _cache_lock(cache_path: str):
    """An exclusive lock on ``cache_path``'s lock file (none if it cannot be made)."""
    return _file_lock(os.path.join(cache_path, LOCK_NAME))


def _locked(method):
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with _cache_lock(self._cache_path):
            return method(self, *args, **kwargs)

    wrapper.bionic_reflex_locked = True
    return wrapper


if fcntl is not None and not getattr(caching.IndexDataCacheFile.save, "bionic_reflex_locked", 0):
    caching.IndexDataCacheFile.save = _locked(caching.IndexDataCacheFile.save)
    caching.IndexDataCacheFile.load = _locked(caching.IndexDataCacheFile.load)



_held: set[str] = set()  # the compile locks this process holds (compiles nest: the callees)


def _locked_compile(method):
    """Dispatcher.compile holding the kernel's lock (:func:`compile_lock_path`) while it loads or
    compiles the kernel.

    One lock per kernel: two workers compiling different kernels do not wait for each other. A
    kernel's callees are compiled inside its compilation and take their own locks; the call
    graph has no cycle, so neither does the waiting. numba's compiler lock is taken first, as
    the compilation itself takes it, so a process takes the two in one order.
    """

    @functools.wraps(method)
    def wrapper(self, sig):
        if isinstance(self._cache, caching.NullCache):
            return method(self, sig)
        with global_compiler_lock:
            path = compile_lock_path(self)
            if path in _held:
                return method(self, sig)
            _held.add(path)
            try:
                with _file_lock(path):
                    return method(self, sig)
            finally:
                _held.discard(path)

    wrapper.bionic_reflex_locked = True
    return wrapper


if fcntl is not None and not getattr(Dispatcher.compile, "bionic_reflex_locked", 0):
    Dispatcher.compile = _locked_compile(Dispatcher.compile)


def pytest_collection_modifyitems(config, items):
    """The tests marked ``slow`` first, each group in collection order."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)

"""Test configuration: deterministic property-based tests on CI; numba's cache safe to share.

The suite runs in parallel (pytest-xdist, ``-n auto`` in pyproject): several worker processes
then compile the same ``cache=True`` kernels at once on a first run. numba writes each cache
file atomically, but its index update is a read-modify-write: two processes adding different
signatures of one kernel at once can pair a signature with the other's machine code. Each
index-and-data update (and each read) is therefore made under an exclusive lock on a file in
the cache directory, held only for the file operations, never while compiling.
"""

import contextlib
import functools
import os

from hypothesis import settings

import bionic_reflex  # noqa: F401  (sets numba's cache directory before numba is imported)

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: numba's own behaviour
    fcntl = None

from numba.core import caching

LOCK_NAME = "bionic-reflex-cache.lock"

# On CI (CI=true) hypothesis draws the same examples every run, so a red build is reproducible
# and never the luck of a new draw; locally it explores new examples each run.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@contextlib.contextmanager
def _cache_lock(cache_path: str):
    """An exclusive lock on ``cache_path``'s lock file (none if it cannot be made)."""
    try:
        handle = open(os.path.join(cache_path, LOCK_NAME), "a")
    except OSError:
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield  # closing the file releases the lock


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

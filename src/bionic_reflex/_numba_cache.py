"""Where numba caches the compiled kernels, when the usual places cannot be written.

numba stores the machine code of ``cache=True`` functions in the ``__pycache__`` beside each
module, or else in the user's cache directory (``$XDG_CACHE_HOME/numba`` or
``~/.cache/numba``). When neither can be written (a read-only install, run by a user whose HOME
is read-only or missing), numba refuses to decorate the functions and every import fails.
:func:`configure` runs when this module is imported, first thing in ``bionic_reflex/__init__``
and so before numba is. It then points numba at a private directory under the system's temporary
directory (through ``NUMBA_CACHE_DIR``, which numba reads) or, if even that cannot be written,
turns caching off: the kernels are then compiled afresh in every process, and one line on stderr
says so.

:func:`uncached_kernels` tells whether the simulation's kernels have machine code in the cache,
so that the CLI can say before a first compilation (about 30 s) that it is not stuck.

numba keys a cached kernel on its own source file only; :func:`configure` also has it key the
kernel on every file of the package that the kernel's module imports (directly or through
others: :mod:`bionic_reflex._numba_locator`), so that an edit to a callee is not met by stale
machine code.

This module is a leaf: it imports nothing of ours but the locator (a leaf too, and only when
numba is imported already), and numba only when caching must be off (or, in
:func:`uncached_kernels`, when numba is imported already).
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def _writable(directory: Path) -> bool:
    """Whether a file can be created in ``directory`` (created if missing), as numba checks."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


def _in_tree_writable(package_dir: Path) -> bool:
    """Whether every directory of the package can hold a ``__pycache__`` with numba's files."""
    dirs = {p.parent for p in package_dir.rglob("*.py")} or {package_dir}
    return all(_writable(d / "__pycache__") for d in dirs)


def _user_cache_dir(env: dict[str, str]) -> Path | None:
    """The user-wide cache directory (its ``appdirs`` rule), or None if it has none here."""
    if sys.platform == "win32":
        base = env.get("LOCALAPPDATA")
        return Path(base) / "numba" if base else None
    if sys.platform == "darwin":
        home = env.get("HOME")
        return Path(home) / "Library" / "Caches" / "numba" if home else None
    base = env.get("XDG_CACHE_HOME") or (
        str(Path(env["HOME"]) / ".cache") if env.get("HOME") else ""
    )
    return Path(base) / "numba" if base else None


def choose_cache_dir(package_dir: Path, env: dict[str, str]) -> str | None:
    """The ``NUMBA_CACHE_DIR`` to use, ``""`` to run uncached, or None to leave numba's choice.

    Parameters
    ----------
    package_dir : pathlib.Path
        The installed package (where the ``__pycache__`` directories go).
    env : dict
        The environment (``NUMBA_CACHE_DIR``, ``XDG_CACHE_HOME``, ``HOME``, ``TMPDIR``).
    """
    given = env.get("NUMBA_CACHE_DIR")
    if given and _writable(Path(given)):
        return None
    if _in_tree_writable(package_dir):
        return None
    user = _user_cache_dir(env)
    if user is not None and _writable(user):
        return None
    for base in (env.get("TMPDIR"), tempfile.gettempdir(), "/tmp", "/var/tmp"):
        if not base:
            continue
        uid = os.getuid() if hasattr(os, "getuid") else "user"
        fallback = Path(base) / f"bionic-reflex-numba-cache-{uid}"
        if _writable(fallback):
            return str(fallback)
    return ""


def _key_on_sources() -> None:
    """Have numba key each kernel's cache on the package files its module imports too.

    :class:`bionic_reflex._numba_locator.SourceTreeLocator` does it; numba imports it by this
    setting at the first cached function (so ``import bionic_reflex`` does not import numba),
    or it is installed now if numba is imported already. A setting of the user's is kept.
    """
    setting = "bionic_reflex._numba_locator.SourceTreeLocator"
    if os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES", setting) != setting:
        return
    if "numba" in sys.modules:
        from bionic_reflex._numba_locator import install

        install()
        return
    os.environ["NUMBA_CACHE_LOCATOR_CLASSES"] = setting


def configure() -> None:
    """Give numba a writable cache directory, or turn caching off, before any kernel exists.

    With a cache, it is keyed on the package's sources as well (:func:`_key_on_sources`).
    """
    choice = choose_cache_dir(_PACKAGE_DIR, dict(os.environ))
    if choice != "":
        _key_on_sources()
    if choice is None:
        return
    if choice:
        os.environ["NUMBA_CACHE_DIR"] = choice
        if "numba" in sys.modules:  # imported before us: update the setting it read
            from numba.core import config

            # numba.core.config creates its settings at run time (inside a reload function)
            config.CACHE_DIR = choice  # type: ignore[attr-defined]
        return
    from numba.core.dispatcher import Dispatcher

    # A dispatcher that never enables caching compiles in memory only (numba's NullCache).
    Dispatcher.enable_caching = lambda self: None  # type: ignore[method-assign]
    print(
        "bionic-reflex: warning: no writable directory for numba's cache; compiling without it",
        file=sys.stderr,
    )


def uncached_kernels(
    prefix: str = "bionic_reflex.sim.", exclude: tuple[str, ...] = ()
) -> list[str]:
    """The kernels of the imported ``prefix`` modules (the simulation's) not compiled yet.

    Modules whose names start with one of ``exclude`` are left out (another command's kernels).

    A kernel here is a numba dispatcher with ``cache=True`` that is not inlined (inlined ones are
    compiled into their callers). Its first call compiles it (seconds each; about 30 s for the
    simulation) unless numba's cache index holds an entry for the current source. Kernels whose
    cache cannot be inspected count as cached, so the worst case is a missing notice.

    Returns
    -------
    list of str
        ``module.function`` names, empty when all are cached (or numba is not imported).
    """
    if "numba" not in sys.modules:
        return []
    from numba.core.caching import FunctionCache
    from numba.core.dispatcher import Dispatcher

    missing = []
    for name, module in list(sys.modules.items()):
        if not name.startswith(prefix) or name.startswith(exclude) or module is None:
            continue
        for attr, obj in list(vars(module).items()):
            if not isinstance(obj, Dispatcher) or obj.py_func.__module__ != name:
                continue
            if obj.targetoptions.get("inline", "never") != "never":
                continue
            cache = getattr(obj, "_cache", None)
            if not isinstance(cache, FunctionCache) or obj.overloads:
                continue  # not cached to disk, or already compiled in this process
            try:
                # numba's private cache-file method is unannotated
                cached = bool(cache._cache_file._load_index())  # type: ignore[no-untyped-call]
            except Exception:  # numba's private layout changed: say nothing rather than fail
                cached = True
            if not cached:
                missing.append(f"{name}.{attr}")
    return missing


configure()

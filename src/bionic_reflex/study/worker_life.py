"""The life of a local pool worker: tied to its parent, and how many of them a machine can hold.

A worker process ends when the process that started it dies, whatever killed it (Ctrl-C,
SIGTERM, SIGKILL, the out-of-memory killer): on Linux the kernel sends it SIGKILL
(``prctl(PR_SET_PDEATHSIG)``); elsewhere a watchdog thread polls the parent's pid. A worker
that finds its parent already gone (it died between the fork and the ``prctl`` call) exits at
once.

:func:`max_workers` bounds ``--workers`` by the cores this process may use and by the memory
available for workers of :data:`WORKER_FOOTPRINT_BYTES` each.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

from bionic_reflex.scenario.config import ConfigError

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
WATCHDOG_PERIOD_S = 0.5  # how often the fallback watchdog looks at the parent
WORKERS_PER_CORE = 4  # CPU-bound workers: more than a few per core only adds memory
# Resident memory of one forked worker running a sweep batch, measured at 94 to 102 MB (the
# model, numba's compiled kernels, numpy and pandas); rounded up.
WORKER_FOOTPRINT_BYTES = 110 * 2**20


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def available_memory_bytes() -> int | None:
    """Memory available for new processes without swapping (None if the OS does not say)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def max_workers() -> tuple[int, str]:
    """``(bound, why)``: the most local workers this machine can run, and what sets the bound."""
    cores = usable_cores()
    by_cores = WORKERS_PER_CORE * cores
    why = f"{WORKERS_PER_CORE} per usable core, {cores} cores"
    memory = available_memory_bytes()
    if memory is not None:
        by_memory = max(1, memory // WORKER_FOOTPRINT_BYTES)
        mb = WORKER_FOOTPRINT_BYTES // 2**20
        if by_memory < by_cores:
            return by_memory, (
                f"{memory / 2**30:.1f} GiB of memory available, about {mb} MB per worker"
            )
        why += f"; memory would allow {by_memory} workers of about {mb} MB"
    return by_cores, why


def check_workers(workers: object) -> int:
    """``workers`` as an int in ``1 ..`` :func:`max_workers`; ConfigError (one line) otherwise."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers must be an integer >= 1, got {workers!r}")
    bound, why = max_workers()
    if workers > bound:
        raise ConfigError(
            f"--workers {workers} is more than this machine can run: at most {bound} ({why})"
        )
    return workers


def _set_parent_death_signal() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies; False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        status: int = libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        return status == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    """Poll the parent's pid; end this process the moment it changes (the parent died)."""
    while os.getppid() == parent_pid:
        time.sleep(WATCHDOG_PERIOD_S)
    os._exit(1)


def tie_to_parent(parent_pid: int) -> None:
    """End this process when ``parent_pid`` (the process that started it) dies.

    The death signal is delivered when the thread that forked this process ends; the pool forks
    its workers from the thread that submits the tasks and waits for them, which outlives them.
    """
    armed = _set_parent_death_signal()
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)
    if not armed:
        threading.Thread(
            target=_watch_parent, args=(parent_pid,), name="parent-watchdog", daemon=True
        ).start()


def worker_init(parent_pid: int) -> None:
    """Initializer of a pool worker: tied to its parent, one thread, SIGTERM ends it.

    Ctrl-C reaches every process of the terminal's group; the parent handles it (cancels what
    has not started, keeps the results of the running tasks), so workers ignore SIGINT. SIGTERM
    keeps its default action: a worker that is sent it ends.
    """
    tie_to_parent(parent_pid)
    os.environ["NUMBA_NUM_THREADS"] = "1"
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    try:
        import numba

        # Read when (if ever) numba starts its threads. numba.config sets its attributes at
        # run time, so its stub does not list them.
        numba.config.NUMBA_NUM_THREADS = 1  # type: ignore[attr-defined]
    except ImportError:  # pragma: no cover - numba is a dependency
        pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


__all__ = [
    "WORKERS_PER_CORE",
    "WORKER_FOOTPRINT_BYTES",
    "available_memory_bytes",
    "check_workers",
    "max_workers",
    "tie_to_parent",
    "usable_cores",
    "worker_init",
]

"""Where a sweep's tasks run: this machine's cores, or an existing Dask distributed cluster.

An executor takes a list of tasks (a picklable function and its arguments; each a batch of
runs lasting about a second) and yields ``(task index, result)`` as tasks finish. Both
executors run the same function on the same arguments, so they give the same results.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import queue
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from bionic_reflex._extras import require
from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.study.dask_probe import CONNECT_TIMEOUT_S, probe_scheduler, unreachable
from bionic_reflex.study.stop_signals import DeferredStop, deferred_stop
from bionic_reflex.study.worker_life import check_workers, usable_cores, worker_init

POLL_S = 0.05  # how often an executor looks for finished tasks (and for a Ctrl-C held back)
CHECK_S = 5.0  # how often, while none finishes, it asks the scheduler for its workers
WORKER_WAIT_S = 30.0  # default: how long a Dask cluster may have no worker before we give up
EXECUTORS = ("local", "dask")
RESUME = "the finished results are stored: run the same command again to resume"

Task = tuple[Any, ...]


class ClusterError(RuntimeError):
    """The workers cannot run the tasks: a worker or the scheduler died, or none came up.

    The message is one line for the console; what was finished before is stored.
    """


class Executor(Protocol):
    """Runs tasks and yields ``(index, result)`` as they finish."""

    @property
    def n_workers(self) -> int:
        """Number of tasks that run at once."""
        ...

    def map_unordered(
        self, fn: Callable[..., Any], tasks: Sequence[Task]
    ) -> Iterator[tuple[int, Any]]:
        """Yield ``(i, fn(*tasks[i]))`` in the order the tasks finish."""
        ...

    def close(self) -> None:
        """Release the workers (or the connection)."""
        ...


class LocalExecutor:
    """Tasks in a pool of worker processes on this machine (``workers = 1``: in this process).

    Parameters
    ----------
    workers : int, optional
        Number of worker processes; default: the cores this process may use. At most
        :func:`~bionic_reflex.study.worker_life.max_workers` (a few per core, and what the
        available memory holds).

    Raises
    ------
    ConfigError
        If ``workers`` is not an integer >= 1 or exceeds the bound; the message names the bound.

    Notes
    -----
    The workers end with this process, whatever ends it (SIGKILL and the out-of-memory killer
    included): see :mod:`bionic_reflex.study.worker_life`.
    """

    def __init__(self, workers: int | None = None) -> None:
        self._workers = usable_cores() if workers is None else check_workers(workers)
        self._pool: ProcessPoolExecutor | None = None

    @property
    def n_workers(self) -> int:
        """Number of worker processes."""
        return self._workers

    def map_unordered(
        self, fn: Callable[..., Any], tasks: Sequence[Task]
    ) -> Iterator[tuple[int, Any]]:
        """Yield ``(i, fn(*tasks[i]))`` as tasks finish.

        On Ctrl-C (or SIGTERM), tasks not started are cancelled, those handed to the workers
        finish and are yielded, then the KeyboardInterrupt is re-raised; a second Ctrl-C ends
        the workers at once. While the iterator is open, the signals act only at its steps
        (:mod:`~bionic_reflex.study.stop_signals`): iterate it to its end or close it. A worker
        that dies (killed by a signal, or by the out-of-memory killer) ends the pool:
        :class:`ClusterError`.
        """
        if self._workers == 1:
            for i, args in enumerate(tasks):
                yield i, fn(*args)
            return
        # Ctrl-C and SIGTERM are held back to the points below where no lock of the pool is
        # held: raised anywhere else, they can leave the pool hung (stop_signals.py).
        with deferred_stop() as stop:
            # Fork: the workers inherit the compiled kernels; numba's threads never start here.
            method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
            self._pool = ProcessPoolExecutor(
                self._workers,
                mp_context=multiprocessing.get_context(method),
                initializer=worker_init,
                initargs=(os.getpid(),),
            )
            # Finished futures arrive in a queue (the pool's thread puts them), so a poll costs
            # the same however many tasks wait.
            finished: queue.SimpleQueue[Future[Any]] = queue.SimpleQueue()
            pending: dict[Future[Any], int] = {}
            for i, args in enumerate(tasks):
                future = self._pool.submit(fn, *args)
                pending[future] = i
                future.add_done_callback(finished.put)
            try:
                while pending:
                    stop.check()
                    try:
                        future = finished.get(timeout=POLL_S)
                    except queue.Empty:
                        continue
                    yield pending.pop(future), _result(future)
            except KeyboardInterrupt:
                # Keep the work in progress: cancel what has not started, let the tasks handed
                # to the workers (about a second each) finish, hand over their results, then
                # stop. A second Ctrl-C ends the workers instead; their tasks' results are lost.
                for future in pending:
                    future.cancel()
                running = {f for f in pending if not f.cancelled()}
                while running:
                    done, running = wait(running, timeout=0.0 if stop.urgent else POLL_S)
                    for future in done:
                        if future.exception() is None:
                            yield pending[future], future.result()
                    if stop.urgent:
                        break
                raise
            finally:
                self._finish(pending, stop)

    def _finish(self, pending: dict[Future[Any], int], stop: DeferredStop) -> None:
        """Cancel the tasks not started and shut the pool down, signals held back.

        The tasks running (a stop that is not Ctrl-C: an error, or the iterator closed early)
        are waited for, unless a Ctrl-C, SIGTERM or a second Ctrl-C comes: then their workers
        are ended.
        """
        pool = self._pool
        if pool is None:
            return
        for future in pending:
            future.cancel()
        running = {f for f in pending if not f.done()}
        while running and not (stop.requested or stop.urgent):
            _, running = wait(running, timeout=POLL_S)
        if running:
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                with contextlib.suppress(OSError, ValueError):
                    process.terminate()  # SIGTERM ends a worker at once (worker_init)
        pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None

    def close(self) -> None:
        """Cancel queued tasks and wait for the running ones (each lasts about a second)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """Tasks on an existing Dask distributed cluster.

    Parameters
    ----------
    scheduler : str
        The scheduler's address, e.g. ``tcp://10.0.0.5:8786``, or a ``distributed.Client``.
    wait_workers_s : float
        How long the cluster may have no worker (at the start, or after losing its workers)
        before :class:`ClusterError`; default :data:`WORKER_WAIT_S`.

    Raises
    ------
    ConfigError
        If the scheduler does not answer within :data:`CONNECT_TIMEOUT_S` (the message names
        it), or ``wait_workers_s`` is not a positive number.
    ClusterError
        If no worker joins within ``wait_workers_s``.
    """

    def __init__(self, scheduler: Any, wait_workers_s: float = WORKER_WAIT_S) -> None:
        Client = require("sweep", "distributed").Client

        if (
            isinstance(wait_workers_s, bool)
            or not isinstance(wait_workers_s, (int, float))
            or not 0.0 < wait_workers_s < float("inf")
        ):
            raise ConfigError(
                f"--wait-workers must be a number of seconds > 0, got {wait_workers_s!r}"
            )
        self._wait_s = float(wait_workers_s)
        if isinstance(scheduler, Client):
            self._client, self._own = scheduler, False
        else:
            if not isinstance(scheduler, str) or not scheduler:
                raise ConfigError("--executor dask needs --scheduler tcp://HOST:PORT")
            probe_scheduler(scheduler)
            try:
                self._client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
            except Exception as exc:  # the probe passed; anything else is still "cannot reach"
                raise ConfigError(unreachable(scheduler, exc)) from None
            self._own = True
        self._address = str(self._client.scheduler.address)
        # The client logs each failed reconnection with a traceback; the failure is reported
        # here in one line (ClusterError), so its log is muted while this executor lives.
        self._log = logging.getLogger("distributed.client")
        self._log_level = self._log.level
        self._log.setLevel(logging.CRITICAL)
        try:
            self._client.wait_for_workers(1, timeout=self._wait_s)
        except Exception as exc:
            self.close()
            if isinstance(exc, TimeoutError):
                raise ClusterError(self._no_worker("has no worker")) from None
            raise ClusterError(self._lost(exc)) from None

    @property
    def n_workers(self) -> int:
        """Total worker threads of the cluster (at least 1)."""
        nthreads: dict[str, int] = self._client.nthreads()
        return max(1, sum(nthreads.values()))

    def _no_worker(self, what: str) -> str:
        return (
            f"the Dask scheduler at {self._address!r} {what} after waiting {self._wait_s:g} s "
            "(--wait-workers SECONDS waits longer)"
        )

    def _lost(self, exc: BaseException) -> str:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if "scheduler-connection-lost" in reason:
            reason = "the connection to the scheduler was lost"
        return f"lost the Dask cluster at {self._address!r} ({reason}); {RESUME}"

    def map_unordered(
        self, fn: Callable[..., Any], tasks: Sequence[Task]
    ) -> Iterator[tuple[int, Any]]:
        """Yield ``(i, fn(*tasks[i]))`` as tasks finish; on Ctrl-C cancel the rest and re-raise.

        A lost scheduler, a worker that died running a task, or no worker left for
        ``wait_workers_s`` ends the tasks with :class:`ClusterError` (one line).
        """
        as_completed = require("sweep", "distributed").as_completed

        # Ctrl-C and SIGTERM are held back to the polls below, as for the local pool: raised
        # inside the client's calls, which wait on its event loop's thread, they could hang it.
        with deferred_stop() as stop:
            futures = [self._client.submit(fn, *args, pure=False) for args in tasks]
            index = {f.key: i for i, f in enumerate(futures)}
            finished = as_completed(futures, loop=self._client.loop)
            workerless_since: float | None = None
            checked = time.monotonic()
            try:
                while not finished.is_empty():
                    stop.check()
                    done = finished.next_batch(block=False)
                    if not done:
                        time.sleep(POLL_S)
                        if time.monotonic() - checked >= min(CHECK_S, self._wait_s):
                            workerless_since = self._check_workers(workerless_since)
                            checked = time.monotonic()
                        continue
                    for future in done:
                        stop.check()  # before each result: the caller's Ctrl-C acts first
                        try:
                            result = future.result()
                        except _cluster_faults() as exc:
                            raise ClusterError(self._lost(exc)) from None
                        yield index[future.key], result
            finally:
                try:
                    self._client.cancel([f for f in futures if not f.done()])
                except Exception:  # the scheduler may be gone; nothing is left to cancel then
                    pass

    def _check_workers(self, since: float | None) -> float | None:
        """While tasks wait: the time the cluster has been without workers (None if it has some).

        ClusterError when the scheduler is gone or it has had none for ``wait_workers_s``.
        """
        try:
            n = len(self._client.nthreads())
        except Exception as exc:
            raise ClusterError(self._lost(exc)) from None
        if n:
            return None
        now = time.monotonic()
        if since is not None and now - since >= self._wait_s:
            raise ClusterError(self._no_worker(f"has had no worker ({RESUME})"))
        return since if since is not None else now

    def close(self) -> None:
        """Close the connection if this executor opened it."""
        if self._own:
            try:
                self._client.close(timeout=CONNECT_TIMEOUT_S)
            except Exception:  # a lost scheduler: the connection is gone already
                pass
        if hasattr(self, "_log") and self._client.status in ("closed", "closing"):
            self._log.setLevel(self._log_level)


def _result(future: Future[Any]) -> Any:
    """A pool task's result; a worker that died ends the pool (:class:`ClusterError`)."""
    try:
        return future.result()
    except BrokenProcessPool:
        raise ClusterError(
            f"a worker process died (killed by a signal, or by the out-of-memory killer); {RESUME}"
        ) from None


def _cluster_faults() -> tuple[type[BaseException], ...]:
    """Exceptions that mean the cluster, not the task, failed."""
    from concurrent.futures import CancelledError

    from distributed.comm.core import CommClosedError
    from distributed.scheduler import KilledWorker

    return (CancelledError, CommClosedError, KilledWorker, OSError, TimeoutError)


def make_executor(
    kind: str = "local",
    workers: int | None = None,
    scheduler: Any = None,
    wait_workers_s: float | None = None,
) -> LocalExecutor | DaskExecutor:
    """An executor by name: ``local`` (``workers`` processes) or ``dask`` (``scheduler``)."""
    if kind == "local":
        if scheduler is not None:
            raise ConfigError("--scheduler applies to --executor dask only")
        if wait_workers_s is not None:
            raise ConfigError("--wait-workers applies to --executor dask only")
        return LocalExecutor(workers)
    if kind == "dask":
        if workers is not None:
            raise ConfigError("--workers applies to --executor local only (Dask has its own)")
        wait_s = WORKER_WAIT_S if wait_workers_s is None else wait_workers_s
        return DaskExecutor(scheduler, wait_s)
    raise ConfigError(f"unknown executor {kind!r} (known: {', '.join(EXECUTORS)})")


__all__ = [
    "CONNECT_TIMEOUT_S",
    "EXECUTORS",
    "WORKER_WAIT_S",
    "ClusterError",
    "DaskExecutor",
    "Executor",
    "LocalExecutor",
    "make_executor",
]

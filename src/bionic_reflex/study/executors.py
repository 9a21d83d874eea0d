"""Where a sweep's tasks run: this machine's cores, or an existing Dask distributed cluster.

An executor takes a list of tasks (a picklable function and its arguments; each a batch of
runs lasting about a second) and yields ``(task index, result)`` as tasks finish. Both
executors run the same function on the same arguments, so they give the same results.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import socket
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol

from bionic_reflex._extras import require
from bionic_reflex.scenario.config import ConfigError

CONNECT_TIMEOUT_S = 5.0
EXECUTORS = ("local", "dask")

Task = tuple[Any, ...]


class Executor(Protocol):
    """Runs tasks and yields ``(index, result)`` as they finish."""

    @property
    def n_workers(self) -> int:
        """Number of tasks that run at once."""
        ...

    def map_unordered(self, fn: Callable[..., Any], tasks: Sequence[Task]) -> Iterator[tuple]:
        """Yield ``(i, fn(*tasks[i]))`` in the order the tasks finish."""
        ...

    def close(self) -> None:
        """Release the workers (or the connection)."""
        ...


def _worker_init() -> None:
    """Each worker process runs one task at a time on one core: numba uses one thread.

    Ctrl-C (and a SIGTERM to the process group) reaches every process; the parent handles it
    and shuts the pool down, so workers ignore both.
    """
    os.environ["NUMBA_NUM_THREADS"] = "1"
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    try:
        import numba

        numba.config.NUMBA_NUM_THREADS = 1  # read when (if ever) numba starts its threads
    except ImportError:  # pragma: no cover - numba is a dependency
        pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


class LocalExecutor:
    """Tasks in a pool of worker processes on this machine (``workers = 1``: in this process).

    Parameters
    ----------
    workers : int, optional
        Number of worker processes; default: the cores this process may use.
    """

    def __init__(self, workers: int | None = None) -> None:
        if workers is None:
            workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ConfigError(f"--workers must be an integer >= 1, got {workers!r}")
        self._workers = workers
        self._pool: ProcessPoolExecutor | None = None

    @property
    def n_workers(self) -> int:
        """Number of worker processes."""
        return self._workers

    def map_unordered(self, fn: Callable[..., Any], tasks: Sequence[Task]) -> Iterator[tuple]:
        """Yield ``(i, fn(*tasks[i]))`` as tasks finish.

        On Ctrl-C, tasks not started are cancelled, the running ones finish and are yielded,
        then the KeyboardInterrupt is re-raised.
        """
        if self._workers == 1:
            for i, args in enumerate(tasks):
                yield i, fn(*args)
            return
        # Fork: the workers inherit the compiled kernels; numba's threads are never started here.
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        self._pool = ProcessPoolExecutor(
            self._workers, mp_context=multiprocessing.get_context(method), initializer=_worker_init
        )
        pending: dict[Future, int] = {self._pool.submit(fn, *a): i for i, a in enumerate(tasks)}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield pending.pop(future), future.result()
        except KeyboardInterrupt:
            # Keep the work in progress: cancel what has not started, let the running tasks
            # (about a second each) finish, hand over their results, then stop.
            for future in pending:
                future.cancel()
            running = [f for f in pending if not f.cancelled()]
            for future in wait(running).done:
                if future.exception() is None:
                    yield pending[future], future.result()
            raise
        finally:
            self.close()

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

    Raises
    ------
    ConfigError
        If the scheduler does not answer within :data:`CONNECT_TIMEOUT_S`; the message names it.
    """

    def __init__(self, scheduler: Any) -> None:
        Client = require("sweep", "distributed").Client

        if isinstance(scheduler, Client):
            self._client, self._own = scheduler, False
            return
        if not isinstance(scheduler, str) or not scheduler:
            raise ConfigError("--executor dask needs --scheduler tcp://HOST:PORT")
        _probe_scheduler(scheduler)
        try:
            self._client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except Exception as exc:  # the probe passed; anything else is still "cannot reach"
            raise ConfigError(_unreachable(scheduler, exc)) from None
        self._own = True

    @property
    def n_workers(self) -> int:
        """Total worker threads of the cluster (at least 1)."""
        return max(1, sum(self._client.nthreads().values()))

    def map_unordered(self, fn: Callable[..., Any], tasks: Sequence[Task]) -> Iterator[tuple]:
        """Yield ``(i, fn(*tasks[i]))`` as tasks finish; on Ctrl-C cancel the rest and re-raise."""
        as_completed = require("sweep", "distributed").as_completed

        futures = [self._client.submit(fn, *args, pure=False) for args in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for future in as_completed(futures, loop=self._client.loop):
                yield index[future.key], future.result()
        finally:
            self._client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        """Close the connection if this executor opened it."""
        if self._own:
            self._client.close()


def _unreachable(address: str, exc: BaseException) -> str:
    reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return (
        f"cannot reach the Dask scheduler at {address!r} within {CONNECT_TIMEOUT_S:g} s ({reason})"
    )


def _probe_scheduler(address: str) -> None:
    """Connect to ``address`` and shake hands as Dask does; ConfigError if that fails.

    A refused or unroutable TCP address fails at once or within :data:`CONNECT_TIMEOUT_S`; a
    server that is not a Dask scheduler fails the handshake. No client is left behind.
    """
    import asyncio

    comm = require("sweep", "distributed.comm")
    connect, parse_address = comm.connect, comm.parse_address

    try:
        scheme, location = parse_address(address)
    except (ValueError, TypeError) as exc:
        raise ConfigError(
            f"--scheduler {address!r} is not an address like tcp://HOST:PORT ({exc})"
        ) from None
    if scheme == "tcp":
        host, _, port = location.rpartition(":")
        if not host or not port.isdigit():
            raise ConfigError(f"--scheduler {address!r} is not an address like tcp://HOST:PORT")
        try:
            with socket.create_connection((host.strip("[]"), int(port)), CONNECT_TIMEOUT_S):
                pass
        except (OSError, ValueError) as exc:
            raise ConfigError(_unreachable(address, exc)) from None

    async def handshake() -> None:
        comm = await asyncio.wait_for(
            connect(address, timeout=CONNECT_TIMEOUT_S), CONNECT_TIMEOUT_S
        )
        await comm.close()

    try:
        asyncio.run(handshake())
    except (OSError, TimeoutError) as exc:
        raise ConfigError(_unreachable(address, exc)) from None
    except Exception:
        raise ConfigError(
            f"the server at {address!r} did not answer as a Dask scheduler (handshake failed)"
        ) from None


def make_executor(
    kind: str = "local", workers: int | None = None, scheduler: Any = None
) -> LocalExecutor | DaskExecutor:
    """An executor by name: ``local`` (``workers`` processes) or ``dask`` (``scheduler``)."""
    if kind == "local":
        if scheduler is not None:
            raise ConfigError("--scheduler applies to --executor dask only")
        return LocalExecutor(workers)
    if kind == "dask":
        if workers is not None:
            raise ConfigError("--workers applies to --executor local only (Dask has its own)")
        return DaskExecutor(scheduler)
    raise ConfigError(f"unknown executor {kind!r} (known: {', '.join(EXECUTORS)})")


__all__ = [
    "CONNECT_TIMEOUT_S",
    "EXECUTORS",
    "DaskExecutor",
    "Executor",
    "LocalExecutor",
    "make_executor",
]

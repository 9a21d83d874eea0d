"""Ctrl-C and SIGTERM, held back to the points where a pool of workers can stop safely.

Python runs a signal's handler in the main thread between any two bytecodes, and the handler
raises there (``KeyboardInterrupt`` for Ctrl-C; the CLI's SIGTERM handler raises it too). Inside
:mod:`concurrent.futures` that can leave a lock held for ever: ``wait()`` takes the futures'
locks one after the other, and an exception between two of them leaves the first ones taken. The
pool's manager thread then blocks on such a lock, no result comes back, and a sweep stopped by
Ctrl-C never exits (it was seen: both workers idle, the parent waiting for them).

While an executor hands out tasks, :func:`deferred_stop` replaces the Python-level handlers of
these signals by one that only notes the signal. The executor polls :meth:`DeferredStop.check`
between its waits, which then calls the handler that was in place, at a point where no lock of
the pool is held. A second signal asks for more than the finishing of the running tasks:
:attr:`DeferredStop.urgent` tells the executor to end its workers.

Signals whose action is not a Python function (ignored, or the default action, such as
SIGTERM's: the process ends, its workers with it) are left as they are, and so is everything
outside the main thread, where no handler can be set. A process forked inside the block (a
pool's worker) starts with the handlers of before it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

Handler = Callable[[int, FrameType | None], Any]


class DeferredStop:
    """The stop signals noted while :func:`deferred_stop` holds them back."""

    def __init__(self) -> None:
        self._previous: dict[int, Handler] = {}
        self._noted: list[int] = []
        self._acted = 0

    @property
    def requested(self) -> bool:
        """Whether a signal came that has not been acted on."""
        return len(self._noted) > self._acted

    @property
    def urgent(self) -> bool:
        """Whether two or more signals came (the user asks to stop now, not after the tasks)."""
        return len(self._noted) >= 2

    def note(self, signum: int, frame: FrameType | None) -> None:
        """The handler in place while held back: remember the signal, nothing else."""
        self._noted.append(signum)

    def check(self) -> None:
        """Act on a noted signal: call the handler it had before (which raises, as a rule)."""
        while self.requested:
            signum = self._noted[self._acted]
            self._acted += 1
            self._previous[signum](signum, None)


_ACTIVE: list[DeferredStop] = []  # the blocks holding signals back, innermost last


def _restore(stop: DeferredStop) -> None:
    for signum, handler in stop._previous.items():
        with contextlib.suppress(ValueError):  # off the main thread (a late finalizer)
            signal.signal(signum, handler)


def _after_fork_in_child() -> None:
    """A process forked inside the block (a pool's worker) gets the handlers of before it."""
    for stop in reversed(_ACTIVE):
        _restore(stop)
    _ACTIVE.clear()


if hasattr(os, "register_at_fork"):  # not on Windows, which has no fork either
    os.register_at_fork(after_in_child=_after_fork_in_child)


@contextlib.contextmanager
def deferred_stop(signums: tuple[int, ...] = STOP_SIGNALS) -> Iterator[DeferredStop]:
    """Hold back the Python-level handlers of ``signums`` while the block runs.

    Yields
    ------
    DeferredStop
        Poll :meth:`~DeferredStop.check` where stopping is safe. A signal noted but not acted on
        when the block ends is acted on then, after the handlers are restored: at once if the
        block ends normally, and in place of the exception it ends with unless that is a
        KeyboardInterrupt already.
    """
    stop = DeferredStop()
    if threading.current_thread() is threading.main_thread():
        for signum in signums:
            handler = signal.getsignal(signum)
            if callable(handler):
                stop._previous[signum] = handler
                signal.signal(signum, stop.note)
    _ACTIVE.append(stop)
    try:
        yield stop
    except BaseException as exc:
        _ACTIVE.remove(stop)
        _restore(stop)
        if not isinstance(exc, KeyboardInterrupt):
            stop.check()
        raise
    _ACTIVE.remove(stop)
    _restore(stop)
    stop.check()


__all__ = ["STOP_SIGNALS", "DeferredStop", "deferred_stop"]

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
outside the main thread, where no handler can be set.
"""

from __future__ import annotations

import contextlib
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


@contextlib.contextmanager
def deferred_stop(signums: tuple[int, ...] = STOP_SIGNALS) -> Iterator[DeferredStop]:
    """Hold back the Python-level handlers of ``signums`` while the block runs.

    Yields
    ------
    DeferredStop
        Poll :meth:`~DeferredStop.check` where stopping is safe. A signal noted but not acted on
        when the block ends normally is acted on then, after the handlers are restored.
    """
    stop = DeferredStop()
    if threading.current_thread() is threading.main_thread():
        for signum in signums:
            handler = signal.getsignal(signum)
            if callable(handler):
                stop._previous[signum] = handler
                signal.signal(signum, stop.note)
    try:
        yield stop
    finally:
        for signum, handler in stop._previous.items():
            signal.signal(signum, handler)
    stop.check()


__all__ = ["STOP_SIGNALS", "DeferredStop", "deferred_stop"]

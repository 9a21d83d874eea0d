"""Running a compiled loop so that Ctrl-C stops it, and the errors of a run that did not finish."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np


class SimulationError(RuntimeError):
    """The run diverged; the message names the time, the quantity and its value."""


class SimulationInterrupted(KeyboardInterrupt):
    """The run was interrupted (Ctrl-C) and stopped cleanly; nothing was returned.

    Attributes
    ----------
    time_s : float
        Simulated time reached when the run stopped (s).
    """

    def __init__(self, time_s: float) -> None:
        super().__init__(f"interrupted at t = {time_s:.6g} s")
        self.time_s = float(time_s)


def divergence(quantity: str, value: float) -> str:
    """What diverged, for a message: ``theta1_rad = 7.1 ran away beyond a full turn``."""
    if quantity == "theta1_rad" and np.isfinite(value):
        return f"{quantity} = {value:.6g} ran away beyond a full turn (|theta1| > 2 pi rad)"
    return f"{quantity} became {value}"


# How often the waiting thread wakes to notice Ctrl-C (s), and how long it then waits for the
# loop, which checks its stop flag once per control period, to return.
_POLL_S = 0.05
_STOP_WAIT_S = 0.4


def call_interruptibly(kernel: Callable[..., Any], stop: np.ndarray, *args: Any) -> Any:
    """Call a compiled loop that releases the GIL in a worker thread, so that Ctrl-C stops it.

    The calling (main) thread waits in short waits, where a KeyboardInterrupt can arrive; it then
    sets ``stop[0] = 1``, which the loop checks once per control period, and waits up to
    ``_STOP_WAIT_S`` for it to return its status (a loop still being compiled is left to finish
    in its daemon thread).

    Parameters
    ----------
    kernel : numba dispatcher
        Compiled with ``nogil=True``; called as ``kernel(*args)`` (``stop`` among ``args``).
    stop : numpy.ndarray of int64, shape (1,)
        The flag the loop polls.

    Returns
    -------
    Whatever ``kernel`` returns. A KeyboardInterrupt is re-raised if the loop could not report
    the time it reached (then as :class:`SimulationInterrupted` at 0 s).
    """
    outcome: dict[str, object] = {}
    # An Event, not Thread.join: a join interrupted by Ctrl-C can report a live thread as done.
    done = threading.Event()

    def work() -> None:
        try:
            outcome["value"] = kernel(*args)
        except BaseException as exc:  # handed to the caller's thread
            outcome["error"] = exc
        finally:
            done.set()

    threading.Thread(target=work, name="bionic-reflex-loop", daemon=True).start()
    try:
        while not done.wait(_POLL_S):
            pass
    except KeyboardInterrupt:
        stop[0] = 1
        if not done.wait(_STOP_WAIT_S):
            raise SimulationInterrupted(0.0) from None
    if "error" in outcome:
        raise outcome["error"]  # type: ignore[misc]
    return outcome["value"]

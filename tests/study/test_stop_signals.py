"""Ctrl-C and SIGTERM held back while the executors hand out tasks (study/stop_signals.py).

A KeyboardInterrupt raised at an arbitrary bytecode inside concurrent.futures can leave one of
its locks held, and the sweep then hangs instead of stopping (it did: a sweep sent Ctrl-C in the
suite never exited). These tests send the signals to this process and check where they act:
never inside the block that holds them back, at the executor's next poll, the handler restored.
"""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from bionic_reflex.study.executors import LocalExecutor
from bionic_reflex.study.stop_signals import deferred_stop


@pytest.fixture
def default_sigint():
    """Ctrl-C raising KeyboardInterrupt, as in a terminal (a backgrounded suite may ignore it)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _interrupt_self() -> None:
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)  # the handler runs in this thread, here, without the deferral


def test_a_signal_in_the_block_is_noted_and_raised_at_the_check(default_sigint) -> None:
    with deferred_stop() as stop:
        _interrupt_self()  # not raised here
        assert stop.requested and not stop.urgent
        with pytest.raises(KeyboardInterrupt):
            stop.check()
        assert not stop.requested
        stop.check()  # acted on once
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_signal_left_unchecked_is_raised_when_the_block_ends(default_sigint) -> None:
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_stop():
            _interrupt_self()
            reached.append("end of block")
    assert reached == ["end of block"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_ignored_signal_and_another_thread_are_left_alone(default_sigint) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with deferred_stop():
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # its action is the process's
        assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    seen = []

    def off_main() -> None:
        with deferred_stop() as stop:
            seen.append((signal.getsignal(signal.SIGINT), stop.requested))

    thread = threading.Thread(target=off_main)
    thread.start()
    thread.join()
    assert seen == [(signal.default_int_handler, False)]


def _task(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_ctrl_c_in_the_consumer_keeps_the_running_tasks_and_stops(default_sigint) -> None:
    """Ctrl-C while the caller stores a result: not raised in the caller's code; the tasks
    running then are yielded, the others cancelled, then KeyboardInterrupt; the handler back."""
    tasks = [(0.0,), *[(0.3,)] * 10]
    got = []
    with pytest.raises(KeyboardInterrupt):
        for i, _ in LocalExecutor(2).map_unordered(_task, tasks):
            got.append(i)
            if len(got) == 1:
                _interrupt_self()
                time.sleep(0.2)  # still the caller's code: the signal waits
                got.append("stored")
    assert got[:2] == [0, "stored"]
    assert 1 <= len(got) - 2 < len(tasks) - 1  # the running tasks finished; the rest did not
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_second_ctrl_c_ends_the_workers_instead_of_waiting(default_sigint) -> None:
    tasks = [(0.0,), (600.0,), (600.0,)]
    start = time.monotonic()
    results = LocalExecutor(2).map_unordered(_task, tasks)
    assert next(results)[0] == 0
    _interrupt_self()
    _interrupt_self()
    with pytest.raises(KeyboardInterrupt):
        next(results)
    # The long tasks were not waited for (a hang guard far below their 600 s, not a speed bound).
    assert time.monotonic() - start < 300.0
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler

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
    """Ctrl-C raising KeyboardInterrupt, as in a terminal (a backgrounded suite may ignore it);
    SIGTERM's handler kept as it was found."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    previous_term = signal.getsignal(signal.SIGTERM)
    yield
    signal.signal(signal.SIGINT, previous)
    signal.signal(signal.SIGTERM, previous_term)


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
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # restored by the fixture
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
    got: list[object] = []
    with pytest.raises(KeyboardInterrupt):
        for i, _ in LocalExecutor(2).map_unordered(_task, tasks):
            got.append(i)
            if len(got) == 1:
                _interrupt_self()
                time.sleep(0.2)  # still the caller's code: the signal waits
                got.append("stored")
    assert isinstance(got[0], int) and got[1] == "stored"
    assert 1 <= len(got) - 2 < len(tasks) - 1  # the running tasks finished; the rest did not
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# Tasks far longer than the hang guards below: a stop that waited for them would fail the test.
LONG_S = 120.0
GUARD_S = 60.0


def test_a_second_ctrl_c_ends_the_workers_instead_of_waiting(default_sigint) -> None:
    tasks = [(0.0,), (LONG_S,), (LONG_S,)]
    start = time.monotonic()
    results = LocalExecutor(2).map_unordered(_task, tasks)
    assert next(results)[0] == 0
    _interrupt_self()
    _interrupt_self()
    with pytest.raises(KeyboardInterrupt):
        next(results)
    assert time.monotonic() - start < GUARD_S  # a hang guard, not a speed bound
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_two_ctrl_c_before_the_next_step_still_hand_over_finished_tasks(default_sigint) -> None:
    """Both signals come while the caller works, after the other quick task finished: its
    result is handed over, the long one's worker ended."""
    tasks = [(0.0,), (0.0,), (LONG_S,)]
    start = time.monotonic()
    results = LocalExecutor(2).map_unordered(_task, tasks)
    got = [next(results)[0]]
    time.sleep(0.5)  # the other quick task finishes meanwhile
    _interrupt_self()
    _interrupt_self()
    with pytest.raises(KeyboardInterrupt):
        for i, _ in results:
            got.append(i)
    assert sorted(got) == [0, 1]
    assert time.monotonic() - start < GUARD_S


def test_an_iterator_closed_early_with_a_ctrl_c_held_back_raises_it(default_sigint) -> None:
    """Closed with its tasks running and a Ctrl-C noted: the workers are ended rather than
    waited for, the Ctrl-C is raised by the close, and the handler is back."""
    results = LocalExecutor(2).map_unordered(_task, [(0.0,), (LONG_S,), (LONG_S,)])
    start = time.monotonic()
    next(results)
    _interrupt_self()
    with pytest.raises(KeyboardInterrupt):
        results.close()
    assert time.monotonic() - start < GUARD_S
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_sigterm_through_a_raising_handler_stops_the_pool_as_ctrl_c_does(default_sigint) -> None:
    """The CLI's SIGTERM handler raises KeyboardInterrupt: held back and raised at a step."""

    def terminate(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    got = []
    with pytest.raises(KeyboardInterrupt):
        for i, _ in LocalExecutor(2).map_unordered(_task, [(0.0,), *[(0.3,)] * 6]):
            got.append(i)
            if len(got) == 1:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)
                got.append("stored")
    assert got[1] == "stored" and len(got) < 8
    assert signal.getsignal(signal.SIGTERM) is terminate


def test_ctrl_c_during_a_dask_map_is_held_back_to_its_next_step(default_sigint) -> None:
    """The Dask executor holds Ctrl-C back too: not raised in the caller's code, raised at the
    next step, the remaining tasks cancelled, the handler back."""
    from distributed import LocalCluster

    from bionic_reflex.study.executors import DaskExecutor

    with LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        executor = DaskExecutor(cluster.scheduler_address)
        try:
            got: list[object] = []
            with pytest.raises(KeyboardInterrupt):
                for i, _ in executor.map_unordered(_task, [(0.0,), *[(0.3,)] * 6]):
                    got.append(i)
                    if len(got) == 1:
                        _interrupt_self()
                        time.sleep(0.2)  # still the caller's code: the signal waits
                        got.append("stored")
            assert got[1] == "stored" and len(got) == 2
            assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        finally:
            executor.close()

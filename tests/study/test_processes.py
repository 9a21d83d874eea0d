"""Local pool workers live and die with their parent, and ``--workers`` has a bound.

A sweep or a tuning study runs its batches in forked worker processes. Whatever ends the parent
(SIGKILL, the out-of-memory killer) ends them too; SIGTERM ends a worker; a worker whose parent
died before it was armed exits at once; without prctl a watchdog thread does the job. The
deaths are polled for with a generous timeout: the tests tell "ends" from "lives on", never
how fast.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from bionic_reflex import cli
from bionic_reflex.study import worker_life
from bionic_reflex.study.executors import LocalExecutor
from bionic_reflex.study.worker_life import check_workers, max_workers, tie_to_parent

GONE_WITHIN_S = 60.0  # generous: a loaded machine; a surviving worker lives for minutes

# Runs of a minute each, one per task: the workers are busy when the parent is killed.
SWEEP = """
base = "step-response"
batch_runs = 1
[set]
"simulation.duration_s" = 60.0
[grid]
"impedance.desired_damping" = [150.0, 170.0, 190.0, 210.0]
"""

TUNE = """
base = "step-response"
seed = 1
n_trials = 3
[set]
"simulation.duration_s" = 60.0
[random]
n_samples = 2
"impedance.desired_damping" = { uniform = [150.0, 250.0] }
[params]
"impedance.desired_stiffness" = { low = 200.0, high = 400.0 }
[objective]
metric = "step.overshoot_pct"  # a metric of the step response
statistic = "max"
"""


def _gone(procs: list[psutil.Process]) -> list[psutil.Process]:
    """Wait up to GONE_WITHIN_S for the processes to end; return those still alive."""
    deadline = time.monotonic() + GONE_WITHIN_S
    while True:
        alive = []
        for p in procs:
            try:
                if p.status() != psutil.STATUS_ZOMBIE:
                    alive.append(p)
            except psutil.NoSuchProcess:
                pass
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.2)


def _children(proc: subprocess.Popen, n: int, timeout_s: float = 300.0) -> list[psutil.Process]:
    """The process's children once there are ``n`` of them (after the warm-up compile)."""
    parent = psutil.Process(proc.pid)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        kids = parent.children(recursive=True)
        if len(kids) >= n:
            return kids
        time.sleep(0.2)
    raise AssertionError(f"no {n} workers within {timeout_s} s")


def _kill_and_check(argv: list[str], tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "bionic_reflex.cli", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    kids: list[psutil.Process] = []
    try:
        kids = _children(proc, 2)
        time.sleep(1.0)  # into the tasks
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        alive = _gone(kids)
        assert not alive, f"workers {[p.pid for p in alive]} outlived their SIGKILLed parent"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for p in kids:  # on failure, leave nothing behind
            try:
                p.kill()
            except psutil.NoSuchProcess:
                pass


def test_sigkill_of_a_sweep_ends_its_workers(tmp_path) -> None:
    """Fails on a pool whose workers only notice their parent's death when their task ends."""
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP, encoding="utf-8")
    argv = ["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "2", "--no-progress"]
    _kill_and_check([*argv, "--no-figures"], tmp_path)


def test_sigkill_of_a_tune_ends_its_workers(tmp_path) -> None:
    spec = tmp_path / "tune.toml"
    spec.write_text(TUNE, encoding="utf-8")
    argv = ["tune", str(spec), "--out", str(tmp_path / "o"), "--workers", "2", "--quiet"]
    _kill_and_check([*argv, "--no-figures"], tmp_path)


def _sleeper(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


def _pid() -> int:
    return os.getpid()


def test_sigterm_ends_a_worker_and_the_pool_fails_in_one_line() -> None:
    """A worker ignoring SIGTERM (the old initializer) would finish its task and return."""
    from bionic_reflex.study.executors import ClusterError

    executor = LocalExecutor(2)
    results = executor.map_unordered(_sleeper, [(0.0,), (120.0,), (120.0,)])
    first = next(results)[1]  # a worker that ran the quick task and now runs a long one
    os.kill(first, signal.SIGTERM)
    with pytest.raises(ClusterError, match="a worker process died") as info:
        next(results)
    assert "\n" not in str(info.value)
    try:
        assert not _gone([psutil.Process(first)])
    except psutil.NoSuchProcess:
        pass  # ended and reaped already


def _grandchild_script(prctl: bool) -> str:
    """A middle process forks a tied worker, prints its pid, and SIGKILLs itself."""
    disarm = "" if prctl else "worker_life._set_parent_death_signal = lambda: False\n"
    return (
        "import os, signal, sys, time\n"
        "from bionic_reflex.study import worker_life\n" + disarm + "parent = os.getpid()\n"
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    worker_life.tie_to_parent(parent)\n"
        "    time.sleep(600)\n"
        "    os._exit(0)\n"
        "print(pid, flush=True)\n"
        "time.sleep(1.0)\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )


@pytest.mark.parametrize("prctl", [True, False], ids=["prctl", "watchdog"])
def test_a_tied_worker_ends_with_its_killed_parent(prctl) -> None:
    """Both ways: the kernel's parent-death signal, and the watchdog where prctl is missing."""
    out = subprocess.run(
        [sys.executable, "-c", _grandchild_script(prctl)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == -signal.SIGKILL, out.stderr
    assert out.stdout.strip(), out.stderr
    worker = psutil.Process(int(out.stdout.split()[0]))
    try:
        assert not _gone([worker])
    finally:
        try:
            worker.kill()
        except psutil.NoSuchProcess:
            pass


def test_a_worker_whose_parent_died_before_it_was_armed_exits() -> None:
    """The getppid race right after fork: the expected parent is not the actual one."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            tie_to_parent(os.getppid() + 1_000_000)  # not our parent: as if it had died
        finally:
            os._exit(0)  # reached only if tie_to_parent returned
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 1


def test_workers_bounded_by_cores_and_memory(monkeypatch) -> None:
    cores = worker_life.usable_cores()
    monkeypatch.setattr(worker_life, "available_memory_bytes", lambda: 10**15)
    bound, why = max_workers()
    assert bound == worker_life.WORKERS_PER_CORE * cores and "core" in why
    assert check_workers(bound) == bound
    with pytest.raises(Exception, match=f"at most {bound} "):
        check_workers(bound + 1)
    # 1 GiB free holds 9 workers of 110 MB: the memory sets the bound, and the message says so.
    monkeypatch.setattr(worker_life, "available_memory_bytes", lambda: 2**30)
    monkeypatch.setattr(worker_life, "usable_cores", lambda: 64)
    bound, why = max_workers()
    assert bound == 2**30 // worker_life.WORKER_FOOTPRINT_BYTES and "memory" in why
    assert LocalExecutor(bound).n_workers == bound


@pytest.mark.parametrize("extra", [[], ["--dry-run"]], ids=["run", "dry-run"])
def test_cli_refuses_too_many_workers_in_one_line(extra, tmp_path, capsys) -> None:
    """Fails on a sweep that forks 100000 processes until memory runs out."""
    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP, encoding="utf-8")
    out = tmp_path / "o"
    argv = ["sweep", str(spec), "--out", str(out), "--workers", "100000", *extra]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    bound, _ = max_workers()
    assert len(err) == 1 and f"at most {bound} " in err[0] and "--workers 100000" in err[0]
    assert not out.exists()

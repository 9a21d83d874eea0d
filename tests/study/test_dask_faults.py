"""A Dask cluster that cannot run the sweep ends it in one line, exit 1, and a rerun resumes.

A scheduler with no worker fails after the stated wait (``--wait-workers``); a cluster killed
mid-sweep (SIGKILL of the process that holds the scheduler and its worker) fails at once with
one line; the finished tasks are stored, and the same command on a new cluster runs the rest.
"""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bionic_reflex import cli
from bionic_reflex.study.executors import ClusterError, DaskExecutor

# 24 runs of about 0.2 s each, one per task, on one worker thread: a sweep of several seconds,
# which the kill after the first two stored tasks interrupts with most of it left to run.
SPEC = """
base = "step-response"
batch_runs = 1
[set]
"simulation.duration_s" = 40.0
[grid]
"impedance.desired_damping" = { linspace = [150.0, 250.0, 24] }
"""

CLUSTER = (
    "from distributed import LocalCluster\n"
    "import time\n"
    "c = LocalCluster(n_workers={n}, threads_per_worker=1, processes=False,"
    ' dashboard_address=None, protocol="tcp", host="127.0.0.1")\n'
    "print(c.scheduler_address, flush=True)\n"
    "time.sleep(3600)\n"
)


def _cluster(n_workers: int) -> tuple[subprocess.Popen, str]:
    """A LocalCluster (scheduler and worker in one process); its address."""
    proc = subprocess.Popen(
        [sys.executable, "-c", CLUSTER.format(n=n_workers)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    address = proc.stdout.readline().strip()
    if not address.startswith("tcp://"):
        proc.kill()
        proc.wait()
        raise AssertionError(f"the cluster did not start: {address!r}")
    return proc, address


def _write(tmp_path: Path) -> Path:
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC, encoding="utf-8")
    return spec


def test_a_scheduler_without_workers_fails_after_the_stated_wait(tmp_path, capsys) -> None:
    """Fails on a sweep that waits for a worker forever (it hung silently)."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        with pytest.raises(ClusterError, match=r"has no worker after waiting 1 s"):
            DaskExecutor(cluster.scheduler_address, wait_workers_s=1)
        out = tmp_path / "o"
        argv = ["sweep", str(_write(tmp_path)), "--out", str(out), "--executor", "dask"]
        argv += ["--scheduler", cluster.scheduler_address, "--wait-workers", "2", "--no-progress"]
        assert cli.main(argv) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "no worker after waiting 2 s" in err[0], err
        assert "--wait-workers" in err[0]


@pytest.mark.parametrize("wait", ["0", "-1", "nan", "inf"])
def test_a_bad_wait_is_refused_in_one_line(wait, tmp_path, capsys) -> None:
    argv = ["sweep", str(_write(tmp_path)), "--out", str(tmp_path / "o"), "--executor", "dask"]
    argv += ["--scheduler", "tcp://127.0.0.1:9", "--wait-workers", wait]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--wait-workers" in err[0]


def _stored(out: Path) -> int:
    """Runs committed to the sweep's store (0 before it exists)."""
    if not (out / "sweep.db").exists():
        return 0
    with sqlite3.connect(out / "sweep.db", timeout=30) as db:
        try:
            return int(db.execute("SELECT count(*) FROM runs").fetchone()[0])
        except sqlite3.OperationalError:  # the table is not made yet
            return 0


@pytest.mark.slow  # among the slowest: queued first (tests/conftest.py)
def test_a_cluster_killed_mid_sweep_fails_in_one_line_and_a_rerun_resumes(tmp_path) -> None:
    """Fails on the 61-line traceback a lost scheduler gave, or on a rerun that starts over."""
    spec = _write(tmp_path)
    out = tmp_path / "o"
    cluster, address = _cluster(1)
    sweep = None
    try:
        argv = [sys.executable, "-m", "bionic_reflex.cli", "sweep", str(spec), "--out", str(out)]
        argv += ["--executor", "dask", "--no-progress", "--no-figures"]
        sweep = subprocess.Popen(
            [*argv, "--scheduler", address],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 300.0
        while _stored(out) < 2:
            assert sweep.poll() is None, sweep.stderr.read()
            assert time.monotonic() < deadline, "no task finished"
            time.sleep(0.1)
        cluster.send_signal(signal.SIGKILL)
        cluster.wait(timeout=30)
        status = sweep.wait(timeout=300)
        err = sweep.stderr.read().strip().splitlines()
        assert status == 1, err
        assert len(err) == 1 and "lost the Dask cluster" in err[0] and "resume" in err[0], (
            "\n".join(err)
        )
        stored = _stored(out)
        assert 2 <= stored < 24
        cluster, address = _cluster(2)
        rerun = subprocess.run(
            [*argv, "--scheduler", address], capture_output=True, text=True, timeout=600
        )
        assert rerun.returncode == 0, rerun.stderr
        assert f"reused {stored} stored" in rerun.stdout and "24 runs" in rerun.stdout
    finally:
        for proc in (sweep, cluster):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()

"""``bionic-reflex sweep``: example, dry run, bad input (exit 2, one line, nothing written), and
a sweep killed part-way that resumes to the table of an uninterrupted run, bit for bit."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bionic_reflex import cli
from bionic_reflex.study.sweep_spec import parse_spec

TINY = """
base = "step-response"
batch_runs = 2
[set]
"simulation.duration_s" = 0.05
[grid]
"impedance.desired_damping" = [150.0, 190.0]
"""


def _write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_example_is_a_valid_spec(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["sweep", "--example"]) == 0
    spec = parse_spec(capsys.readouterr().out)
    assert spec.n_runs == 48


def test_dry_run_prints_count_and_time_and_writes_nothing(tmp_path, capsys) -> None:
    spec = _write(tmp_path, TINY)
    assert cli.main(["sweep", str(spec), "--dry-run", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("2 runs (2 impedance.desired_damping), about ")
    assert not (tmp_path / "o").exists()


def test_sweep_writes_table_and_summary(tmp_path, capsys) -> None:
    spec = _write(tmp_path, TINY)
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "2 runs: 2 ok" in out
    assert "failure rate (creeping, slid, dropped, crushed or diverged): 0.0%" in out
    assert {p.name for p in (tmp_path / "o").iterdir()} >= {"sweep.parquet", "sweep.csv"}


@pytest.mark.parametrize(
    ("extra", "args", "message"),
    [
        ('"contact.stiffnes_n_per_m" = [1.0]', [], "unknown key 'contact.stiffnes_n_per_m'"),
        ('"contact.stiffness_n_per_m" = []', [], "is empty"),
        ("", ["--executor", "dask", "--scheduler", "tcp://127.0.0.1:9"], "tcp://127.0.0.1:9"),
        ("", ["--workers", "0"], "--workers must be an integer >= 1"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    tmp_path, capsys, extra: str, args: list[str], message: str
) -> None:
    spec = _write(tmp_path, TINY + extra)
    start = time.monotonic()
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o"), *args]) == 2
    # An unreachable scheduler fails at once (its probe), not after Dask's 30 s connect timeout;
    # the bound leaves the rest to a loaded machine.
    assert time.monotonic() - start < 25.0
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_more_runs_than_max_runs_need_yes(tmp_path, capsys) -> None:
    spec = _write(tmp_path, TINY.replace("batch_runs = 2", "max_runs = 1"))
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    assert "2 runs, more than max_runs = 1" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--yes"]) == 0


def test_another_sweep_in_the_same_directory_is_refused(tmp_path, capsys) -> None:
    out = str(tmp_path / "o")
    assert cli.main(["sweep", str(_write(tmp_path, TINY)), "--out", out, "--workers", "1"]) == 0
    other = _write(tmp_path, TINY.replace("190.0", "200.0"), "other.toml")
    assert cli.main(["sweep", str(other), "--out", out]) == 2
    assert "holds the results of a different sweep" in capsys.readouterr().err


# 40 runs of about 0.2 s, two per chunk: several seconds of work, stopped once chunks appear (long
# enough that the pool cannot finish them all while the signal is handled).
LONG = """
base = "step-response"
batch_runs = 2
[set]
"simulation.duration_s" = 30.0
[grid]
"impedance.desired_damping" = { linspace = [150.0, 250.0, 20] }
[random]
n_samples = 2
seed = 4
"finger.link_masses_kg[0]" = { uniform = [0.006, 0.008] }
"""


def _start(spec: Path, out: Path, workers: int) -> subprocess.Popen:
    argv = [sys.executable, "-m", "bionic_reflex.cli", "sweep", str(spec), "--out", str(out)]
    argv += ["--workers", str(workers), "--no-progress", "--no-figures"]
    # SIGINT at its default in the child: a suite started in the background (a shell's `&`)
    # ignores it, and a child inheriting that could not be interrupted.
    return subprocess.Popen(
        argv,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _stored(out: Path) -> int:
    """Runs committed to the sweep's store (0 before it exists)."""
    if not (out / "sweep.db").exists():
        return 0
    with sqlite3.connect(out / "sweep.db", timeout=30) as db:
        try:
            return db.execute("SELECT count(*) FROM runs").fetchone()[0]
        except sqlite3.OperationalError:  # the table is not made yet
            return 0


def _stop_after_chunks(proc: subprocess.Popen, out: Path, n: int, sig: int) -> int:
    deadline = time.monotonic() + 600.0  # a hang guard, not a speed bound
    while _stored(out) < 2 * n:
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        assert time.monotonic() < deadline
        time.sleep(0.01)
    os.killpg(proc.pid, sig)
    try:
        return proc.wait(timeout=120)  # a hang guard: the running tasks take about a second
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # no sweep left running after the test
        proc.wait()
        raise AssertionError(f"the sweep did not stop: {proc.stderr.read().decode()}") from None


def test_interrupted_and_killed_sweep_resumes_to_the_same_table(tmp_path, capsys) -> None:
    spec = _write(tmp_path, LONG)
    out = tmp_path / "resumed"
    # Ctrl-C to the process pool: exit 130, one line saying how much is stored, which includes
    # the tasks that were running (they finish and are stored).
    proc = _start(spec, out, workers=2)
    assert _stop_after_chunks(proc, out, 2, signal.SIGINT) == 130
    err = proc.stderr.read().decode()
    stored = _stored(out)
    assert f"interrupted: {stored} of 40 runs stored" in err and "Traceback" not in err
    assert stored < 40
    # A kill at any moment leaves only committed tasks (one process: no pool to finish tasks).
    proc = _start(spec, out, workers=1)
    _stop_after_chunks(proc, out, 6, signal.SIGKILL)
    stored_before = _stored(out)
    assert 12 <= stored_before < 40
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 0
    expected = f"ran {40 - stored_before} runs, reused {stored_before} stored"
    assert expected in capsys.readouterr().out
    whole = tmp_path / "whole"
    assert cli.main(["sweep", str(spec), "--out", str(whole), "--workers", "2"]) == 0
    for name in ("sweep.parquet", "sweep.csv"):
        assert (out / name).read_bytes() == (whole / name).read_bytes()


# Eight runs of 0.2 s of simulated time: long enough that two sweeps started together overlap.
PAIR = """
base = "step-response"
[set]
"simulation.duration_s" = 0.2
[grid]
"impedance.desired_damping" = { linspace = [150.0, 250.0, 8] }
"""


def test_two_sweeps_at_once_on_one_directory_store_each_run_once(tmp_path) -> None:
    out = tmp_path / "shared"
    procs = []
    for batch in (1, 3):
        spec = _write(tmp_path, f"batch_runs = {batch}\n" + PAIR, f"spec{batch}.toml")
        procs.append(_start(spec, out, workers=1))
    results = [(p.wait(timeout=300), p.stderr.read().decode()) for p in procs]
    for code, err in results:
        assert code == 0 or (
            code == 2 and err.count("\n") == 1 and "being written by another sweep" in err
        ), err
    assert any(code == 0 for code, _ in results)
    import pandas as pd

    table = pd.read_parquet(out / "sweep.parquet")
    assert sorted(table["run_id"]) == list(range(8))
    assert _stored(out) == 8
    # A rerun (with either batching) finds every run and adds none.
    assert (
        cli.main(["sweep", str(tmp_path / "spec3.toml"), "--out", str(out), "--workers", "1"]) == 0
    )
    assert sorted(pd.read_parquet(out / "sweep.parquet")["run_id"]) == list(range(8))


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        (lambda out: None, "too long"),
        (lambda out: (out / "sweep.parquet").mkdir(parents=True), "it is a directory"),
        (lambda out: (out / "sweep.csv").mkdir(parents=True), "it is a directory"),
        (lambda out: (out / "sweep.db").mkdir(parents=True), "it is a directory"),
        (lambda out: (out / "sweep-spec.toml").mkdir(parents=True), "it is a directory"),
        (
            lambda out: (out / "ecdf-worst-force-settling-s.png").mkdir(parents=True),
            "it is a directory",
        ),
    ],
)
def test_a_bad_output_path_exits_2_in_one_line_before_any_run(tmp_path, capsys, setup, message):
    random = '[random]\n"finger.link_masses_kg[0]" = { uniform = [0.006, 0.008] }\n'
    spec = _write(tmp_path, TINY + random)
    out = tmp_path / ("x" * 300 if message == "too long" else "o")
    setup(out)
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    if message != "too long":
        assert not (out / "sweep.db").is_file()  # no run was stored: none ran


def test_the_out_directory_read_only_exits_2(tmp_path, capsys) -> None:
    if os.geteuid() == 0:
        pytest.skip("root writes into a read-only directory")
    spec = _write(tmp_path, TINY)
    out = tmp_path / "o"
    out.mkdir()
    out.chmod(0o555)
    try:
        assert cli.main(["sweep", str(spec), "--out", str(out)]) == 2
    finally:
        out.chmod(0o755)
    assert "not a writable directory" in capsys.readouterr().err


def _deep(n: int) -> str:
    return "[" * n + "]" * n


@pytest.mark.parametrize(
    "argv",
    [
        lambda d: ["sweep", str(_write(d, TINY + f"x = {_deep(500)}\n")), "--dry-run"],
        lambda d: ["sweep", str(_write(d, f'base = "step-response"\n[set]\nx = {_deep(500)}\n'))],
        lambda d: ["tune", str(_write(d, f'base = "step-response"\nx = {_deep(500)}\n'))],
        lambda d: ["show-config", "--config", str(_write(d, f"x = {_deep(500)}\n", "c.toml"))],
        lambda d: ["show-config", "step-response", "--set", f"contact.enabled={_deep(500)}"],
        lambda d: ["show-config", "step-response", "--set", "x.y={a=" * 500 + "1" + "}" * 500],
        lambda d: ["sweep", str(_write(d, "a." * 500 + "b = 1\n")), "--dry-run"],
    ],
)
def test_toml_nested_500_deep_exits_2_in_one_line(tmp_path, capsys, argv) -> None:
    assert cli.main(argv(tmp_path)) == 2
    err = capsys.readouterr().err
    assert "nests tables or arrays deeper than" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    ("axis", "message"),
    [
        ('"contact.stiffness_n_per_m" = { uniform = [-1.7e308, 1.7e308] }', "spans more than"),
        ('"reflex.slip_gain_per_s" = { normal = [100.0, 1e308] }', "spans more than"),
        ('"simulation.duration_s" = { uniform = [-1.0, 0.1] }', "outside the key's range"),
        ('"contact.stiffness_n_per_m" = { loguniform = [1e3, 1e300] }', "outside the key's range"),
    ],
)
def test_a_random_range_beyond_a_float_or_the_key_exits_2(tmp_path, capsys, axis, message):
    spec = _write(tmp_path, TINY + f"[random]\n{axis}\n")
    assert cli.main(["sweep", str(spec), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize(
    "grid",
    [
        '"impedance.desired_damping" = { linspace = [150.0, 250.0, 1000000000] }',
        '"impedance.desired_damping" = { logspace = [150.0, 250.0, 1000000000] }',
        '"a.b" = { linspace = [0.0, 1.0, 2000] }\n"c.d" = { linspace = [0.0, 1.0, 2000] }',
    ],
)
def test_a_huge_grid_is_counted_and_refused_before_it_is_built(tmp_path, capsys, grid) -> None:
    spec = _write(tmp_path, f'base = "step-response"\n[grid]\n{grid}\n')
    assert cli.main(["sweep", str(spec), "--dry-run", "--yes"]) == 2
    err = capsys.readouterr().err
    assert "more than the 1000000 any sweep may have" in err and err.count("\n") == 1


def test_ctrl_c_after_the_runs_says_what_is_stored(tmp_path, capsys, monkeypatch) -> None:
    from bionic_reflex.study import sweep

    spec = _write(tmp_path, TINY)
    out = str(tmp_path / "o")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep, "write_table", interrupted)
    assert cli.main(["sweep", str(spec), "--out", out, "--workers", "1"]) == 130
    err = capsys.readouterr().err
    assert "interrupted: 2 of 2 runs stored" in err and "nothing written" not in err
    monkeypatch.undo()
    assert cli.main(["sweep", str(spec), "--out", out, "--workers", "1"]) == 0
    assert "ran 0 runs, reused 2 stored" in capsys.readouterr().out

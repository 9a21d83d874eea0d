"""The sweep store: one writer per directory, every stored row checked against the run list,
and a fingerprint that is the sweep's content (not its paths, not its batching)."""

from __future__ import annotations

import json
import sqlite3
from dataclasses import replace
from pathlib import Path

import pytest

from bionic_reflex import cli
from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.study.grid import expand, spec_fingerprint
from bionic_reflex.study.sweep import run_sweep
from bionic_reflex.study.sweep_spec import load_spec, parse_spec
from bionic_reflex.study.sweep_store import SweepStore

# Three runs of 50 ms of simulated time.
SPEC = """
base = "step-response"
[set]
"simulation.duration_s" = 0.05
[grid]
"impedance.desired_damping" = [150.0, 190.0, 230.0]
"""


class _Serial:
    """A one-process executor (no pool), enough for three tiny runs."""

    n_workers = 1

    def map_unordered(self, fn, tasks):
        for i, task in enumerate(tasks):
            yield i, fn(*task)

    def close(self) -> None:
        pass


@pytest.fixture
def done(tmp_path: Path) -> Path:
    out = tmp_path / "o"
    run_sweep(parse_spec(SPEC), out, executor=_Serial(), progress=False)
    return out


def _db(out: Path) -> sqlite3.Connection:
    return sqlite3.connect(out / "sweep.db", isolation_level=None)


def _rerun(out: Path):
    return run_sweep(parse_spec(SPEC), out, executor=_Serial(), progress=False)


def test_a_resumed_sweep_reuses_every_stored_run_once(done: Path) -> None:
    outcome = _rerun(done)
    assert (outcome.n_run_now, outcome.n_reused) == (0, 3)
    assert outcome.table["run_id"].tolist() == [0, 1, 2]


def test_a_row_no_run_produced_is_named_and_refused(done: Path) -> None:
    with _db(done) as db:
        record = json.loads(db.execute("SELECT record FROM runs WHERE run_id = 2").fetchone()[0])
        db.execute("INSERT INTO runs VALUES (31, ?)", (json.dumps({**record, "run_id": 31}),))
    with pytest.raises(ConfigError, match=r"stored run 31 is no run of this sweep \(3 runs\)"):
        _rerun(done)


@pytest.mark.parametrize(
    ("record", "message"),
    [
        ('{"run_id": 1, "replic', "is not a JSON record"),
        (b"\x00\xff\xfe binary", "is not a JSON record"),
        ('{"run_id": 1, "replicate": 0, "impedance.desired_damping": 999.0}', "does not match"),
        ('{"run_id": 2, "replicate": 0, "impedance.desired_damping": 190.0}', "does not match"),
        ("[1, 2, 3]", "does not match"),
    ],
)
def test_a_truncated_binary_or_mismatched_row_is_named_and_refused(
    done: Path, record: str | bytes, message: str
) -> None:
    with _db(done) as db:
        db.execute("UPDATE runs SET record = ? WHERE run_id = 1", (record,))
    with pytest.raises(ConfigError, match=f"stored run 1 {message}"):
        _rerun(done)


@pytest.mark.parametrize("content", [b"", b"\x00" * 4096, b"SQLite format 3\x00" + b"\xab" * 9000])
def test_a_store_that_is_not_a_database_exits_2_in_one_line(tmp_path, capsys, content) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "o"
    out.mkdir()
    (out / "sweep.db").write_bytes(content)
    code = cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-figures"])
    err = capsys.readouterr().err
    if content == b"":  # an empty file is an empty database: the sweep just runs
        assert code == 0
        return
    assert code == 2 and "sweep.db" in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (out / "sweep.parquet").exists()


def test_a_directory_being_written_is_refused_in_one_line(tmp_path, capsys) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "o"
    out.mkdir()
    parsed = parse_spec(SPEC)
    with SweepStore(out, spec_fingerprint(parsed), SPEC) as holder:
        holder.open(expand(parsed))
        assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 2
        err = capsys.readouterr().err
        assert "being written by another sweep" in err and err.count("\n") == 1
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 0


def test_the_fingerprint_is_the_content_not_the_batching_or_the_paths(tmp_path, monkeypatch):
    spec = parse_spec(SPEC)
    assert spec_fingerprint(spec) == spec_fingerprint(replace(spec, batch_runs=1, max_runs=7))
    assert spec_fingerprint(spec) != spec_fingerprint(replace(spec, seed=spec.seed + 1))
    # A relative base names the file beside the spec, from whatever directory it is read.
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "my.toml").write_text('base = "step-response"\n')
    (tmp_path / "a" / "spec.toml").write_text(SPEC.replace('"step-response"', '"my.toml"'))
    monkeypatch.chdir(tmp_path / "a")
    here = load_spec("spec.toml")
    monkeypatch.chdir(tmp_path / "b")
    there = load_spec("../a/spec.toml")
    assert here.base == there.base == str(tmp_path / "a" / "my.toml")
    before = spec_fingerprint(here)
    assert before == spec_fingerprint(there)
    # The base enters by its content: the same file with another value is another sweep.
    (tmp_path / "a" / "my.toml").write_text('base = "step-response"\n[sensors]\nseed = 5\n')
    assert spec_fingerprint(load_spec("../a/spec.toml")) != before


def test_a_relative_base_resumes_from_another_directory(tmp_path, monkeypatch, capsys) -> None:
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "my.toml").write_text('base = "step-response"\n')
    (tmp_path / "a" / "spec.toml").write_text(SPEC.replace('"step-response"', '"my.toml"'))
    out = str(tmp_path / "o")
    argv = ["--out", out, "--workers", "1", "--no-figures"]
    monkeypatch.chdir(tmp_path / "a")
    assert cli.main(["sweep", "spec.toml", *argv]) == 0
    capsys.readouterr()
    monkeypatch.chdir(tmp_path / "b")
    assert cli.main(["sweep", "../a/spec.toml", *argv]) == 0
    assert "ran 0 runs, reused 3 stored" in capsys.readouterr().out


def test_a_directory_of_the_earlier_layout_is_refused(tmp_path, capsys) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "o"
    (out / "chunks").mkdir(parents=True)
    (out / "chunks" / "chunk-0000000-0000002.json").write_text("[]")
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 2
    assert "earlier version" in capsys.readouterr().err
    assert not (out / "sweep.db").exists()


def test_a_full_disk_is_the_machine_s_fault_and_a_malformed_store_the_input_s(tmp_path) -> None:
    import errno
    import sqlite3 as sq

    from bionic_reflex.sim.result import OutputError

    store = SweepStore(tmp_path, "f", "")
    full = store._error(sq.OperationalError("database or disk is full"))
    assert isinstance(full, OutputError) and full.errno == errno.ENOSPC and not full.target_error
    bad = store._error(sq.DatabaseError("database disk image is malformed"))
    assert isinstance(bad, ConfigError) and "sweep.db" in str(bad)

"""Tuning inputs checked before any trial: the objective's metric, the --out path as a path,
a corrupt study.db, and a full disk during a study (one line, no traceback)."""

from __future__ import annotations

import errno
import sqlite3
from pathlib import Path

import pytest

from bionic_reflex import cli
from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.sim.result import OutputError
from bionic_reflex.study.tune import STUDY_FILE, run_tune, storage_url
from bionic_reflex.study.tune_spec import parse_tune_spec, validate

SPEC = """
base = "slip-reflex"
seed = 1
n_trials = 2
sampler = "random"
[set]
"simulation.duration_s" = 0.3
[params]
"reflex.slip_gain_per_s" = { low = 2.0, high = 80.0, log = true }
[objective]
metric = "held_fraction"
direction = "maximize"
"""


def _score(values: dict) -> float:
    return float(values["reflex.slip_gain_per_s"])


@pytest.mark.parametrize(
    ("objective", "constraint"),
    [
        ('metric = "reflex.load_steps.7.slip_distance_m"', ""),  # no such load step
        ('metric = "force.force_steps.0.overshoot_pct"', ""),  # no force section
        ('metric = "arrest_time_s"', ""),  # 0.3 s reach no load step
        ('metric = "held_fraction"', '[[constraints]]\nmetric = "grasp.nothing"\nmax = 1.0\n'),
    ],
)
def test_an_objective_the_scenario_lacks_is_refused_before_any_trial(
    tmp_path, objective: str, constraint: str
) -> None:
    text = SPEC.replace('metric = "held_fraction"', objective) + constraint
    spec = parse_tune_spec(text)
    with pytest.raises(ConfigError, match="has no such metric"):
        validate(spec)
    out = tmp_path / "o"
    with pytest.raises(ConfigError, match="has no such metric"):
        run_tune(spec, out, score_fn=_score, progress=False)
    assert not (out / STUDY_FILE).exists()


def test_a_metric_the_scenario_has_passes() -> None:
    validate(parse_tune_spec(SPEC.replace('"held_fraction"', '"grasp.peak_contact_force_n"')))


@pytest.mark.parametrize("name", ["a?mode=ro", "b#frag", "c%3Fd", "e f"])
def test_out_is_a_path_never_a_url(tmp_path, name: str) -> None:
    from sqlalchemy.engine import make_url

    out = tmp_path / "d" / name
    url = storage_url(out, None)
    assert make_url(url).database == str(out.resolve() / STUDY_FILE)
    assert not make_url(url).query
    outcome = run_tune(parse_tune_spec(SPEC), out, score_fn=_score, progress=False, write=False)
    assert outcome.n_run_now == 2
    assert (out / STUDY_FILE).is_file() and not (tmp_path / "d" / "a").exists()


def _corrupt(path: Path) -> None:
    run_tune(parse_tune_spec(SPEC), path.parent, score_fn=_score, progress=False, write=False)
    data = bytearray(path.read_bytes())
    data[4096:7096] = b"\xff" * 3000  # a damaged page: the header still reads as a database
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("kind", ["random bytes", "damaged pages"])
def test_a_corrupt_study_db_exits_2_in_one_line(tmp_path, capsys, kind: str) -> None:
    spec = tmp_path / "t.toml"
    spec.write_text(SPEC)
    out = tmp_path / "o"
    out.mkdir()
    db = out / STUDY_FILE
    if kind == "random bytes":
        db.write_bytes(b"SQLite format 3\x00" + bytes(range(256)) * 40)
    else:
        _corrupt(db)
    argv = ["tune", str(spec), "--out", str(out), "--workers", "1", "--trials", "4"]
    assert cli.main([*argv, "--no-figures", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "study.db" in err and err.count("\n") == 1 and "Traceback" not in err


def _disk_full(*args, **kwargs):
    import optuna

    try:
        raise sqlite3.OperationalError("database or disk is full")
    except sqlite3.OperationalError as exc:
        raise optuna.exceptions.StorageInternalError(
            "An exception is raised during the commit"
        ) from exc


def test_a_full_disk_during_a_study_is_one_line_exit_1(tmp_path, capsys, monkeypatch) -> None:
    import optuna

    spec = tmp_path / "t.toml"
    spec.write_text(SPEC)
    monkeypatch.setattr(optuna.study.Study, "tell", _disk_full)
    with pytest.raises(OutputError) as info:
        run_tune(parse_tune_spec(SPEC), tmp_path / "a", score_fn=_score, progress=False)
    assert info.value.errno == errno.ENOSPC and not info.value.target_error
    argv = ["tune", str(spec), "--out", str(tmp_path / "b"), "--workers", "1", "--no-figures"]
    assert cli.main(argv) == 1
    err = capsys.readouterr().err
    assert "disk is full" in err and err.count("\n") == 1 and "Traceback" not in err

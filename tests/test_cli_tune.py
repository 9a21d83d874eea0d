"""``bionic-reflex tune``: example, a tiny study and its files, resuming, bad input (exit 2,
one line, nothing written), and the fragile object's holding check."""

from __future__ import annotations

import pytest

from bionic_reflex import cli
from bionic_reflex.study.tune_spec import parse_tune_spec

TINY = """
base = "fragile-object"
seed = 2
n_trials = 6
[set]
"simulation.duration_s" = 3.0
"object.mass_over_mu_times_s" = [0.0, 1.0, 2.0]
[params]
"reflex.slip_gain_per_s" = { low = 5.0, high = 80.0, log = true }
"reflex.force_ceiling_n" = { low = 0.79, high = 0.83 }
[objective]
metric = "slip_per_event_m"
statistic = "p95"
[[constraints]]
metric = "dropped_fraction"
max = 0.0
[[constraints]]
metric = "peak_force_n"
statistic = "max"
max = "crush_limit"
"""


def _write(tmp_path, text: str):
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_example_is_a_valid_spec(capsys) -> None:
    assert cli.main(["tune", "--example"]) == 0
    spec = parse_tune_spec(capsys.readouterr().out)
    assert spec.n_trials == 40 and spec.runs_per_trial == 4
    assert [p.key for p in spec.params] == [
        "reflex.slip_gain_per_s",
        "reflex.adaptive_gain_per_n2_s",
    ]


def test_tune_writes_best_config_fronts_and_resumes(tmp_path, capsys) -> None:
    spec = _write(tmp_path, TINY)
    out = tmp_path / "o"
    args = ["tune", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
    assert cli.main([*args, "--trials", "4"]) == 0
    first = capsys.readouterr().out
    assert "ran 4 trials now" in first and "4 trials completed" in first
    assert cli.main(args) == 0  # the spec's budget, 6: two more
    second = capsys.readouterr().out
    assert "ran 2 trials now" in second and "6 trials completed" in second
    names = {p.name for p in out.iterdir()}
    assert names >= {"study.db", "trials.csv", "best.toml", "history.png", "importances.csv"}
    assert names >= {"pareto-peak_force_n.csv", "pareto-peak_force_n.png"}
    assert cli.main(["run", "--config", str(out / "best.toml"), "--out", str(tmp_path / "r")]) == 0
    capsys.readouterr()
    other = _write(tmp_path, TINY.replace('statistic = "p95"', 'statistic = "max"'))
    assert cli.main(["tune", str(other), "--out", str(out), "--workers", "1"]) == 2
    assert "was made by another spec" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("old", "new", "args", "message"),
    [
        (
            '"reflex.slip_gain_per_s" = {',
            '"reflex.slip_gian_per_s" = {',
            [],
            "unknown key 'reflex.slip_gian_per_s'",
        ),
        ("low = 0.79, high = 0.83", "low = 0.83, high = 0.83", [], "empty range"),
        ("low = 5.0, high = 80.0", "low = 0.0, high = 80.0", [], "a log range needs low > 0"),
        ("n_trials = 6", "n_trials = 6\nmax_runs = 5", [], "infeasible budget: 6 trials x 1"),
        ("n_trials = 6", "n_trials = 6", ["--trials", "0"], "--trials must be an integer >= 1"),
        (
            '"object.mass_over_mu_times_s"',
            '"object.mass_over_mu_kg" = [0.05, 0.07, 0.1]\n"object.mass_over_mu_times_s"',
            [],
            "infeasible: holding the heaviest load needs m g / "
            "mu = 0.981 N, above the crush limit 0.82 N",
        ),
        ('statistic = "p95"', 'statistic = "p101"', [], "statistic must be mean, median"),
        (
            "n_trials = 6",
            "n_trials = 6",
            ["--storage", "postgresql+psycopg2://nobody@127.0.0.1:1/x"],
            "cannot open the study storage",
        ),
        (
            "n_trials = 6",
            "n_trials = 6",
            ["--storage", "sqlite:////nonexistent/dir/study.db"],
            "cannot open the study storage",
        ),
        ("n_trials = 6", "n_trials = 6", ["--storage", "nonsense"], "must be a database URL"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    tmp_path, capsys, old, new, args, message
) -> None:
    assert old in TINY
    spec = _write(tmp_path, TINY.replace(old, new))
    out = tmp_path / "o"
    assert cli.main(["tune", str(spec), "--out", str(out), "--workers", "1", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()


@pytest.mark.parametrize("command", ["sweep", "tune"])
@pytest.mark.parametrize("kind", ["fifo", "large", "directory"])
def test_a_spec_that_is_not_a_small_regular_file_is_refused(command, kind, tmp_path, capsys):
    """Spec files get the config files' guard (issue 8): a FIFO would hang a plain read and a
    huge file fill the memory. Exit 2, one line naming the file, nothing written, at once.
    """
    import os

    spec = tmp_path / "spec.toml"
    if kind == "fifo":
        os.mkfifo(spec)
    elif kind == "large":
        spec.write_text("# " + "x" * 1_100_000 + "\n")
    else:
        spec.mkdir()
    out = tmp_path / "out"
    assert cli.main([command, str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(spec) in err[0] and f"{command} spec" in err[0], err
    assert not out.exists()

"""Tuning that explains itself: the spec's own config is the first trial (clipped to the ranges,
with a note), each trial says which constraint failed, and `tune --dry-run` describes the study
and writes nothing."""

from __future__ import annotations

import math

import optuna

from bionic_reflex import cli
from bionic_reflex.scenario.registry import REGISTRY
from bionic_reflex.study.executors import LocalExecutor
from bionic_reflex.study.tune import run_tune
from bionic_reflex.study.tune_plan import (
    BASE_TRIAL,
    FAILED,
    base_values,
    failed_constraints,
)
from bionic_reflex.study.tune_spec import EXAMPLE_SPEC, Criterion, parse_tune_spec

SPEC = """
base = "slip-reflex"
seed = 4
n_trials = {n}
[set]
"reflex.adaptive_gain_per_n2_s" = 500.0
[params]
"reflex.slip_gain_per_s" = {{ low = {low}, high = 80.0, log = true }}
"reflex.adaptive_gain_per_n2_s" = {{ low = 50.0, high = 2000.0, log = true }}
[objective]
metric = "slip_per_event_m"
"""


def _spec(n: int = 3, low: float = 5.0):
    return parse_tune_spec(SPEC.format(n=n, low=low))


def test_base_values_are_the_specs_own_config() -> None:
    values, notes = base_values(_spec())
    base = REGISTRY["slip-reflex"]
    assert values == {
        "reflex.slip_gain_per_s": base.reflex.slip_gain_per_s,
        "reflex.adaptive_gain_per_n2_s": 500.0,  # the [set] value, not the registry's
    }
    assert notes == []


def test_a_base_value_outside_its_range_is_clipped_with_a_note() -> None:
    b = REGISTRY["slip-reflex"].reflex.slip_gain_per_s
    low = 2.0 * b
    values, notes = base_values(_spec(low=low))
    assert values["reflex.slip_gain_per_s"] == low
    assert len(notes) == 1 and "reflex.slip_gain_per_s" in notes[0] and "outside" in notes[0]


def test_the_first_trial_is_the_base_and_a_resume_does_not_repeat_it(tmp_path) -> None:
    def score(values):  # a bowl away from the base
        return math.log(values["reflex.slip_gain_per_s"] / 40.0) ** 2

    kwargs = {"executor": LocalExecutor(1), "score_fn": score, "progress": False}
    out = run_tune(_spec(n=3), tmp_path, **kwargs)
    first = out.study.trials[0]
    assert first.params == base_values(_spec())[0]
    assert first.user_attrs[BASE_TRIAL] is True
    assert all(BASE_TRIAL not in t.user_attrs for t in out.study.trials[1:])
    out = run_tune(_spec(n=5), tmp_path, **kwargs)
    assert len(out.study.trials) == 5
    assert sum(bool(t.user_attrs.get(BASE_TRIAL)) for t in out.study.trials) == 1


def test_failed_constraints_name_the_value_and_the_bound() -> None:
    held = Criterion("held_fraction", minimum=1.0)
    peak = Criterion("peak_force_n", "max", maximum=0.82)
    both = (held, peak)
    attrs = {"held_fraction": 0.25, "max(peak_force_n)": 0.8}
    assert failed_constraints(both, attrs, [0.75, -0.02]) == ["held_fraction = 0.25, needs >= 1"]
    assert failed_constraints(both, {"held_fraction": 1.0}, [0.0, math.inf]) == [
        "max(peak_force_n) has no value (no run measured peak_force_n), needs <= 0.82"
    ]
    assert failed_constraints(both, attrs, [0.0, 0.0]) == []


def test_dry_run_describes_the_study_and_writes_nothing(tmp_path, monkeypatch, capsys) -> None:
    spec = tmp_path / "ex.toml"
    spec.write_text(EXAMPLE_SPEC, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["tune", str(spec), "--trials", "5", "--dry-run", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    parsed = parse_tune_spec(EXAMPLE_SPEC)
    assert out.startswith(f"5 trials x {parsed.runs_per_trial} runs = ")
    for p in parsed.params:
        assert f"  {p.key}: {p.low:.6g} .. {p.high:.6g} (log)" in out
    assert f"objective: minimize {parsed.objective.label}" in out
    assert "dropped_fraction <= 0" in out and "(the crush limit)" in out
    assert "first trial: the spec's own config" in out
    assert "estimated time: about " in out and "on 2 worker(s)" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ex.toml"]


TINY = """
base = "fragile-object"
seed = 2
n_trials = 2
[set]
"simulation.duration_s" = 3.0
"object.mass_over_mu_times_s" = [0.0, 1.0, 2.0]
[params]
"reflex.slip_gain_per_s" = { low = 5.0, high = 80.0, log = true }
[objective]
metric = "slip_per_event_m"
[[constraints]]
metric = "held_fraction"
min = 1.0
[[constraints]]
metric = "peak_force_n"
statistic = "max"
max = "crush_limit"
"""


def test_each_trial_says_which_constraint_failed(tmp_path, capsys) -> None:
    spec = tmp_path / "t.toml"
    spec.write_text(TINY, encoding="utf-8")
    out = tmp_path / "o"
    assert cli.main(["tune", str(spec), "--out", str(out), "--workers", "1", "--no-figures"]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("trial ")]
    assert len(lines) == 2 and lines[0].startswith("trial 0 (the spec's own config): ")
    study = optuna.load_study(study_name="bionic-reflex-tune", storage=f"sqlite:///{out}/study.db")
    for trial, line in zip(study.trials, lines, strict=True):
        failed = trial.user_attrs[FAILED]
        # As many verdicts as constraints over their bounds, each in the trial's line.
        assert len(failed) == sum(v > 0 for v in trial.user_attrs["constraint_values"])
        assert ("(feasible)" in line) == (not failed)
        for reason in failed:
            assert reason in line and ", needs " in reason


def test_the_example_has_a_best_config_after_its_first_trial(tmp_path, capsys) -> None:
    """`tune --example` scores its base first, and that base neither drops nor crushes the
    fragile object in any run: even a one-trial study ends with a best config."""
    spec = tmp_path / "ex.toml"
    spec.write_text(EXAMPLE_SPEC, encoding="utf-8")
    out = tmp_path / "o"
    argv = ["tune", str(spec), "--trials", "1", "--out", str(out), "--workers", "1"]
    assert cli.main([*argv, "--no-figures"]) == 0
    captured = capsys.readouterr()
    assert "1 trials completed (1 feasible, 0 failed)" in captured.out
    assert "trial 0 (the spec's own config): " in captured.err and "(feasible)" in captured.err
    assert (out / "best.toml").is_file()

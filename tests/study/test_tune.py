"""``run_tune``: a planted optimum comes back (synthetic, and b of the slip scenario), a study
stopped mid-trial resumes to the study of an uninterrupted run, scores and fronts by hand."""

from __future__ import annotations

import math

import numpy as np
import optuna
import pandas as pd
import pytest

from bionic_reflex.analysis.metrics import scenario_metrics
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import get_scenario
from bionic_reflex.study.executors import LocalExecutor
from bionic_reflex.study.tune import (
    pareto_front,
    pooled,
    run_tune,
    statistic,
    trial_scores,
)
from bionic_reflex.study.tune_spec import parse_tune_spec, resolved_constraints

# The slip scenario, short: load steps at 0.3 and 0.6 s, 1 s long.
SHORT_SLIP = """
base = "slip-reflex"
seed = {seed}
n_trials = {n}
[set]
"simulation.duration_s" = 1.0
"object.mass_over_mu_times_s" = [0.0, 0.3, 0.6]
[params]
"reflex.slip_gain_per_s" = {{ low = 5.0, high = 80.0, log = true }}
{extra_params}
[objective]
metric = "slip_per_event_m"
statistic = "mean"
{target}
"""


def _synthetic(values: dict[str, float]) -> float:
    """A bowl in log space with its minimum at b = 20, alpha = 300."""
    b = values["reflex.slip_gain_per_s"]
    a = values["reflex.adaptive_gain_per_n2_s"]
    return math.log(b / 20.0) ** 2 + math.log(a / 300.0) ** 2


def _synthetic_spec(n: int, seed: int = 3) -> str:
    alpha = '"reflex.adaptive_gain_per_n2_s" = { low = 10.0, high = 3000.0, log = true }'
    return SHORT_SLIP.format(seed=seed, n=n, extra_params=alpha, target="")


def test_synthetic_optimum_is_recovered(tmp_path) -> None:
    spec = parse_tune_spec(_synthetic_spec(12))
    # Without the base trial: the planted optimum is (near) the base config's own values.
    out = run_tune(
        spec,
        tmp_path,
        executor=LocalExecutor(1),
        score_fn=_synthetic,
        progress=False,
        base_trial=False,
    )
    assert len(out.study.trials) == 12
    best = out.best_params
    assert best is not None
    # Within 25 % of each planted value after 12 trials (a random draw in these ranges lands
    # that close to both with probability about 1 %).
    assert 0.8 * 20.0 < best["reflex.slip_gain_per_s"] < 1.25 * 20.0
    assert 0.75 * 300.0 < best["reflex.adaptive_gain_per_n2_s"] < 1.33 * 300.0
    assert {p.name for p in out.paths} >= {"best.toml", "trials.csv", "importances.csv"}


def test_slip_gain_comes_back_within_20_percent(tmp_path) -> None:
    """Plant b = 20: the objective is the distance of the mean slip per event to the slip that
    b = 20 gives (slip falls monotonically with b, so b = 20 is the only optimum)."""
    base = get_scenario("slip-reflex").with_overrides(
        {"simulation.duration_s": 1.0, "object.mass_over_mu_times_s": [0.0, 0.3, 0.6]}
    )
    result = build(base).simulate()
    slips = [e["slip_distance_m"] for e in scenario_metrics(base, result)["reflex"]["load_steps"]]
    target = float(np.mean(slips))
    spec = parse_tune_spec(
        SHORT_SLIP.format(seed=1, n=10, extra_params="", target=f"target = {target!r}")
    )
    # Without the base trial, whose b is the planted 20.
    out = run_tune(spec, tmp_path, executor=LocalExecutor(1), progress=False, base_trial=False)
    b = out.best_params["reflex.slip_gain_per_s"]
    assert 0.8 * 20.0 <= b <= 1.2 * 20.0
    assert out.best_value < 0.1 * target
    # The best config runs: `run --config best.toml` reads it.
    from bionic_reflex.scenario.config import load_toml
    from bionic_reflex.scenario.registry import REGISTRY

    tuned = load_toml(tmp_path / "best.toml", REGISTRY)
    assert tuned.reflex.slip_gain_per_s == pytest.approx(b, rel=1e-12)


def test_resume_after_a_kill_gives_the_uninterrupted_study(tmp_path, monkeypatch) -> None:
    """A process killed mid-trial (os._exit in a forked child: no cleanup, the trial stays
    RUNNING with its heartbeat), resumed after the grace period: the same completed trials.

    Fails if the dead trial's draw is not made again, or if it is counted as evaluated.
    """
    import os
    import time

    from bionic_reflex.study import tune_storage

    monkeypatch.setattr(tune_storage, "HEARTBEAT_INTERVAL_S", 1)
    monkeypatch.setattr(tune_storage, "GRACE_PERIOD_S", 2)
    spec = parse_tune_spec(_synthetic_spec(9, seed=7))
    whole = run_tune(
        spec,
        tmp_path / "a",
        executor=LocalExecutor(1),
        score_fn=_synthetic,
        progress=False,
        write=False,
    )
    calls = {"n": 0}

    def dies_at_the_fifth(values: dict[str, float]) -> float:
        calls["n"] += 1
        if calls["n"] == 5:
            os._exit(9)  # as a SIGKILL: no finally, no tell
        return _synthetic(values)

    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            run_tune(
                spec,
                tmp_path / "b",
                executor=LocalExecutor(1),
                score_fn=dies_at_the_fifth,
                progress=False,
                write=False,
            )
        finally:
            os._exit(0)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 9
    time.sleep(3.5)  # past the grace period: the dead trial is stale
    resumed = run_tune(
        spec,
        tmp_path / "b",
        executor=LocalExecutor(1),
        score_fn=_synthetic,
        progress=False,
        write=False,
    )
    assert resumed.n_run_now == 5

    def complete(study: optuna.Study) -> list[tuple[dict, float]]:
        states = (optuna.trial.TrialState.COMPLETE,)
        return [(t.params, t.value) for t in study.get_trials(states=states)]

    assert complete(resumed.study) == complete(whole.study)
    assert resumed.best_params == whole.best_params
    stale = resumed.study.get_trials(states=(optuna.trial.TrialState.FAIL,))
    assert len(stale) == 1 and tune_storage.EVALUATED not in stale[0].user_attrs
    assert not resumed.study.get_trials(states=(optuna.trial.TrialState.RUNNING,))


def test_scores_by_hand() -> None:
    spec = parse_tune_spec(
        SHORT_SLIP.format(seed=0, n=5, extra_params="", target="")
        + '\n[[constraints]]\nmetric = "held_fraction"\nmin = 1.0\n'
        + '[[constraints]]\nmetric = "peak_force_n"\nstatistic = "max"\nmax = 0.75\n'
    )
    records = [
        {
            "status": "held",
            "metrics.reflex.load_steps.0.slip_distance_m": 0.01,
            "metrics.reflex.load_steps.1.slip_distance_m": 0.03,
            "metrics.grasp.peak_contact_force_n": 0.7,
        },
        {
            "status": "dropped",
            "metrics.reflex.load_steps.0.slip_distance_m": 0.05,
            "metrics.reflex.load_steps.1.slip_distance_m": math.nan,
            "metrics.grasp.peak_contact_force_n": 0.8,
        },
    ]
    np.testing.assert_array_equal(pooled(records, "held_fraction"), [1.0, 0.0])
    objective, attrs, values = trial_scores(records, spec, resolved_constraints(spec))
    assert objective == pytest.approx(0.03)  # NaN left out: mean of 0.01, 0.03, 0.05
    assert values == pytest.approx([0.5, 0.05])  # 1 - 0.5 held; 0.8 - 0.75 N
    assert attrs["max(peak_force_n)"] == 0.8
    assert statistic(np.array([1.0, 2.0, 3.0, 4.0, 5.0]), "p95") == pytest.approx(4.8)
    assert math.isnan(statistic(np.array([math.nan]), "mean"))


def test_pareto_front_keeps_only_the_undominated_feasible_trials() -> None:
    table = pd.DataFrame(
        {
            "trial": [0, 1, 2, 3, 4],
            "objective": [3.0, 2.0, 2.5, 1.0, 0.5],
            "force": [1.0, 2.0, 2.5, 3.0, 0.1],
            "feasible": [True, True, True, True, False],
        }
    )
    front = pareto_front(table, "force")
    assert front["trial"].tolist() == [0, 1, 3]  # 2 is beaten by 1; 4 is infeasible

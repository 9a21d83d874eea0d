"""One tuning trial: draw the parameters, run the trial's scenario set, score and tell it.

:func:`make_sampler` makes the spec's Optuna sampler, :func:`evaluate` runs a trial's scenario
set through the sweep engine on an executor, and :func:`run_trial` draws a trial's values,
evaluates them (or a user's score function), records the scores and the failed constraints on
the trial and tells the study. :func:`bionic_reflex.study.tune.run_tune` runs the trials.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.study.executors import Executor
from bionic_reflex.study.grid import base_config, expand, run_config
from bionic_reflex.study.sweep import SimulateFn, estimate_run_s, make_batches, run_batch
from bionic_reflex.study.tune_plan import FAILED, failed_constraints
from bionic_reflex.study.tune_scores import trial_scores
from bionic_reflex.study.tune_spec import Criterion, TuneSpec, trial_sweep
from bionic_reflex.study.tune_storage import EVALUATED

# Records -> (objective, {label: value}); the objective for tests and user-defined scores.
ScoreFn = Callable[[dict[str, Any]], float]


def make_sampler(spec: TuneSpec, seed: int) -> Any:
    """The spec's Optuna sampler with ``seed``.

    TPE takes the constraints the trials carry (``Trial.set_constraint``); Optuna's CMA-ES and
    random sampler ignore them, and the constraints then only choose the best trial.
    """
    import optuna

    if spec.sampler == "tpe":
        return optuna.samplers.TPESampler(
            seed=seed,
            n_startup_trials=min(10, max(2, spec.n_trials // 4)),
            multivariate=True,
        )
    if spec.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed)
    return optuna.samplers.RandomSampler(seed=seed)


def _suggest(trial: Any, spec: TuneSpec) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for p in spec.params:
        if p.integer:
            values[p.key] = trial.suggest_int(p.key, round(p.low), round(p.high), log=p.log)
        else:
            values[p.key] = trial.suggest_float(p.key, p.low, p.high, log=p.log)
    return values


def evaluate(
    spec: TuneSpec,
    values: dict[str, Any],
    executor: Executor,
    simulate_fn: SimulateFn,
) -> list[dict[str, Any]]:
    """Run the trial's scenario set with ``values`` on the executor; the run records in order."""
    sweep = trial_sweep(spec, values)
    runs = expand(sweep, confirm_large=True, validate=False)
    base = base_config(sweep)
    estimates = [estimate_run_s(run_config(base, r), sweep.backend) for r in runs]
    batches = make_batches(runs, estimates, executor.n_workers, sweep.batch_runs)
    rep_key = sweep.replicate_key if sweep.replicates > 1 else None
    tasks = [(base, batch, simulate_fn, rep_key) for batch in batches]
    records: list[dict[str, Any]] = []
    for _, chunk in executor.map_unordered(run_batch, tasks):
        records.extend(chunk)
    return sorted(records, key=lambda r: r["run_id"])


def run_trial(
    trial: Any,
    spec: TuneSpec,
    executor: Executor,
    simulate_fn: SimulateFn,
    score_fn: ScoreFn | None,
    constraints: tuple[Criterion, ...],
    progress: bool,
) -> tuple[float, dict[str, Any], list[float]] | None:
    """Evaluate and tell one trial: ``(objective, values, constraint values)``, None if failed.

    A failed trial says why on stderr when ``progress`` is on; each trial records the
    constraints it failed (user attribute :data:`~.tune_plan.FAILED`).
    """
    import sys

    import optuna

    study = trial.study
    values = _suggest(trial, spec)
    attrs: dict[str, float]
    if score_fn is not None:
        objective, attrs, cvals = float(score_fn(values)), {}, [0.0] * len(constraints)
    else:
        try:
            records = evaluate(spec, values, executor, simulate_fn)
        except ConfigError as exc:
            trial.set_user_attr("message", str(exc))
            trial.set_user_attr(EVALUATED, True)
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
            if progress:
                print(f"trial {trial.number} failed: {exc}", file=sys.stderr)
            return None
        objective, attrs, cvals = trial_scores(records, spec, constraints)
        trial.set_user_attr("statuses", _status_counts(records))
    for k, v in attrs.items():
        trial.set_user_attr(k, v if math.isfinite(v) else None)
    trial.set_user_attr("constraint_values", cvals)
    trial.set_user_attr(FAILED, failed_constraints(constraints, attrs, cvals))
    for i, (c, v) in enumerate(zip(constraints, cvals, strict=True)):
        trial.set_constraint(f"{i}:{c.label}", v)  # TPE samples toward feasibility
    if not math.isfinite(objective):
        reason = f"{spec.objective.label} has no value (no run measured it)"
        trial.set_user_attr("message", reason)
        trial.set_user_attr(EVALUATED, True)
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        if progress:
            print(f"trial {trial.number} failed: {reason}", file=sys.stderr)
        return None
    study.tell(trial, objective)
    return objective, values, cvals


def _status_counts(records: list[dict[str, Any]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in records:
        out[r["status"]] = out.get(r["status"], 0) + 1
    return out

"""Tuning: Optuna trials, each scored on a sweep's runs, in a persistent (resumable) study.

:func:`run_tune` opens (or resumes) an Optuna study in an RDB storage (by default SQLite,
``study.db`` in the output directory), and runs trials until the study holds ``n_trials``
completed ones. A trial draws the tuned parameters, runs the spec's scenario set with them
through the sweep engine (:func:`bionic_reflex.study.sweep.run_batch` on an executor: local
processes or Dask), and reduces the runs' metrics to the objective and the constraints
(:func:`trial_scores`). Then it writes the outputs (:func:`write_outputs`): the best config as
TOML for ``run --config``, the trials, the Pareto front of the objective against the peak force
and the grip overshoot, and the parameter importances.

Determinism. Before each trial the sampler is made afresh with the seed
``spec.seed + (completed trials)``, so a trial's draw depends only on the completed trials before
it: a study killed and resumed ends with the same completed trials as an uninterrupted one. A
trial interrupted (Ctrl-C, a lost worker) is marked failed at once and its draw is made again; one
left running by a SIGKILL is marked failed by the first process that finds its heartbeat older
than the grace period (:mod:`.tune_storage`). Several processes can share a study: the seed also
counts the trials other processes are running, so they draw different parameters (the study then
depends on their timing).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bionic_reflex._extras import require
from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.study.executors import Executor, LocalExecutor
from bionic_reflex.study.grid import base_config, expand, run_config
from bionic_reflex.study.sweep import (
    SimulateFn,
    _warm_up,
    estimate_run_s,
    make_batches,
    run_batch,
    simulate_builtin,
)
from bionic_reflex.study.sweep_store import _atomic_write
from bionic_reflex.study.tune_plan import (
    BASE_TRIAL,
    FAILED,
    base_values,
    failed_constraints,
    failure_summary,
)
from bionic_reflex.study.tune_spec import (
    FRACTIONS,
    QUANTITIES,
    Criterion,
    TuneSpec,
    best_config_toml,
    resolved_constraints,
    trial_sweep,
    validate,
)
from bionic_reflex.study.tune_storage import (
    EVALUATED,
    STUDY_FILE,
    STUDY_NAME,
    Heartbeat,
    ask,
    check_study_file,
    draws,
    fail_stale,
    open_study,
    redact,
    storage_failure,
    storage_url,
)

TRADE_OFF = ("peak_force_n", "grip_overshoot_pct", "force_over_holding")
# Records -> (objective, {label: value}); the objective for tests and user-defined scores.
ScoreFn = Callable[[list[dict[str, Any]]], float]


class TuneInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a study; completed trials are stored and a rerun resumes it."""

    def __init__(self, completed: int, total: int, storage: str) -> None:
        super().__init__(f"interrupted: {completed} of {total} trials stored in {storage}")


@dataclass(frozen=True)
class TuneOutcome:
    """A finished study: the Optuna study, the best trial's values, the files, the summary."""

    study: Any  # optuna.Study
    best_params: dict[str, Any] | None
    best_value: float | None
    n_run_now: int
    paths: list[Path]
    summary: list[str]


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


def statistic(values: np.ndarray, name: str) -> float:
    """``mean``, ``median``, ``max``, ``min`` or ``pNN`` of the finite values (NaN if none)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return math.nan
    if name == "mean":
        return float(np.mean(finite))
    if name == "median":
        return float(np.median(finite))
    if name == "max":
        return float(np.max(finite))
    if name == "min":
        return float(np.min(finite))
    return float(np.percentile(finite, float(name[1:])))


def pooled(records: list[dict[str, Any]], metric: str) -> np.ndarray:
    """The values of a quantity over a trial's runs (one per run and matching metric key)."""
    if metric in FRACTIONS:
        return np.array([float(r["status"] == FRACTIONS[metric]) for r in records])
    patterns = [re.compile(p) for p in QUANTITIES.get(metric, (re.escape(metric),))]
    values = [
        float(v)
        for r in records
        for k, v in r.items()
        if k.startswith("metrics.")
        and any(p.fullmatch(k[8:]) for p in patterns)
        and isinstance(v, (int, float))
        and not isinstance(v, bool)
    ]
    return np.array(values, dtype=float)


def criterion_value(records: list[dict[str, Any]], c: Criterion) -> float:
    """The statistic of a criterion's quantity over the records (NaN if it has no values)."""
    return statistic(pooled(records, c.metric), c.statistic)


def trial_scores(
    records: list[dict[str, Any]], spec: TuneSpec, constraints: tuple[Criterion, ...]
) -> tuple[float, dict[str, float], list[float]]:
    """``(objective, attributes, constraint values)`` of a trial's run records.

    The objective is the statistic of the objective's quantity (or its distance to the target);
    a constraint value is ``min - value`` or ``value - max`` (Optuna's convention: feasible when
    ``<= 0``), the larger of the two for a range, and ``+inf`` when the quantity has no value.
    The attributes hold every criterion's value and the trade-off quantities' maxima.
    """
    objective = criterion_value(records, spec.objective)
    attrs = {spec.objective.label: objective}
    if spec.objective.target is not None and math.isfinite(objective):
        objective = abs(objective - spec.objective.target)
    values: list[float] = []
    for c in constraints:
        v = criterion_value(records, c)
        attrs[c.label] = v
        slack = []
        if c.minimum is not None:
            slack.append(c.minimum - v)
        if c.maximum is not None:
            slack.append(v - c.maximum)
        values.append(max(slack) if math.isfinite(v) else math.inf)
    for name in TRADE_OFF:
        attrs[f"max({name})"] = statistic(pooled(records, name), "max")
    for name in FRACTIONS:
        attrs.setdefault(name, statistic(pooled(records, name), "mean"))
    return objective, attrs, values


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


def _run_trial(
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


def run_tune(
    spec: TuneSpec,
    out_dir: str | os.PathLike[str],
    *,
    storage: str | None = None,
    executor: Executor | None = None,
    confirm_large: bool = False,
    simulate_fn: SimulateFn | None = None,
    score_fn: ScoreFn | None = None,
    progress: bool = True,
    write: bool = True,
    base_trial: bool = True,
) -> TuneOutcome:
    """Run (or resume) a study until it holds ``spec.n_trials`` completed trials.

    Parameters
    ----------
    spec : TuneSpec
    out_dir : path
        Where the outputs (and, by default, ``study.db``) go.
    storage : str, optional
        An Optuna storage URL (``sqlite:///...``, ``postgresql://...``); default SQLite
        ``study.db`` in ``out_dir``.
    executor : LocalExecutor or DaskExecutor, optional
        Runs each trial's scenario set; default all local cores.
    confirm_large : bool
        Allow more than ``spec.max_runs`` runs in all.
    simulate_fn : callable, optional
        ``config -> SimulationResult``; default the built-in model.
    score_fn : callable, optional
        ``(parameter values) -> objective``, replacing the simulations (a synthetic objective;
        constraints are then not evaluated).
    progress : bool
        Print one line per trial on stderr.
    write : bool
        Write the output files (:func:`write_outputs`).
    base_trial : bool
        Make the study's first trial the spec's own config (the tuned keys' values in the base
        with its ``[set]``, clipped to the ranges: :func:`~.tune_plan.base_values`).

    Raises
    ------
    ConfigError
        On bad input (before any trial) or an unreachable storage.
    TuneInterrupted
        On Ctrl-C; completed trials are stored.
    """
    import sys

    import sqlalchemy.exc

    optuna = require("tune", "optuna")
    validate(spec, confirm_large)
    constraints = resolved_constraints(spec)
    if simulate_fn is None:
        if spec.sweep.backend != "builtin":
            raise ConfigError(
                f"backend {spec.sweep.backend!r}: pass simulate_fn (bionic_reflex.runner has "
                "the MuJoCo backend)"
            )
        simulate_fn = simulate_builtin
    out = Path(out_dir)
    if write or storage is None:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot create {str(out)!r}: {exc.strerror}") from None
    url = storage_url(out, storage)
    if storage is None:
        check_study_file(out / STUDY_FILE)
    study = open_study(spec, url)
    if base_trial:
        _enqueue_base(study, spec, progress)
    executor = executor if executor is not None else LocalExecutor()
    if score_fn is None and isinstance(executor, LocalExecutor):
        _warm_up(base_config(spec.sweep), simulate_fn)
    complete = optuna.trial.TrialState.COMPLETE
    n_now = 0
    try:
        while True:
            fail_stale(study)
            done, evaluated, running = draws(study)
            if done >= spec.n_trials:
                break
            if evaluated - done >= spec.n_trials:
                raise ConfigError(
                    f"{evaluated - done} trials failed (no finite objective, or a config the "
                    f"ranges reject) against a budget of {spec.n_trials}; check the ranges"
                )
            study.sampler = make_sampler(spec, spec.sweep.seed + evaluated + running)
            trial = ask(study)
            with Heartbeat(study, trial):
                try:
                    scored = _run_trial(
                        trial, spec, executor, simulate_fn, score_fn, constraints, progress
                    )
                except BaseException:
                    # Interrupted or a lost worker: failed, not evaluated; the draw is made again.
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                    raise
            if scored is None:
                continue
            objective, values, _ = scored
            n_now += 1
            if progress:
                failed = trial.user_attrs.get(FAILED) or []
                feasible = "feasible" if not failed else "infeasible: " + "; ".join(failed)
                own = " (the spec's own config)" if trial.user_attrs.get(BASE_TRIAL) else ""
                print(
                    f"trial {trial.number}{own}: {spec.objective.label} = {objective:.4g} "
                    f"({feasible}); "
                    + ", ".join(f"{k} = {v:.4g}" for k, v in values.items()),
                    file=sys.stderr,
                )
    except KeyboardInterrupt:
        executor.close()
        done = len(study.get_trials(deepcopy=False, states=(complete,)))
        raise TuneInterrupted(done, spec.n_trials, redact(url)) from None
    except (optuna.exceptions.StorageInternalError, sqlalchemy.exc.SQLAlchemyError) as exc:
        raise storage_failure(exc, url) from None
    finally:
        if not isinstance(executor, LocalExecutor):
            executor.close()
    best = best_trial(study)
    paths: list[Path] = []
    if write:
        paths = write_outputs(study, spec, out)
    return TuneOutcome(
        study,
        dict(best.params) if best is not None else None,
        float(best.value) if best is not None else None,
        n_now,
        paths,
        summarize(study, spec),
    )


def _enqueue_base(study: Any, spec: TuneSpec, progress: bool) -> None:
    """Queue the spec's own config as the next trial, unless the study has evaluated it."""
    import sys

    import optuna

    state = optuna.trial.TrialState
    for t in study.get_trials(deepcopy=False):
        if t.user_attrs.get(BASE_TRIAL):
            # Queued, running (here or in another process) or evaluated: not again. One that a
            # Ctrl-C or a lost worker failed before it was evaluated is queued anew.
            evaluated = t.state == state.FAIL and t.user_attrs.get(EVALUATED, False)
            if t.state in (state.COMPLETE, state.WAITING, state.RUNNING) or evaluated:
                return
    values, notes = base_values(spec)
    study.enqueue_trial(values, user_attrs={BASE_TRIAL: True})
    if progress:
        for note in notes:
            print(f"note: {note}", file=sys.stderr)


def _status_counts(records: list[dict[str, Any]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in records:
        out[r["status"]] = out.get(r["status"], 0) + 1
    return out


def is_feasible(trial: Any) -> bool:
    """Whether a completed trial meets every constraint."""
    return all(c <= 0.0 for c in trial.user_attrs.get("constraint_values", []))


def best_trial(study: Any) -> Any:
    """The best feasible completed trial (None if there is none)."""
    import optuna

    trials = [
        t
        for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
        if is_feasible(t)
    ]
    if not trials:
        return None
    sign = -1.0 if study.direction == optuna.study.StudyDirection.MAXIMIZE else 1.0
    return min(trials, key=lambda t: (sign * t.value, t.number))


def trials_table(study: Any, spec: TuneSpec) -> Any:
    """One row per completed trial: number, parameters, objective, feasibility, attributes."""
    import optuna

    pd = require("tune", "pandas")

    rows = []
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
        row: dict[str, Any] = {"trial": t.number, **t.params, "objective": t.value}
        row["feasible"] = is_feasible(t)
        for k, v in t.user_attrs.items():
            if isinstance(v, (int, float)) or v is None:
                row[k] = math.nan if v is None else v
        rows.append(row)
    return pd.DataFrame(rows)


def pareto_front(table: Any, x: str, y: str = "objective") -> Any:
    """The feasible trials no other feasible trial beats in both ``x`` and ``y``, by ``x``.

    Both columns are minimised.
    """
    if table.empty or x not in table.columns:
        return table.iloc[0:0]
    sub = table[table["feasible"] & np.isfinite(table[x]) & np.isfinite(table[y])]
    sub = sub.sort_values([x, y], kind="mergesort")
    keep, best_y = [], math.inf
    for idx, row in sub.iterrows():
        if row[y] < best_y:
            keep.append(idx)
            best_y = row[y]
    return sub.loc[keep]


def importances(study: Any) -> dict[str, float]:
    """Parameter importances by PED-ANOVA (no scikit-learn); empty when too few trials."""
    import optuna
    from optuna.importance import PedAnovaImportanceEvaluator

    complete = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    if len(complete) < 4 or not complete[0].params:
        return {}
    if len(complete[0].params) == 1:
        return {next(iter(complete[0].params)): 1.0}
    try:
        return dict(
            optuna.importance.get_param_importances(study, evaluator=PedAnovaImportanceEvaluator())
        )
    except (RuntimeError, ValueError, ZeroDivisionError):
        return {}


def write_outputs(study: Any, spec: TuneSpec, out: Path) -> list[Path]:
    """Write the best config, the trials, the Pareto fronts and the importances into ``out``.

    Files: ``best.toml`` (for ``run --config``; absent if no trial is feasible), ``trials.csv``,
    ``pareto-NAME.csv`` per trade-off quantity the trials report, ``importances.csv``, and the
    figures of :mod:`bionic_reflex.plots.tune` are the top layer's.
    """
    paths = []
    table = trials_table(study, spec)
    path = out / "trials.csv"
    _atomic_write(path, (table.to_csv(index=False)).encode())
    paths.append(path)
    best = best_trial(study)
    if best is not None:
        path = out / "best.toml"
        _atomic_write(path, (best_config_toml(spec, dict(best.params))).encode())
        paths.append(path)
    for name in TRADE_OFF:
        column = f"max({name})"
        if column in table.columns and np.isfinite(table[column]).any():
            path = out / f"pareto-{name}.csv"
            _atomic_write(path, (pareto_front(table, column).to_csv(index=False)).encode())
            paths.append(path)
    imp = importances(study)
    path = out / "importances.csv"
    _atomic_write(
        path, ("parameter,importance\n" + "".join(f"{k},{v!r}\n" for k, v in imp.items())).encode()
    )
    paths.append(path)
    return paths


def summarize(study: Any, spec: TuneSpec) -> list[str]:
    """Console lines: trials, feasible trials, the best trial, its values and the importances."""
    import optuna

    complete = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    failed = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.FAIL,))
    feasible = [t for t in complete if is_feasible(t)]
    lines = [
        f"{len(complete)} trials completed ({len(feasible)} feasible, {len(failed)} failed), "
        f"{spec.runs_per_trial} runs each"
    ]
    best = best_trial(study)
    if best is None:
        lines.append("no trial met every constraint: no best config")
        lines += ["  " + line for line in failure_summary(complete)]
        return lines
    value = best.user_attrs.get(spec.objective.label, best.value)
    target = spec.objective.target
    lines.append(
        f"best trial {best.number}: {spec.objective.label} = {value:.4g}"
        + (f" (target {target:.4g})" if target is not None else "")
    )
    lines.append("  " + ", ".join(f"{k} = {v:.4g}" for k, v in best.params.items()))
    others = [
        f"{k} = {v:.4g}"
        for k, v in best.user_attrs.items()
        if isinstance(v, float) and k != spec.objective.label
    ]
    if others:
        lines.append("  " + ", ".join(others))
    imp = importances(study)
    if imp:
        lines.append("importances: " + ", ".join(f"{k} {v:.2f}" for k, v in imp.items()))
    return lines


__all__ = [
    "STUDY_FILE",
    "STUDY_NAME",
    "TRADE_OFF",
    "TuneInterrupted",
    "TuneOutcome",
    "best_trial",
    "criterion_value",
    "evaluate",
    "importances",
    "is_feasible",
    "make_sampler",
    "open_study",
    "pareto_front",
    "pooled",
    "run_tune",
    "statistic",
    "storage_url",
    "summarize",
    "trial_scores",
    "trials_table",
    "write_outputs",
]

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

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bionic_reflex._extras import require
from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.study.executors import Executor, LocalExecutor
from bionic_reflex.study.grid import base_config
from bionic_reflex.study.sweep import SimulateFn, _warm_up, simulate_builtin
from bionic_reflex.study.tune_outputs import (
    TRADE_OFF,
    best_trial,
    importances,
    is_feasible,
    pareto_front,
    summarize,
    trials_table,
    write_outputs,
)
from bionic_reflex.study.tune_plan import BASE_TRIAL, FAILED, base_values
from bionic_reflex.study.tune_scores import criterion_value, pooled, statistic, trial_scores
from bionic_reflex.study.tune_spec import TuneSpec, resolved_constraints, validate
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
from bionic_reflex.study.tune_trial import ScoreFn, evaluate, make_sampler, run_trial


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
    storage_errors = (optuna.exceptions.StorageInternalError, sqlalchemy.exc.SQLAlchemyError)
    if base_trial:
        try:
            fail_stale(study)  # a base trial whose process died is queued anew
            _enqueue_base(study, spec, progress)
        except storage_errors as exc:
            raise storage_failure(exc, url) from None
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
            try:
                # The heartbeat's first beat is inside the try: a trial that fails to start
                # beating (a locked store, a Ctrl-C) is failed here, not left running unbeaten,
                # which no process would ever find stale.
                with Heartbeat(study, trial):
                    scored = run_trial(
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
    except storage_errors as exc:
        raise storage_failure(exc, url) from None
    finally:
        if not isinstance(executor, LocalExecutor):
            executor.close()
    try:
        best = best_trial(study)
        paths: list[Path] = write_outputs(study, spec, out) if write else []
        summary = summarize(study, spec)
    except storage_errors as exc:
        raise storage_failure(exc, url) from None
    return TuneOutcome(
        study,
        dict(best.params) if best is not None else None,
        float(best.value) if best is not None else None,
        n_now,
        paths,
        summary,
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

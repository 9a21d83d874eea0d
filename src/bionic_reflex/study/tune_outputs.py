"""What a tuning study shows: trials, the best one, Pareto fronts, importances, files.

The trials as a table, the best feasible trial, the Pareto fronts of the objective against the
trade-offs, parameter importances, the summary lines and the files :func:`~.tune.run_tune`
writes.

Everything here reads a study; nothing runs a trial.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from bionic_reflex._extras import require
from bionic_reflex.study.sweep_store import _atomic_write
from bionic_reflex.study.tune_plan import failure_summary
from bionic_reflex.study.tune_spec import TuneSpec, best_config_toml

# The trade-offs whose Pareto fronts (against the objective) a study writes.
TRADE_OFF = ("peak_force_n", "grip_overshoot_pct", "force_over_holding")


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

"""Figures of a tuning study: the Pareto fronts, the optimisation history, the importances.

Each function takes the trials table of :func:`bionic_reflex.study.tune.trials_table` (or the
importances) and returns a figure; :func:`write_tune_figures` writes all that apply.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.ticker import MaxNLocator

from bionic_reflex.plots.annotate import metric_label

# matplotlib comes through plots.paper, which sets the file-only backend.
from bionic_reflex.plots.paper import Axes, Figure, plt, save_figure
from bionic_reflex.plots.style import figure_of
from bionic_reflex.study.tune import TRADE_OFF, pareto_front
from bionic_reflex.study.tune_spec import (
    CRUSH_LIMIT,
    TuneSpec,
    crush_limit_n,
    resolved_constraints,
)

# A limit drawn on a plot: (value in the column's own unit, its label).
Limit = tuple[float, str]


def objective_label(label: str) -> tuple[str, float]:
    """Display label and factor of the objective, ``|stat(metric) - target|`` included."""
    if label.startswith("|") and label.endswith("|") and " - " in label:
        inner, target = label[1:-1].rsplit(" - ", 1)
        text, factor = metric_label(inner)
        return f"|{text} - {float(target) * factor:g}|", factor
    return metric_label(label)


def _limit_lines(ax: Axes, limits: Sequence[Limit], factor: float, vertical: bool) -> None:
    for value, text in limits:
        v = value * factor
        line = ax.axvline if vertical else ax.axhline
        line(v, color="tab:red", linestyle="--", linewidth=1.0, label=text, gid="limit")


def pareto_figure(
    table: Any,
    x: str,
    label: str,
    ax: Axes | None = None,
    x_limits: Sequence[Limit] = (),
    y_limits: Sequence[Limit] = (),
) -> Figure:
    """Every completed trial in (``x``, objective), feasible or not, with the feasible front.

    ``x_limits`` and ``y_limits`` are constraint bounds on either axis (``(value, label)`` in the
    column's unit: the crush limit on the peak force, say), drawn as dashed lines.
    """
    fig, ax = (figure_of(ax), ax) if ax is not None else plt.subplots(layout="constrained")
    x_label, xf = metric_label(x)
    y_label, yf = objective_label(label)
    feasible = table["feasible"].to_numpy(dtype=bool)
    xs = table[x].to_numpy(dtype=float) * xf
    ys = table["objective"].to_numpy(dtype=float) * yf
    ax.scatter(xs[~feasible], ys[~feasible], marker="x", color="0.6", label="infeasible")
    ax.scatter(xs[feasible], ys[feasible], s=16, color="C0", label="feasible")
    front = pareto_front(table, x)
    if not front.empty:
        ax.step(
            front[x] * xf, front["objective"] * yf, where="post", color="C3", label="Pareto front"
        )
    _limit_lines(ax, x_limits, xf, vertical=True)
    _limit_lines(ax, y_limits, yf, vertical=False)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.set_title(f"trade-off: {y_label} against {x_label}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return fig


def history_figure(
    table: Any,
    label: str,
    maximize: bool,
    ax: Axes | None = None,
    y_limits: Sequence[Limit] = (),
) -> Figure:
    """The objective of each trial and the best feasible value so far (whole trial numbers)."""
    fig, ax = (figure_of(ax), ax) if ax is not None else plt.subplots(layout="constrained")
    y_label, yf = objective_label(label)
    order = table.sort_values("trial")
    n, y = order["trial"].to_numpy(), order["objective"].to_numpy(dtype=float) * yf
    feasible = order["feasible"].to_numpy(dtype=bool)
    ax.scatter(n[feasible], y[feasible], s=14, color="C0", label="feasible")
    ax.scatter(n[~feasible], y[~feasible], marker="x", color="0.6", label="infeasible")
    masked = np.where(feasible, y, -np.inf if maximize else np.inf)
    best = np.maximum.accumulate(masked) if maximize else np.minimum.accumulate(masked)
    ax.step(n, np.where(np.isfinite(best), best, np.nan), where="post", color="C3", label="best")
    _limit_lines(ax, y_limits, yf, vertical=False)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("trial")
    ax.set_ylabel(y_label)
    ax.set_title("optimisation history", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return fig


def constraint_limits(spec: TuneSpec, column: str) -> list[Limit]:
    """The bounds the spec's constraints put on ``column`` (a criterion's label), labelled.

    The peak force's column also gets the base's crush limit when it states one, constrained
    or not: it is the line the trade-off is read against.
    """
    limits: list[Limit] = []
    for c in resolved_constraints(spec):
        if c.label != column:
            continue
        for bound, word in ((c.minimum, "min"), (c.maximum, "max")):
            if bound is not None and np.isfinite(bound):
                limits.append((bound, f"constraint: {word} {metric_label(column)[0]}"))
    crush = crush_limit_n(spec)
    if column == "max(peak_force_n)" and crush > 0.0:
        if not any(np.isclose(v, crush) for v, _ in limits):
            limits.append((crush, f"{CRUSH_LIMIT.replace('_', ' ')} {crush:g} N"))
        else:
            limits = [
                (v, f"{CRUSH_LIMIT.replace('_', ' ')} {crush:g} N" if np.isclose(v, crush) else t)
                for v, t in limits
            ]
    return limits


def importance_figure(importances: dict[str, float], ax: Axes | None = None) -> Figure:
    """A horizontal bar per tuned parameter (PED-ANOVA importances, summing to 1)."""
    fig, ax = (figure_of(ax), ax) if ax is not None else plt.subplots(layout="constrained")
    names = list(importances)[::-1]
    ax.barh(names, [importances[k] for k in names], color="C0")
    ax.set_xlabel("importance (PED-ANOVA)")
    ax.set_title("parameter importances")
    return fig


def write_tune_figures(
    table: Any, importances: dict[str, float], spec: TuneSpec, out_dir: str | Path
) -> list[Path]:
    """Write ``history.png``, ``pareto-NAME.png`` per trade-off quantity, ``importances.png``."""
    out = Path(out_dir)
    paths: list[Path] = []
    if table.empty:
        return paths
    label = spec.objective.label
    if spec.objective.target is not None:
        label = f"|{label} - {spec.objective.target:g}|"
    # A bound on the objective's own criterion maps to the objective axis (without a target).
    y_limits = [] if spec.objective.target is not None else constraint_limits(spec, label)
    path = out / "history.png"
    maximize = spec.objective.direction == "maximize"
    save_figure(history_figure(table, label, maximize, y_limits=y_limits), str(path))
    paths.append(path)
    for name in TRADE_OFF:
        column = f"max({name})"
        if column in table.columns and np.isfinite(table[column].to_numpy(dtype=float)).any():
            path = out / f"pareto-{name}.png"
            x_limits = constraint_limits(spec, column)
            figure = pareto_figure(table, column, label, x_limits=x_limits, y_limits=y_limits)
            save_figure(figure, str(path))
            paths.append(path)
    if importances:
        path = out / "importances.png"
        save_figure(importance_figure(importances), str(path))
        paths.append(path)
    return paths


__all__ = [
    "constraint_limits",
    "history_figure",
    "importance_figure",
    "objective_label",
    "pareto_figure",
    "write_tune_figures",
]

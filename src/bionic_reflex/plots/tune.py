"""Figures of a tuning study: the Pareto fronts, the optimisation history, the importances.

Each function takes the trials table of :func:`bionic_reflex.study.tune.trials_table` (or the
importances) and returns a figure; :func:`write_tune_figures` writes all that apply.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

# matplotlib comes through plots.paper, which sets the file-only backend.
from bionic_reflex.plots.paper import Axes, Figure, plt, save_figure
from bionic_reflex.study.tune import TRADE_OFF, pareto_front
from bionic_reflex.study.tune_spec import TuneSpec


def pareto_figure(table: Any, x: str, label: str, ax: Axes | None = None) -> Figure:
    """Every completed trial in (``x``, objective), feasible or not, with the feasible front."""
    fig, ax = (ax.get_figure(), ax) if ax is not None else plt.subplots(layout="constrained")
    feasible = table["feasible"].to_numpy(dtype=bool)
    xs, ys = table[x].to_numpy(dtype=float), table["objective"].to_numpy(dtype=float)
    ax.scatter(xs[~feasible], ys[~feasible], marker="x", color="0.6", label="infeasible")
    ax.scatter(xs[feasible], ys[feasible], s=16, color="C0", label="feasible")
    front = pareto_front(table, x)
    if not front.empty:
        ax.step(front[x], front["objective"], where="post", color="C3", label="Pareto front")
    ax.set_xlabel(x)
    ax.set_ylabel(label)
    ax.set_title(f"trade-off: {label} against {x}")
    ax.legend(loc="best", fontsize="small")
    return fig


def history_figure(table: Any, label: str, maximize: bool, ax: Axes | None = None) -> Figure:
    """The objective of each trial and the best feasible value so far."""
    fig, ax = (ax.get_figure(), ax) if ax is not None else plt.subplots(layout="constrained")
    order = table.sort_values("trial")
    n, y = order["trial"].to_numpy(), order["objective"].to_numpy(dtype=float)
    feasible = order["feasible"].to_numpy(dtype=bool)
    ax.scatter(n[feasible], y[feasible], s=14, color="C0", label="feasible")
    ax.scatter(n[~feasible], y[~feasible], marker="x", color="0.6", label="infeasible")
    masked = np.where(feasible, y, -np.inf if maximize else np.inf)
    best = np.maximum.accumulate(masked) if maximize else np.minimum.accumulate(masked)
    ax.step(n, np.where(np.isfinite(best), best, np.nan), where="post", color="C3", label="best")
    ax.set_xlabel("trial")
    ax.set_ylabel(label)
    ax.set_title("optimisation history")
    ax.legend(loc="best", fontsize="small")
    return fig


def importance_figure(importances: dict[str, float], ax: Axes | None = None) -> Figure:
    """A horizontal bar per tuned parameter (PED-ANOVA importances, summing to 1)."""
    fig, ax = (ax.get_figure(), ax) if ax is not None else plt.subplots(layout="constrained")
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
    path = out / "history.png"
    save_figure(history_figure(table, label, spec.objective.direction == "maximize"), str(path))
    paths.append(path)
    for name in TRADE_OFF:
        column = f"max({name})"
        if column in table.columns and np.isfinite(table[column].to_numpy(dtype=float)).any():
            path = out / f"pareto-{name}.png"
            save_figure(pareto_figure(table, column, label), str(path))
            paths.append(path)
    if importances:
        path = out / "importances.png"
        save_figure(importance_figure(importances), str(path))
        paths.append(path)
    return paths


__all__ = ["history_figure", "importance_figure", "pareto_figure", "write_tune_figures"]

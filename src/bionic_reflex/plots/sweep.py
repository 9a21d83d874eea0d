"""Figures of a sweep table: heatmaps over pairs of grid axes, ECDFs over Monte Carlo runs.

Each function takes the table of :func:`bionic_reflex.study.sweep.run_sweep` and returns a
figure; :func:`write_sweep_figures` writes all that apply.
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap

from bionic_reflex.plots.annotate import metric_label

# matplotlib comes through plots.paper, which sets the file-only backend.
from bionic_reflex.plots.paper import Axes, Figure, plt, save_figure
from bionic_reflex.plots.style import figure_of
from bionic_reflex.study.sweep import HEADLINES, HELD_FRACTION
from bionic_reflex.study.sweep_spec import SweepSpec

MAX_ECDF_GROUPS = 8


def _tick(value: float) -> str:
    """A grid value as a tick label: whole numbers in full (20000, not 2e+04)."""
    if float(value).is_integer() and abs(value) < 1e7:
        return str(int(value))
    return f"{value:.3g}"


def _values(table: Any, metric: str) -> np.ndarray:
    values: np.ndarray
    if metric == HELD_FRACTION:
        values = (table["status"] == "held").to_numpy(dtype=float)
    else:
        values = table[metric].to_numpy(dtype=float)
    return values


def headline_columns(table: Any) -> list[str]:
    """The headline metrics present in ``table`` (and the held fraction, if it applies)."""
    names = [m for m in HEADLINES if m in table.columns and np.isfinite(_values(table, m)).any()]
    if table["status"].isin(["held", "dropped"]).any():
        names.append(HELD_FRACTION)
    return names


def heatmap_figure(
    table: Any, x_key: str, y_key: str, metric: str, ax: Axes | None = None
) -> Figure:
    """The median of ``metric`` over every run at each (``x_key``, ``y_key``) cell.

    The median is taken over the other axes, samples and replicates; for the held fraction the
    cell shows the share of runs held. Diverged runs count as NaN (blank), except in the held
    fraction, where they count as not held; a cell whose median run never arrested the slip or
    never settled (``inf``) is blank and marked "never".
    """
    fig, ax = (figure_of(ax), ax) if ax is not None else plt.subplots(layout="constrained")
    label, factor = metric_label(metric)
    frame = table[[x_key, y_key]].copy()
    frame["v"] = _values(table, metric) * factor
    how = "mean" if metric == HELD_FRACTION else "median"
    grid = frame.groupby([y_key, x_key], sort=True)["v"].agg(how).unstack(x_key)
    cells = grid.to_numpy(dtype=float)
    finite = cells[np.isfinite(cells)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    constant = finite.size > 0 and lo == hi
    # A constant field gets one colour and its value on the bar, not a made-up range about it.
    cmap = ListedColormap([plt.get_cmap("viridis")(0.55)]) if constant else "viridis"
    norm_lo, norm_hi = (lo - 0.5, hi + 0.5) if constant else (lo, hi)
    image = ax.imshow(cells, origin="lower", aspect="auto", cmap=cmap, vmin=norm_lo, vmax=norm_hi)
    x_label, x_factor = metric_label(x_key)
    y_label, y_factor = metric_label(y_key)
    ax.set_xticks(range(grid.shape[1]), [_tick(v * x_factor) for v in grid.columns], rotation=45)
    ax.set_yticks(range(grid.shape[0]), [_tick(v * y_factor) for v in grid.index])
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    for (i, j), v in np.ndenumerate(cells):
        if np.isfinite(v):  # dark text on the bright end of the map, light on the dark
            colour = "k" if constant or (v - lo) > 0.6 * (hi - lo) else "w"
            ax.text(j, i, f"{v:.3g}", ha="center", va="center", color=colour, fontsize=7)
        elif v == np.inf:  # the median run never arrested the slip or never settled
            ax.text(j, i, "never", ha="center", va="center", color="tab:red", fontsize=7)
    bar = fig.colorbar(image, ax=ax, label=label)
    if constant:
        bar.set_ticks([lo], labels=[f"{lo:.4g}\n(every cell)"])
    ax.set_title(f"{how} {label}", fontsize=9)
    return fig


def ecdf_figure(table: Any, metric: str, group_key: str | None = None) -> Figure:
    """Empirical CDF of ``metric`` over the runs, one line per value of ``group_key``."""
    fig, ax = plt.subplots(layout="constrained")
    label, factor = metric_label(metric)
    group_label, group_factor = metric_label(group_key) if group_key is not None else ("", 1.0)
    groups = [(None, table)] if group_key is None else list(table.groupby(group_key, sort=True))
    for value, part in groups:
        v = np.sort(_values(part, metric) * factor)
        n = v.size
        v = v[np.isfinite(v)]
        if v.size == 0:
            continue
        name = None if value is None else f"{group_label} = {value * group_factor:.4g}"
        ax.step(v, np.arange(1, v.size + 1) / n, where="post", label=name)
    ax.set_xlabel(label)
    ax.set_ylabel("fraction of runs")
    ax.set_ylim(0.0, 1.02)
    ax.grid(alpha=0.3)
    if group_key is not None:
        ax.legend(fontsize=7)
    return fig


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-")


# A figure of a sweep: (path, kind, metric, x_key, y_key); an ECDF's keys are its group's, or None.
_FigureSpec = tuple[Path, str, str, str | None, str | None]


def _figures(spec: SweepSpec, metrics: list[str], out_dir: str | Path) -> list[_FigureSpec]:
    """``(path, kind, metric, x_key, y_key)`` of every figure of the sweep for ``metrics``."""
    out = Path(out_dir)
    numeric = [k for k, values in spec.grid if all(isinstance(v, (int, float)) for v in values)]
    pairs = itertools.product(itertools.combinations(numeric, 2), metrics)
    figures: list[_FigureSpec] = [
        (out / f"heatmap-{_slug(m)}--{_slug(x)}--{_slug(y)}.png", "heatmap", m, x, y)
        for (y, x), m in pairs
    ]
    if spec.random or spec.replicates > 1:
        group = None
        if numeric and len(dict(spec.grid)[numeric[0]]) <= MAX_ECDF_GROUPS:
            group = numeric[0]
        figures += [
            (out / f"ecdf-{_slug(m)}.png", "ecdf", m, group, None)
            for m in metrics
            if m != HELD_FRACTION
        ]
    return figures


def figure_paths(spec: SweepSpec, metrics: list[str], out_dir: str | Path) -> list[Path]:
    """The figures :func:`write_sweep_figures` writes for ``metrics``, in its order.

    With every headline metric (``[*HEADLINES, HELD_FRACTION]``) it lists every figure the
    sweep may write, so the targets can be checked before any run.
    """
    return [f[0] for f in _figures(spec, metrics, out_dir)]


def write_sweep_figures(table: Any, spec: SweepSpec, out_dir: str | Path) -> list[Path]:
    """Write a heatmap per pair of numeric grid axes and headline metric, and ECDFs.

    ECDFs (one per headline metric) are drawn when the sweep has random axes or replicates,
    one line per value of the first grid axis when it has at most :data:`MAX_ECDF_GROUPS`.
    """
    paths: list[Path] = []
    for path, kind, metric, a, b in _figures(spec, headline_columns(table), out_dir):
        if kind == "heatmap":
            assert a is not None and b is not None  # a heatmap's two grid axes
            save_figure(heatmap_figure(table, a, b, metric), str(path))
        else:
            save_figure(ecdf_figure(table, metric, a), str(path))
        paths.append(path)
    return paths


__all__ = [
    "ecdf_figure",
    "figure_paths",
    "headline_columns",
    "heatmap_figure",
    "write_sweep_figures",
]

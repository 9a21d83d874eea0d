"""Shared looks of the scenario figures: line styles, panel layouts, titles, finishing touches.

matplotlib is configured here (file-only backend) before pyplot is imported anywhere in plots/.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypedDict

import matplotlib
import numpy as np

matplotlib.use("Agg")  # files only; no display is assumed
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from bionic_reflex.plots.annotate import mark_events
from bionic_reflex.plots.zoom import Window, zoom_grid
from bionic_reflex.sim.result import SimulationResult, atomic_writer


class LineStyle(TypedDict, total=False):
    """Keyword arguments of a line (:class:`matplotlib.lines.Line2D`) the figures share."""

    color: str
    linestyle: str | tuple[float, tuple[float, ...]]  # a name, or (offset, dash pattern)
    linewidth: float  # points
    zorder: float


STYLE: LineStyle = {"linewidth": 1.4}
# A reference (set-point, demand, true m/mu) is thin and dashed, under the solid signal drawn
# on top of it in a colour of its own: an estimate that matches the truth must not hide.
TRUTH: LineStyle = {"color": "k", "linestyle": "--", "linewidth": 1.0, "zorder": 2}
DEMAND: LineStyle = {"color": "0.35", "linestyle": ":", "linewidth": 1.2, "zorder": 2}
SIGNAL: LineStyle = {"linewidth": 1.7, "zorder": 3}


def signal(i: int) -> LineStyle:
    """The style of run ``i`` of an overlay: the first solid, the others dashed and on top.

    Two backends that agree draw the same curve; dashes on a solid line show both.
    """
    if i == 0:
        return {**SIGNAL, "color": "C0"}
    return {"linewidth": 1.3, "linestyle": (0, (4, 2)), "zorder": 3 + i, "color": f"C{i}"}


def run_label(result: SimulationResult, default: str) -> str:
    """The name a run goes by in a legend: its backend, or ``default``."""
    return str(result.info.get("backend", default))


def figure_of(ax: Axes) -> Figure:
    """The figure ``ax`` is drawn in (the top-level one, which can be saved)."""
    fig = ax.get_figure(root=True)
    if fig is None:
        raise ValueError("the Axes belongs to no figure")
    return fig


def panels(n: int, height_in: float, axes: Sequence[Axes] | None) -> tuple[Figure, list[Axes]]:
    """``n`` stacked panels sharing the time axis, or the caller's ``axes``."""
    if axes is not None:
        if len(axes) != n:
            raise ValueError(f"axes must hold {n} Axes for this figure, got {len(axes)}")
        return figure_of(axes[0]), list(axes)
    fig, new = plt.subplots(n, 1, figsize=(6.4, height_in), sharex=True, layout="constrained")
    return fig, list(np.atleast_1d(new))


def zoomed(
    n: int, windows: list[Window], height_in: float, axes: Sequence[Axes] | None
) -> tuple[Figure, list[Axes], list[list[Axes]]]:
    """``n`` whole-run panels with a zoom column per window, or the caller's ``axes`` alone."""
    if axes is not None:
        fig, main = panels(n, height_in, axes)
        return fig, main, [[] for _ in main]
    fig = plt.figure(figsize=(6.4 + 2.6 * len(windows), height_in), layout="constrained")
    main, zooms = zoom_grid(fig, fig.add_gridspec(1, 1)[0], n, len(windows))
    return fig, main, zooms


def put_title(fig: Figure, ax: Axes, own: bool, text: str) -> None:
    """The figure's title over all its panels, or over ``ax`` when the figure is the caller's."""
    if own:
        fig.suptitle(text)
    else:
        ax.set_title(text)


def finish(main: list[Axes], zooms: list[list[Axes]], marks: list[tuple[float, str]]) -> None:
    """Marks on every panel (labelled on the top row), grids, legends on the whole-run panels."""
    everything = [*main, *(z for row in zooms for z in row)]
    mark_events(everything, marks, labelled=[main[0], *zooms[0]])
    for ax in main:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="small", loc="best")
    main[-1].set_xlabel("time (s)")


def crush_line(axes: Sequence[Axes], limit_n: float) -> None:
    """The fragile object's crush limit on the grip-force panels, in view on each."""
    for ax in axes:
        lo, hi = ax.get_ylim()
        ax.axhline(limit_n, color="tab:red", linestyle="--", linewidth=1.0, gid="crush-limit")
        ax.set_ylim(min(lo, limit_n - 0.02 * (hi - lo)), max(hi, limit_n + 0.05 * (hi - lo)))
    axes[0].text(
        0.01,
        limit_n,
        f"crush limit {limit_n:g} N",
        transform=axes[0].get_yaxis_transform(),
        va="bottom",
        fontsize=7,
        color="tab:red",
    )


def save_figure(fig: Figure, path: str) -> None:
    """Save ``fig`` as PNG atomically and close it."""
    try:
        with atomic_writer(path, "wb") as handle:
            fig.savefig(handle, dpi=120, format="png")
    finally:
        plt.close(fig)


__all__ = [
    "DEMAND",
    "SIGNAL",
    "STYLE",
    "TRUTH",
    "Axes",
    "Figure",
    "LineStyle",
    "crush_line",
    "figure_of",
    "finish",
    "panels",
    "plt",
    "put_title",
    "run_label",
    "save_figure",
    "signal",
    "zoomed",
]

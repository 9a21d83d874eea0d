"""Sweep and tune figures: labels in display units, honest colour bars, constraint lines."""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from bionic_reflex.plots.sweep import ecdf_figure, heatmap_figure
from bionic_reflex.plots.tune import (
    constraint_limits,
    history_figure,
    pareto_figure,
    write_tune_figures,
)
from bionic_reflex.study.tune_spec import parse_tune_spec

STIFFNESS = "contact.stiffness_n_per_m"
GAIN = "reflex.slip_gain_per_s"


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def _sweep_table(held: list[str] | None = None) -> pd.DataFrame:
    """A 2 x 3 grid, two replicates per cell, slip per event rising with the gain's index."""
    rows = []
    for i, k in enumerate((3e3, 3e4)):
        for j, b in enumerate((5.0, 20.0, 50.0)):
            for r in range(2):
                rows.append(
                    {
                        STIFFNESS: k,
                        GAIN: b,
                        "status": "held",
                        "mean_slip_per_event_m": 1e-3 * (1 + i + 2 * j) + 1e-4 * r,
                        "worst_arrest_time_s": 0.1 + 0.01 * (i + j + r),
                    }
                )
    table = pd.DataFrame(rows)
    if held is not None:
        table["status"] = held
    return table


def _colorbar(fig):
    return fig.axes[-1]


def test_heatmap_colour_bar_spans_the_medians_in_mm_and_says_so_once() -> None:
    table = _sweep_table()
    fig = heatmap_figure(table, GAIN, STIFFNESS, "mean_slip_per_event_m")
    bar = _colorbar(fig)
    assert bar.get_ylabel() == "mean slip per event (mm)"
    medians = table.groupby([STIFFNESS, GAIN])["mean_slip_per_event_m"].median() * 1e3
    assert bar.get_ylim() == pytest.approx((medians.min(), medians.max()), rel=1e-12)
    assert medians.min() == pytest.approx(1.05) and medians.max() == pytest.approx(6.05)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "contact stiffness (kN/m)"
    assert [t.get_text() for t in ax.get_yticklabels()] == ["3", "30"]
    assert ax.get_xlabel() == "reflex slip gain (1/s)"


def test_a_constant_held_fraction_shows_its_value_not_a_made_up_range() -> None:
    fig = heatmap_figure(_sweep_table(), GAIN, STIFFNESS, "held_fraction")
    bar = _colorbar(fig)
    assert list(bar.get_yticks()) == [1.0]
    assert "every cell" in bar.get_yticklabels()[0].get_text()
    assert fig.axes[0].images[0].get_cmap().N == 1  # one colour: nothing varies
    # A varying held fraction gets the ordinary map over its real range.
    status = ["held"] * 10 + ["dropped", "held"]
    varied = heatmap_figure(_sweep_table(status), GAIN, STIFFNESS, "held_fraction")
    assert _colorbar(varied).get_ylim() == pytest.approx((0.5, 1.0))
    assert varied.axes[0].images[0].get_cmap().N > 1


def test_ecdf_axis_is_labelled_and_drawn_in_ms() -> None:
    table = _sweep_table()
    fig = ecdf_figure(table, "worst_arrest_time_s", group_key=STIFFNESS)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "worst arrest time (ms)"
    xs = np.concatenate([line.get_xdata() for line in ax.get_lines()])
    assert xs.min() == pytest.approx(100.0) and xs.max() == pytest.approx(140.0)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["contact stiffness (kN/m) = 3", "contact stiffness (kN/m) = 30"]


SPEC = """
base = "fragile-object"
n_trials = 5
[params]
"reflex.slip_gain_per_s" = { low = 2.0, high = 200.0, log = true }
[objective]
metric = "slip_per_event_m"
statistic = "p95"
[[constraints]]
metric = "held_fraction"
min = 1.0
[[constraints]]
metric = "peak_force_n"
statistic = "max"
max = "crush_limit"
[[constraints]]
metric = "slip_per_event_m"
statistic = "p95"
max = 0.03
"""


def _trials() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "trial": [0, 1, 2, 3, 4],
            "objective": [0.040, 0.028, 0.025, 0.020, 0.031],
            "feasible": [False, True, True, False, True],
            "max(peak_force_n)": [0.81, 0.815, 0.818, 0.83, 0.80],
        }
    )


def _limits(ax, vertical: bool) -> list[float]:
    """The values of the dashed limit lines, vertical (x) or horizontal (y)."""
    out = []
    for ln in ax.get_lines():
        x, y = (np.asarray(d, dtype=float) for d in ln.get_data())
        if ln.get_gid() == "limit" and (x[0] == x[-1]) == vertical:
            out.append(float(x[0] if vertical else y[0]))
    return out


def test_pareto_plot_has_the_crush_limit_and_the_objectives_bound(tmp_path) -> None:
    spec = parse_tune_spec(SPEC)
    paths = write_tune_figures(_trials(), {GAIN: 1.0}, spec, tmp_path)
    assert {p.name for p in paths} == {"history.png", "pareto-peak_force_n.png", "importances.png"}
    crush = constraint_limits(spec, "max(peak_force_n)")
    assert crush == [(0.82, "crush limit 0.82 N")]
    bound = constraint_limits(spec, "p95(slip_per_event_m)")
    assert [v for v, _ in bound] == [0.03]
    fig = pareto_figure(
        _trials(), "max(peak_force_n)", "p95(slip_per_event_m)", x_limits=crush, y_limits=bound
    )
    ax = fig.axes[0]
    assert _limits(ax, vertical=True) == pytest.approx([0.82], abs=1e-12)
    assert _limits(ax, vertical=False) == pytest.approx([30.0], abs=1e-9)  # mm, as the axis
    assert ax.get_ylabel() == "p95 slip per event (mm)"
    assert ax.get_xlabel() == "max peak force (N)"
    ys = np.concatenate([c.get_offsets()[:, 1] for c in ax.collections])
    assert ys.min() == pytest.approx(20.0) and ys.max() == pytest.approx(40.0)


def test_history_ticks_are_whole_trials() -> None:
    fig = history_figure(_trials(), "p95(slip_per_event_m)", maximize=False)
    ax = fig.axes[0]
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert len(ticks) >= 2
    assert all(float(t).is_integer() for t in ticks)
    best = next(ln for ln in ax.get_lines() if ln.get_label() == "best")
    # Best feasible so far, in mm: nothing feasible at trial 0, then 28 and 25 mm.
    assert np.isnan(best.get_ydata()[0])
    assert best.get_ydata()[1:] == pytest.approx([28.0, 25.0, 25.0, 25.0])

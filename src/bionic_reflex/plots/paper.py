"""Figures of the paper, one function per scenario kind: result in, figure out.

Plotting is kept apart from simulation; matplotlib is imported here only. Each scenario figure
shows the whole run beside zoomed panels on the transients its claim is about (plots/zoom.py),
marks the load and force steps, and is titled by scenario, conditions and law
(plots/annotate.py).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib
import numpy as np

matplotlib.use("Agg")  # files only; no display is assumed
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from bionic_reflex.analysis.metrics import acquisition_metrics
from bionic_reflex.plots.annotate import mark_events, scenario_title, schedule_marks, steps_in
from bionic_reflex.plots.zoom import (
    Window,
    fit_ylim,
    force_windows,
    slip_windows,
    zoom_grid,
    zoom_rows,
)
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.sim.result import SimulationResult, atomic_writer

_STYLE = {"linewidth": 1.4}
# A reference (set-point, demand, true m/mu) is thin and dashed, under the solid signal drawn
# on top of it in a colour of its own: an estimate that matches the truth must not hide.
_TRUTH = {"color": "k", "linestyle": "--", "linewidth": 1.0, "zorder": 2}
_DEMAND = {"color": "0.35", "linestyle": ":", "linewidth": 1.2, "zorder": 2}
_SIGNAL = {"linewidth": 1.7, "zorder": 3}


def _label(result: SimulationResult, default: str) -> str:
    return str(result.info.get("backend", default))


def _panels(n: int, height_in: float, axes: Sequence[Axes] | None) -> tuple[Figure, list[Axes]]:
    """``n`` stacked panels sharing the time axis, or the caller's ``axes``."""
    if axes is not None:
        if len(axes) != n:
            raise ValueError(f"axes must hold {n} Axes for this figure, got {len(axes)}")
        return axes[0].get_figure(), list(axes)
    fig, new = plt.subplots(n, 1, figsize=(6.4, height_in), sharex=True, layout="constrained")
    return fig, list(np.atleast_1d(new))


def _zoomed(
    n: int, windows: list[Window], height_in: float, axes: Sequence[Axes] | None
) -> tuple[Figure, list[Axes], list[list[Axes]]]:
    """``n`` whole-run panels with a zoom column per window, or the caller's ``axes`` alone."""
    if axes is not None:
        fig, main = _panels(n, height_in, axes)
        return fig, main, [[] for _ in main]
    fig = plt.figure(figsize=(6.4 + 2.6 * len(windows), height_in), layout="constrained")
    main, zooms = zoom_grid(fig, fig.add_gridspec(1, 1)[0], n, len(windows))
    return fig, main, zooms


def _title(fig: Figure, ax: Axes, own: bool, text: str) -> None:
    if own:
        fig.suptitle(text)
    else:
        ax.set_title(text)


def _finish(main: list[Axes], zooms: list[list[Axes]], marks: list[tuple[float, str]]) -> None:
    """Marks on every panel (labelled on the top row), grids, legends on the whole-run panels."""
    everything = [*main, *(z for row in zooms for z in row)]
    mark_events(everything, marks, labelled=[main[0], *zooms[0]])
    for ax in main:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize="small", loc="best")
    main[-1].set_xlabel("time (s)")


def _crush_line(axes: Sequence[Axes], limit_n: float) -> None:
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


def step_response_figure(
    results: Sequence[SimulationResult],
    axes: Sequence[Axes] | None = None,
    config: ScenarioConfig | None = None,
) -> Figure:
    """Fig. 3: theta1 and its set-point against time (one panel; or draw into ``axes``)."""
    fig, (ax,) = _panels(1, 4.0, axes)
    ax.plot(results[0].time_s * 1e3, results[0].theta1_desired_rad, label="set-point", **_TRUTH)
    for res in results:
        ax.plot(res.time_s * 1e3, res.theta1_rad, label=f"theta1 ({_label(res, 'sim')})", **_SIGNAL)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("theta1 (rad)")
    ax.set_title(scenario_title(config) if config else "step response of joint 1")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def force_tracking_figure(
    results: Sequence[SimulationResult],
    axes: Sequence[Axes] | None = None,
    config: ScenarioConfig | None = None,
) -> Figure:
    """Figs. 4-5: desired and contact force, and the tracking error.

    Two whole-run panels, each force step marked, and a zoom column per step (the step and its
    2 % settling) when the figure is its own (``axes`` None). ``config`` gives the title and the
    exact step times; without it they are read from the recorded demand.
    """
    ref = results[0]
    windows = force_windows(config, ref)
    fig, (ax4, ax5), zooms = _zoomed(2, windows, 6.0, axes)
    ax4.plot(ref.time_s, ref.desired_force_n, label="desired f_d", **_TRUTH)
    for i, res in enumerate(results):
        lab = _label(res, "sim")
        ax4.plot(
            res.time_s, res.contact_force_n, color=f"C{i}", label=f"contact f_e ({lab})", **_SIGNAL
        )
        err = res.desired_force_n - res.contact_force_n
        ax5.plot(res.time_s, err, color=f"C{i}", label=lab, **_SIGNAL)
    ax4.set_ylabel("force (N)")
    ax4.set_title("desired and contact force", fontsize=9)
    ax5.set_ylabel("f_d - f_e (N)")
    ax5.set_title("force tracking error", fontsize=9)
    zoom_rows([ax4, ax5], zooms, windows)
    marks = (
        schedule_marks(config) if config else steps_in(ref.time_s, ref.desired_force_n, "N", 1.0)
    )
    _finish([ax4, ax5], zooms, marks)
    _title(fig, ax4, axes is None, scenario_title(config) if config else "force tracking")
    return fig


def slip_reflex_figure(
    results: Sequence[SimulationResult],
    axes: Sequence[Axes] | None = None,
    config: ScenarioConfig | None = None,
) -> Figure:
    """Figs. 6-7: slip velocity, m/mu and its estimate, and the grip force (three panels).

    The load steps are marked; with its own figure (``axes`` None) a zoom column per load step
    shows the slip and its arrest.
    """
    ref = results[0]
    windows = slip_windows(config, ref)
    fig, (ax6, ax7, axf), zooms = _zoomed(3, windows, 8.0, axes)
    ax7.plot(ref.time_s, ref.m_over_mu_kg * 1e3, label="true m/mu", **_TRUTH)
    axf.plot(ref.time_s, ref.desired_force_n, label="desired f_d", **_DEMAND)
    for i, res in enumerate(results):
        lab, c = _label(res, "sim"), f"C{i}"
        ax6.plot(res.time_s, res.slip_velocity_m_s * 1e3, color=c, label=lab, **_SIGNAL)
        ax7.plot(
            res.time_s,
            res.m_over_mu_estimate_kg * 1e3,
            color=c,
            label=f"estimate ({lab})",
            **_SIGNAL,
        )
        axf.plot(res.time_s, res.contact_force_n, color=c, label=f"contact f_e ({lab})", **_SIGNAL)
    ax6.set_ylabel("slip velocity (mm/s)")
    ax6.set_title("slip velocity of the object", fontsize=9)
    ax7.set_ylabel("m/mu (g)")
    ax7.set_title("mass/(coefficient of friction) and its estimate", fontsize=9)
    axf.set_ylabel("grip force (N)")
    axf.set_title("grip force", fontsize=9)
    zoom_rows([ax6, ax7, axf], zooms, windows)
    marks = schedule_marks(config) if config else steps_in(ref.time_s, ref.m_over_mu_kg, "g", 1e3)
    _finish([ax6, ax7, axf], zooms, marks)
    if config is not None and config.object.crush_limit_n > 0.0:
        _crush_line([axf, *zooms[2]], config.object.crush_limit_n)
    _title(fig, ax6, axes is None, scenario_title(config) if config else "slip reflex")
    return fig


def grasp_and_lift_figure(
    results: Sequence[SimulationResult],
    grasp_time_s: float,
    lift_time_s: float,
    axes: Sequence[Axes] | None = None,
    config: ScenarioConfig | None = None,
) -> Figure:
    """The grasp from the open finger: acquisition, lift and slip.

    Top, over the acquisition (from the start to twice the grip's settling after the grasp
    command): theta1 and its set-point, and beside it the contact force and its demand, each
    panel on its own scale. Below, over the whole run: the grip force, the slip velocity and the
    m/mu estimate, with the grasp, the lift and the load steps marked, and (own figure only) a
    zoom column on the lift and on each load step. ``axes``: five Axes in that order.
    """
    ref = results[0]
    windows = slip_windows(config, ref) if config else slip_windows(None, ref)
    if config is None and lift_time_s > 0.0:  # the lift is in no recorded schedule
        windows = [Window(lift_time_s, lift_time_s - 0.02, lift_time_s + 0.15, "lift"), *windows]
    if axes is None:
        fig = plt.figure(figsize=(6.4 + 2.6 * len(windows), 10.5), layout="constrained")
        top, bottom = fig.add_gridspec(2, 1, height_ratios=[1.0, 3.0])
        pair = top.subgridspec(1, 2)
        ax_a, ax_c = fig.add_subplot(pair[0]), fig.add_subplot(pair[1])
        main, zooms = zoom_grid(fig, bottom, 3, len(windows))
    else:
        fig, five = _panels(5, 10.5, axes)
        ax_a, ax_c, main, zooms = five[0], five[1], five[2:], [[], [], []]
    ax_f, ax_v, ax_m = main
    # The acquisition: the touch and the grip's build-up, on their own time scale.
    f_d, f_e = ref.desired_force_n, ref.contact_force_n
    settle = acquisition_metrics(ref, grasp_time_s)["grip_settling_time_2pct_s"]
    span = settle if settle is not None and np.isfinite(settle) else 0.5
    acq_end = min(grasp_time_s + 2.0 * max(span, 0.05), float(ref.time_s[-1]))
    acq = ref.time_s <= acq_end
    ax_a.plot(ref.time_s[acq], ref.theta1_desired_rad[acq], label="set-point", **_TRUTH)
    ax_c.plot(ref.time_s[acq], f_d[acq], label="desired f_d", **_DEMAND)
    for i, res in enumerate(results):
        lab, c, w = _label(res, "sim"), f"C{i}", res.time_s <= acq_end
        ax_a.plot(res.time_s[w], res.theta1_rad[w], color=c, label=f"theta1 ({lab})", **_SIGNAL)
        ax_c.plot(res.time_s[w], res.contact_force_n[w], color=c, label=f"f_e ({lab})", **_SIGNAL)
        ax_f.plot(res.time_s, res.contact_force_n, color=c, label=f"contact f_e ({lab})", **_SIGNAL)
        ax_v.plot(res.time_s, res.slip_velocity_m_s * 1e3, color=c, label=lab, **_SIGNAL)
        ax_m.plot(
            res.time_s,
            res.m_over_mu_estimate_kg * 1e3,
            color=c,
            label=f"estimate ({lab})",
            **_SIGNAL,
        )
    ax_f.plot(ref.time_s, f_d, label="desired f_d", **_DEMAND)
    ax_m.plot(ref.time_s, ref.m_over_mu_kg * 1e3, label="true m/mu", **_TRUTH)
    for ax, data in ((ax_a, ref.theta1_rad[acq]), (ax_c, np.concatenate([f_e[acq], f_d[acq]]))):
        ax.set_xlim(0.0, acq_end)
        fit_ylim(ax, data)
    ax_a.set_ylabel("theta1 (rad)")
    ax_a.set_title("approach: theta1 closes on the object", fontsize=9)
    ax_c.set_ylabel("contact force (N)")
    ax_c.set_title(
        "touch and grip after the grasp command"
        + (f" ({settle * 1e3:.0f} ms to 2 %)" if span == settle else " (never within 2 %)"),
        fontsize=9,
    )
    ax_f.set_ylabel("grip force (N)")
    ax_f.set_title("grip force", fontsize=9)
    ax_v.set_ylabel("slip velocity (mm/s)")
    ax_v.set_title("slip of the object (after the lift and the load steps)", fontsize=9)
    ax_m.set_ylabel("m/mu (g)")
    ax_m.set_title("m/mu and its estimate", fontsize=9)
    zoom_rows(main, zooms, windows)
    marks = schedule_marks(config) if config else [(grasp_time_s, "grasp"), (lift_time_s, "lift")]
    for ax in (ax_a, ax_c):
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="lower right")
    mark_events([ax_a, ax_c], marks, labelled=[ax_a, ax_c])
    _finish(main, zooms, marks)
    title = scenario_title(config) if config else "grasp and lift"
    _title(fig, ax_a, axes is None, title)
    return fig


def difference_figure(
    reference: SimulationResult, other: SimulationResult, axes: Sequence[Axes] | None = None
) -> Figure:
    """``other - reference`` of theta1, contact force and slip velocity against time.

    Overlaid curves of two backends that agree hide their differences; this shows them. The
    other run is interpolated onto the reference's samples.
    """
    fig, axes = _panels(3, 7.0, axes)
    t = reference.time_s
    rows = (
        ("theta1_rad", 1e6, "theta1 (urad)"),
        ("contact_force_n", 1e3, "contact force (mN)"),
        ("slip_velocity_m_s", 1e3, "slip velocity (mm/s)"),
    )
    for ax, (name, scale, label) in zip(axes, rows, strict=True):
        diff = np.interp(t, other.time_s, getattr(other, name)) - getattr(reference, name)
        ax.plot(t, diff * scale, **_STYLE)
        ax.set_ylabel(f"diff. {label}")
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"{_label(other, 'other')} minus {_label(reference, 'reference')}")
    axes[-1].set_xlabel("time (s)")
    return fig


_MEASURED_ROWS = (
    ("theta1_rad", 1.0, "theta1 (rad)"),
    ("theta1_rate_rad_s", 1.0, "theta1 rate (rad/s)"),
    ("contact_force_n", 1.0, "contact force (N)"),
    ("slip_velocity_m_s", 1e3, "slip velocity (mm/s)"),
)


def measured_figure(
    result: SimulationResult,
    zoom_s: tuple[float, float] | None = None,
    axes: Sequence[Axes] | None = None,
) -> Figure:
    """What the controller measured against the true signals, per channel.

    Four rows (theta1, its rate, contact force, slip velocity); the left column shows the whole
    run, the right one the window ``zoom_s`` (s), where delay, quantisation and noise show.
    ``axes``: eight Axes, row by row.
    """
    if axes is None:
        fig, grid = plt.subplots(4, 2, figsize=(10.0, 9.0), layout="constrained")
        axes = list(grid.ravel())
    elif len(axes) != 8:
        raise ValueError(f"axes must hold 8 Axes for this figure, got {len(axes)}")
    fig = axes[0].get_figure()
    t = result.time_s
    window = zoom_s if zoom_s is not None else (float(t[0]), float(t[min(len(t) - 1, 300)]))
    inside = (t >= window[0]) & (t <= window[1])
    for row, (name, scale, label) in enumerate(_MEASURED_ROWS):
        true = getattr(result, name) * scale
        measured = getattr(result, f"{name}_measured") * scale
        for col, mask in enumerate((slice(None), inside)):
            ax = axes[2 * row + col]
            ax.plot(t[mask], measured[mask], color="tab:orange", linewidth=0.7, label="measured")
            ax.plot(t[mask], true[mask], color="k", linewidth=1.2, label="true")
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(label)
    axes[0].set_title("measured and true, whole run")
    axes[1].set_title(f"zoom {window[0]:.3g}-{window[1]:.3g} s")
    axes[0].legend()
    for ax in axes[-2:]:
        ax.set_xlabel("time (s)")
    return fig


def law_comparison_figure(
    columns: Sequence[tuple[str, SimulationResult, SimulationResult]],
    window_s: tuple[float, float] | None = None,
    title: str | None = None,
) -> Figure:
    """Laws side by side: one column per ``(label, force-tracking result, slip-reflex result)``.

    Rows: contact force against its demand (force tracking), slip velocity, grip force, and
    m/mu with its estimate (slip reflex). Each panel has its own scale (the paper's law may slip
    a thousand times faster); ``window_s`` limits the slip-reflex rows to a time window (a zoom
    on one event). The force and load steps are marked; ``title`` goes above the columns.
    """
    n = len(columns)
    if n == 0:
        raise ValueError("law_comparison_figure needs at least one column")
    fig, axes = plt.subplots(4, n, figsize=(4.6 * n, 9.0), squeeze=False, layout="constrained")
    for j, (label, force, slip) in enumerate(columns):
        ax_f, ax_v, ax_g, ax_m = axes[:, j]
        ax_f.plot(force.time_s, force.desired_force_n, label="desired f_d", **_TRUTH)
        ax_f.plot(force.time_s, force.contact_force_n, color="C0", label="contact f_e", **_SIGNAL)
        ax_f.set_title(f"{label}: force tracking")
        w = np.ones(slip.time_s.shape, dtype=bool)
        if window_s is not None:
            w = (slip.time_s >= window_s[0]) & (slip.time_s <= window_s[1])
        t = slip.time_s[w]
        ax_v.plot(t, slip.slip_velocity_m_s[w] * 1e3, color="C0", **_SIGNAL)
        ax_v.set_title(f"{label}: slip velocity")
        ax_g.plot(t, slip.desired_force_n[w], label="desired f_d", **_DEMAND)
        ax_g.plot(t, slip.contact_force_n[w], color="C0", label="contact f_e", **_SIGNAL)
        ax_g.set_title(f"{label}: grip force")
        ax_m.plot(t, slip.m_over_mu_kg[w] * 1e3, label="true m/mu", **_TRUTH)
        ax_m.plot(t, slip.m_over_mu_estimate_kg[w] * 1e3, color="C1", label="estimate", **_SIGNAL)
        ax_m.set_title(f"{label}: m/mu estimate")
        ax_m.set_xlabel("time (s)")
        force_steps = steps_in(force.time_s, force.desired_force_n, "N", 1.0)
        mark_events([ax_f], [(s, f"f_d {lab}") for s, lab in force_steps], [ax_f])
        load = steps_in(slip.time_s, slip.m_over_mu_kg, "g", 1e3)
        mark_events([ax_v, ax_g, ax_m], [(s, f"m/mu {lab}") for s, lab in load], [ax_v])
        for ax in (ax_f, ax_v, ax_g, ax_m):
            ax.grid(True, alpha=0.3)
        if j == 0:
            ax_f.set_ylabel("force (N)")
            ax_v.set_ylabel("slip velocity (mm/s)")
            ax_g.set_ylabel("grip force (N)")
            ax_m.set_ylabel("m/mu (g)")
            for ax in (ax_f, ax_g, ax_m):
                ax.legend(fontsize="small", loc="lower right")
    if title:
        fig.suptitle(title)
    return fig


def scenario_figure(config: ScenarioConfig, results: Sequence[SimulationResult]) -> Figure:
    """The paper figure(s) that fit the scenario's kind, titled by scenario, conditions and law."""
    if config.reflex.enabled and config.object.can_slip:
        if not config.simulation.settled_grasp and config.contact.enabled:
            return grasp_and_lift_figure(
                results, config.reflex.grasp_time_s, config.object.lift_time_s, config=config
            )
        return slip_reflex_figure(results, config=config)
    if config.contact.enabled:
        return force_tracking_figure(results, config=config)
    return step_response_figure(results, config=config)


def save_figure(fig: Figure, path: str) -> None:
    """Save ``fig`` as PNG atomically and close it."""
    try:
        with atomic_writer(path, "wb") as handle:
            fig.savefig(handle, dpi=120, format="png")
    finally:
        plt.close(fig)

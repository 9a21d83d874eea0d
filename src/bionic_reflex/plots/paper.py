"""Figures of the paper, one function per scenario kind: result in, figure out.

Plotting is kept apart from simulation; matplotlib is set up in plots/style.py, with the shared
styles and layouts. Each scenario figure shows the whole run beside zoomed panels on the
transients its claim is about (plots/zoom.py), marks the load and force steps, and is titled by
scenario, conditions and law (plots/annotate.py).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from bionic_reflex.plots.annotate import mark_events, scenario_title, schedule_marks, steps_in
from bionic_reflex.plots.grasp import grasp_and_lift_figure
from bionic_reflex.plots.style import (
    DEMAND,
    SIGNAL,
    STYLE,
    TRUTH,
    Axes,
    Figure,
    crush_line,
    figure_of,
    finish,
    panels,
    plt,
    put_title,
    run_label,
    save_figure,
    signal,
    zoomed,
)
from bionic_reflex.plots.zoom import force_windows, slip_windows, zoom_rows
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.sim.result import SimulationResult


def step_response_figure(
    results: Sequence[SimulationResult],
    axes: Sequence[Axes] | None = None,
    config: ScenarioConfig | None = None,
) -> Figure:
    """Fig. 3: theta1 and its set-point against time (one panel; or draw into ``axes``)."""
    fig, (ax,) = panels(1, 4.0, axes)
    ax.plot(results[0].time_s * 1e3, results[0].theta1_desired_rad, label="set-point", **TRUTH)
    for i, res in enumerate(results):
        ax.plot(
            res.time_s * 1e3, res.theta1_rad, label=f"theta1 ({run_label(res, 'sim')})", **signal(i)
        )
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
    fig, (ax4, ax5), zooms = zoomed(2, windows, 6.0, axes)
    ax4.plot(ref.time_s, ref.desired_force_n, label="desired f_d", **TRUTH)
    for i, res in enumerate(results):
        lab = run_label(res, "sim")
        ax4.plot(res.time_s, res.contact_force_n, label=f"contact f_e ({lab})", **signal(i))
        err = res.desired_force_n - res.contact_force_n
        ax5.plot(res.time_s, err, label=lab, **signal(i))
    ax4.set_ylabel("force (N)")
    ax4.set_title("desired and contact force", fontsize=9)
    ax5.set_ylabel("f_d - f_e (N)")
    ax5.set_title("force tracking error", fontsize=9)
    zoom_rows([ax4, ax5], zooms, windows)
    marks = (
        schedule_marks(config) if config else steps_in(ref.time_s, ref.desired_force_n, "N", 1.0)
    )
    finish([ax4, ax5], zooms, marks)
    put_title(fig, ax4, axes is None, scenario_title(config) if config else "force tracking")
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
    fig, (ax6, ax7, axf), zooms = zoomed(3, windows, 8.0, axes)
    ax7.plot(ref.time_s, ref.m_over_mu_kg * 1e3, label="true m/mu", **TRUTH)
    axf.plot(ref.time_s, ref.desired_force_n, label="desired f_d", **DEMAND)
    for i, res in enumerate(results):
        lab = run_label(res, "sim")
        ax6.plot(res.time_s, res.slip_velocity_m_s * 1e3, label=lab, **signal(i))
        ax7.plot(
            res.time_s,
            res.m_over_mu_estimate_kg * 1e3,
            label=f"estimate ({lab})",
            **signal(i),
        )
        axf.plot(res.time_s, res.contact_force_n, label=f"contact f_e ({lab})", **signal(i))
    ax6.set_ylabel("slip velocity (mm/s)")
    ax6.set_title("slip velocity of the object", fontsize=9)
    ax7.set_ylabel("m/mu (g)")
    ax7.set_title("mass/(coefficient of friction) and its estimate", fontsize=9)
    axf.set_ylabel("grip force (N)")
    axf.set_title("grip force", fontsize=9)
    zoom_rows([ax6, ax7, axf], zooms, windows)
    marks = schedule_marks(config) if config else steps_in(ref.time_s, ref.m_over_mu_kg, "g", 1e3)
    finish([ax6, ax7, axf], zooms, marks)
    if config is not None and config.object.crush_limit_n > 0.0:
        crush_line([axf, *zooms[2]], config.object.crush_limit_n)
    put_title(fig, ax6, axes is None, scenario_title(config) if config else "slip reflex")
    return fig


def difference_figure(
    reference: SimulationResult, other: SimulationResult, axes: Sequence[Axes] | None = None
) -> Figure:
    """``other - reference`` of theta1, contact force and slip velocity against time.

    Overlaid curves of two backends that agree hide their differences; this shows them. The
    other run is interpolated onto the reference's samples, over the time both runs cover (a
    MuJoCo run ends early when the object slides off the fingertip); the load steps are marked.
    """
    fig, axes = panels(3, 7.0, axes)
    both = reference.time_s <= other.time_s[-1] + 1e-12
    t = reference.time_s[both]
    rows = (
        ("theta1_rad", 1e6, "theta1 (urad)"),
        ("contact_force_n", 1e3, "contact force (mN)"),
        ("slip_velocity_m_s", 1e3, "slip velocity (mm/s)"),
    )
    for ax, (name, scale, label) in zip(axes, rows, strict=True):
        diff = np.interp(t, other.time_s, getattr(other, name)) - getattr(reference, name)[both]
        ax.plot(t, diff * scale, **STYLE)
        ax.set_ylabel(f"diff. {label}")
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"{run_label(other, 'other')} minus {run_label(reference, 'reference')}")
    axes[-1].set_xlabel("time (s)")
    load = reference.m_over_mu_kg[both]
    if np.isfinite(load).all():  # the load steps, where the backends part most
        steps = steps_in(t, load, "g", 1e3)
        mark_events(axes, [(s, f"m/mu {lab}") for s, lab in steps], labelled=axes[:1])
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
    fig = figure_of(axes[0])
    t = result.time_s
    window = zoom_s if zoom_s is not None else (float(t[0]), float(t[min(len(t) - 1, 300)]))
    inside = (t >= window[0]) & (t <= window[1])
    for row, (name, scale, label) in enumerate(_MEASURED_ROWS):
        true = getattr(result, name) * scale
        measured = getattr(result, f"{name}_measured") * scale
        masks: tuple[slice | npt.NDArray[np.bool_], ...] = (slice(None), inside)
        for col, mask in enumerate(masks):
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
        ax_f.plot(force.time_s, force.desired_force_n, label="desired f_d", **TRUTH)
        ax_f.plot(force.time_s, force.contact_force_n, color="C0", label="contact f_e", **SIGNAL)
        ax_f.set_title(f"{label}: force tracking")
        w = np.ones(slip.time_s.shape, dtype=bool)
        if window_s is not None:
            w = (slip.time_s >= window_s[0]) & (slip.time_s <= window_s[1])
        t = slip.time_s[w]
        ax_v.plot(t, slip.slip_velocity_m_s[w] * 1e3, color="C0", **SIGNAL)
        ax_v.set_title(f"{label}: slip velocity")
        ax_g.plot(t, slip.desired_force_n[w], label="desired f_d", **DEMAND)
        ax_g.plot(t, slip.contact_force_n[w], color="C0", label="contact f_e", **SIGNAL)
        ax_g.set_title(f"{label}: grip force")
        ax_m.plot(t, slip.m_over_mu_kg[w] * 1e3, label="true m/mu", **TRUTH)
        ax_m.plot(t, slip.m_over_mu_estimate_kg[w] * 1e3, color="C1", label="estimate", **SIGNAL)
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


__all__ = [
    "Axes",
    "Figure",
    "difference_figure",
    "force_tracking_figure",
    "grasp_and_lift_figure",
    "law_comparison_figure",
    "measured_figure",
    "plt",
    "save_figure",
    "scenario_figure",
    "slip_reflex_figure",
    "step_response_figure",
]

"""The figure of a grasp from the open finger (``grasp-and-lift``): acquisition, lift and slip."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bionic_reflex.analysis.metrics import acquisition_metrics
from bionic_reflex.plots.annotate import mark_events, scenario_title, schedule_marks
from bionic_reflex.plots.style import (
    DEMAND,
    TRUTH,
    Axes,
    Figure,
    finish,
    panels,
    plt,
    put_title,
    run_label,
    signal,
)
from bionic_reflex.plots.zoom import Window, fit_ylim, slip_windows, zoom_grid, zoom_rows
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.sim.result import SimulationResult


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
        rows = fig.add_gridspec(2, 1, height_ratios=[1.0, 3.0])
        top, bottom = rows[0], rows[1]
        pair = top.subgridspec(1, 2)
        ax_a, ax_c = fig.add_subplot(pair[0]), fig.add_subplot(pair[1])
        main, zooms = zoom_grid(fig, bottom, 3, len(windows))
    else:
        fig, five = panels(5, 10.5, axes)
        ax_a, ax_c, main, zooms = five[0], five[1], five[2:], [[], [], []]
    ax_f, ax_v, ax_m = main
    # The acquisition: the touch and the grip's build-up, on their own time scale.
    f_d, f_e = ref.desired_force_n, ref.contact_force_n
    settle = acquisition_metrics(ref, grasp_time_s)["grip_settling_time_2pct_s"]
    span = settle if settle is not None and np.isfinite(settle) else 0.5
    acq_end = min(grasp_time_s + 2.0 * max(span, 0.05), float(ref.time_s[-1]))
    acq = ref.time_s <= acq_end
    ax_a.plot(ref.time_s[acq], ref.theta1_desired_rad[acq], label="set-point", **TRUTH)
    ax_c.plot(ref.time_s[acq], f_d[acq], label="desired f_d", **DEMAND)
    for i, res in enumerate(results):
        lab, w = run_label(res, "sim"), res.time_s <= acq_end
        ax_a.plot(res.time_s[w], res.theta1_rad[w], label=f"theta1 ({lab})", **signal(i))
        ax_c.plot(res.time_s[w], res.contact_force_n[w], label=f"f_e ({lab})", **signal(i))
        ax_f.plot(res.time_s, res.contact_force_n, label=f"contact f_e ({lab})", **signal(i))
        ax_v.plot(res.time_s, res.slip_velocity_m_s * 1e3, label=lab, **signal(i))
        ax_m.plot(
            res.time_s,
            res.m_over_mu_estimate_kg * 1e3,
            label=f"estimate ({lab})",
            **signal(i),
        )
    ax_f.plot(ref.time_s, f_d, label="desired f_d", **DEMAND)
    ax_m.plot(ref.time_s, ref.m_over_mu_kg * 1e3, label="true m/mu", **TRUTH)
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
    finish(main, zooms, marks)
    title = scenario_title(config) if config else "grasp and lift"
    put_title(fig, ax_a, axes is None, title)
    return fig


__all__ = ["grasp_and_lift_figure"]

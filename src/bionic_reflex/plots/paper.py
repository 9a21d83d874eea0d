"""Figures of the paper, one function per scenario kind: result in, figure out.

Plotting is kept apart from simulation; matplotlib is imported here only.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib
import numpy as np

matplotlib.use("Agg")  # files only; no display is assumed
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.sim.result import SimulationResult, atomic_writer

_STYLE = {"linewidth": 1.4}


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


def step_response_figure(
    results: Sequence[SimulationResult], axes: Sequence[Axes] | None = None
) -> Figure:
    """Fig. 3: theta1 and its set-point against time (one panel; or draw into ``axes``)."""
    fig, (ax,) = _panels(1, 4.0, axes)
    for res in results:
        ax.plot(res.time_s * 1e3, res.theta1_rad, label=f"theta1 ({_label(res, 'sim')})", **_STYLE)
    ax.plot(
        results[0].time_s * 1e3, results[0].theta1_desired_rad, "k--", label="set-point", **_STYLE
    )
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("theta1 (rad)")
    ax.set_title("Fig. 3: step response of joint 1")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def force_tracking_figure(
    results: Sequence[SimulationResult], axes: Sequence[Axes] | None = None
) -> Figure:
    """Figs. 4-5: desired and contact force, and the tracking error (two panels)."""
    fig, (ax4, ax5) = _panels(2, 6.0, axes)
    ref = results[0]
    ax4.plot(ref.time_s, ref.desired_force_n, "k--", label="desired f_d", **_STYLE)
    for res in results:
        ax4.plot(
            res.time_s, res.contact_force_n, label=f"contact f_e ({_label(res, 'sim')})", **_STYLE
        )
        ax5.plot(
            res.time_s,
            res.desired_force_n - res.contact_force_n,
            label=_label(res, "sim"),
            **_STYLE,
        )
    ax4.set_ylabel("force (N)")
    ax4.set_title("Fig. 4: desired force tracking")
    ax4.legend()
    ax5.set_ylabel("f_d - f_e (N)")
    ax5.set_xlabel("time (s)")
    ax5.set_title("Fig. 5: force tracking error")
    if len(results) > 1:
        ax5.legend()
    for ax in (ax4, ax5):
        ax.grid(True, alpha=0.3)
    return fig


def slip_reflex_figure(
    results: Sequence[SimulationResult], axes: Sequence[Axes] | None = None
) -> Figure:
    """Figs. 6-7: slip velocity, m/mu and its estimate, and the grip force (three panels)."""
    fig, (ax6, ax7, axf) = _panels(3, 8.0, axes)
    ref = results[0]
    for res in results:
        lab = _label(res, "sim")
        ax6.plot(res.time_s, res.slip_velocity_m_s * 1e3, label=lab, **_STYLE)
        ax7.plot(res.time_s, res.m_over_mu_estimate_kg * 1e3, label=f"estimate ({lab})", **_STYLE)
        axf.plot(res.time_s, res.contact_force_n, label=f"contact f_e ({lab})", **_STYLE)
    ax7.plot(ref.time_s, ref.m_over_mu_kg * 1e3, "k--", label="true m/mu", **_STYLE)
    axf.plot(ref.time_s, ref.desired_force_n, ":", color="0.4", label="desired f_d", **_STYLE)
    ax6.set_ylabel("slip velocity (mm/s)")
    ax6.set_title("Fig. 6: slip velocity of the object")
    ax7.set_ylabel("m/mu (g)")
    ax7.set_title("Fig. 7: mass/(coefficient of friction) estimation")
    axf.set_ylabel("grip force (N)")
    axf.set_xlabel("time (s)")
    axf.set_title("Grip force")
    for ax in (ax6, ax7, axf):
        ax.grid(True, alpha=0.3)
        ax.legend()
    return fig


def grasp_and_lift_figure(
    results: Sequence[SimulationResult],
    grasp_time_s: float,
    lift_time_s: float,
    axes: Sequence[Axes] | None = None,
) -> Figure:
    """The grasp from the open finger: acquisition, lift and slip (four panels).

    Top: theta1, its set-point and the contact force over the acquisition (up to the lift and a
    little after);
    then, over the whole run, the grip force, the slip velocity and the m/mu estimate, with the
    grasp command and the lift marked.
    """
    if axes is None:
        fig = plt.figure(figsize=(6.4, 9.0), layout="constrained")
        grid = fig.add_gridspec(4, 1)
        ax_a = fig.add_subplot(grid[0])
        ax_f = fig.add_subplot(grid[1])
        ax_v = fig.add_subplot(grid[2], sharex=ax_f)
        ax_m = fig.add_subplot(grid[3], sharex=ax_f)
    else:
        fig, (ax_a, ax_f, ax_v, ax_m) = _panels(4, 9.0, axes)
    ref = results[0]
    zoom = ref.time_s <= lift_time_s + 0.3 if lift_time_s > 0.0 else ref.time_s <= 0.5
    for res in results:
        lab = _label(res, "sim")
        w = res.time_s <= float(ref.time_s[zoom][-1])
        ax_a.plot(res.time_s[w], res.theta1_rad[w], label=f"theta1 ({lab})", **_STYLE)
        ax_f.plot(res.time_s, res.contact_force_n, label=f"contact f_e ({lab})", **_STYLE)
        ax_v.plot(res.time_s, res.slip_velocity_m_s * 1e3, label=lab, **_STYLE)
        ax_m.plot(res.time_s, res.m_over_mu_estimate_kg * 1e3, label=f"estimate ({lab})", **_STYLE)
    ax_a.plot(ref.time_s[zoom], ref.theta1_desired_rad[zoom], "k--", label="set-point", **_STYLE)
    touch = ax_a.twinx()  # the touch and the grip's build-up, on the acquisition's time scale
    touch.plot(
        ref.time_s[zoom], ref.contact_force_n[zoom], color="tab:orange", label="f_e", **_STYLE
    )
    touch.set_ylabel("contact force (N)", color="tab:orange")
    ax_f.plot(ref.time_s, ref.desired_force_n, ":", color="0.4", label="desired f_d", **_STYLE)
    ax_m.plot(ref.time_s, ref.m_over_mu_kg * 1e3, "k--", label="true m/mu", **_STYLE)
    for ax in (ax_a, ax_f, ax_v, ax_m):
        ax.axvline(grasp_time_s, color="tab:green", linestyle="-.", linewidth=0.9)
        if lift_time_s > 0.0:
            ax.axvline(lift_time_s, color="tab:red", linestyle="-.", linewidth=0.9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    ax_a.set_title(
        f"Acquisition: close, touch, grip at {grasp_time_s:g} s; lift at {lift_time_s:g} s"
    )
    ax_a.set_ylabel("theta1 (rad)")
    ax_a.set_xlabel("time (s)")
    ax_f.set_ylabel("grip force (N)")
    ax_f.set_title("Grip force")
    ax_v.set_ylabel("slip velocity (mm/s)")
    ax_v.set_title("Slip of the object (after the lift and the load steps)")
    ax_m.set_ylabel("m/mu (g)")
    ax_m.set_xlabel("time (s)")
    ax_m.set_title("m/mu estimate")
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
) -> Figure:
    """Laws side by side: one column per ``(label, force-tracking result, slip-reflex result)``.

    Rows: contact force against its demand (force tracking), slip velocity, grip force, and
    m/mu with its estimate (slip reflex). Each panel has its own scale (the paper's law may slip
    a thousand times faster); ``window_s`` limits the slip-reflex rows to a time window (a zoom
    on one event).
    """
    n = len(columns)
    if n == 0:
        raise ValueError("law_comparison_figure needs at least one column")
    fig, axes = plt.subplots(4, n, figsize=(4.6 * n, 9.0), squeeze=False, layout="constrained")
    for j, (label, force, slip) in enumerate(columns):
        ax_f, ax_v, ax_g, ax_m = axes[:, j]
        ax_f.plot(force.time_s, force.desired_force_n, "k--", label="desired f_d", **_STYLE)
        ax_f.plot(force.time_s, force.contact_force_n, label="contact f_e", **_STYLE)
        ax_f.set_title(f"{label}: force tracking")
        w = np.ones(slip.time_s.shape, dtype=bool)
        if window_s is not None:
            w = (slip.time_s >= window_s[0]) & (slip.time_s <= window_s[1])
        t = slip.time_s[w]
        ax_v.plot(t, slip.slip_velocity_m_s[w] * 1e3, **_STYLE)
        ax_v.set_title(f"{label}: slip velocity")
        ax_g.plot(t, slip.desired_force_n[w], ":", color="0.4", label="desired f_d", **_STYLE)
        ax_g.plot(t, slip.contact_force_n[w], label="contact f_e", **_STYLE)
        ax_g.set_title(f"{label}: grip force")
        ax_m.plot(t, slip.m_over_mu_kg[w] * 1e3, "k--", label="true m/mu", **_STYLE)
        ax_m.plot(t, slip.m_over_mu_estimate_kg[w] * 1e3, label="estimate", **_STYLE)
        ax_m.set_title(f"{label}: m/mu estimate")
        ax_m.set_xlabel("time (s)")
        for ax in (ax_f, ax_v, ax_g, ax_m):
            ax.grid(True, alpha=0.3)
        if j == 0:
            ax_f.set_ylabel("force (N)")
            ax_v.set_ylabel("slip velocity (mm/s)")
            ax_g.set_ylabel("grip force (N)")
            ax_m.set_ylabel("m/mu (g)")
            for ax in (ax_f, ax_g, ax_m):
                ax.legend(fontsize="small")
    return fig


def scenario_figure(config: ScenarioConfig, results: Sequence[SimulationResult]) -> Figure:
    """The paper figure(s) that fit the scenario's kind."""
    if config.reflex.enabled and config.object.can_slip:
        if not config.simulation.settled_grasp and config.contact.enabled:
            return grasp_and_lift_figure(
                results, config.reflex.grasp_time_s, config.object.lift_time_s
            )
        return slip_reflex_figure(results)
    if config.contact.enabled:
        return force_tracking_figure(results)
    return step_response_figure(results)


def save_figure(fig: Figure, path: str) -> None:
    """Save ``fig`` as PNG atomically and close it."""
    try:
        with atomic_writer(path, "wb") as handle:
            fig.savefig(handle, dpi=120, format="png")
    finally:
        plt.close(fig)

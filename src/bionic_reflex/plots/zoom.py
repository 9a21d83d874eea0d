"""Zoomed panels on the transients a figure's claim is about.

A 118 ms force transient or a 150 ms slip event is a sliver on a 15 s axis. Each figure draws the
whole run in its left column and one narrow column per event (a force step and its settling, a
load step and the slip's arrest, the lift), holding copies of the left column's curves over the
event's window, each on its own scale. The windows come from the run's own metrics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure, SubFigure
from matplotlib.gridspec import SubplotSpec

from bionic_reflex.analysis.metrics import force_metrics, reflex_metrics
from bionic_reflex.model.schedule import Schedule
from bionic_reflex.plots.annotate import steps_in
from bionic_reflex.scenario.config import ObjectSection, ScenarioConfig
from bionic_reflex.sim.result import SimulationResult

# An event's window: from LEAD x its duration before it to TAIL x its duration after it.
LEAD = 0.2
TAIL = 1.5
NO_SLIP_S = 0.1  # the window of a load step that slipped nothing
NEVER_S = 1.0  # the window of a slip never arrested or a force never settled
ZOOM_MARK = "zoom-window"  # gid of the shaded spans that show a zoom's window on the whole run
MIN_RELATIVE_SPAN = 0.01  # the least y-span of a zoom, as a fraction of the values' magnitude


@dataclass(frozen=True)
class Window:
    """A zoom: ``[start_s, end_s]`` around the event at ``event_s``, and its panel title.

    ``done_s`` is when the transient ended (the slip's arrest, the force within 2 %), marked
    ``done_label`` in the zoom; None if it never did.
    """

    event_s: float
    start_s: float
    end_s: float
    title: str
    done_s: float | None = None
    done_label: str = ""


def _around(t0: float, duration_s: float | None, title: str, done: str = "") -> Window:
    """The window of an event at ``t0`` that lasted ``duration_s`` (None: never ended)."""
    ended = duration_s if duration_s is not None and math.isfinite(duration_s) else None
    d = max(NEVER_S if ended is None else ended, 0.02)
    end = t0 + ended if ended is not None and done else None
    return Window(t0, t0 - LEAD * d, t0 + TAIL * d, title, end, done)


def _ms(value_s: float) -> str:
    return f"{value_s * 1e3:.0f} ms"


def _length(value_m: float) -> str:
    """A slip distance in mm, or in m from a metre on (an object that fell)."""
    return f"{value_m:.3g} m" if abs(value_m) >= 1.0 else f"{value_m * 1e3:.3g} mm"


def force_windows(config: ScenarioConfig | None, result: SimulationResult) -> list[Window]:
    """One window per step of the force demand: the step and its 2 % settling."""
    if config is not None:
        cmd = config.command
        schedule = Schedule(cmd.force_times_s, cmd.force_n, "force_n")
    else:
        steps = steps_in(result.time_s, result.desired_force_n, "N", 1.0)
        times = (0.0, *(t for t, _ in steps))
        values = [float(result.desired_force_n[0])]
        values += [float(np.interp(t, result.time_s, result.desired_force_n)) for t, _ in steps]
        schedule = Schedule(times, tuple(values), "force_n")
    out = []
    for step in force_metrics(result, schedule)["force_steps"]:
        if step["time_s"] <= 0.0:
            continue
        settle = step["settling_time_2pct_s"]
        when = f"{_ms(settle)} to 2 %" if math.isfinite(settle) else "never within 2 %"
        title = f"f_d {step['target_n']:.3g} N at {step['time_s']:g} s: {when}"
        out.append(_around(step["time_s"], settle, title, "2 %"))
    return out


def slip_windows(config: ScenarioConfig | None, result: SimulationResult) -> list[Window]:
    """One window per load step (the slip and its arrest), and the lift's if there is one."""
    lift_s = 0.0
    if config is not None:
        obj = config.object
        schedule = Schedule(obj.mass_over_mu_times_s, obj.mass_over_mu_kg, "mass_over_mu_kg")
        lift_s = obj.lift_time_s
    else:
        steps = steps_in(result.time_s, result.m_over_mu_kg, "g", 1e3)
        idx = [0, *(int(np.searchsorted(result.time_s, t)) for t, _ in steps)]
        schedule = Schedule(
            (0.0, *(t for t, _ in steps)), tuple(float(result.m_over_mu_kg[i]) for i in idx)
        )
    metrics = reflex_metrics(result, schedule, ObjectSection().gravity_m_s2, lift_time_s=lift_s)
    out = []
    if "lift" in metrics:
        lift = metrics["lift"]
        title = f"lift at {lift_s:g} s: slid {_length(lift['slip_distance_m'])}"
        out.append(_around(lift_s, lift["slip_arrest_time_s"] or NO_SLIP_S, title))
    for event in metrics["load_steps"]:
        arrest = event["slip_arrest_time_s"]
        slid = f"slid {_length(event['slip_distance_m'])}"
        if not event["slipped"]:
            head, duration = "no slip", NO_SLIP_S
        elif event["arrested"]:
            head, duration = f"arrest {_ms(arrest)}", arrest
        else:
            head, duration = "never arrested", None
        load = f"m/mu {event['m_over_mu_kg'] * 1e3:.3g} g at {event['time_s']:g} s"
        done = "arrest" if event["slipped"] and event["arrested"] else ""
        out.append(_around(event["time_s"], duration, f"{load}\n{head}, {slid}", done))
    return out


def zoom_grid(
    fig: Figure | SubFigure, spec: SubplotSpec, n_rows: int, n_zooms: int
) -> tuple[list[Axes], list[list[Axes]]]:
    """``n_rows`` whole-run panels (shared time axis) and ``n_zooms`` zoom columns beside them.

    Returns the whole-run axes and, per row, its zoom axes (each column shares its time axis).
    """
    grid = spec.subgridspec(n_rows, 1 + n_zooms, width_ratios=[2.4] + [1.0] * n_zooms)
    main: list[Axes] = []
    zooms: list[list[Axes]] = []
    for i in range(n_rows):
        ax = fig.add_subplot(grid[i, 0], sharex=main[0] if main else None)
        main.append(ax)
        row = []
        for j in range(n_zooms):
            share = zooms[0][j] if zooms else None
            row.append(fig.add_subplot(grid[i, 1 + j], sharex=share))
        zooms.append(row)
    return main, zooms


def copy_into(src: Axes, dst: Axes, window: Window) -> None:
    """Draw ``src``'s data lines over ``window`` into ``dst``, same style, scaled to that data."""
    ys = []
    for line in src.get_lines():
        if line.get_gid() == "mark":
            continue
        x = np.asarray(line.get_xdata(), dtype=float)
        y = np.asarray(line.get_ydata(), dtype=float)
        inside = np.nonzero((x >= window.start_s) & (x <= window.end_s))[0]
        if inside.size == 0:
            continue
        keep = slice(max(inside[0] - 1, 0), min(inside[-1] + 2, x.size))
        dst.plot(
            x[keep],
            y[keep],
            color=line.get_color(),
            linestyle=line.get_linestyle(),
            linewidth=line.get_linewidth(),
            zorder=line.get_zorder(),
            label=line.get_label(),
        )
        ys.append(y[inside])
    dst.set_xlim(window.start_s, window.end_s)
    fit_ylim(dst, np.concatenate(ys) if ys else np.zeros(1))
    dst.grid(True, alpha=0.3)


def fit_ylim(ax: Axes, values: np.ndarray, pad_fraction: float = 0.08) -> None:
    """y-limits over the finite ``values``, padded.

    A span below :data:`MIN_RELATIVE_SPAN` of the values' magnitude (a constant, or a change of
    1e-11 N on 0.49 N) is widened to it about the middle: what does not change shows as flat.
    """
    v = values[np.isfinite(values)]
    if v.size == 0:
        return
    lo, hi = float(v.min()), float(v.max())
    least = MIN_RELATIVE_SPAN * max(abs(lo), abs(hi))
    if hi - lo < least:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * least, mid + 0.5 * least
    if hi <= lo:  # all zero
        lo, hi = -1.0, 1.0
    pad = (hi - lo) * pad_fraction
    ax.set_ylim(lo - pad, hi + pad)


def zoom_rows(main: list[Axes], zooms: list[list[Axes]], windows: list[Window]) -> None:
    """Fill each row's zoom panels from its whole-run panel; shade the windows on the latter.

    Rows without zoom panels (the caller's own axes) are left as they are.
    """
    if not any(zooms):
        return
    for ax, row in zip(main, zooms, strict=True):
        for zax, window in zip(row, windows, strict=True):
            copy_into(ax, zax, window)
            ax.axvspan(window.start_s, window.end_s, color="0.85", zorder=0, gid=ZOOM_MARK)
    for row in zooms:
        for zax, window in zip(row, windows, strict=True):
            if window.done_s is not None:
                zax.axvline(
                    window.done_s, color="tab:green", linestyle=":", linewidth=1.2, gid="done"
                )
    if zooms[0]:
        for zax, window in zip(zooms[0], windows, strict=True):
            zax.set_title(window.title, fontsize=8)
            if window.done_s is not None:
                zax.text(
                    window.done_s,
                    0.02,
                    f" {window.done_label}",
                    transform=zax.get_xaxis_transform(),
                    fontsize=7,
                    color="tab:green",
                )
        for zax in zooms[-1]:
            zax.set_xlabel("time (s)")
            zax.tick_params(axis="x", labelsize=7, labelrotation=30)


__all__ = [
    "Window",
    "copy_into",
    "fit_ylim",
    "force_windows",
    "slip_windows",
    "zoom_grid",
    "zoom_rows",
]

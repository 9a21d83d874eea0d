"""The pinch run's figure (forces per contact, slip, object pose) and the backends' overlay."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from bionic_reflex.plots.style import (
    DEMAND,
    Figure,
    finish,
    panels,
    plt,
    put_title,
    signal,
)
from bionic_reflex.sim.pinch_simulate import PinchResult


def pinch_figure(result: PinchResult, title: str) -> Any:
    """The pinch run's figure.

    Four panels over time: normal forces (and demands), tangential forces, slip per contact,
    object height and rotation.
    """
    t = result["time_s"]
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    ax = axes[0]
    ax.plot(t, result["finger_normal_force_n"], label="finger")
    ax.plot(t, result["thumb_normal_force_n"], "--", label="thumb")
    ax.plot(t, result["finger_desired_force_n"], ":", label="finger demand")
    ax.set_ylabel("normal force (N)")
    ax.legend(loc="best")
    ax.set_title(title)
    ax = axes[1]
    ax.plot(t, result["finger_tangential_force_n"], label="finger")
    ax.plot(t, result["thumb_tangential_force_n"], "--", label="thumb")
    ax.set_ylabel("tangential force (N)")
    ax.legend(loc="best")
    ax = axes[2]
    ax.plot(t, 1e3 * result["finger_slip_distance_m"], label="finger")
    ax.plot(t, 1e3 * result["thumb_slip_distance_m"], "--", label="thumb")
    ax.set_ylabel("slip down (mm)")
    ax.legend(loc="best")
    ax = axes[3]
    ax.plot(t, 1e3 * result["object_y_m"], label="height (mm)")
    ax.plot(t, 1e3 * result["object_angle_rad"], label="rotation (mrad)")
    ax.set_ylabel("object")
    ax.set_xlabel("time (s)")
    ax.legend(loc="best")
    fig.tight_layout()
    return fig


def save_pinch_figure(result: PinchResult, title: str, path: str) -> None:
    """Write :func:`pinch_figure` to ``path`` (PNG) and close it."""
    fig = pinch_figure(result, title)
    fig.savefig(path, dpi=100)
    plt.close(fig)


# The overlay's panels, top to bottom: (y label, [(column, contact label, scale)]).
OVERLAY_PANELS: tuple[tuple[str, tuple[tuple[str, str, float], ...]], ...] = (
    ("normal force (N)", (("finger_normal_force_n", "finger", 1.0),
                          ("thumb_normal_force_n", "thumb", 1.0))),
    ("tangential force (N)", (("finger_tangential_force_n", "finger", 1.0),
                              ("thumb_tangential_force_n", "thumb", 1.0))),
    ("slip down (mm)", (("finger_slip_distance_m", "finger", 1e3),
                        ("thumb_slip_distance_m", "thumb", 1e3))),
    ("object height (mm)", (("object_y_m", "", 1e3),)),
    ("object rotation (mrad)", (("object_angle_rad", "", 1e3),)),
)  # fmt: skip


def pinch_overlay_figure(
    results: Sequence[PinchResult], title: str, marks: Sequence[tuple[float, str]] = ()
) -> Figure:
    """The pinch's runs overlaid (``compare``: the built-in model's and MuJoCo's).

    One panel per row of :data:`OVERLAY_PANELS` over time; each run in the style of
    :func:`~bionic_reflex.plots.style.signal` (the first solid, the others dashed on top), the
    thumb's curves thinner than the finger's; the first run's demands on the normal force
    panel; ``marks`` (time s, label) on every panel.
    """
    fig, axes = panels(len(OVERLAY_PANELS), 11.0, None)
    for i, result in enumerate(results):
        lab, t = str(result.info.get("backend", "sim")), result["time_s"]
        for ax, (_, lines) in zip(axes, OVERLAY_PANELS, strict=True):
            for j, (column, contact, scale) in enumerate(lines):
                style = signal(i)
                if j:
                    style = {**style, "linewidth": 0.9, "color": f"C{i + 2}"}
                name = f"{contact} ({lab})" if contact else lab
                ax.plot(t, scale * result[column], label=name, gid=f"{column}:{lab}", **style)
    ref = results[0]
    axes[0].plot(ref["time_s"], ref["finger_desired_force_n"], label="finger demand",
                 gid="finger_desired_force_n", **DEMAND)  # fmt: skip
    for ax, (ylabel, _) in zip(axes, OVERLAY_PANELS, strict=True):
        ax.set_ylabel(ylabel)
    put_title(fig, axes[0], True, title)
    finish(axes, [[] for _ in axes], list(marks))
    return fig

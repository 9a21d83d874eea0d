"""The pinch run's figure: normal and tangential forces per contact, slip, object pose."""

from __future__ import annotations

from typing import Any

from bionic_reflex.plots.style import plt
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

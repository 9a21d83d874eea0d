"""Metrics of a pinch run: slip per contact, object rotation, internal force, outcome."""

from __future__ import annotations

from typing import Any

import numpy as np

from bionic_reflex.sim.pinch_simulate import PinchResult

# An object that has fallen this far below its start has been dropped (m).
DROP_DISTANCE_M = 0.01


def pinch_metrics(result: PinchResult, lift_time_s: float) -> dict[str, Any]:
    """The run's metrics after the lift (SI units in the names).

    ``internal_force_n`` is the squeeze ``min(f_finger, f_thumb)`` (the part of the normal
    forces that cancels on the object), ``net_push_n`` their difference; ``outcome`` is
    ``"held"`` or ``"dropped"`` (the object fell more than :data:`DROP_DISTANCE_M`).
    """
    t = result["time_s"]
    after = t >= lift_time_s
    f1, f2 = result["finger_normal_force_n"], result["thumb_normal_force_n"]
    y = result["object_y_m"]
    drop = float(y[0] - np.min(y))
    held = bool(drop < DROP_DISTANCE_M)
    metrics: dict[str, Any] = {
        "outcome": "held" if held else "dropped",
        "object_drop_m": drop,
        "finger_slip_m": float(np.max(np.abs(result["finger_slip_distance_m"]))),
        "thumb_slip_m": float(np.max(np.abs(result["thumb_slip_distance_m"]))),
        "object_rotation_max_rad": float(np.max(np.abs(result["object_angle_rad"]))),
        "object_rotation_final_rad": float(result["object_angle_rad"][-1]),
        "internal_force_final_n": float(min(f1[-1], f2[-1])),
        "internal_force_max_n": float(np.max(np.minimum(f1, f2))),
        "net_push_max_after_lift_n": float(np.max(np.abs(f1 - f2)[after])) if after.any() else 0.0,
        "finger_estimate_final_kg": float(result["finger_estimate_kg"][-1]),
        "thumb_estimate_final_kg": float(result["thumb_estimate_kg"][-1]),
    }
    return metrics

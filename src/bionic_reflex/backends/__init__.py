"""Alternative plants for the grip controller: the MuJoCo model of the full finger.

The names are imported lazily, so ``import bionic_reflex.backends`` does not import MuJoCo:

* :func:`simulate_mujoco` - closed-loop run in MuJoCo, same columns as the built-in simulation;
* :func:`mjcf_xml`, :func:`export_mjcf` - the MJCF generated from a grasp plant;
* :func:`measured_contact_stiffness` - the calibrated contact's stiffness measured in the model;
* :class:`MujocoSettings` - the model choices the plant leaves open.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "MujocoSettings": "bionic_reflex.backends.mujoco_model",
    "build_model": "bionic_reflex.backends.mujoco_model",
    "export_mjcf": "bionic_reflex.backends.mujoco_model",
    "mjcf_xml": "bionic_reflex.backends.mujoco_model",
    "MujocoGrasp": "bionic_reflex.backends.mujoco_sim",
    "measured_contact_stiffness": "bionic_reflex.backends.mujoco_sim",
    "simulate_mujoco": "bionic_reflex.backends.mujoco_sim",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    """Import the MuJoCo backend on first use of one of its names."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))

"""The MuJoCo validation backend: public names of :mod:`.mujoco_model` and :mod:`.mujoco_sim`.

The grasp plant is rebuilt in MuJoCo from the full three-joint finger (not the reduced model):
the coupling is an equality constraint, the contact a calibrated soft contact between a sphere pad
and the object box, and the object slides on a joint under Coulomb friction. Running the same
controller on it checks the built-in reduced model independently.

Examples
--------
>>> from bionic_reflex.backends.mujoco import simulate_mujoco  # doctest: +SKIP
>>> result = simulate_mujoco(plant, controller, options)  # doctest: +SKIP
"""

from __future__ import annotations

from bionic_reflex.backends.mujoco_contact import ContactCalibration, touch_angle
from bionic_reflex.backends.mujoco_grasp import MujocoGrasp, measured_contact_stiffness
from bionic_reflex.backends.mujoco_model import (
    MAX_TIMESTEP_S,
    BuiltModel,
    MujocoSettings,
    build_model,
    export_mjcf,
    mjcf_xml,
)
from bionic_reflex.backends.mujoco_sim import simulate_mujoco

__all__ = [
    "MAX_TIMESTEP_S",
    "BuiltModel",
    "ContactCalibration",
    "MujocoGrasp",
    "MujocoSettings",
    "build_model",
    "export_mjcf",
    "measured_contact_stiffness",
    "mjcf_xml",
    "simulate_mujoco",
    "touch_angle",
]

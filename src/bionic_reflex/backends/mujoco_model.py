"""MJCF generation and contact calibration of the grasp plant for MuJoCo.

The model is generated from a :class:`~bionic_reflex.model.plant.GraspPlant`, never kept by hand:

* **Finger.** ``n`` bodies chained along +X, one hinge about +Z each (``q = 0`` straight along +X,
  positive counter-clockwise), the base joint at the world origin, so the world frame is the
  plant's base frame. Each body has an explicit ``<inertial>`` at its centre of mass with
  ``Izz`` the link's inertia about its centre of mass, so MuJoCo's joint-space mass matrix equals
  :meth:`bionic_reflex.PlanarFinger.mass_matrix`. Hinges have no armature or limits; their
  ``damping`` and ``frictionloss`` are the plant's joint friction (viscous ``b_j`` and Coulomb
  ``c_j``; MuJoCo's friction loss has one level, so the breakaway torque is ``c_j`` here), with a
  stiff ``solreffriction`` (two time steps) and ``solimpfriction`` (d = 0.9999) so that a
  sticking joint barely creeps (friction loss is a soft constraint in MuJoCo).
  The link capsules are visual only (``contype = conaffinity = 0``).
* **Coupling.** For every dependent joint ``j``, an equality ``<joint>`` constraint
  ``q_j = particular[j] + basis[j] q_i`` from
  :class:`CouplingConstraints` (``i`` the independent joint), stiff:
  ``solref = (2 dt, 1)``, ``solimp = 0.9999``.
* **Actuator.** ``tau = r tau_a`` with a single control ``tau_a`` (N m): a ``<motor>`` on the joint
  when ``r`` has one non-zero entry, otherwise a motor on a fixed tendon whose coefficients are
  ``r`` (the tendon's moment arm on joint ``j`` is ``r_j``, so one control drives all joints).
  A motor bandwidth ``f_c`` makes it a ``<general>`` actuator with ``dyntype="filterexact"``
  and time constant ``1 / (2 pi f_c)``, the built-in model's first-order lag.
* **Contact.** A sphere pad of radius ``rho`` centred on the fingertip (site ``fingertip``) is the
  only geometry that collides, through one explicit ``<pair>`` with the object box. The box face
  is the plant's face shifted by ``rho`` along its normal, so MuJoCo's penetration of the sphere
  equals the plant's ``(tip - point) . normal`` exactly. One sphere against a face makes one
  contact point (a box pad would make four).
* **Object.** A box whose near face is that plane, on a slide joint along +Z (the slip direction
  is -Z); a fixed body when ``grasped.can_slip`` is False. The palm is a fixed box touching the
  far face. The slide joint is the palm's support: it carries the normal force without friction,
  so **the palm is frictionless** and friction acts only at the fingertip with coefficient ``mu``.
  The object's mass is ``m' = mu m`` with ``m = m'/mu`` the scenario's value: it then slips exactly
  when ``f_e < m g``, the threshold of the built-in model (paper Eq. (16)).
* **Stiffness calibration.** A negative ``solref = (-K, -B)`` is not in N/m. With a constant
  impedance ``d`` (``solimp = (d, d, ...)``) MuJoCo's contact force at rest is
  ``K / ((1 - d) A) delta`` with ``A = efc_diagA``, the approximate constraint inertia of the pad
  contact (fixed by the bodies' ``body_invweight0``). So ``K = k (1 - d) A`` and
  ``B = c (1 - d) A`` give the plant's stiffness ``k`` (N/m) and damping ``c`` (N s/m). ``A`` is
  read from a probe of the compiled model, and again whenever the object's mass changes.
* **Friction.** Elliptic cone (a pyramidal cone with the anisotropic friction below let the
  finger run away). Friction acts along Z only (``mu``; 1e-5, MuJoCo's minimum, in the finger
  plane, which the built-in model does not have either); the noslip post-processor makes sticking
  hard, and a small friction damping keeps the sliding normal force the spring's (see
  :class:`MujocoSettings` for the measured reasons). The tangent of MuJoCo's contact frame that is
  along Z is found by the calibration probe.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bionic_reflex._extras import require
from bionic_reflex.backends.mjcf import (
    ACTUATOR,
    CONTACT_PAIR,
    FINGERTIP_SITE,
    OBJECT_BODY,
    OBJECT_GEOM,
    OBJECT_JOINT,
    model_xml,
)
from bionic_reflex.backends.mujoco_contact import (
    ContactCalibration,
    probe_contact,
    slip_tangent_index,
    touch_angle,
)
from bionic_reflex.backends.mujoco_settings import MAX_TIMESTEP_S, MujocoSettings, check_timestep
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.sim.result import atomic_writer

if TYPE_CHECKING:
    import mujoco
else:
    mujoco = require("mujoco", "mujoco")


def calibrate(
    plant: GraspPlant, settings: MujocoSettings, diag_a: float, slip_tangent: int
) -> ContactCalibration:
    """Solver references that give the plant's stiffness (N/m) and damping (N s/m).

    Parameters
    ----------
    plant : GraspPlant
    settings : MujocoSettings
    diag_a : float
        ``efc_diagA`` of the pad contact's normal row (1/kg).
    slip_tangent : int
        Which contact-frame tangent (0 or 1) is along Z (:func:`slip_tangent_index`).
    """
    scale = (1.0 - settings.contact_impedance) * diag_a
    k = plant.contact.stiffness_n_per_m
    c = plant.contact.damping_n_s_per_m
    solref = (-k * scale, -c * scale)
    solreffriction = (-1.0, -settings.friction_damping_n_s_per_m * scale)
    friction = [settings.in_plane_friction, settings.in_plane_friction]
    friction[slip_tangent] = settings.friction_coefficient
    return ContactCalibration(float(diag_a), solref, solreffriction, (friction[0], friction[1]))


@dataclass(frozen=True)
class BuiltModel:
    """A compiled, calibrated MuJoCo model of a plant.

    Attributes
    ----------
    xml : str
        The calibrated MJCF.
    model : mujoco.MjModel
    touch_rad : float or None
        Touch angle (rad); None without a face.
    calibration : ContactCalibration or None
    settings : MujocoSettings
    """

    xml: str
    model: mujoco.MjModel
    touch_rad: float | None
    calibration: ContactCalibration | None
    settings: MujocoSettings


def build_model(
    plant: GraspPlant,
    object_angle_rad: float | None = None,
    timestep_s: float = 1e-4,
    settings: MujocoSettings | None = None,
) -> BuiltModel:
    """Generate, compile and calibrate the MuJoCo model of ``plant``.

    Parameters
    ----------
    plant : GraspPlant
    object_angle_rad : float, optional
        ``theta1`` (rad) at which the fingertip touches the face (checked); default: found.
    timestep_s : float
        MuJoCo time step (s), <= 5e-4.
    settings : MujocoSettings, optional

    Returns
    -------
    BuiltModel
    """
    settings = settings or MujocoSettings()
    dt = check_timestep(timestep_s)
    if plant.face is None:
        xml = model_xml(plant, settings, dt, None, None)
        return BuiltModel(xml, mujoco.MjModel.from_xml_string(xml), None, None, settings)
    touch = touch_angle(plant, object_angle_rad)
    tip = plant.reduced.fingertip_position([touch])
    tangent = np.array([-plant.face.normal[1], plant.face.normal[0]])
    offset = float(np.dot(tip - np.asarray(plant.face.point_m), tangent))
    if abs(offset) > settings.object_half_width_m - settings.pad_radius_m:
        raise ValueError(
            f"the fingertip touches the face {offset:.4g} m from plant.face.point_m, beyond the "
            f"object's half-width {settings.object_half_width_m} m"
        )
    draft = mujoco.MjModel.from_xml_string(model_xml(plant, settings, dt, touch, None))
    diag_a, frame = probe_contact(draft, plant, touch)
    cal = calibrate(plant, settings, diag_a, slip_tangent_index(frame))
    xml = model_xml(plant, settings, dt, touch, cal)
    return BuiltModel(xml, mujoco.MjModel.from_xml_string(xml), touch, cal, settings)


def mjcf_xml(
    plant: GraspPlant,
    object_angle_rad: float | None = None,
    timestep_s: float = 1e-4,
    settings: MujocoSettings | None = None,
) -> str:
    """The calibrated MJCF of ``plant`` (see the module docstring).

    Parameters
    ----------
    plant : GraspPlant
    object_angle_rad : float, optional
        ``theta1`` (rad) at which the fingertip touches the face (checked); default: found.
    timestep_s : float
        MuJoCo time step (s), <= 5e-4.
    settings : MujocoSettings, optional

    Returns
    -------
    str
        MJCF text; angles in radians, SI units.
    """
    return build_model(plant, object_angle_rad, timestep_s, settings).xml


def export_mjcf(
    plant: GraspPlant,
    object_angle_rad: float | None,
    path: str | os.PathLike[str],
    timestep_s: float = 1e-4,
    settings: MujocoSettings | None = None,
) -> Path:
    """Write :func:`mjcf_xml` to ``path`` atomically (a partial file never appears).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    xml = mjcf_xml(plant, object_angle_rad, timestep_s, settings)
    out = Path(path)
    with atomic_writer(out) as handle:
        handle.write(xml)
    return out


__all__ = [
    "ACTUATOR",
    "CONTACT_PAIR",
    "FINGERTIP_SITE",
    "MAX_TIMESTEP_S",
    "OBJECT_BODY",
    "OBJECT_GEOM",
    "OBJECT_JOINT",
    "BuiltModel",
    "MujocoSettings",
    "build_model",
    "calibrate",
    "check_timestep",
    "export_mjcf",
    "mjcf_xml",
]

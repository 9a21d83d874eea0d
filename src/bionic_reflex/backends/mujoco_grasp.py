"""A compiled MuJoCo grasp with accessors in the plant's terms, and its measured stiffness.

:class:`MujocoGrasp` reads what the loop of :mod:`.mujoco_sim` measures: ``theta1`` and its
rate, the normal force and the tangential (friction) force of the pad-object contacts from
``mj_contactForce``, the object's slip.
"""

from __future__ import annotations

import math

import numpy as np

from bionic_reflex._extras import require
from bionic_reflex.backends.mujoco_contact import (
    PAD_GEOM,
    angle_for_penetration,
    independent_joint,
    probe_contact,
    slip_tangent_index,
)
from bionic_reflex.backends.mujoco_model import (
    ACTUATOR,
    CONTACT_PAIR,
    FINGERTIP_SITE,
    OBJECT_BODY,
    OBJECT_JOINT,
    BuiltModel,
    MujocoSettings,
    build_model,
    calibrate,
)
from bionic_reflex.model.plant import GraspPlant

mujoco = require("mujoco", "mujoco")


class MujocoGrasp:
    """A compiled MuJoCo grasp with accessors in the plant's terms.

    Parameters
    ----------
    plant : GraspPlant
    built : BuiltModel
        From :func:`~bionic_reflex.backends.mujoco_model.build_model`.
    """

    def __init__(self, plant: GraspPlant, built: BuiltModel) -> None:
        self.plant = plant
        self.built = built
        self.model = built.model
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        m = self.model
        n = plant.finger.n_links
        self.n_joints = n
        self.basis = np.ascontiguousarray(plant.constraints.basis[:, 0])
        self.particular = np.ascontiguousarray(plant.constraints.particular)
        joint_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{j + 1}") for j in range(n)]
        self.finger_qpos = np.array([m.jnt_qposadr[j] for j in joint_ids])
        self.finger_dof = np.array([m.jnt_dofadr[j] for j in joint_ids])
        ind = independent_joint(plant)
        self.theta_qpos = int(self.finger_qpos[ind])
        self.theta_dof = int(self.finger_dof[ind])
        self.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, FINGERTIP_SITE)
        self.actuator = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, ACTUATOR)
        self.pad = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, PAD_GEOM)
        self.has_object = plant.face is not None
        self.object_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
        self.pair = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_PAIR, CONTACT_PAIR)
        slide = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, OBJECT_JOINT)
        self.slide_qpos = int(m.jnt_qposadr[slide]) if slide >= 0 else -1
        self.slide_dof = int(m.jnt_dofadr[slide]) if slide >= 0 else -1
        self._wrench = np.zeros(6)
        self.calibration = built.calibration

    # -- state ------------------------------------------------------------------------------
    def set_state(self, theta_rad: float, rate_rad_s: float = 0.0) -> None:
        """Put the finger at ``q = L theta + q0``, ``dq = L rate``, the object at rest; forward."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self.finger_qpos] = self.basis * theta_rad + self.particular
        d.qvel[self.finger_dof] = self.basis * rate_rad_s
        mujoco.mj_forward(self.model, d)

    def holding_torque_n_m(self) -> float:
        """Actuator torque (N m) that balances the plant's spring at the current ``theta1``.

        ``tau_a = H f_e / (L^T r)`` with ``f_e = k delta`` of the plant; zero out of contact.
        """
        if self.plant.face is None:
            return 0.0
        theta = float(self.data.qpos[self.theta_qpos])
        red = self.plant.reduced
        force = self.plant.contact_force_n(theta)
        lever = float(red.contact_gain([theta], self.plant.face.normal)[0])
        gain = float(red.actuation_gain(self.plant.actuation_vector)[0])
        return lever * force / gain

    def joint_angles(self) -> np.ndarray:
        """Finger joint angles (n,), rad."""
        q: np.ndarray = self.data.qpos[self.finger_qpos].copy()
        return q

    def fingertip_position(self) -> np.ndarray:
        """Fingertip site in the base (world) frame, (3,), m."""
        tip: np.ndarray = self.data.site_xpos[self.site].copy()
        return tip

    def penetration_m(self) -> float:
        """Plant penetration ``(tip - point) . normal`` of the fingertip site (m)."""
        if self.plant.face is None:
            return -math.inf
        return self.plant.face.penetration_m(self.data.site_xpos[self.site, :2])

    def contact_force_n(self) -> float:
        """Normal force (N) of the pad-object contacts in the last evaluation, summed."""
        d = self.data
        total = 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 == self.pad or c.geom2 == self.pad:
                mujoco.mj_contactForce(self.model, d, i, self._wrench)
                total += self._wrench[0]
        return float(total)

    def tangential_force_n(self) -> float:
        """Friction force (N) the object exerts on the pad along -Z, summed over the contacts.

        ``mj_contactForce`` gives the force geom1 exerts on geom2 in the contact frame (rows of
        ``contact.frame``: normal, two tangents); turned into the world frame and onto the pad,
        its -Z component is the load the pad carries, the tangential axis of a 3-axis fingertip
        sensor (:mod:`bionic_reflex.conditions.sensors`).
        """
        d = self.data
        total = 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 == self.pad or c.geom2 == self.pad:
                mujoco.mj_contactForce(self.model, d, i, self._wrench)
                frame = c.frame.reshape(3, 3)
                along_z = float(frame[:, 2] @ self._wrench[:3])  # on geom2, world Z
                on_pad = along_z if c.geom2 == self.pad else -along_z
                total -= on_pad
        return float(total)

    def slip_velocity_m_s(self) -> float:
        """Downward object speed (m/s): minus the +Z slide joint's velocity; 0 if fixed."""
        return -float(self.data.qvel[self.slide_dof]) if self.slide_dof >= 0 else 0.0

    def slip_distance_m(self) -> float:
        """Downward object displacement (m) from its start."""
        return -float(self.data.qpos[self.slide_qpos]) if self.slide_qpos >= 0 else 0.0

    # -- object mass ------------------------------------------------------------------------
    def set_mass_over_mu(self, mass_over_mu_kg: float) -> None:
        """Give the object the mass ``mu m`` and re-calibrate the contact to the plant's stiffness.

        ``efc_diagA`` of the pad contact contains the object's inverse weight, so after the mass
        change (and ``mj_setConst``) the contact's ``solref`` is recomputed from a new probe.
        """
        if not self.has_object:
            return
        m = self.model
        new = self.built.settings.friction_coefficient * float(mass_over_mu_kg)
        old = float(m.body_mass[self.object_body])
        if new == old:
            return
        m.body_mass[self.object_body] = new
        m.body_inertia[self.object_body] *= new / old
        mujoco.mj_setConst(m, self._scratch)
        assert self.built.touch_rad is not None
        diag_a, frame = probe_contact(m, self.plant, self.built.touch_rad)
        cal = calibrate(self.plant, self.built.settings, diag_a, slip_tangent_index(frame))
        m.pair_solref[self.pair] = cal.solref
        m.pair_solreffriction[self.pair] = cal.solreffriction
        self.calibration = cal


def measured_contact_stiffness(
    plant: GraspPlant,
    object_angle_rad: float | None,
    penetration_m: float,
    mass_over_mu_kg: float | None = None,
    timestep_s: float = 1e-4,
    settings: MujocoSettings | None = None,
    settle_s: float = 0.2,
) -> tuple[float, float, float]:
    """Contact stiffness (N/m) of the MuJoCo model, measured at a static press.

    The finger is pressed by the constant actuator torque that holds the plant's spring at
    ``penetration_m`` and, to come to rest, by a temporary viscous damper on the independent joint
    (critical for the pressed finger; it exerts nothing at rest). Gravity is switched off so that a
    sliding object rests on its slide joint under the press. After ``settle_s`` the normal force
    from ``mj_contactForce`` is divided by the penetration of the fingertip site in the model.

    Parameters
    ----------
    plant : GraspPlant
        Must have a face.
    object_angle_rad : float or None
        Touch angle (rad), as for :func:`~.mujoco_model.build_model`; None: found.
    penetration_m : float
        Target penetration of the press (m), > 0.
    mass_over_mu_kg : float, optional
        Switch the object to this ``m/mu`` (kg) first, through the run-time re-calibration that
        the simulation applies at the schedule's steps.
    timestep_s : float
        Time step (s).
    settings : MujocoSettings, optional
    settle_s : float
        Settling time (s).

    Returns
    -------
    tuple of float
        ``(stiffness_n_per_m, force_n, penetration_m)`` at rest.
    """
    if plant.face is None:
        raise ValueError("measured_contact_stiffness needs a plant with a contact face")
    if not penetration_m > 0.0:
        raise ValueError(f"penetration_m must be > 0, got {penetration_m!r}")
    built = build_model(plant, object_angle_rad, timestep_s, settings)
    grasp = MujocoGrasp(plant, built)
    if mass_over_mu_kg is not None:
        grasp.set_mass_over_mu(mass_over_mu_kg)
    assert built.touch_rad is not None
    theta = angle_for_penetration(plant, built.touch_rad, penetration_m)
    red = plant.reduced
    lever = float(red.contact_gain([theta], plant.face.normal)[0])
    inertia = float(red.inertia([theta])[0, 0])
    model = grasp.model
    model.opt.gravity[:] = 0.0
    model.dof_damping[grasp.theta_dof] = 2.0 * math.sqrt(
        plant.contact.stiffness_n_per_m * lever**2 * inertia
    )
    grasp.set_state(theta)
    grasp.data.ctrl[grasp.actuator] = grasp.holding_torque_n_m()
    mujoco.mj_step(model, grasp.data, nstep=round(settle_s / model.opt.timestep))
    mujoco.mj_forward(model, grasp.data)
    force = grasp.contact_force_n()
    delta = grasp.penetration_m()
    return force / delta, force, delta

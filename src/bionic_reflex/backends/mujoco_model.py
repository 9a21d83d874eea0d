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

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from bionic_reflex._extras import require
from bionic_reflex.backends.mujoco_contact import (
    PAD_GEOM,
    ContactCalibration,
    independent_joint,
    probe_contact,
    slip_tangent_index,
    touch_angle,
)
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.sim.result import atomic_writer

if TYPE_CHECKING:
    import mujoco
else:
    mujoco = require("mujoco", "mujoco")

# Names of the generated elements, shared with the simulation loop and the tests.
FINGERTIP_SITE = "fingertip"
OBJECT_BODY = "object"
OBJECT_GEOM = "object"
OBJECT_JOINT = "slip"
CONTACT_PAIR = "pad_object"
ACTUATOR = "tau_a"
MAX_TIMESTEP_S = 5e-4  # at 1e-3 s the fingertip passed through the object
# MuJoCo rejects a moving body whose mass or inertia is below mjMINVAL (1e-15).
_MIN_MASS_KG = 1e-12
_MIN_INERTIA_KG_M2 = 1e-14


@dataclass(frozen=True)
class MujocoSettings:
    """Numerical and geometric choices of the MuJoCo model that the plant does not fix.

    Parameters
    ----------
    contact_impedance : float
        Constant solver impedance ``d`` of the pad contact (``solimp = (d, d, ...)``), in
        [0.0001, 0.9999]. A soft MuJoCo contact obeys ``f = k delta + c delta_d + m_c delta_dd``
        with an apparent mass ``m_c = d / ((1 - d) A)``: 1.1e-6 kg at the default 0.0001 against
        the fingertip's 3.7 g along the normal. At d = 0.5 (m_c = 11 g) the 2 N step settled in
        162 ms instead of 118 ms and the slip run lost the object; at 0.01 the object slipped at
        5 mm/s before the first load step.
    friction_coefficient : float
        ``mu`` of the pad-object contact along Z, the slip direction (dimensionless); the object's
        mass is ``mu m``.
    in_plane_friction : float
        Friction coefficient along the face in the finger plane. Default MuJoCo's minimum, 1e-5:
        the built-in model has none, and in MuJoCo an in-plane friction competes with the soft
        joint coupling (the solver lets friction carry part of the coupling's load). With
        ``mu = 1`` in the plane the 2 N step took 0.24 s to settle (soft friction) or never settled
        in 5 s (with noslip), against 0.12 s.
    friction_damping_n_s_per_m : float
        Damping ``b_f`` of the friction rows in the main solver
        (``solreffriction = (-1, -b_f (1 - d) A)``), N s/m. While the object slides, the
        elliptic cone's solution raises the normal force by about ``mu b_f v`` above the
        spring's: at 10 N s/m that is 0.19 N at 2 cm/s and slowed the arrest of slip from 0.16 s
        to 0.64 s. Sticking is made hard by the noslip solver instead, so ``b_f`` is kept small.
    impratio : float
        Ratio of friction to normal impedance (MuJoCo ``impratio``). With noslip it has no
        measurable effect; MuJoCo's default 1.
    integrator : {"Euler", "implicitfast", "RK4"}
        MuJoCo integrator. Default RK4: like the built-in model, the contact force then varies
        within a step while the torque is held. Semi-implicit Euler at dt = T holds the contact
        force over the step as well, which the controller's ``tau_c = H f_e`` term then cancels
        exactly: the 2 N step settled in 53 ms instead of 118 ms and the 70 g load step slipped
        6.8 mm instead of 10.3 mm. Euler converges to RK4 as dt shrinks (104 ms at T/4, 113 ms at
        T/10).
    noslip_iterations : int
        Iterations of MuJoCo's noslip post-processor (0: off), which recomputes the friction forces
        without regularisation: a sticking object does not creep and a sliding one feels
        ``mu f_e``. Without it the Z friction row is soft whenever MuJoCo's contact frame puts Z
        first (faces with ``|n_y| >= 0.5``: its regularisation is then ``R_n / impratio`` instead of
        ``R_n (1e-5 / mu)^2 / impratio``), and at theta1e = 1.2 rad the object fell 0.1 m in
        0.14 s.
    coupling_time_constant_steps : float
        Time constant of the equality coupling in time steps (``solref[0] = this * dt``, >= 2).
    coupling_impedance : float
        Impedance ``d`` of the equality coupling (``solimp = (d, d, ...)``), close to 1: stiff.
    pad_radius_m : float
        Radius of the fingertip sphere pad (m). It does not change the contact law (the face is
        shifted by it) but bounds the penetration the model can represent (5 N at 3 kN/m is
        1.7 mm).
    object_thickness_m, object_half_width_m, object_half_height_m : float
        Object box: thickness along the face normal, half-extent along the face in the finger
        plane, half-extent along Z (m). The half-height bounds the slip distance the model can
        represent.
    palm_thickness_m : float
        Thickness of the palm box along the normal (m).
    """

    contact_impedance: float = 0.0001
    friction_coefficient: float = 1.0
    in_plane_friction: float = 1e-5
    friction_damping_n_s_per_m: float = 0.01
    impratio: float = 1.0
    integrator: Literal["Euler", "implicitfast", "RK4"] = "RK4"
    noslip_iterations: int = 10
    coupling_time_constant_steps: float = 2.0
    coupling_impedance: float = 0.9999
    pad_radius_m: float = 5e-3
    object_thickness_m: float = 0.02
    object_half_width_m: float = 0.02
    object_half_height_m: float = 0.1
    palm_thickness_m: float = 0.01

    def __post_init__(self) -> None:
        if not 1e-4 <= self.contact_impedance <= 0.9999:
            raise ValueError(
                f"contact_impedance must lie in [0.0001, 0.9999], got {self.contact_impedance!r}"
            )
        if not 1e-4 <= self.coupling_impedance <= 0.9999:
            raise ValueError(
                f"coupling_impedance must lie in [0.0001, 0.9999], got {self.coupling_impedance!r}"
            )
        for name in (
            "friction_coefficient", "in_plane_friction", "friction_damping_n_s_per_m",
            "impratio", "pad_radius_m", "object_thickness_m", "object_half_width_m",
            "object_half_height_m", "palm_thickness_m",
        ):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if self.integrator not in ("Euler", "implicitfast", "RK4"):
            raise ValueError(
                f"integrator must be 'Euler', 'implicitfast' or 'RK4', got {self.integrator!r}"
            )
        if not isinstance(self.noslip_iterations, int) or self.noslip_iterations < 0:
            raise ValueError(
                f"noslip_iterations must be an integer >= 0, got {self.noslip_iterations!r}"
            )
        if not self.coupling_time_constant_steps >= 2.0:
            raise ValueError(
                "coupling_time_constant_steps must be >= 2 (MuJoCo's stability limit), got "
                f"{self.coupling_time_constant_steps!r}"
            )
        if self.object_half_width_m <= self.pad_radius_m:
            raise ValueError(
                f"object_half_width_m ({self.object_half_width_m!r}) must exceed pad_radius_m "
                f"({self.pad_radius_m!r})"
            )


# Impedance of the joints' friction-loss constraints: d = 0.9999 (MuJoCo's default 0.9 lets a
# "sticking" joint creep at a tenth of the unopposed rate).
_STIFF_FRICTION = "0.9999 0.9999 0.001 0.5 2"


def check_timestep(timestep_s: float) -> float:
    """Return ``timestep_s`` (s) if it is in ``(0, 5e-4]``, else raise :class:`ValueError`."""
    dt = float(timestep_s)
    if not (math.isfinite(dt) and 0.0 < dt <= MAX_TIMESTEP_S):
        raise ValueError(
            f"timestep_s must lie in (0, {MAX_TIMESTEP_S}] s (the fingertip passes through the "
            f"object at 1e-3 s), got {timestep_s!r}"
        )
    return dt


def _f(value: float) -> str:
    """One float with full precision (``repr``), for MJCF attributes."""
    return repr(float(value))


def _fmt(values: object) -> str:
    """Space-separated floats with full precision, for MJCF attributes."""
    return " ".join(repr(float(v)) for v in np.atleast_1d(np.asarray(values, dtype=float)))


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


def _xml(
    plant: GraspPlant,
    settings: MujocoSettings,
    timestep_s: float,
    touch_rad: float | None,
    calibration: ContactCalibration | None,
) -> str:
    """The MJCF text; with ``calibration`` None, the uncalibrated draft that the probe measures.

    The draft's contact references (unit stiffness) only have to make a contact appear, so that
    the probe can read its ``efc_diagA`` and frame; the calibrated model replaces them.
    """
    fp = plant.finger
    cc = plant.constraints
    n = fp.n_links
    lengths, masses, coms, inertias = fp.arrays()
    g = plant.grasped.gravity_m_s2
    independent = independent_joint(plant)
    lines: list[str] = []
    add = lines.append
    add('<mujoco model="bionic_reflex_grasp">')
    add("  <!-- Generated by bionic_reflex.backends.mujoco_model from a GraspPlant. -->")
    add('  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>')
    add(
        f'  <option timestep="{_f(timestep_s)}" gravity="0 0 {_f(-g)}" '
        f'integrator="{settings.integrator}" cone="elliptic" '
        f'impratio="{_f(settings.impratio)}" '
        f'noslip_iterations="{settings.noslip_iterations}" iterations="100" '
        'tolerance="1e-12"/>'
    )
    add("  <worldbody>")
    indent = "    "
    radius = 0.004
    coulomb, _, viscous = plant.joint_friction.per_joint(n)
    for i in range(n):
        mass = max(float(masses[i]), _MIN_MASS_KG)
        izz = max(float(inertias[i]), _MIN_INERTIA_KG_M2)
        # About the link axis (X) the inertia is irrelevant to the planar motion; keep it small
        # and positive, and Iyy = Izz satisfies MuJoCo's triangle inequality.
        ixx = max(1e-3 * izz, _MIN_INERTIA_KG_M2)
        pos = "0 0 0" if i == 0 else f"{_f(lengths[i - 1])} 0 0"
        add(f'{indent}<body name="link{i + 1}" pos="{pos}">')
        add(
            f'{indent}  <inertial pos="{_f(coms[i])} 0 0" mass="{_f(mass)}" '
            f'diaginertia="{_f(ixx)} {_f(izz)} {_f(izz)}"/>'
        )
        friction = (
            f'solreffriction="{_f(2.0 * timestep_s)} 1" solimpfriction="{_STIFF_FRICTION}" '
            if coulomb[i] > 0.0
            else ""
        )
        add(
            f'{indent}  <joint name="j{i + 1}" type="hinge" axis="0 0 1" pos="0 0 0" '
            f'damping="{_f(viscous[i])}" armature="0" frictionloss="{_f(coulomb[i])}" '
            f'{friction}limited="false"/>'
        )
        add(
            f'{indent}  <geom name="link{i + 1}" type="capsule" '
            f'fromto="0 0 0 {_f(lengths[i])} 0 0" size="{radius}" contype="0" conaffinity="0" '
            'rgba="0.8 0.6 0.5 0.6"/>'
        )
        indent += "  "
    tip = f"{_f(lengths[-1])} 0 0"
    add(f'{indent}<site name="{FINGERTIP_SITE}" pos="{tip}" size="0.001"/>')
    add(
        f'{indent}<geom name="{PAD_GEOM}" type="sphere" pos="{tip}" '
        f'size="{_f(settings.pad_radius_m)}" contype="0" conaffinity="0" rgba="0.9 0.3 0.3 1"/>'
    )
    for _ in range(n):
        indent = indent[:-2]
        add(f"{indent}</body>")
    if plant.face is not None:
        normal = np.array([*plant.face.normal, 0.0])
        point = np.array([*plant.face.point_m, 0.0])
        yaw = math.atan2(normal[1], normal[0])
        w = settings.object_thickness_m
        obj_pos = point + settings.pad_radius_m * normal
        palm_pos = obj_pos + w * normal
        mass = settings.friction_coefficient * float(plant.grasped.mass_over_mu_kg(0.0))
        hw, hh = settings.object_half_width_m, settings.object_half_height_m
        size = f"{_f(w / 2)} {_f(hw)} {_f(hh)}"
        ixx = mass * (hw**2 + hh**2) / 3.0
        iyy = mass * ((w / 2) ** 2 + hh**2) / 3.0
        izz = mass * ((w / 2) ** 2 + hw**2) / 3.0
        add(f'    <body name="{OBJECT_BODY}" pos="{_fmt(obj_pos)}" euler="0 0 {_f(yaw)}">')
        add(
            f'      <inertial pos="{_f(w / 2)} 0 0" mass="{_f(mass)}" '
            f'diaginertia="{_f(ixx)} {_f(iyy)} {_f(izz)}"/>'
        )
        if plant.grasped.can_slip:
            add(
                f'      <joint name="{OBJECT_JOINT}" type="slide" axis="0 0 1" damping="0" '
                'armature="0" frictionloss="0" limited="false"/>'
            )
        add(
            f'      <geom name="{OBJECT_GEOM}" type="box" pos="{_f(w / 2)} 0 0" size="{size}" '
            'contype="0" conaffinity="0" rgba="0.3 0.5 0.9 0.8"/>'
        )
        add("    </body>")
        p = settings.palm_thickness_m
        add(f'    <body name="palm" pos="{_fmt(palm_pos)}" euler="0 0 {_f(yaw)}">')
        add(
            f'      <geom name="palm" type="box" pos="{_f(p / 2)} 0 0" '
            f'size="{_f(p / 2)} {_f(2 * hw)} {_f(hh)}" contype="0" conaffinity="0" '
            'rgba="0.6 0.6 0.6 0.5"/>'
        )
        add("    </body>")
    add("  </worldbody>")
    dependent = [j for j in range(n) if j != independent]
    if dependent:
        tc = settings.coupling_time_constant_steps * timestep_s
        dc = settings.coupling_impedance
        add("  <equality>")
        for j in dependent:
            add(
                f'    <joint name="couple_j{j + 1}" joint1="j{j + 1}" joint2="j{independent + 1}" '
                f'polycoef="{_f(cc.particular[j])} {_f(cc.basis[j, 0])} 0 0 0" solref="{_f(tc)} 1" '
                f'solimp="{_f(dc)} {_f(dc)} 0.001 0.5 2"/>'
            )
        add("  </equality>")
    r = np.asarray(plant.actuation_vector, dtype=float)
    nonzero = [j for j in range(n) if r[j] != 0.0]
    limit = plant.torque_limit_n_m
    ctrl = f' ctrlrange="{_f(-limit)} {_f(limit)}"' if math.isfinite(limit) else ""
    if len(nonzero) > 1:
        add("  <tendon>")
        add('    <fixed name="actuation">')
        for j in nonzero:
            add(f'      <joint joint="j{j + 1}" coef="{_f(r[j])}"/>')
        add("    </fixed>")
        add("  </tendon>")
    add("  <actuator>")
    if not nonzero:
        raise ValueError("actuation_vector is zero: nothing drives the finger")
    target = f'joint="j{nonzero[0] + 1}" gear="{_f(r[nonzero[0]])}"'
    if len(nonzero) > 1:
        target = 'tendon="actuation" gear="1"'
    if math.isinf(plant.motor_bandwidth_hz):
        add(f'    <motor name="{ACTUATOR}" {target}{ctrl}/>')
    else:
        time_constant = 1.0 / (2.0 * math.pi * plant.motor_bandwidth_hz)
        add(
            f'    <general name="{ACTUATOR}" {target} dyntype="filterexact" '
            f'dynprm="{_f(time_constant)}" gainprm="1"{ctrl}/>'
        )
    add("  </actuator>")
    if plant.face is not None:
        mu = settings.friction_coefficient
        d = settings.contact_impedance
        cal = calibration or ContactCalibration(1.0, (-1.0, -0.0), (-1.0, -1.0), (mu, mu))
        add("  <contact>")
        add(
            f'    <pair name="{CONTACT_PAIR}" geom1="{PAD_GEOM}" geom2="{OBJECT_GEOM}" condim="3" '
            f'friction="{_fmt(cal.friction)} 0.005 0.0001 0.0001" margin="0" gap="0" '
            f'solref="{_fmt(cal.solref)}" solreffriction="{_fmt(cal.solreffriction)}" '
            f'solimp="{_f(d)} {_f(d)} 0.001 0.5 2"/>'
        )
        add("  </contact>")
    if touch_rad is not None:
        q = cc.basis[:, 0] * touch_rad + cc.particular
        extra = " 0" if (plant.face is not None and plant.grasped.can_slip) else ""
        add("  <keyframe>")
        add(f'    <key name="touch" qpos="{_fmt(q)}{extra}"/>')
        add("  </keyframe>")
    add("</mujoco>")
    return "\n".join(lines) + "\n"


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
        xml = _xml(plant, settings, dt, None, None)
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
    draft = mujoco.MjModel.from_xml_string(_xml(plant, settings, dt, touch, None))
    diag_a, frame = probe_contact(draft, plant, touch)
    cal = calibrate(plant, settings, diag_a, slip_tangent_index(frame))
    xml = _xml(plant, settings, dt, touch, cal)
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

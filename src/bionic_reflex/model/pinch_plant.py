"""The two-finger pinch plant: two coupled planar chains and a free planar object under gravity.

World frame: X horizontal, Y up, gravity ``(0, -g)`` in the plane (the pinch holds the object
against gravity in the fingers' plane, unlike the single finger, whose object slides normal to
it). Each finger is a :class:`~bionic_reflex.model.params.FingerParams` chain reduced by a
linear coupling ``q = L theta + q0`` (any number of independent coordinates), mounted at a base
pose ``(x, y, beta)``, optionally mirrored (``y -> -y`` in its base frame, so a thumb curls the
other way). Its tip carries a round pad of radius ``r_p``. The first independent coordinate is
driven by the actuator (``tau' = L^T r tau_a``); any further ones are passive, held by a joint
spring-damper about 0. A one-coordinate finger may have joint friction
(:mod:`bionic_reflex.model.joint_friction`, reflected onto ``theta1`` through ``L``) and any
finger a first-order motor (``motor_bandwidth_hz``). The object has pose ``(x, y, phi)`` and
the contacts of :mod:`bionic_reflex.model.pinch_kernels`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from bionic_reflex._validation import OPEN_RATE, Range, as_float_tuple, check_field_ranges, param
from bionic_reflex.model.constraints import CouplingConstraints
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.friction import GRAVITY_RANGE, STANDARD_GRAVITY_M_S2
from bionic_reflex.model.joint_friction import JointFriction
from bionic_reflex.model.params import FingerParams
from bionic_reflex.model.pinch_shapes import Shape
from bionic_reflex.model.schedule import Schedule

POSITION = Range(-1.0, 1.0)  # a base or support position within a metre of the object (m)
# FingerRecord.joint: the reflected friction (c', s', b'), then the loop's stick-slip state (the
# Coulomb torque now, signed; 1 while the joints are stuck) and, written by the rates, the
# torque of everything but the actuator and the friction on theta1 (N m).
JOINT_COULOMB, JOINT_STATIC, JOINT_VISCOUS, JOINT_SLIDING, JOINT_FROZEN, JOINT_OTHER = range(6)


@dataclass(frozen=True)
class PinchFinger:
    """One finger of the pinch: chain, coupling, actuation, mounting and pad.

    Parameters
    ----------
    finger : FingerParams
    coupling : CouplingConstraints
        Its columns must match the finger's joints; one or more independent coordinates.
    actuation_vector : tuple of float
        ``r`` of ``tau = r tau_a`` (one entry per joint).
    base_x_m, base_y_m : float
        Position of the first joint in the world (m).
    base_angle_rad : float
        Rotation of the base frame from the world's (rad).
    mirrored : bool
        Reflect the base frame (``y -> -y``) before the rotation: the finger curls clockwise.
    pad_radius_m : float
        Radius of the round fingertip pad (m); 0: a point fingertip.
    passive_stiffness_n_m_per_rad, passive_damping_n_m_s_per_rad : float
        Joint spring and damper on the independent coordinates after the first (unused with one).
    torque_limit_n_m : float
        Saturation of ``|tau_a|`` (N m).
    joint_friction : JointFriction
        Friction at the finger's joints (default: frictionless); only with one independent
        coordinate.
    motor_bandwidth_hz : float
        First-order bandwidth of the motor (Hz), as
        :attr:`bionic_reflex.model.plant.GraspPlant.motor_bandwidth_hz`; ``inf`` (default) applies
        ``tau_a`` at once.
    """

    finger: FingerParams
    coupling: CouplingConstraints
    actuation_vector: tuple[float, ...]
    base_x_m: float = param(0.0, range=POSITION)
    base_y_m: float = param(0.0, range=POSITION)
    base_angle_rad: float = param(0.0, range=Range(-2 * math.pi, 2 * math.pi))
    mirrored: bool = False
    pad_radius_m: float = param(0.0, range=Range(0.0, 0.05))
    passive_stiffness_n_m_per_rad: float = param(0.05, range=Range(0.0, 1e3))
    passive_damping_n_m_s_per_rad: float = param(1e-4, range=Range(0.0, 1e3))
    torque_limit_n_m: float = param(math.inf, range=OPEN_RATE)
    joint_friction: JointFriction = field(default_factory=JointFriction)
    motor_bandwidth_hz: float = param(math.inf, range=OPEN_RATE)

    def __post_init__(self) -> None:
        r = as_float_tuple("actuation_vector", self.actuation_vector)
        n = self.finger.n_links
        if self.coupling.n_joints != n:
            raise ValueError(
                f"coupling_matrix has {self.coupling.n_joints} columns but the finger has "
                f"{n} joints"
            )
        if len(r) != n:
            raise ValueError(f"actuation_vector must have {n} entries (one per joint), got {r!r}")
        object.__setattr__(self, "actuation_vector", r)
        self.joint_friction.per_joint(n)  # one entry per joint
        if not self.joint_friction.is_frictionless and self.coupling.n_independent != 1:
            raise ValueError(
                "joint friction needs a coupling with one independent joint, got "
                f"{self.coupling.n_independent}"
            )
        if not self.motor_bandwidth_hz > 0.0:
            raise ValueError(f"motor_bandwidth_hz must be > 0, got {self.motor_bandwidth_hz!r}")
        gain = self.coupling.basis.T @ np.array(r)
        if abs(gain[0]) < 1e-12:
            raise ValueError(
                f"actuation_vector {r!r} does not drive the first independent joint (L^T r = 0)"
            )
        check_field_ranges(self)

    @property
    def n_independent(self) -> int:
        """Number of independent coordinates ``r``."""
        return self.coupling.n_independent

    def record(self) -> FingerRecord:
        """The arrays compiled code reads."""
        lengths, masses, coms, inertias = self.finger.arrays()
        basis = np.ascontiguousarray(self.coupling.basis)
        act = np.zeros(basis.shape[1])
        act[0] = float((basis.T @ np.array(self.actuation_vector))[0])
        passive = np.zeros(basis.shape[1])
        passive[1:] = self.passive_stiffness_n_m_per_rad
        passive_c = np.zeros(basis.shape[1])
        passive_c[1:] = self.passive_damping_n_m_s_per_rad
        frame = np.array(
            [
                self.base_x_m,
                self.base_y_m,
                math.cos(self.base_angle_rad),
                math.sin(self.base_angle_rad),
                -1.0 if self.mirrored else 1.0,
            ]
        )
        joint = np.zeros(6)
        joint[:3] = self.joint_friction.reduced(basis[:, 0])
        # basis[:, 0] is a read-only view of a one-column basis and a copy otherwise; numba
        # types the two apart, so always copy (one compilation of the plant for every finger).
        return FingerRecord(
            lengths, masses, coms, inertias, basis, np.array(basis[:, 0], dtype=float),
            np.ascontiguousarray(self.coupling.particular), act, passive,
            passive_c,
            frame, float(self.pad_radius_m), joint,
        )  # fmt: skip


class FingerRecord(NamedTuple):
    """A finger for compiled code.

    Links, coupling ``(basis, offset)`` (and the basis's first column), actuation gains per
    independent coordinate, passive joint stiffness/damping, base frame
    ``(x, y, cos, sin, mirror)``, pad radius (SI) and the joints' friction and stick-slip
    state (:data:`JOINT_COULOMB` ...; the loop writes the state, so a record serves one run).
    """

    lengths: FloatArray
    masses: FloatArray
    coms: FloatArray
    inertias: FloatArray
    basis: FloatArray
    basis0: FloatArray
    offset: FloatArray
    act: FloatArray
    passive_k: FloatArray
    passive_c: FloatArray
    frame: FloatArray
    pad: float
    joint: FloatArray


@dataclass(frozen=True)
class PinchContact:
    """Fingertip-object contact, the same at both fingers.

    Parameters
    ----------
    stiffness_n_per_m, damping_n_s_per_m : float
        Normal spring-damper on the penetration (N/m, N s/m).
    tangential_stiffness_n_per_m, tangential_damping_n_s_per_m : float
        The stick state's tangential spring-damper (N/m, N s/m): while it sticks, the contact
        holds the object like a stiff spring; it slides when that force would exceed
        ``mu f_n``.
    friction_coefficient : float
        Coulomb coefficient ``mu`` (static = kinetic).
    """

    stiffness_n_per_m: float = param(10_000.0, range=Range(1.0, 1e8))
    damping_n_s_per_m: float = param(2.0, range=Range(0.0, 1e5))
    tangential_stiffness_n_per_m: float = param(5_000.0, range=Range(1.0, 1e8))
    tangential_damping_n_s_per_m: float = param(2.0, range=Range(0.0, 1e5))
    friction_coefficient: float = param(0.5, range=Range(0.0, 10.0))

    def __post_init__(self) -> None:
        check_field_ranges(self)

    def packed(self) -> FloatArray:
        """``(k, c, k_t, c_t, mu)`` for compiled code."""
        return np.array(
            [
                self.stiffness_n_per_m,
                self.damping_n_s_per_m,
                self.tangential_stiffness_n_per_m,
                self.tangential_damping_n_s_per_m,
                self.friction_coefficient,
            ]
        )


@dataclass(frozen=True)
class PinchObject:
    """The free object: shape, mass schedule (load steps) and initial pose.

    Parameters
    ----------
    shape : RoundedBox, Cylinder or Ellipse
    mass_kg : Schedule
        Mass over time (kg): a load step adds mass at rest. The moment of inertia follows it,
        ``I = m * shape.unit_inertia_m2()`` (uniform density).
    x_m, y_m, angle_rad : float
        Initial pose of the centre of mass (m, m, rad).
    """

    shape: Shape
    mass_kg: Schedule
    x_m: float = param(0.0, range=POSITION)
    y_m: float = param(0.0, range=POSITION)
    angle_rad: float = param(0.0, range=Range(-math.pi, math.pi))

    def __post_init__(self) -> None:
        for t, v in zip(self.mass_kg.times_s, self.mass_kg.values, strict=True):
            if not 0.0 < v <= 100.0:
                raise ValueError(f"mass_kg must be in (0, 100] kg, got {v!r} at {t} s")
        check_field_ranges(self)


@dataclass(frozen=True)
class PinchSupport:
    """The surface under the object until the lift.

    Parameters
    ----------
    height_m : float
        Height of the surface (m, world Y).
    stiffness_n_per_m, damping_n_s_per_m : float
        Its normal spring-damper (N/m, N s/m).
    friction_coefficient : float
        Its Coulomb coefficient, regularised: ``mu f_n tanh(v / v_eps)``.
    slip_scale_m_s : float
        ``v_eps`` (m/s).
    lift_time_s : float
        The surface drops away at this time (s); from then on the object hangs on the fingers.
    """

    height_m: float = param(-0.03, range=POSITION)
    stiffness_n_per_m: float = param(10_000.0, range=Range(1.0, 1e8))
    damping_n_s_per_m: float = param(20.0, range=Range(0.0, 1e5))
    friction_coefficient: float = param(0.5, range=Range(0.0, 10.0))
    slip_scale_m_s: float = param(1e-3, range=Range(1e-6, 1.0))
    lift_time_s: float = param(1.0, range=Range(0.0, 1e6))

    def __post_init__(self) -> None:
        check_field_ranges(self)

    def packed(self) -> FloatArray:
        """``(height, k, c, mu, v_eps)`` for compiled code."""
        return np.array(
            [
                self.height_m,
                self.stiffness_n_per_m,
                self.damping_n_s_per_m,
                self.friction_coefficient,
                self.slip_scale_m_s,
            ]
        )


@dataclass(frozen=True)
class PinchPlant:
    """Everything physical about the pinch: the finger, the thumb, the object and the contacts.

    Parameters
    ----------
    finger, thumb : PinchFinger
    grasped : PinchObject
    contact : PinchContact
    support : PinchSupport or None
        None: no surface, the object hangs from the start.
    gravity_m_s2 : float
        Magnitude of gravity along world -Y (m/s^2).
    """

    finger: PinchFinger
    thumb: PinchFinger
    grasped: PinchObject
    contact: PinchContact = field(default_factory=PinchContact)
    support: PinchSupport | None = field(default_factory=PinchSupport)
    gravity_m_s2: float = param(STANDARD_GRAVITY_M_S2, range=GRAVITY_RANGE)

    def __post_init__(self) -> None:
        check_field_ranges(self)

    def object_record(self) -> FloatArray:
        """``(shape kind, a, b, r, I/m)`` for compiled code."""
        return np.append(self.grasped.shape.packed(), self.grasped.shape.unit_inertia_m2())

    def support_record(self) -> tuple[FloatArray, float]:
        """The support's packed parameters and its lift time (0 with no support)."""
        if self.support is None:
            return np.array([-1.0, 1.0, 0.0, 0.0, 1.0]), 0.0
        return self.support.packed(), self.support.lift_time_s

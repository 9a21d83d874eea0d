"""Force-tracking impedance control of the reduced finger, after Jung, Hsia and Bonitz (2004).

Paper Eqs. (10)-(14). Notation: ``theta`` is ``theta1``, ``theta_dot`` and ``theta_ddot`` its
rate and acceleration, ``theta_ref`` the set-point (the paper's ``theta_1d``). With the reduced
model ``D' theta_ddot + C' theta_dot + tau_c = tau'`` and ``tau_c = H |f_e|`` (Eq. (9)), the law

    tau' = D' U + C' theta_dot + tau_c,
    U = theta_ref_ddot + (B (theta_ref_dot - theta_dot) + K (theta_ref - theta) + tau_d - tau_c) / M

makes the closed loop the target impedance ``M e_ddot + B e_dot + K e = tau_c - tau_d``
(``e = theta_ref - theta``). The gravity term ``G'`` of Eq. (7) is left out, as in the paper's
Eq. (8): gravity is along -Z, normal to the finger plane, so ``G' = 0``. Two phases:

* **free space**: ``tau_d = 0``, position control of ``theta1`` to the set-point with M, B, K;
* **contact**: ``K = 0``, set-point ``theta1e`` (the known object angle) and ``tau_d = H f_d``, so
  at rest ``tau_c = tau_d``, that is ``|f_e| = f_d``, whatever the contact stiffness.

The set-points are steps, so ``theta_ref_dot = 0`` and, as in the paper's Sec. IV-A, the desired
acceleration ("inertia term", an impulse for a step) is dropped; M stays in the law.

**Phase switch** (not specified by the paper; chosen to be free of chatter): the controller enters
contact when it senses a touch (``|f_e| >= contact_on_force_n``) or when a grip force is demanded
(``f_d >= contact_on_force_n``: the object's position is known, so a demanded force means "press
on the object"). It leaves contact only when it senses no touch (``|f_e| <= contact_off_force_n``)
and no force is demanded. The two thresholds form a hysteresis band, and in free space the
set-point of a force task is the face itself, so leaving contact at zero demanded force does not
bring the finger back into contact.

**Units of M, B, K** (docs/guide/interpretations.md): the paper prints bare numbers. Three
named readings convert them to the joint-space gains the law uses (``h = H(theta1e)``, the
fingertip's path length per radian at the object, m/rad):

* ``"contact-normal"`` (default, and :meth:`ImpedanceGains.paper`): an impedance along the
  contact normal in SI (kg, N s/m, N/m), ``M_j = M h^2``, ``B_j = B h^2``, ``K_j = K h^2``.
  Free space: zeta = 1 and omega_n = 95 rad/s; against 10 kN/m: omega_n = 100 rad/s,
  zeta = 0.95. This is the reading that reproduces "near real time" force tracking with a
  well-damped response.
* ``"joint-n-mm"``: joint-space gains with torques in N mm (kg mm^2, N mm s/rad, N mm/rad), i.e.
  ``1e-3`` times the numbers in SI. Same free-space response; in contact zeta is about 0.2.
* ``"joint-si"``: the literal reading, joint space in SI (kg m^2, N m s/rad, N m/rad). Force
  tracking then has a pole near ``h^2 k_e / B``, about 1/s, and takes seconds.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np

from bionic_reflex._jit import step_jit
from bionic_reflex._validation import Range, check_field_ranges, non_negative, param, positive
from bionic_reflex.control.base import Measurement
from bionic_reflex.control.layout import LAW_ID, Layout, Slot
from bionic_reflex.model.constraints import ReducedFinger
from bionic_reflex.model.contact import ContactFace
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.finger_kernels import reduced_terms_1dof

GainUnits = Literal["contact-normal", "joint-n-mm", "joint-si"]
GAIN_UNITS: tuple[str, ...] = typing.get_args(GainUnits)

# The packed parameter vector passed to compiled code.
# (lengths, masses, coms, inertias, basis, offset, direction): the controller's model, as the
# compiled step takes it.
ModelArrays = tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray
]

IMPEDANCE_PARAMS = Layout(
    Slot("m", unit="kg m^2", doc="joint-space desired inertia M_j"),
    Slot("b", unit="N m s/rad", doc="joint-space desired damping B_j"),
    Slot("k", unit="N m/rad", doc="joint-space desired stiffness K_j (free space)"),
    Slot("f_on", unit="N", doc="touch threshold that enters contact"),
    Slot("f_off", unit="N", doc="release threshold that leaves contact"),
    Slot("tau_max", unit="N m", doc="actuator torque limit"),
    Slot("act_gain", doc="L^T r, the actuation vector on the coupled finger"),
    Slot("theta_e", unit="rad", doc="object angle theta1e"),
)
_M, _B, _K, _F_ON, _F_OFF, _TAU_MAX, _ACT_GAIN, _THETA_E = IMPEDANCE_PARAMS.offsets(
    *IMPEDANCE_PARAMS.names
)
N_IMPEDANCE_PARAMS = IMPEDANCE_PARAMS.size
# The grip controller's view: the law's id after the paper's parameters (0: paper, 1: robust).
PAPER_IMPEDANCE_PARAMS = IMPEDANCE_PARAMS.extend(LAW_ID)


@dataclass(frozen=True)
class ImpedanceGains:
    """Target impedance of the paper, in the units named by ``gain_units``.

    Parameters
    ----------
    desired_inertia : float
        ``M`` (> 0): kg along the normal, kg mm^2 or kg m^2 (see ``gain_units``).
    desired_damping : float
        ``B`` (>= 0): N s/m, N mm s/rad or N m s/rad.
    desired_stiffness : float
        ``K`` (>= 0, free space only): N/m, N mm/rad or N m/rad.
    gain_units : {"contact-normal", "joint-n-mm", "joint-si"}
        How to read the three numbers (module docstring).
    contact_on_force_n : float
        Touch-detection threshold (N) that enters the contact phase.
    contact_off_force_n : float
        Release threshold (N) that leaves it; must not exceed ``contact_on_force_n``.
    """

    desired_inertia: float = param(1.0, range=Range(0.0, 1e6, low_open=True))
    desired_damping: float = param(190.0, range=Range(0.0, 1e8))
    desired_stiffness: float = param(9025.0, range=Range(0.0, 1e10))
    gain_units: GainUnits = "contact-normal"
    contact_on_force_n: float = param(0.02, range=Range(0.0, 1e3, low_open=True))
    contact_off_force_n: float = param(0.01, range=Range(0.0, 1e3))

    def __post_init__(self) -> None:
        positive("desired_inertia", self.desired_inertia)
        non_negative("desired_damping", self.desired_damping)
        non_negative("desired_stiffness", self.desired_stiffness)
        if self.gain_units not in GAIN_UNITS:
            raise ValueError(f"gain_units must be one of {GAIN_UNITS}, got {self.gain_units!r}")
        on = positive("contact_on_force_n", self.contact_on_force_n)
        off = non_negative("contact_off_force_n", self.contact_off_force_n)
        if off > on:
            raise ValueError(
                f"contact_off_force_n ({off!r}) must not exceed contact_on_force_n ({on!r})"
            )
        check_field_ranges(self)

    @classmethod
    def paper(cls) -> ImpedanceGains:
        """The paper's gains (Sec. IV-A: M = 1, B = 190, K = 9025) in the reading we justify.

        ``gain_units = "contact-normal"``; see the module docstring for why.
        """
        return cls()  # the defaults are the paper's

    def joint_space(self, lever_arm_m_per_rad: float) -> tuple[float, float, float]:
        """Joint-space gains ``(M_j, B_j, K_j)`` in kg m^2, N m s/rad, N m/rad.

        Parameters
        ----------
        lever_arm_m_per_rad : float
            ``h``, the fingertip's path length per radian along the contact normal (m/rad); used
            by the ``"contact-normal"`` reading only.
        """
        if self.gain_units == "contact-normal":
            scale = positive("lever_arm_m_per_rad", lever_arm_m_per_rad) ** 2
        elif self.gain_units == "joint-n-mm":
            scale = 1e-3
        else:
            scale = 1.0
        return (
            self.desired_inertia * scale,
            self.desired_damping * scale,
            self.desired_stiffness * scale,
        )

    def natural_frequency_rad_s(self) -> float:
        """Free-space natural frequency ``sqrt(K/M)`` (rad/s); the same in every reading."""
        return float(np.sqrt(self.desired_stiffness / self.desired_inertia))

    def damping_ratio(self) -> float:
        """Free-space damping ratio ``B / (2 sqrt(K M))``; the same in every reading."""
        return float(
            self.desired_damping / (2.0 * np.sqrt(self.desired_stiffness * self.desired_inertia))
        )


@step_jit
def impedance_step(
    params: FloatArray, lengths: FloatArray, masses: FloatArray, coms: FloatArray,
    inertias: FloatArray, basis: FloatArray, offset: FloatArray, direction: FloatArray,
    theta: float, dtheta: float, force: float, setpoint: float, desired_force: float,
    in_contact: bool,
) -> tuple[float, bool]:  # fmt: skip
    """One period of the two-phase force-tracking impedance law (compiled).

    Returns ``(tau_a, in_contact)``: the actuator torque (N m) and the phase after the switch.
    """
    dp, slope, _, _, jx, jy = reduced_terms_1dof(
        lengths, masses, coms, inertias, basis, offset, theta
    )
    tau_a, in_contact = impedance_law(
        params, dp, slope, jx * direction[0] + jy * direction[1],
        theta, dtheta, force, setpoint, desired_force, in_contact,
    )  # fmt: skip
    return tau_a, in_contact


@step_jit
def actuator_torque(params: FloatArray, tau_reduced: float) -> float:
    """The actuator torque ``tau_a`` (N m) that gives the reduced torque ``tau_reduced`` (N m).

    ``tau_reduced / r_1`` through the actuation gain, clipped at the torque limit; the robust
    laws' packed parameters start with these slots too.
    """
    tau_a: float = tau_reduced / params[_ACT_GAIN]
    limit: float = params[_TAU_MAX]
    if tau_a > limit:
        return limit
    if tau_a < -limit:
        return -limit
    return tau_a


@step_jit
def impedance_law(
    params: FloatArray, dp: float, slope: float, h: float, theta: float, dtheta: float,
    force: float, setpoint: float, desired_force: float, in_contact: bool,
) -> tuple[float, bool]:  # fmt: skip
    """:func:`impedance_step` given the model's terms at ``theta``.

    ``dp``, ``slope`` and ``h`` are ``D'`` (kg m^2), ``dD'/dtheta`` (kg m^2/rad) and the lever
    arm ``H = (J L)^T p`` (m/rad) of the controller's model
    (:func:`~bionic_reflex.model.finger_kernels.reduced_terms_1dof`).
    """
    if in_contact:
        if force <= params[_F_OFF] and desired_force < params[_F_ON]:
            in_contact = False
    elif force >= params[_F_ON] or desired_force >= params[_F_ON]:
        in_contact = True
    tau_c = h * force
    if in_contact:
        stiffness = 0.0
        reference = params[_THETA_E]
        tau_d = h * desired_force
    else:
        stiffness = params[_K]
        reference = setpoint
        tau_d = 0.0
    u = (-params[_B] * dtheta + stiffness * (reference - theta) + tau_d - tau_c) / params[_M]
    tau_reduced = dp * u + 0.5 * slope * dtheta * dtheta + tau_c
    return actuator_torque(params, tau_reduced), in_contact


# The law's part of the grip controller's packed state.
IMPEDANCE_STATE = Layout(Slot("in_contact", doc="phase flag: 1 contact (K = 0), 0 free space"))


class ImpedanceState(NamedTuple):
    """State of :class:`ForceTrackingImpedance`: the phase (True: contact, K = 0)."""

    in_contact: bool = False


@dataclass(frozen=True)
class ForceTrackingImpedance:
    """Two-phase force-tracking impedance controller of a finger with one independent joint.

    Parameters
    ----------
    reduced : ReducedFinger
        The controller's model of the finger (it cancels ``D'`` and ``C'``).
    face : ContactFace
        The expected object face; its normal is the force direction ``p`` of Eq. (9). The
        controller knows where the object is, not how stiff it is.
    object_angle_rad : float
        ``theta1e``, where the fingertip meets the face (rad).
    gains : ImpedanceGains
    actuation_vector : tuple of float
        ``r`` of ``tau = r tau_a`` (Eq. (8)).
    torque_limit_n_m : float
        Saturation of ``|tau_a|`` (N m); ``inf`` for none.
    """

    reduced: ReducedFinger
    face: ContactFace
    object_angle_rad: float
    gains: ImpedanceGains
    actuation_vector: tuple[float, ...]
    torque_limit_n_m: float = float("inf")
    if TYPE_CHECKING:  # derived in __post_init__; declared for the type checker only
        _packed: FloatArray = field(init=False)
        _model: ModelArrays = field(init=False)
        _lever_arm: float = field(init=False)

    def __post_init__(self) -> None:
        if not self.torque_limit_n_m > 0.0:
            raise ValueError(f"torque_limit_n_m must be > 0, got {self.torque_limit_n_m!r}")
        if self.reduced.constraints.n_independent != 1:
            raise ValueError(
                "the impedance controller needs constraints that leave one independent "
                f"coordinate, got {self.reduced.constraints.n_independent}"
            )
        act_gain = float(self.reduced.actuation_gain(self.actuation_vector)[0])
        if abs(act_gain) < 1e-12:
            raise ValueError(
                f"actuation_vector {tuple(self.actuation_vector)!r} does not drive the coupled "
                "finger (L^T r = 0)"
            )
        lever = float(self.reduced.contact_gain([self.object_angle_rad], self.face.normal)[0])
        m_j, b_j, k_j = self.gains.joint_space(abs(lever))
        packed = np.array(
            IMPEDANCE_PARAMS.pack(
                {
                    "m": m_j, "b": b_j, "k": k_j, "f_on": self.gains.contact_on_force_n,
                    "f_off": self.gains.contact_off_force_n, "tau_max": self.torque_limit_n_m,
                    "act_gain": act_gain, "theta_e": self.object_angle_rad,
                }
            )
        )  # fmt: skip
        lengths, masses, coms, inertias = self.reduced.finger.params.arrays()
        c = self.reduced.constraints
        model = (
            lengths,
            masses,
            coms,
            inertias,
            np.ascontiguousarray(c.basis[:, 0]),
            np.ascontiguousarray(c.particular),
            np.array(self.face.normal, dtype=float),
        )
        object.__setattr__(self, "_packed", packed)
        object.__setattr__(self, "_model", model)
        object.__setattr__(self, "_lever_arm", lever)

    @property
    def lever_arm_m_per_rad(self) -> float:
        """``h = H(theta1e)`` (m/rad), the scale of the ``contact-normal`` gain reading."""
        return self._lever_arm

    @property
    def joint_space_gains(self) -> tuple[float, float, float]:
        """``(M_j, B_j, K_j)`` in kg m^2, N m s/rad, N m/rad."""
        return (float(self._packed[_M]), float(self._packed[_B]), float(self._packed[_K]))

    def packed(self) -> np.ndarray:
        """Parameter vector for compiled code (a copy)."""
        return self._packed.copy()

    def model_arrays(self) -> ModelArrays:
        """(lengths, masses, coms, inertias, basis, offset, direction) for compiled code."""
        return self._model

    def init(self, in_contact: bool = False) -> ImpedanceState:
        """Initial state: free space unless told otherwise."""
        return ImpedanceState(bool(in_contact))

    def step(
        self,
        state: ImpedanceState,
        measurement: Measurement,
        setpoint_rad: float,
        desired_force_n: float,
    ) -> tuple[float, ImpedanceState]:
        """One control period; returns the actuator torque ``tau_a`` (N m) and the next state."""
        tau_a, in_contact = impedance_step(
            self._packed,
            *self._model,
            float(measurement.theta1_rad),
            float(measurement.theta1_rate_rad_s),
            float(measurement.contact_force_n),
            float(setpoint_rad),
            float(desired_force_n),
            bool(state.in_contact),
        )
        return float(tau_a), ImpedanceState(bool(in_contact))

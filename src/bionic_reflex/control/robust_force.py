"""A force loop for a real hand: contact feed-forward, integral action and a reference filter.

The paper's contact law (:mod:`bionic_reflex.control.impedance`) cancels the measured contact
torque with a gain of ``1 - D'/M_j`` and closes the force error through ``D'/M_j`` (1/270): slow
at 1 kHz, and a near-unity positive feedback of a late, noisy force (docs/robust-laws.md).

This law does not feed the measured force back at high gain. In the contact phase

    r   = critically damped second-order filter of f_d   (natural frequency w_r),
    z  <- clip(z + lambda T dz(r - f_f), +-z_max)          (integral of the force error),
    tau' = h_e (r + z) - B_d theta_dot + C' theta_dot,

with ``h_e = H(theta1e)`` the lever arm at the object angle (not at the late, quantised
measured angle: that is a late position feedback of ``H' f``), ``f_f``
the measured force through a first-order low-pass and ``dz`` a dead zone. Why each piece:

* **Contact feed-forward** ``h r``: at rest the reduced model gives ``tau' = H f_e`` whatever
  the contact stiffness ``k_e``, so the feed-forward alone puts the force on the reference at
  every stiffness; the force then follows ``r`` with the contact's own dynamics (a resonance
  ``sqrt(H^2 k_e / D')`` of 143-452 Hz for 3-30 kN/m, far above the reference's bandwidth).
* **Integral action** at ``lambda``: removes what the feed-forward does not know (joint
  friction, a model error in ``H``); its rate follows from the loop's phase margin
  (:func:`~bionic_reflex.control.robust_force_gains.integral_rate_for_phase_margin`).
* **Reference filter**: a force step through the feed-forward excites the undamped contact
  resonance at full amplitude. A critically damped filter at ``w_r`` attenuates the step's
  content at the resonance ``w_c`` by ``(w_r / w_c)^2`` (0.7 % for 12 Hz against 143 Hz) and
  settles (2 %) in ``5.83 / w_r``. Feeding the integrator ``r - f_f`` rather than ``f_d - f_f``
  keeps it from winding up while the reference moves.
* **No rate damping** by default (``B_d = 0``): behind the preset's 50 Hz motor and 1 ms
  rate channel, rate feedback reaches the contact resonance (83-829 Hz over 1-100 kN/m) so
  late that it is negative damping at some stiffness whatever its sign or filter; with
  frictionless joints it drove the force to hundreds of newtons. The gains and why
  (:mod:`bionic_reflex.control.robust_force_gains`, docs/guide/stability.md).
* **Dead zone** on the error fed to the integrator (set it a few times the filtered force
  noise): stops the integrator's random walk on noise and its hunting against stiction.

**Free space** is the paper's position law (its gains) aimed at the set-point through a
critically damped filter, plus the integral of the position error, but without the paper's
cancellation of the measured contact torque: fed back 2 ms late, that near-unity positive
feedback of the force pumps energy into a contact the finger grazes before the touch is
sensed. The phase switch is the paper's.

**The approach.** In the contact phase before the touch (entered because a force is demanded,
the measured force still below the touch threshold ``f_on``), the position reference closes on
the object's face at the rate ``w_a`` of the gap, but never slower, and never faster near the
face, than ``v = max(f_d / 2, f_on) / sqrt(k_max D')``: the speed whose kinetic energy in the
hardest contact of the design range becomes a force of half the demand, so that the impact
stays below 1.5 times the demanded force; once the reference is past the face the law also
presses with the touch threshold's torque ``h_e f_on`` while the finger is all but still
(below half that speed), so that a finger resting on the face
below the threshold (held by stiction) reaches it. The touch (``f >= f_on``) starts the force
law from the measured force. The state carries ``r``, ``r_dot``, ``z`` and ``f_f`` (the position
reference, its rate and integral in free space and in the approach, with ``model_reference`` at
:data:`APPROACHING`); leaving contact resets them. A grasp that starts in contact (``primed``
false) starts with ``r = f_d``.

**The settled touch** (``touch_press_ramp_s`` ``T_p > 0``; docs/guide/stability.md): a rebound
from the face (the finger moving away at more than half the approach speed, the reference near
the face) stops the reference; the free-space law holds the finger there with
:data:`HOLD_DAMPING` of its rate damping for ``HOLD_RAMPS T_p``, then a press ``h_e p`` is
added whose ``p`` ramps to ``max(f_d, f_on)`` over ``T_p``, not rising while the finger moves
toward the face faster than half the approach speed. The touch is the force through the law's
low-pass at ``f_on``, and the force law starts from the force the torque presses with then
(bumpless). The state carries the stopped reference and ``p`` (negative in the hold), with
``model_reference`` at :data:`SETTLING`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from bionic_reflex._jit import step_jit
from bionic_reflex.control.base import Measurement
from bionic_reflex.control.impedance import ForceTrackingImpedance, ModelArrays, impedance_law
from bionic_reflex.control.robust_force_gains import (
    IMPEDANCE_LAWS,
    LAW_INDEX,
    ROBUST_FORCE_PARAMS,
    RobustForceGains,
    integral_rate_for_phase_margin,
    loop_lag_s,
)
from bionic_reflex.control.robust_force_state import (
    ROBUST_FORCE_STATE,
    ROBUST_FORCE_STATE_FIELDS,
    RobustForceState,
)
from bionic_reflex.control.robust_force_terms import (
    _DT,
    _DZ_POS,
    _F_ON,
    _H_E,
    _K_TOUCH,
    _KI_POS,
    _P11,
    _P12,
    _P21,
    _P22,
    _PB1,
    _PB2,
    _T_PRESS,
    _THETA_E,
    APPROACHING,
    approach_reference,
    contact_law,
    dead_zone,
    position_torque,
)
from bionic_reflex.control.robust_touch import (
    HOLD_DAMPING,
    HOLD_RAMPS,
    LATE_TIME_CONSTANTS,
    SETTLING,
    settled_touch,
)
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.finger_kernels import reduced_terms_1dof

__all__ = [
    "APPROACHING",
    "HOLD_DAMPING",
    "HOLD_RAMPS",
    "IMPEDANCE_LAWS",
    "LATE_TIME_CONSTANTS",
    "LAW_INDEX",
    "ROBUST_FORCE_PARAMS",
    "ROBUST_FORCE_STATE",
    "ROBUST_FORCE_STATE_FIELDS",
    "SETTLING",
    "RobustForceControl",
    "RobustForceGains",
    "RobustForceState",
    "dead_zone",
    "integral_rate_for_phase_margin",
    "loop_lag_s",
    "robust_force_law",
    "robust_force_step",
]


@step_jit
def robust_force_step(
    params: FloatArray, lengths: FloatArray, masses: FloatArray, coms: FloatArray,
    inertias: FloatArray, basis: FloatArray, offset: FloatArray, direction: FloatArray,
    theta: float, dtheta: float, force: float, setpoint: float, desired_force: float,
    in_contact: bool, reference: float, reference_rate: float, integral: float,
    filtered_force: float, model_reference: float, primed: bool,
) -> tuple[float, bool, float, float, float, float, float, bool]:  # fmt: skip
    """One period of the robust force law (compiled).

    Returns ``(tau_a, in_contact, reference, reference_rate, integral, filtered_force,
    model_reference, primed)``: the actuator torque (N m), the phase, and the next state
    (N, N/s, N, N, N, flag) in contact;
    in free space ``reference``, ``reference_rate`` and ``integral`` are the filtered position
    set-point (rad), its rate (rad/s) and the position integral (N m).
    """
    dp, slope, _, _, jx, jy = reduced_terms_1dof(
        lengths, masses, coms, inertias, basis, offset, theta
    )
    tau_a, in_contact, r, r_dot, z, f_f, r_m, primed = robust_force_law(
        params, dp, slope, jx * direction[0] + jy * direction[1],
        theta, dtheta, force, setpoint, desired_force, in_contact,
        reference, reference_rate, integral, filtered_force, model_reference, primed,
    )  # fmt: skip
    return tau_a, in_contact, r, r_dot, z, f_f, r_m, primed


@step_jit
def robust_force_law(
    params: FloatArray, dp: float, slope: float, h: float, theta: float, dtheta: float,
    force: float, setpoint: float, desired_force: float, in_contact: bool, reference: float,
    reference_rate: float, integral: float, filtered_force: float, model_reference: float,
    primed: bool,
) -> tuple[float, bool, float, float, float, float, float, bool]:  # fmt: skip
    """:func:`robust_force_step` given the model's terms at ``theta``.

    ``dp``, ``slope`` and ``h``: ``D'``, ``dD'/dtheta`` and the lever arm ``H``, as for
    :func:`~bionic_reflex.control.impedance.impedance_law`.
    """
    # In free space and in the approach, (reference, reference_rate, integral) are the position
    # reference (rad, rad/s) and the position integral (N m); they restart from theta on
    # leaving the force law.
    approaching = in_contact and primed and model_reference == APPROACHING
    settling = in_contact and primed and model_reference == SETTLING
    position = reference
    position_rate = reference_rate
    position_integral = integral
    if not primed or (in_contact and not approaching and not settling):
        position = theta
        position_rate = 0.0
        position_integral = 0.0
    # The paper's law switches the phase (its torque is not used).
    _, now_in_contact = impedance_law(
        params, dp, slope, h, theta, dtheta, force, setpoint, desired_force, in_contact
    )
    dt = params[_DT]
    # The approach speed: its kinetic energy in the hardest contact designed for is half the
    # demanded force (at least f_on), so that the impact stays below 1.5 times the demand. The
    # position integral (against joint friction) runs only while the reference is that slow,
    # so it does not wind up on the position loop's lag behind a moving reference.
    impact = 0.5 * desired_force
    if impact < params[_F_ON]:
        impact = params[_F_ON]
    speed = impact / math.sqrt(params[_K_TOUCH] * dp)
    if not now_in_contact:
        next_position = (
            params[_P11] * position + params[_P12] * position_rate + params[_PB1] * setpoint
        )
        position_rate = (
            params[_P21] * position + params[_P22] * position_rate + params[_PB2] * setpoint
        )
        if abs(position_rate) <= speed:
            error = dead_zone(next_position - theta, params[_DZ_POS])
            position_integral += params[_KI_POS] * dt * error
        tau_a = position_torque(
            params, dp, slope, theta, dtheta, next_position, 0.0, position_integral, 1.0
        )
        return tau_a, False, next_position, position_rate, position_integral, force, 0.0, True
    if not primed:
        # A grasp that starts in contact starts settled at the demanded force.
        reference = desired_force
        reference_rate = 0.0
        integral = 0.0
        filtered_force = force
        model_reference = force
    elif params[_T_PRESS] > 0.0 and (not in_contact or approaching or settling):
        tau_a, contact, r0, r1, z, f_f, r_m, ready = settled_touch(
            params, dp, slope, h, theta, dtheta, force, desired_force, position, position_rate,
            position_integral, filtered_force, settling, speed,
        )  # fmt: skip
        return tau_a, contact, r0, r1, z, f_f, r_m, ready
    elif not in_contact or approaching:
        if force < params[_F_ON]:
            # Not touching yet: close on the face at the rate w_a of the gap, never faster than
            # the speed that the hardest contact turns into f_on, and at that speed past it.
            sign = 1.0 if h >= 0.0 else -1.0
            next_position, rate, position_integral = approach_reference(
                params, sign, speed, theta, position, position_integral
            )
            press = 0.0
            if sign * (next_position - params[_THETA_E]) > 0.0 and abs(dtheta) < 0.5 * speed:
                # The reference is past the face and the finger all but still: it is on the
                # face or nearly, held by stiction below the touch threshold; press with the
                # threshold's torque.
                press = params[_H_E] * params[_F_ON]
            tau_a = position_torque(
                params, dp, slope, theta, dtheta, next_position, rate,
                position_integral + press, 1.0,
            )  # fmt: skip
            return tau_a, True, next_position, rate, position_integral, force, APPROACHING, True
        # The touch: the reference starts from the force the finger presses with now.
        reference = force
        reference_rate = 0.0
        integral = 0.0
        filtered_force = force
        model_reference = reference
    tau_a, contact, r0, r1, z, f_f, r_m, ready = contact_law(
        params, dtheta, slope, force, desired_force, reference, reference_rate, integral,
        filtered_force, model_reference,
    )  # fmt: skip
    return tau_a, contact, r0, r1, z, f_f, r_m, ready


@dataclass(frozen=True)
class RobustForceControl:
    """The paper's free-space law and phase switch, with the robust contact law.

    Parameters
    ----------
    paper : ForceTrackingImpedance
        The paper's controller: its model of the finger, the face, ``theta1e``, the free-space
        gains, the switch thresholds, the actuation and the torque limit.
    gains : RobustForceGains
    control_period_s : float
        Period of ``step`` (s); the reference filter and the integrator are discretised on it.
    """

    paper: ForceTrackingImpedance
    gains: RobustForceGains
    control_period_s: float
    if TYPE_CHECKING:  # derived in __post_init__; declared for the type checker only
        _packed: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        packed = np.concatenate(
            [
                self.paper.packed(),
                [1.0],
                self.gains.packed(self.control_period_s, self.paper.lever_arm_m_per_rad),
            ]
        )
        object.__setattr__(self, "_packed", packed)

    @property
    def lever_arm_m_per_rad(self) -> float:
        """``h = H(theta1e)`` (m/rad)."""
        return self.paper.lever_arm_m_per_rad

    @property
    def joint_space_gains(self) -> tuple[float, float, float]:
        """The free-space ``(M_j, B_j, K_j)`` in kg m^2, N m s/rad, N m/rad (the paper's)."""
        return self.paper.joint_space_gains

    def packed(self) -> np.ndarray:
        """Parameters for compiled code (a copy): the paper's, the law's id (1), the law's own."""
        return self._packed.copy()

    def model_arrays(self) -> ModelArrays:
        """(lengths, masses, coms, inertias, basis, offset, direction) for compiled code."""
        return self.paper.model_arrays()

    def init(self, in_contact: bool = False) -> RobustForceState:
        """Initial state: free space unless told otherwise, unprimed."""
        return RobustForceState(in_contact=bool(in_contact))

    def step(
        self,
        state: RobustForceState,
        measurement: Measurement,
        setpoint_rad: float,
        desired_force_n: float,
    ) -> tuple[float, RobustForceState]:
        """One control period; returns the actuator torque ``tau_a`` (N m) and the next state."""
        tau_a, in_contact, r, r_dot, z, f_f, r_m, primed = robust_force_step(
            self._packed,
            *self.model_arrays(),
            float(measurement.theta1_rad),
            float(measurement.theta1_rate_rad_s),
            float(measurement.contact_force_n),
            float(setpoint_rad),
            float(desired_force_n),
            bool(state.in_contact),
            float(state.reference_force_n),
            float(state.reference_rate_n_s),
            float(state.integral_n),
            float(state.filtered_force_n),
            float(state.model_reference_n),
            bool(state.primed),
        )
        return float(tau_a), RobustForceState(
            bool(in_contact),
            float(r),
            float(r_dot),
            float(z),
            float(f_f),
            float(r_m),
            bool(primed),
        )

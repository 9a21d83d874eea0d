"""A force loop for a real hand: contact feed-forward, integral action and a reference filter.

The paper's contact law (:mod:`bionic_reflex.control.impedance`) cancels the measured contact
torque ``tau_c = H f_e`` with a gain of ``1 - D'/M_j`` (0.996 for the paper's gains) and closes
the force error through ``D'/M_j``, 1/270. Sampled at ``T``, the cancellation lags the contact
spring by half a period, which acts as a damping of about ``H^2 k_e T / (2 D')`` and makes the
loop slow at 1 kHz (637 ms of 2 % settling); against a delayed, noisy force sensor the
near-unity positive feedback of ``tau_c`` is worse still. Any torque the controller's model
does not know (joint friction) is amplified by ``M_j/(D' H)``, about 1 700 N per N m.

This law does not feed the measured force back at high gain. In the contact phase

    r   = critically damped second-order filter of f_d   (natural frequency w_r),
    z  <- clip(z + lambda T dz(r - f_f), +-z_max)          (integral of the force error),
    tau' = h(theta) (r + z) - B_d theta_dot + C' theta_dot,

with ``h(theta) = H(theta)`` the lever arm at the measured angle (gain scheduling), ``f_f``
the measured force through a first-order low-pass and ``dz`` a dead zone. Why each piece:

* **Contact feed-forward** ``h r``: at rest the reduced model gives ``tau' = H f_e`` whatever
  the contact stiffness ``k_e``, so the feed-forward alone puts the force on the reference at
  every stiffness; the force then follows ``r`` with the contact's own dynamics (a resonance
  ``sqrt(H^2 k_e / D')`` of 143-452 Hz for 3-30 kN/m, far above the reference's bandwidth).
* **Integral action** at ``lambda``: removes what the feed-forward does not know (joint
  friction, a model error in ``H``, a tendon drag). With ``z`` as the only feedback of the
  force, the quasi-static loop is ``z_{k+1} = z_k - lambda T (z_{k-d} + disturbance)``: a
  first-order pole at ``1 - lambda T`` that does not depend on ``k_e``, and stays well inside the
  unit circle for a delay of ``d`` periods while ``lambda T d`` is small (0.12 for
  ``lambda = 40/s``, 3 ms).
* **Reference filter**: a force step through the feed-forward excites the undamped contact
  resonance at full amplitude. A critically damped filter at ``w_r`` attenuates the step's
  content at the resonance ``w_c`` by ``(w_r / w_c)^2`` (0.7 % for 12 Hz against 143 Hz) and
  settles (2 %) in ``5.83 / w_r``. Feeding the integrator ``r - f_f`` rather than ``f_d - f_f``
  keeps it from winding up while the reference moves.
* **Rate damping** ``B_d``: damps the contact resonance when the motor is fast enough to act on
  it. Sampled at 1 kHz with an ideal motor, ``B_d = 0.03`` N m s/rad places the slowest closed-loop
  pole at ``|z| <= 0.90`` over 3-30 kN/m. Behind a 100 Hz motor no rate feedback damps a 143-452 Hz
  resonance (the lag turns it into negative damping): set ``B_d = 0`` there and let the joint's
  friction dissipate the ringing the reference filter leaves.
* **Dead zone** on the error fed to the integrator (set it a few times the filtered force
  noise): stops the integrator's random walk on noise and its hunting against stiction.

The free-space phase and the phase switch are the paper's law, unchanged (its position loop is
well damped at 1 kHz). The state carries ``r``, ``r_dot``, ``z`` and ``f_f``; leaving contact
resets them. A grasp that starts in contact (``primed`` false) starts with ``r = f_d``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit

from bionic_reflex._validation import (
    OPEN_RATE,
    Range,
    check_field_ranges,
    non_negative,
    param,
    positive,
)
from bionic_reflex.control.base import Measurement
from bionic_reflex.control.impedance import (
    PAPER_IMPEDANCE_PARAMS,
    ForceTrackingImpedance,
    ModelArrays,
    impedance_law,
)
from bionic_reflex.control.layout import Layout, Slot
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.finger_kernels import reduced_terms_1dof

# The packed parameters: the paper's impedance parameters (free space and the phase switch),
# then the law's id, then this law's parameters.
ROBUST_FORCE_PARAMS = PAPER_IMPEDANCE_PARAMS.extend(
    Slot("lambda", unit="1/s", doc="integral rate"),
    Slot("b_d", unit="N m s/rad", doc="rate damping"),
    Slot("dz", unit="N", doc="dead zone of the force integrator"),
    Slot("z_max", unit="N", doc="bound of the force integral"),
    Slot("beta", doc="force low-pass factor per period"),
    Slot("a11", doc="reference filter A[0][0]"),
    Slot("a12", unit="s", doc="reference filter A[0][1]"),
    Slot("a21", unit="1/s", doc="reference filter A[1][0]"),
    Slot("a22", doc="reference filter A[1][1]"),
    Slot("b1", doc="reference filter b[0]"),
    Slot("b2", unit="1/s", doc="reference filter b[1]"),
    Slot("dt", unit="s", doc="control period"),
    Slot("ki_pos", unit="N m/(rad s)", doc="free-space position integral gain"),
    Slot("dz_pos", unit="rad", doc="dead zone of the position integrator"),
    Slot("f_comp", unit="N m", doc="friction compensation"),
    Slot("f_comp_rate", unit="N/s", doc="reference rate of half the compensation"),
    Slot("gamma", doc="reference lag factor per period"),
    Slot("p11", doc="position filter A[0][0]"),
    Slot("p12", unit="s", doc="position filter A[0][1]"),
    Slot("p21", unit="1/s", doc="position filter A[1][0]"),
    Slot("p22", doc="position filter A[1][1]"),
    Slot("pb1", doc="position filter b[0]"),
    Slot("pb2", unit="1/s", doc="position filter b[1]"),
)
LAW_INDEX = ROBUST_FORCE_PARAMS.offset("law")
_ACT_GAIN, _TAU_MAX = ROBUST_FORCE_PARAMS.offsets("act_gain", "tau_max")
(
    _LAMBDA, _B_D, _DZ, _Z_MAX, _BETA, _A11, _A12, _A21, _A22, _B1, _B2, _DT, _KI_POS, _DZ_POS,
    _F_COMP, _F_COMP_RATE, _GAMMA, _P11, _P12, _P21, _P22, _PB1, _PB2,
) = ROBUST_FORCE_PARAMS.offsets(*ROBUST_FORCE_PARAMS.names[LAW_INDEX + 1 :])  # fmt: skip
IMPEDANCE_LAWS: tuple[str, ...] = ("paper", "robust")


@dataclass(frozen=True)
class RobustForceGains:
    """Gains of the contact phase of :class:`RobustForceControl` (module docstring).

    Parameters
    ----------
    integral_rate_per_s : float
        ``lambda`` (1/s), > 0: the integral action's rate; the force error decays as
        ``exp(-lambda t)``.
    rate_damping_n_m_s_per_rad : float
        ``B_d`` (N m s/rad), >= 0: joint-rate damping of the contact resonance.
    reference_filter_hz : float
        Natural frequency of the critically damped reference filter (Hz), > 0; ``inf`` passes
        ``f_d`` unfiltered.
    force_filter_hz : float
        Cut-off of the first-order low-pass on the measured force fed to the integrator (Hz),
        > 0; ``inf`` for none.
    integral_dead_zone_n : float
        Force errors smaller than this (N) are not integrated, >= 0.
    integral_limit_n : float
        Bound of ``|z|`` (N), > 0 (anti-windup).
    position_integral_gain_n_m_per_rad_s : float
        ``K_ip`` (N m/(rad s)), >= 0: integral action on the free-space position error, added to
        the paper's free-space torque, so that joint friction does not stall the finger short
        of its set-point; 0 for the paper's free-space law unchanged.
    position_dead_zone_rad : float
        Position errors smaller than this (rad) are not integrated, >= 0 (an encoder step).
    friction_compensation_n_m : float
        ``F_c`` (N m), >= 0: the joint's Coulomb friction reflected to ``theta1`` as the
        controller knows it, fed forward in the direction the reference force moves,
        ``F_c r_dot / (|r_dot| + friction_compensation_rate_n_s)``; 0 for none.
    friction_compensation_rate_n_s : float
        The reference rate (N/s), > 0, at which half of ``F_c`` is fed forward.
    reference_lag_s : float
        ``L`` (s), >= 0: the loop's lag from the reference to the filtered force measurement as
        the controller knows it (motor lag + sensor delay and filters + ``force_filter_hz``).
        The integrator compares the measurement with the reference through a first-order lag
        of ``L``, so it does not wind up on the loop's own lag while the reference moves.
    position_filter_hz : float
        Natural frequency (Hz), > 0, of the critically damped filter of the free-space
        set-point, so that the finger reaches the object slowly enough not to bounce off it;
        ``inf`` passes the set-point as the paper does.
    """

    integral_rate_per_s: float = param(60.0, range=Range(0.0, 1e4, low_open=True))
    rate_damping_n_m_s_per_rad: float = param(0.01, range=Range(0.0, 1e3))
    reference_filter_hz: float = param(15.0, range=OPEN_RATE)
    force_filter_hz: float = param(50.0, range=OPEN_RATE)
    integral_dead_zone_n: float = param(0.0, range=Range(0.0, 1e3))
    integral_limit_n: float = param(2.0, range=Range(0.0, 1e3, low_open=True))
    position_integral_gain_n_m_per_rad_s: float = param(6.0, range=Range(0.0, 1e4))
    position_dead_zone_rad: float = param(0.0, range=Range(0.0, math.pi))
    friction_compensation_n_m: float = param(0.0, range=Range(0.0, 10.0))
    friction_compensation_rate_n_s: float = param(1.0, range=Range(0.0, 1e6, low_open=True))
    reference_lag_s: float = param(0.006, range=Range(0.0, 1.0))
    position_filter_hz: float = param(3.0, range=OPEN_RATE)

    def __post_init__(self) -> None:
        positive("integral_rate_per_s", self.integral_rate_per_s)
        non_negative("rate_damping_n_m_s_per_rad", self.rate_damping_n_m_s_per_rad)
        for name in ("reference_filter_hz", "force_filter_hz", "position_filter_hz"):
            value = getattr(self, name)
            if not (value > 0.0 and not math.isnan(value)):
                raise ValueError(f"{name} must be > 0 (inf for none), got {value!r}")
        non_negative("integral_dead_zone_n", self.integral_dead_zone_n)
        positive("integral_limit_n", self.integral_limit_n)
        non_negative(
            "position_integral_gain_n_m_per_rad_s", self.position_integral_gain_n_m_per_rad_s
        )
        non_negative("position_dead_zone_rad", self.position_dead_zone_rad)
        non_negative("friction_compensation_n_m", self.friction_compensation_n_m)
        positive("friction_compensation_rate_n_s", self.friction_compensation_rate_n_s)
        non_negative("reference_lag_s", self.reference_lag_s)
        check_field_ranges(self)

    def packed(self, control_period_s: float) -> np.ndarray:
        """The law's block of the packed parameters (after the law's id), for compiled code.

        The reference filter is discretised exactly (zero-order hold of ``f_d``): with
        ``w = 2 pi reference_filter_hz`` and ``e = exp(-w T)``,
        ``[r, r_dot] <- e [[1 + w T, T], [-w^2 T, 1 - w T]] [r, r_dot]``
        ``+ [1 - e (1 + w T), w^2 T e] f_d``.
        """
        dt = positive("control_period_s", control_period_s)
        reference = _critically_damped(self.reference_filter_hz, dt)
        position = _critically_damped(self.position_filter_hz, dt)
        beta = (
            1.0
            if math.isinf(self.force_filter_hz)
            else -math.expm1(-2.0 * math.pi * self.force_filter_hz * dt)
        )
        values = {
            "lambda": self.integral_rate_per_s,
            "b_d": self.rate_damping_n_m_s_per_rad,
            "dz": self.integral_dead_zone_n,
            "z_max": self.integral_limit_n,
            "beta": beta,
            **dict(zip(("a11", "a12", "a21", "a22", "b1", "b2"), reference, strict=True)),
            "dt": dt,
            "ki_pos": self.position_integral_gain_n_m_per_rad_s,
            "dz_pos": self.position_dead_zone_rad,
            "f_comp": self.friction_compensation_n_m,
            "f_comp_rate": self.friction_compensation_rate_n_s,
            "gamma": (
                -math.expm1(-dt / self.reference_lag_s) if self.reference_lag_s > 0.0 else 1.0
            ),
            **dict(zip(("p11", "p12", "p21", "p22", "pb1", "pb2"), position, strict=True)),
        }
        own = ROBUST_FORCE_PARAMS.pack(values)
        return np.array(own[LAW_INDEX + 1 :])


def _critically_damped(natural_hz: float, dt: float) -> tuple[float, ...]:
    """Exact zero-order-hold discretisation of a critically damped filter at ``natural_hz``.

    Returns ``(a11, a12, a21, a22, b1, b2)`` of ``[y, y'] <- A [y, y'] + b u``; ``inf`` gives
    ``y = u``.
    """
    if math.isinf(natural_hz):
        return 0.0, 0.0, 0.0, 0.0, 1.0, 0.0
    w = 2.0 * math.pi * natural_hz
    e = math.exp(-w * dt)
    return (
        e * (1.0 + w * dt), e * dt, -e * w * w * dt, e * (1.0 - w * dt),
        1.0 - e * (1.0 + w * dt), w * w * dt * e,
    )  # fmt: skip


@njit(cache=True, inline="always")
def dead_zone(error: float, width: float) -> float:
    """``error`` with the band ``[-width, width]`` taken out: 0 inside, shifted toward 0 outside.

    Keeps the integrators from winding on noise and on the stiction band (units of ``error``).
    """
    if error > width:
        return error - width
    if error < -width:
        return error + width
    return 0.0


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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
    # Free space: the paper's law, aimed at the set-point through the position filter, plus
    # the integral of the position error (N m). Its (r, r_dot, integral) are the position
    # reference (rad, rad/s) and that integral; they restart from theta on leaving contact.
    position = reference
    position_rate = reference_rate
    position_integral = integral
    if in_contact or not primed:
        position = theta
        position_rate = 0.0
        position_integral = 0.0
    next_position = params[_P11] * position + params[_P12] * position_rate + params[_PB1] * setpoint
    position_rate = params[_P21] * position + params[_P22] * position_rate + params[_PB2] * setpoint
    # The paper's law switches the phase and gives the free-space torque.
    tau_a, now_in_contact = impedance_law(
        params, dp, slope, h, theta, dtheta, force, next_position, desired_force, in_contact
    )
    if not now_in_contact:
        error = dead_zone(next_position - theta, params[_DZ_POS])
        position_integral += params[_KI_POS] * params[_DT] * error
        tau_a += position_integral / params[_ACT_GAIN]
        limit = params[_TAU_MAX]
        if tau_a > limit:
            tau_a = limit
        elif tau_a < -limit:
            tau_a = -limit
        return tau_a, False, next_position, position_rate, position_integral, force, 0.0, True
    if not primed:
        # A grasp that starts in contact starts settled at the demanded force.
        reference = desired_force
        reference_rate = 0.0
        integral = 0.0
        filtered_force = force
        model_reference = force
    elif not in_contact:
        # Entering contact: the reference starts from the force the finger presses with now.
        reference = force if force > 0.0 else 0.0
        reference_rate = 0.0
        integral = 0.0
        filtered_force = force
        model_reference = reference
    r = params[_A11] * reference + params[_A12] * reference_rate + params[_B1] * desired_force
    r_dot = params[_A21] * reference + params[_A22] * reference_rate + params[_B2] * desired_force
    filtered_force += params[_BETA] * (force - filtered_force)
    model_reference += params[_GAMMA] * (r - model_reference)
    error = dead_zone(model_reference - filtered_force, params[_DZ])
    integral += params[_LAMBDA] * params[_DT] * error
    limit_z = params[_Z_MAX]
    if integral > limit_z:
        integral = limit_z
    elif integral < -limit_z:
        integral = -limit_z
    friction = params[_F_COMP] * r_dot / (abs(r_dot) + params[_F_COMP_RATE])
    tau_reduced = (
        h * (r + integral) + friction - params[_B_D] * dtheta + 0.5 * slope * dtheta * dtheta
    )
    tau_a = tau_reduced / params[_ACT_GAIN]
    limit = params[_TAU_MAX]
    if tau_a > limit:
        tau_a = limit
    elif tau_a < -limit:
        tau_a = -limit
    return tau_a, True, r, r_dot, integral, filtered_force, model_reference, True


# The law's part of the grip controller's packed state (beyond the phase), by field of
# RobustForceState.
ROBUST_FORCE_STATE = Layout(
    Slot("r_ref", unit="N", doc="filtered reference r (rad in free space)"),
    Slot("r_ref_rate", unit="N/s", doc="its rate r_dot (rad/s in free space)"),
    Slot("r_int", unit="N", doc="integral z (N m in free space)"),
    Slot("r_ff", unit="N", doc="low-passed measured force f_f"),
    Slot("r_rm", unit="N", doc="reference through the loop's lag"),
    Slot("r_primed", doc="flag: 0 until the first sample"),
)
ROBUST_FORCE_STATE_FIELDS = {
    "r_ref": "reference_force_n",
    "r_ref_rate": "reference_rate_n_s",
    "r_int": "integral_n",
    "r_ff": "filtered_force_n",
    "r_rm": "model_reference_n",
    "r_primed": "primed",
}


class RobustForceState(NamedTuple):
    """State of :class:`RobustForceControl`.

    Attributes
    ----------
    in_contact : bool
        Phase (True: contact).
    reference_force_n : float
        Filtered reference ``r`` (N); in free space the filtered position set-point (rad).
    reference_rate_n_s : float
        Its rate ``r_dot`` (N/s; rad/s in free space).
    integral_n : float
        Integral action: ``z`` (N) in contact; in free space the position integral (N m).
    filtered_force_n : float
        Low-passed measured force ``f_f`` (N).
    model_reference_n : float
        The reference through the loop's lag ``L``, the integrator's target (N).
    primed : bool
        False until the first sample.
    """

    in_contact: bool = False
    reference_force_n: float = 0.0
    reference_rate_n_s: float = 0.0
    integral_n: float = 0.0
    filtered_force_n: float = 0.0
    model_reference_n: float = 0.0
    primed: bool = False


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
            [self.paper.packed(), [1.0], self.gains.packed(self.control_period_s)]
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

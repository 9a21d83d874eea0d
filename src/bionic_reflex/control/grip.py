"""The grip controller: the bionic reflex feeding the force-tracking impedance law (paper Fig. 2).

One object drives any plant: ``init()`` gives the state, ``step(state, measurement)`` gives the
actuator command and the next state once per control period. Its references, the position
set-point and (without the reflex) the desired force, are schedules in time.

**Sensor faults.** A measurement that is not finite (NaN, inf) or lies outside the ranges of
:class:`MeasurementLimits` is rejected: the step returns the last safe command (the command of
the last accepted measurement; zero torque and force before the first), leaves the impedance
phase and the reflex estimate as they were, raises the fault flag of the state and restarts the
reflex's velocity derivative (the next accepted sample primes it again, since a difference across
a gap is not a derivative over one period). The next accepted measurement clears the flag. No
measurement, however wrong, makes the command NaN or infinite. A fault also closes the robust
reflex's slip window, committing its running estimate if that was in use (so a sample lost
mid-slip does not lower the grip), and refills its force history from the next accepted
sample.

**Laws by name.** The force loop is the paper's impedance law
(:class:`~bionic_reflex.control.impedance.ForceTrackingImpedance`) or the robust force law
(:class:`~bionic_reflex.control.robust_force.RobustForceControl`); the reflex is the paper's
(:class:`~bionic_reflex.control.reflex.BionicReflex`) or the robust one
(:class:`~bionic_reflex.control.robust_reflex.RobustReflex`). Each packed parameter vector
carries its law's id after the paper's parameters (0: paper, 1: robust), and the packed state
has room for every law (and records which laws it holds), so one compiled step serves every
combination; with the paper's laws it runs exactly the paper's arithmetic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from bionic_reflex._validation import Range, check_field_ranges, param, positive
from bionic_reflex.control.base import Measurement
from bionic_reflex.control.impedance import (
    N_IMPEDANCE_PARAMS,
    ForceTrackingImpedance,
    ImpedanceState,
    impedance_law,
)
from bionic_reflex.control.reflex import (
    N_REFLEX_PARAMS,
    REFLEX_GRASP_TIME,
    BionicReflex,
    ReflexParams,
    ReflexState,
    reflex_step,
)
from bionic_reflex.control.robust_force import (
    RobustForceControl,
    RobustForceState,
    robust_force_law,
)
from bionic_reflex.control.robust_reflex import (
    HISTORY_LENGTH,
    RobustReflex,
    RobustReflexState,
    robust_reflex_step,
)
from bionic_reflex.model.finger_kernels import reduced_terms_1dof
from bionic_reflex.model.schedule import Schedule, schedule_value

# Layout of the packed state that compiled code updates in place.
_IN_CONTACT, _A_HAT, _V_PREV, _U_FILT, _F_FILT, _PRIMED = range(6)
# Fault handling: the flag (1: the last measurement was rejected) and the last safe command.
_FAULT, _TAU_SAFE, _FD_SAFE, _SP_SAFE = range(6, 10)
# Which laws the state holds (0: paper, 1: robust), for unpacking; the kernels do not read them.
_IMP_LAW, _REFLEX_LAW = range(10, 12)
# The robust force law's state, then the robust reflex's (its estimate in use is at _A_HAT).
_R_REF, _R_REF_RATE, _R_INT, _R_FF, _R_RM, _R_PRIMED = range(12, 18)
(
    _X_COMMIT, _X_CONFIRMED, _X_WINDOW, _X_SF, _X_ST, _X_VS, _X_VP, _X_FP, _X_POS, _X_SUM,
    _X_PRIMED,
) = range(18, 29)  # fmt: skip
_X_HISTORY = 29
N_STATE = _X_HISTORY + HISTORY_LENGTH
# Where each packed parameter vector carries its law's id (0: paper, 1: robust).
IMPEDANCE_LAW_INDEX = N_IMPEDANCE_PARAMS
REFLEX_LAW_INDEX = N_REFLEX_PARAMS
STATE_IN_CONTACT = _IN_CONTACT
STATE_A_HAT = _A_HAT
STATE_FAULT = _FAULT
# Layout of the packed measurement limits.
_ANGLE_LIM, _RATE_LIM, _FORCE_MIN, _FORCE_MAX, _SLIP_LIM = range(5)
# Without a reflex the state still carries a reflex part, unused (it reads m_hat = 1 kg).
_NO_REFLEX = ReflexState(a_hat_per_kg=-1.0)


@dataclass(frozen=True)
class MeasurementLimits:
    """Ranges of plausible measurements; a reading outside them is a sensor fault.

    Parameters
    ----------
    angle_limit_rad : float
        Largest ``|theta1|`` (rad) a finger joint can reach (> 0).
    rate_limit_rad_s : float
        Largest ``|theta1_dot|`` (rad/s) (> 0).
    force_min_n, force_max_n : float
        Range of the contact-force reading (N); slightly negative readings (sensor noise around
        zero) are plausible, so the default lower bound is -1 N.
    slip_velocity_limit_m_s : float
        Largest ``|v|`` of the slip sensor (m/s) (> 0).
    """

    angle_limit_rad: float = param(math.pi, range=Range(0.0, 2.0 * math.pi, low_open=True))
    rate_limit_rad_s: float = param(1.0e3, range=Range(0.0, 1e5, low_open=True))
    force_min_n: float = param(-1.0, range=Range(-1e4, 1e4))  # and below force_max_n
    force_max_n: float = param(1.0e3, range=Range(0.0, 1e4, low_open=True))
    slip_velocity_limit_m_s: float = param(10.0, range=Range(0.0, 100.0, low_open=True))

    def __post_init__(self) -> None:
        for name in ("angle_limit_rad", "rate_limit_rad_s", "slip_velocity_limit_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        lo, hi = self.force_min_n, self.force_max_n
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(
                f"force_min_n ({lo!r}) and force_max_n ({hi!r}) must be finite with "
                "force_min_n < force_max_n"
            )
        check_field_ranges(self)

    def packed(self) -> np.ndarray:
        """Parameter vector for compiled code."""
        return np.array(
            [
                self.angle_limit_rad,
                self.rate_limit_rad_s,
                self.force_min_n,
                self.force_max_n,
                self.slip_velocity_limit_m_s,
            ]
        )


class GripCommand(NamedTuple):
    """Output of one control period.

    Attributes
    ----------
    actuator_torque_n_m : float
        ``tau_a`` (N m); the joint torques are ``r tau_a``.
    desired_force_n : float
        Grip force demanded at this period (N).
    setpoint_rad : float
        Free-space position set-point at this period (rad).
    """

    actuator_torque_n_m: float
    desired_force_n: float
    setpoint_rad: float


# The safe command before any measurement has been accepted: no torque, no force.
_NO_COMMAND = GripCommand(0.0, 0.0, 0.0)


class GripState(NamedTuple):
    """Explicit state of :class:`GripController`: the states of its two parts and of its faults.

    Attributes
    ----------
    impedance : ImpedanceState or RobustForceState
        Phase (and memory) of the force law.
    reflex : ReflexState or RobustReflexState
        Estimate and memory of the reflex (kept, unused, when the reflex is off).
    fault : bool
        True if the last measurement was rejected (non-finite or out of range).
    safe_command : GripCommand
        The command of the last accepted measurement, held while measurements are rejected.
    """

    impedance: ImpedanceState | RobustForceState
    reflex: ReflexState | RobustReflexState
    fault: bool = False
    safe_command: GripCommand = _NO_COMMAND

    @property
    def in_contact(self) -> bool:
        """Phase of the impedance law (True: contact, K = 0)."""
        return self.impedance.in_contact

    @property
    def a_hat_per_kg(self) -> float:
        """Reflex estimate ``a_hat = -1/m_hat`` (1/kg)."""
        return self.reflex.a_hat_per_kg

    @property
    def mass_over_mu_estimate_kg(self) -> float:
        """``m_hat = -1/a_hat`` (kg)."""
        return self.reflex.mass_over_mu_estimate_kg


@njit(cache=True, inline="always")
def measurement_ok(limits, t, theta, dtheta, force, velocity):
    """True if every measurement is finite and within its range (compiled).

    NaN fails every comparison, and the limits are finite, so NaN and inf are rejected too.
    """
    return (
        np.isfinite(t)
        and abs(theta) <= limits[_ANGLE_LIM]
        and abs(dtheta) <= limits[_RATE_LIM]
        and force >= limits[_FORCE_MIN]
        and force <= limits[_FORCE_MAX]
        and abs(velocity) <= limits[_SLIP_LIM]
    )


@njit(cache=True, inline="always")
def grip_step(
    imp, reflex, use_reflex, lengths, masses, coms, inertias, basis, offset, direction,
    sp_times, sp_values, fd_times, fd_values, limits, state, t, theta, dtheta, force, velocity,
):  # fmt: skip
    """One control period of the grip controller (compiled); updates ``state`` in place.

    Returns ``(tau_a, f_d, setpoint)`` in N m, N and rad. A rejected measurement returns the last
    safe command and raises the fault flag (module docstring).
    """
    # The controller's model at the measured angle (NaN for a NaN reading, then unused).
    dp, slope, _, _, jx, jy = reduced_terms_1dof(
        lengths, masses, coms, inertias, basis, offset, theta
    )
    tau_a, f_d, setpoint = grip_law(
        imp, reflex, use_reflex, sp_times, sp_values, fd_times, fd_values, limits, state,
        t, theta, dtheta, force, velocity, dp, slope, jx * direction[0] + jy * direction[1],
    )  # fmt: skip
    return tau_a, f_d, setpoint


@njit(cache=True, inline="always")
def grip_law(
    imp, reflex, use_reflex, sp_times, sp_values, fd_times, fd_values, limits, state,
    t, theta, dtheta, force, velocity, dp, slope, h,
):  # fmt: skip
    """:func:`grip_step` given the controller model's terms at ``theta``.

    ``dp``, ``slope`` and ``h`` are ``D'`` (kg m^2), ``dD'/dtheta`` (kg m^2/rad) and the lever
    arm ``H`` (m/rad) of the controller's model at the measured angle
    (:func:`~bionic_reflex.control.impedance.impedance_law`). A loop that already has them, for
    the same model at the same angle, passes them instead of computing them again.
    """
    if not measurement_ok(limits, t, theta, dtheta, force, velocity):
        state[_FAULT] = 1.0
        state[_PRIMED] = 0.0
        if state[_X_WINDOW] > 0.5 and -1.0 / state[_A_HAT] > state[_X_COMMIT]:
            # The window's running estimate was in use (long enough, above the committed one):
            # commit it as the window's end would, so a slip the sensor stops showing for a
            # sample does not drop the grip back to the lower committed estimate.
            state[_X_COMMIT] = -1.0 / state[_A_HAT]
            state[_X_CONFIRMED] = 1.0
        state[_X_WINDOW] = 0.0
        state[_X_PRIMED] = 0.0
        return state[_TAU_SAFE], state[_FD_SAFE], state[_SP_SAFE]
    state[_FAULT] = 0.0
    setpoint = schedule_value(sp_times, sp_values, t)
    if use_reflex and reflex[REFLEX_LAW_INDEX] > 0.5:
        f_d, m_used, m_c, confirmed, window, s_f, s_t, v_s, v_p, f_p, pos, h_sum, primed_x = (
            robust_reflex_step(
                reflex, state, _X_HISTORY, -1.0 / state[_A_HAT], state[_X_COMMIT],
                state[_X_CONFIRMED] > 0.5, state[_X_WINDOW] > 0.5, state[_X_SF], state[_X_ST],
                state[_X_VS], state[_X_VP], state[_X_FP], state[_X_POS], state[_X_SUM],
                state[_X_PRIMED] > 0.5, velocity, force,
            )
        )  # fmt: skip
        state[_A_HAT] = -1.0 / m_used
        state[_X_COMMIT] = m_c
        state[_X_CONFIRMED] = 1.0 if confirmed else 0.0
        state[_X_WINDOW] = 1.0 if window else 0.0
        state[_X_SF] = s_f
        state[_X_ST] = s_t
        state[_X_VS] = v_s
        state[_X_VP] = v_p
        state[_X_FP] = f_p
        state[_X_POS] = pos
        state[_X_SUM] = h_sum
        state[_X_PRIMED] = 1.0 if primed_x else 0.0
    elif use_reflex:
        f_d, a_hat, v_prev, u_f, f_f, primed = reflex_step(
            reflex, state[_A_HAT], state[_V_PREV], state[_U_FILT], state[_F_FILT],
            state[_PRIMED] > 0.5, velocity, force,
        )  # fmt: skip
        state[_A_HAT] = a_hat
        state[_V_PREV] = v_prev
        state[_U_FILT] = u_f
        state[_F_FILT] = f_f
        state[_PRIMED] = 1.0 if primed else 0.0
    else:
        f_d = schedule_value(fd_times, fd_values, t)
    if use_reflex and t < reflex[REFLEX_GRASP_TIME]:
        f_d = 0.0  # before the grasp command the finger closes under position control
    if imp[IMPEDANCE_LAW_INDEX] > 0.5:
        tau_a, in_contact, r, r_dot, z, f_ff, r_m, primed_f = robust_force_law(
            imp, dp, slope, h, theta, dtheta, force, setpoint, f_d, state[_IN_CONTACT] > 0.5,
            state[_R_REF], state[_R_REF_RATE], state[_R_INT], state[_R_FF], state[_R_RM],
            state[_R_PRIMED] > 0.5,
        )  # fmt: skip
        state[_R_REF] = r
        state[_R_REF_RATE] = r_dot
        state[_R_INT] = z
        state[_R_FF] = f_ff
        state[_R_RM] = r_m
        state[_R_PRIMED] = 1.0 if primed_f else 0.0
    else:
        tau_a, in_contact = impedance_law(
            imp, dp, slope, h, theta, dtheta, force, setpoint, f_d, state[_IN_CONTACT] > 0.5
        )
    state[_IN_CONTACT] = 1.0 if in_contact else 0.0
    state[_TAU_SAFE] = tau_a
    state[_FD_SAFE] = f_d
    state[_SP_SAFE] = setpoint
    return tau_a, f_d, setpoint


@dataclass(frozen=True)
class GripController:
    """Bionic reflex + two-phase force-tracking impedance control (paper Fig. 2).

    Parameters
    ----------
    impedance : ForceTrackingImpedance or RobustForceControl
        The force law: the paper's or the robust one.
    setpoint_rad : Schedule
        Free-space set-point of ``theta1`` (rad).
    desired_force_n : Schedule
        Desired grip force (N), used when ``reflex`` is None.
    reflex : BionicReflex, RobustReflex or None
        When given, it sets the desired force.
    control_period_s : float
        Period of ``step`` (s); must equal the reflex's.
    limits : MeasurementLimits
        Ranges outside which a measurement is a fault (module docstring).
    """

    impedance: ForceTrackingImpedance | RobustForceControl
    setpoint_rad: Schedule
    desired_force_n: Schedule
    reflex: BionicReflex | RobustReflex | None
    control_period_s: float
    limits: MeasurementLimits = MeasurementLimits()

    def __post_init__(self) -> None:
        positive("control_period_s", self.control_period_s)
        if self.reflex is not None and self.reflex.control_period_s != self.control_period_s:
            raise ValueError(
                f"reflex.control_period_s ({self.reflex.control_period_s!r}) differs from "
                f"control_period_s ({self.control_period_s!r})"
            )
        if self.reflex is None:
            reflex_packed = np.append(ReflexParams().packed(self.control_period_s), 0.0)
        elif isinstance(self.reflex, RobustReflex):
            reflex_packed = self.reflex.packed()
        else:
            reflex_packed = np.append(self.reflex.packed(), 0.0)
        if isinstance(self.impedance, RobustForceControl):
            imp_packed = self.impedance.packed()
        else:
            imp_packed = np.append(self.impedance.packed(), 0.0)
        sp_t, sp_v = self.setpoint_rad.arrays()
        fd_t, fd_v = self.desired_force_n.arrays()
        args = (
            imp_packed,
            reflex_packed,
            self.reflex is not None,
            *self.impedance.model_arrays(),
            sp_t,
            sp_v,
            fd_t,
            fd_v,
            self.limits.packed(),
        )
        object.__setattr__(self, "_kernel_args", args)

    def kernel_args(self) -> tuple:
        """The fixed leading arguments of :func:`grip_step`, for compiled loops."""
        return self._kernel_args

    def init(self, in_contact: bool = False) -> GripState:
        """Initial state: the given impedance phase and the reflex's initial estimate."""
        reflex = self.reflex.init() if self.reflex is not None else _NO_REFLEX
        return GripState(self.impedance.init(in_contact), reflex)

    @staticmethod
    def packed_state(state: GripState) -> np.ndarray:
        """The state as the float vector compiled code updates in place."""
        out = np.zeros(N_STATE)
        imp = state.impedance
        out[_IN_CONTACT] = float(imp.in_contact)
        if isinstance(imp, RobustForceState):
            out[_IMP_LAW] = 1.0
            out[_R_REF : _R_PRIMED + 1] = imp[1:]
        rx = state.reflex
        out[_A_HAT] = rx.a_hat_per_kg
        if isinstance(rx, RobustReflexState):
            out[_REFLEX_LAW] = 1.0
            out[_X_COMMIT : _X_FP + 1] = rx[1:9]
            out[_X_HISTORY:] = rx.force_history_n
            out[_X_POS] = rx.force_history_position
            out[_X_SUM] = rx.force_history_sum_n
            out[_X_PRIMED] = float(rx.primed)
        else:
            out[_V_PREV : _PRIMED + 1] = rx[1:]
        out[_FAULT] = float(state.fault)
        out[_TAU_SAFE : _SP_SAFE + 1] = state.safe_command
        return out

    @staticmethod
    def unpack_state(packed: np.ndarray) -> GripState:
        """Inverse of :meth:`packed_state`."""
        in_contact = bool(packed[_IN_CONTACT] > 0.5)
        imp: ImpedanceState | RobustForceState = ImpedanceState(in_contact)
        if packed[_IMP_LAW] > 0.5:
            imp = RobustForceState(
                in_contact,
                float(packed[_R_REF]),
                float(packed[_R_REF_RATE]),
                float(packed[_R_INT]),
                float(packed[_R_FF]),
                float(packed[_R_RM]),
                bool(packed[_R_PRIMED] > 0.5),
            )
        reflex: ReflexState | RobustReflexState = ReflexState(
            a_hat_per_kg=float(packed[_A_HAT]),
            previous_velocity_m_s=float(packed[_V_PREV]),
            filtered_slip_accel_m_s2=float(packed[_U_FILT]),
            filtered_force_n=float(packed[_F_FILT]),
            primed=bool(packed[_PRIMED] > 0.5),
        )
        if packed[_REFLEX_LAW] > 0.5:
            reflex = RobustReflexState(
                a_hat_per_kg=float(packed[_A_HAT]),
                committed_estimate_kg=float(packed[_X_COMMIT]),
                confirmed=bool(packed[_X_CONFIRMED] > 0.5),
                in_window=bool(packed[_X_WINDOW] > 0.5),
                force_integral_n_s=float(packed[_X_SF]),
                window_time_s=float(packed[_X_ST]),
                start_velocity_m_s=float(packed[_X_VS]),
                previous_velocity_m_s=float(packed[_X_VP]),
                previous_force_n=float(packed[_X_FP]),
                force_history_n=tuple(float(v) for v in packed[_X_HISTORY:]),
                force_history_position=float(packed[_X_POS]),
                force_history_sum_n=float(packed[_X_SUM]),
                primed=bool(packed[_X_PRIMED] > 0.5),
            )
        return GripState(
            imp,
            reflex,
            fault=bool(packed[_FAULT] > 0.5),
            safe_command=GripCommand(
                float(packed[_TAU_SAFE]), float(packed[_FD_SAFE]), float(packed[_SP_SAFE])
            ),
        )

    def step(self, state: GripState, measurement: Measurement) -> tuple[GripCommand, GripState]:
        """One control period: read ``measurement``, return the command and the next state."""
        packed = self.packed_state(state)
        tau_a, f_d, setpoint = grip_step(
            *self._kernel_args,
            packed,
            float(measurement.time_s),
            float(measurement.theta1_rad),
            float(measurement.theta1_rate_rad_s),
            float(measurement.contact_force_n),
            float(measurement.slip_velocity_m_s),
        )
        return GripCommand(float(tau_a), float(f_d), float(setpoint)), self.unpack_state(packed)

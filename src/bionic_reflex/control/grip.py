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
(:class:`~bionic_reflex.control.robust_reflex.RobustReflex`) or the one that follows the load
(:class:`~bionic_reflex.control.load_reflex.LoadReflex`). Each packed parameter vector carries
its law's id after the paper's parameters (0: paper, 1: robust, 2: load), and the packed state
has room for every law (and records which laws it holds), so one compiled step serves every
combination; with the paper's laws it runs exactly the paper's arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from bionic_reflex._jit import step_jit
from bionic_reflex._validation import positive
from bionic_reflex.control.base import Measurement
from bionic_reflex.control.grasp_reflex import robust_reflex_on_state
from bionic_reflex.control.grip_state import (
    GRIP_STATE,
    LIMITS,
    N_STATE,
    GripCommand,
    GripState,
    MeasurementLimits,
    pack_state,
    unpack_state,
)
from bionic_reflex.control.impedance import (
    PAPER_IMPEDANCE_PARAMS,
    ForceTrackingImpedance,
    impedance_law,
)
from bionic_reflex.control.layout import Layout
from bionic_reflex.control.load_reflex import (
    LOAD_REFLEX_PARAMS,
    LOAD_REFLEX_STATE,
    LoadReflex,
    load_reflex_step,
)
from bionic_reflex.control.reflex import (
    PAPER_REFLEX_PARAMS,
    BionicReflex,
    ReflexParams,
    ReflexState,
    reflex_step,
)
from bionic_reflex.control.robust_force import (
    ROBUST_FORCE_PARAMS,
    ROBUST_FORCE_STATE,
    RobustForceControl,
    robust_force_law,
)
from bionic_reflex.control.robust_reflex import ROBUST_REFLEX_PARAMS, RobustReflex
from bionic_reflex.control.robust_reflex_state import ROBUST_REFLEX_STATE
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.finger_kernels import reduced_terms_1dof
from bionic_reflex.model.schedule import Schedule, schedule_value

__all__ = [
    "GRIP_STATE",
    "LIMITS",
    "N_STATE",
    "GripCommand",
    "GripController",
    "GripState",
    "MeasurementLimits",
    "grip_law",
    "grip_step",
    "measurement_ok",
]

# Offsets into the packed state (GRIP_STATE) and parameters, as compile-time constants.
_IN_CONTACT, _A_HAT, _V_PREV, _U_FILT, _F_FILT, _PRIMED = GRIP_STATE.offsets(
    "in_contact", "a_hat", "v_prev", "u_filt", "f_filt", "primed"
)
_FAULT, _TAU_SAFE, _FD_SAFE, _SP_SAFE = GRIP_STATE.offsets(
    "fault", "tau_safe", "fd_safe", "sp_safe"
)
_R_REF, _R_REF_RATE, _R_INT, _R_FF, _R_RM, _R_PRIMED = GRIP_STATE.offsets(*ROBUST_FORCE_STATE.names)
(
    _X_COMMIT, _X_CONFIRMED, _X_WINDOW, _X_SF, _X_ST, _X_VS, _X_VP, _X_FP, _X_POS, _X_SUM,
    _X_PRIMED, _X_HISTORY,
) = GRIP_STATE.offsets(*ROBUST_REFLEX_STATE.names)  # fmt: skip
# The first slot of the load law's part of the state.
_L_BASE = GRIP_STATE.offset(LOAD_REFLEX_STATE.names[0])
# Where each packed parameter vector carries its law's id (0: paper, 1: robust, 2: load).
IMPEDANCE_LAW_INDEX = PAPER_IMPEDANCE_PARAMS.offset("law")
REFLEX_LAW_INDEX = PAPER_REFLEX_PARAMS.offset("law")
REFLEX_GRASP_TIME = PAPER_REFLEX_PARAMS.offset("t_grasp")
STATE_IN_CONTACT = _IN_CONTACT
STATE_A_HAT = _A_HAT
STATE_FAULT = _FAULT
_ANGLE_LIM, _RATE_LIM, _FORCE_MIN, _FORCE_MAX, _SLIP_LIM = LIMITS.offsets(*LIMITS.names)
# Without a reflex the state still carries a reflex part, unused (it reads m_hat = 1 kg).
_NO_REFLEX = ReflexState(a_hat_per_kg=-1.0)
# grip_step's fixed leading arguments: imp, reflex, use_reflex, the model (lengths .. direction),
# the two schedules (times, values) and the limits.
GripKernelArgs = tuple[
    FloatArray, FloatArray, bool, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
]  # fmt: skip


@step_jit
def measurement_ok(
    limits: FloatArray, t: float, theta: float, dtheta: float, force: float, velocity: float,
    shear: float,
) -> bool:  # fmt: skip
    """True if every measurement is finite and within its range (compiled).

    NaN fails every comparison, and the limits are finite, so NaN and inf are rejected too. The
    tangential force is bounded by the contact force's largest reading.
    """
    ok: bool = (
        np.isfinite(t)
        and abs(theta) <= limits[_ANGLE_LIM]
        and abs(dtheta) <= limits[_RATE_LIM]
        and force >= limits[_FORCE_MIN]
        and force <= limits[_FORCE_MAX]
        and abs(velocity) <= limits[_SLIP_LIM]
        and abs(shear) <= limits[_FORCE_MAX]
    )
    return ok


@step_jit
def grip_step(
    imp: FloatArray, reflex: FloatArray, use_reflex: bool, lengths: FloatArray,
    masses: FloatArray, coms: FloatArray, inertias: FloatArray, basis: FloatArray,
    offset: FloatArray, direction: FloatArray, sp_times: FloatArray, sp_values: FloatArray,
    fd_times: FloatArray, fd_values: FloatArray, limits: FloatArray, state: FloatArray,
    t: float, theta: float, dtheta: float, force: float, velocity: float, shear: float,
) -> tuple[float, float, float]:  # fmt: skip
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
        t, theta, dtheta, force, velocity, shear, dp, slope, jx * direction[0] + jy * direction[1],
    )  # fmt: skip
    return tau_a, f_d, setpoint


@step_jit
def grip_law(
    imp: FloatArray, reflex: FloatArray, use_reflex: bool, sp_times: FloatArray,
    sp_values: FloatArray, fd_times: FloatArray, fd_values: FloatArray, limits: FloatArray,
    state: FloatArray, t: float, theta: float, dtheta: float, force: float, velocity: float,
    shear: float, dp: float, slope: float, h: float,
) -> tuple[float, float, float]:  # fmt: skip
    """:func:`grip_step` given the controller model's terms at ``theta``.

    ``dp``, ``slope`` and ``h`` are ``D'`` (kg m^2), ``dD'/dtheta`` (kg m^2/rad) and the lever
    arm ``H`` (m/rad) of the controller's model at the measured angle
    (:func:`~bionic_reflex.control.impedance.impedance_law`). A loop that already has them, for
    the same model at the same angle, passes them instead of computing them again.
    """
    if not measurement_ok(limits, t, theta, dtheta, force, velocity, shear):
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
    if use_reflex and reflex[REFLEX_LAW_INDEX] > 1.5:
        f_d, m_load = load_reflex_step(reflex, state, _L_BASE, velocity, force, shear)
        state[_A_HAT] = -1.0 / m_load
    elif use_reflex and reflex[REFLEX_LAW_INDEX] > 0.5:
        f_d = robust_reflex_on_state(reflex, state, velocity, force)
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
    reflex : BionicReflex, RobustReflex, LoadReflex or None
        When given, it sets the desired force.
    control_period_s : float
        Period of ``step`` (s); must equal the reflex's.
    limits : MeasurementLimits
        Ranges outside which a measurement is a fault (module docstring).
    """

    impedance: ForceTrackingImpedance | RobustForceControl
    setpoint_rad: Schedule
    desired_force_n: Schedule
    reflex: BionicReflex | RobustReflex | LoadReflex | None
    control_period_s: float
    limits: MeasurementLimits = MeasurementLimits()  # noqa: RUF009 (frozen)
    if TYPE_CHECKING:  # derived in __post_init__; declared for the type checker only
        _kernel_args: GripKernelArgs = field(init=False)

    def __post_init__(self) -> None:
        positive("control_period_s", self.control_period_s)
        if self.reflex is not None and self.reflex.control_period_s != self.control_period_s:
            raise ValueError(
                f"reflex.control_period_s ({self.reflex.control_period_s!r}) differs from "
                f"control_period_s ({self.control_period_s!r})"
            )
        if self.reflex is None:
            reflex_packed = np.append(ReflexParams().packed(self.control_period_s), 0.0)
        elif isinstance(self.reflex, (RobustReflex, LoadReflex)):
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

    def kernel_args(self) -> tuple[Any, ...]:
        """The fixed leading arguments of :func:`grip_step`, for compiled loops.

        Typed loosely on purpose: callers take the values by position, as arrays or the flag
        (:data:`GripKernelArgs` is the exact type).
        """
        return self._kernel_args

    def init(self, in_contact: bool = False) -> GripState:
        """Initial state: the given impedance phase and the reflex's initial estimate."""
        reflex = self.reflex.init() if self.reflex is not None else _NO_REFLEX
        return GripState(self.impedance.init(in_contact), reflex)

    @staticmethod
    def packed_state(state: GripState) -> np.ndarray:
        """The state as the float vector compiled code updates in place (:data:`GRIP_STATE`)."""
        return pack_state(state)

    @staticmethod
    def unpack_state(packed: np.ndarray) -> GripState:
        """Inverse of :meth:`packed_state`."""
        return unpack_state(packed)

    def kernel_layouts(self) -> dict[str, Layout]:
        """The layout of each packed vector, by :func:`grip_step`'s parameter name.

        The parameter vectors among :meth:`kernel_args` (``imp``, ``reflex``, ``limits``) and
        the state (``state``).
        """
        imp = (
            ROBUST_FORCE_PARAMS
            if isinstance(self.impedance, RobustForceControl)
            else (PAPER_IMPEDANCE_PARAMS)
        )
        reflex = PAPER_REFLEX_PARAMS
        if isinstance(self.reflex, RobustReflex):
            reflex = ROBUST_REFLEX_PARAMS
        elif isinstance(self.reflex, LoadReflex):
            reflex = LOAD_REFLEX_PARAMS
        return {"imp": imp, "reflex": reflex, "limits": LIMITS, "state": GRIP_STATE}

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
            float(measurement.tangential_force_n),
        )
        return GripCommand(float(tau_a), float(f_d), float(setpoint)), self.unpack_state(packed)

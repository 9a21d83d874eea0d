"""Closed-loop simulation of the grasp plant under a grip controller.

The controller runs at its own period ``T``; the plant is integrated with the classical
fourth-order Runge-Kutta method at ``T / integration_substeps`` with the actuator torque held
(zero-order hold) over the period. The object's stick-slip is advanced after each integration
step with the normal force taken linear over the step
(:func:`~bionic_reflex.model.friction.object_step`).

The whole loop is compiled (numba) and calls the same compiled controller step as
:meth:`bionic_reflex.control.GripController.step`, so one implementation of the equations
serves every use. When the controller's model is the plant's and it reads the angle exactly, the
loop calls that step's :func:`~bionic_reflex.control.grip.grip_law` with the model terms the
integrator computed at the same angle, which the step would compute again (the same numbers).
"""

from __future__ import annotations

import functools
import inspect
import math
import threading
import types
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from bionic_reflex._validation import finite, positive
from bionic_reflex.conditions.sensors import CHANNELS, SensorModel, sense
from bionic_reflex.control.grip import (
    STATE_A_HAT,
    STATE_IN_CONTACT,
    GripController,
    grip_law,
    grip_step,
)
from bionic_reflex.model.contact import spring_normal_force
from bionic_reflex.model.finger_kernels import reduced_terms_1dof
from bionic_reflex.model.friction import object_step
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.model.schedule import schedule_value
from bionic_reflex.sim.result import COLUMNS, SimulationResult, blank_fixed_object


class SimulationError(RuntimeError):
    """The run diverged; the message names the time, the quantity and its value."""


class SimulationInterrupted(KeyboardInterrupt):
    """The run was interrupted (Ctrl-C) and stopped cleanly; nothing was returned.

    Attributes
    ----------
    time_s : float
        Simulated time reached when the run stopped (s).
    """

    def __init__(self, time_s: float) -> None:
        super().__init__(f"interrupted at t = {time_s:.6g} s")
        self.time_s = float(time_s)


# The work of one run is bounded, so that no input can make it run for days or exhaust the memory.
# The recorded samples hold every column in float64: 1e7 samples are about 1 GB.
MAX_CONTROL_PERIODS = 100_000_000
MAX_INTEGRATION_STEPS = 1_000_000_000
MAX_RECORDED_SAMPLES = 10_000_000


# Rows of the recorded output: the CSV columns, in their order (compile-time constants).
RESULT_ROWS = tuple(COLUMNS)
(
    _T, _TH, _TH_D, _DTH, _F, _F_D, _V, _Z, _M, _M_HAT, _TAU, _PHASE,
    _TH_MEAS, _DTH_MEAS, _F_MEAS, _V_MEAS,
) = (
    RESULT_ROWS.index(name)
    for name in (
        "time_s", "theta1_rad", "theta1_desired_rad", "theta1_rate_rad_s", "contact_force_n",
        "desired_force_n", "slip_velocity_m_s", "slip_distance_m", "m_over_mu_kg",
        "m_over_mu_estimate_kg", "actuator_torque_n_m", "in_contact",
        "theta1_rad_measured", "theta1_rate_rad_s_measured", "contact_force_n_measured",
        "slip_velocity_m_s_measured",
    )
)  # fmt: skip

# Quantities checked each control period, in the order of the failure codes.
_CHECKED = (
    "theta1_rad",
    "theta1_rate_rad_s",
    "contact_force_n",
    "slip_velocity_m_s",
    "actuator_torque_n_m",
    "desired_force_n",
)
# A revolute finger joint that turns a full revolution has run away.
RUNAWAY_ANGLE_RAD = 2.0 * np.pi


@dataclass(frozen=True)
class SimulationOptions:
    """Numerical settings of a run.

    Parameters
    ----------
    duration_s : float
        Simulated time (s).
    integration_substeps : int
        Integration steps per control period (>= 1); the integration step is
        ``control_period_s / integration_substeps``.
    record_period_s : float
        Sampling period of the result (s); rounded to a whole number of control periods.
    initial_angle_rad, initial_rate_rad_s : float
        Initial ``theta1`` (rad) and its rate (rad/s).
    initial_in_contact : bool
        Initial phase of the impedance law (a settled grasp starts in contact).
    """

    duration_s: float
    integration_substeps: int = 1
    record_period_s: float = 1e-3
    initial_angle_rad: float = 0.0
    initial_rate_rad_s: float = 0.0
    initial_in_contact: bool = False

    def grid(self, control_period_s: float) -> tuple[int, int, int]:
        """``(control periods, periods per record, records)`` of a run at ``control_period_s``.

        Every backend samples on this grid, so their results share one time base.
        """
        period = positive("control_period_s", control_period_s)
        ratio = self.duration_s / period
        if not ratio <= MAX_CONTROL_PERIODS:  # also an overflow to inf
            raise ValueError(
                f"{ratio:.3g} control periods (duration_s / control_period_s) exceed the bound "
                f"of {MAX_CONTROL_PERIODS:.0e} per run"
            )
        n_periods = round(ratio) + 1
        record_every = max(1, round(self.record_period_s / period))
        n_records = (n_periods - 1) // record_every + 1
        # Counted as the config counts them: periods and samples after the initial one.
        for what, count, limit in (
            (
                "integration steps (control periods x integration_substeps)",
                (n_periods - 1) * self.integration_substeps,
                MAX_INTEGRATION_STEPS,
            ),
            (
                "recorded samples (duration_s / record_period_s)",
                n_records - 1,
                MAX_RECORDED_SAMPLES,
            ),
        ):
            if count > limit:
                raise ValueError(f"{count:.3g} {what} exceed the bound of {limit:.0e} per run")
        return n_periods, record_every, n_records

    def __post_init__(self) -> None:
        positive("duration_s", self.duration_s)
        if not isinstance(self.integration_substeps, int) or self.integration_substeps < 1:
            raise ValueError(
                f"integration_substeps must be an integer >= 1, got {self.integration_substeps!r}"
            )
        positive("record_period_s", self.record_period_s)
        if abs(finite("initial_angle_rad", self.initial_angle_rad)) > RUNAWAY_ANGLE_RAD:
            raise ValueError(
                f"initial_angle_rad must be within a full turn (|theta1| <= 2 pi rad), got "
                f"{self.initial_angle_rad!r}"
            )
        finite("initial_rate_rad_s", self.initial_rate_rad_s)


@njit(cache=True, inline="always")
def _plant_terms(lengths, masses, coms, inertias, basis, offset, face, contact, theta, dtheta):
    """Reduced plant at one state: ``(D', C' dtheta + H f_e, f_e, dD'/dtheta, (J L)_x, (J L)_y)``.

    The acceleration is ``(tau' - rest) / D'``; ``tau'`` is left out so that the terms at the end
    of an integration step serve as the first stage of the next one (and, when the controller's
    model is the plant's, as the controller's model terms).
    """
    dp, slope, tx, ty, jx, jy = reduced_terms_1dof(
        lengths, masses, coms, inertias, basis, offset, theta
    )
    force = 0.0
    h = 0.0
    if face[0] > 0.5:
        h = jx * face[3] + jy * face[4]
        penetration = (tx - face[1]) * face[3] + (ty - face[2]) * face[4]
        force = spring_normal_force(penetration, h * dtheta, contact[0], contact[1])
    return dp, 0.5 * slope * dtheta * dtheta + h * force, force, slope, jx, jy


# Compiled without numba's reference-counted runtime (``_nrt=False``): every array is the
# caller's, so nothing needs counting, and with the runtime on, each array handed to the
# inlined controller step cost an atomic increment and decrement every control period, which
# took half the loop's time (numba's atomic reference counts; benchmarks/bench_slip.py). The loop
# therefore allocates nothing: its scratch arrays are arguments.
_LOOP_OPTIONS = {"nogil": True, "_nrt": False}


@njit(cache=True, **_LOOP_OPTIONS)
def simulate_kernel(
    ctrl_args, state, lengths, masses, coms, inertias, basis, offset, face, contact,
    actuation_gain, torque_limit, can_slip, lift_time, gravity, mass_times, mass_values,
    control_period, substeps, n_periods, record_every, theta0, dtheta0, out, stop,
    sensor_params, noise, sensor_filter, sensor_line, friction, motor_lag, sensed, share_terms,
):  # fmt: skip
    """Run the loop; fill ``out`` (rows in the order of :data:`RESULT_ROWS`, one column a record).

    ``sensor_params``, ``noise``, ``sensor_filter`` and ``sensor_line`` are the sensor model
    (:mod:`bionic_reflex.conditions.sensors`; all channels inactive for ideal sensors).
    ``friction`` is ``(c', s', b')``, the joint friction reflected onto theta1
    (:mod:`bionic_reflex.model.joint_friction`), ``motor_lag`` the motor's decay factors over half
    and a whole integration step (zeros: no lag). ``sensed`` (2, 4) is scratch for the true and
    the measured values of the four sensor channels. ``share_terms`` says that the controller's
    model is the plant's and that it reads the angle exactly: the model terms it needs at the
    measured angle are then those the integrator computed at the end of the last step, and are
    passed to :func:`~bionic_reflex.control.grip.grip_law` instead of being computed again.

    Returns ``(status, period, quantity, value)``: status 0 on success, 1 if quantity
    ``quantity`` (index into the checked list) became non-finite or ran away with ``value`` at
    control period ``period``, 2 if ``stop[0]`` was set (checked once per control period).
    """
    h = control_period / substeps
    theta = theta0
    dtheta = dtheta0
    velocity = 0.0
    distance = 0.0
    dp, rest, force, slope, jx, jy = _plant_terms(
        lengths, masses, coms, inertias, basis, offset, face, contact, theta, dtheta
    )
    # Unpacked by name: numba cannot inline a call made with *args.
    imp, reflex, use_reflex, c_l, c_m, c_c, c_i, c_b, c_o, c_p, sp_t, sp_v, fd_t, fd_v, lim = (
        ctrl_args
    )
    sensing = False
    for c in range(sensor_params.shape[0]):
        if sensor_params[c, 5] > 0.5:
            sensing = True
    true_values = sensed[0]
    measured = sensed[1]
    f_coulomb, f_static, f_viscous = friction[0], friction[1], friction[2]
    # Dry friction makes the joints a hybrid system: stuck (exactly still) or sliding in
    # `direction`; viscous friction alone needs no events.
    has_dry = f_coulomb > 0.0 or f_static > 0.0
    lag_half, lag_full = motor_lag[0], motor_lag[1]
    has_lag = lag_full > 0.0
    stuck = has_dry and dtheta == 0.0
    direction = 1.0 if dtheta >= 0.0 else -1.0
    motor = 0.0
    col = 0
    for k in range(n_periods):
        if stop[0] != 0:
            return 2, k, -1, 0.0
        t = k * control_period
        m_theta, m_rate, m_force, m_velocity = theta, dtheta, force, velocity
        if sensing:
            true_values[0] = theta
            true_values[1] = dtheta
            true_values[2] = force
            true_values[3] = velocity
            sense(sensor_params, noise, k, sensor_filter, sensor_line, true_values, measured)
            m_theta, m_rate = measured[0], measured[1]
            m_force, m_velocity = measured[2], measured[3]
        if share_terms:
            tau_a, f_d, setpoint = grip_law(
                imp, reflex, use_reflex, sp_t, sp_v, fd_t, fd_v, lim, state,
                t, m_theta, m_rate, m_force, m_velocity, dp, slope, jx * c_p[0] + jy * c_p[1],
            )  # fmt: skip
        else:
            tau_a, f_d, setpoint = grip_step(
                imp, reflex, use_reflex, c_l, c_m, c_c, c_i, c_b, c_o, c_p, sp_t, sp_v, fd_t,
                fd_v, lim, state, t, m_theta, m_rate, m_force, m_velocity,
            )  # fmt: skip
        if tau_a > torque_limit:
            tau_a = torque_limit
        elif tau_a < -torque_limit:
            tau_a = -torque_limit
        m_true = schedule_value(mass_times, mass_values, t)
        if k % record_every == 0:
            out[_T, col] = t
            out[_TH, col] = theta
            out[_TH_D, col] = setpoint
            out[_DTH, col] = dtheta
            out[_F, col] = force
            out[_F_D, col] = f_d
            out[_V, col] = velocity
            out[_Z, col] = distance
            out[_M, col] = m_true
            out[_M_HAT, col] = -1.0 / state[STATE_A_HAT]
            out[_TAU, col] = tau_a
            out[_PHASE, col] = state[STATE_IN_CONTACT]
            out[_TH_MEAS, col] = m_theta
            out[_DTH_MEAS, col] = m_rate
            out[_F_MEAS, col] = m_force
            out[_V_MEAS, col] = m_velocity
            col += 1
        checks = (theta, dtheta, force, velocity, tau_a, f_d)
        for q in range(6):
            if not np.isfinite(checks[q]):
                return 1, k, q, checks[q]
        if abs(theta) > RUNAWAY_ANGLE_RAD:
            return 1, k, 0, theta
        tau_reduced = actuation_gain * tau_a
        # The support holds the object until the lift; then it hangs on the grasp.
        slipping_allowed = can_slip and t >= lift_time
        if k == 0:
            motor = tau_reduced  # a lagging motor starts at rest at the first command
        for _ in range(substeps):
            # Applied torque at the start, middle and end of the step (exact first-order lag).
            tau1 = tau_reduced
            tau2 = tau_reduced
            tau4 = tau_reduced
            if has_lag:
                tau1 = motor
                tau2 = tau_reduced + (motor - tau_reduced) * lag_half
                tau4 = tau_reduced + (motor - tau_reduced) * lag_full
                motor = tau4
            f_start = force
            coulomb = 0.0
            frozen = False
            if has_dry:
                if stuck:
                    # Still while the other torques stay within the breakaway torque.
                    net = tau1 - rest
                    if abs(net) <= f_static:
                        frozen = True
                    else:
                        stuck = False
                        direction = 1.0 if net > 0.0 else -1.0
                coulomb = f_coulomb * direction
            if not frozen:
                # Classical RK4 on (theta, dtheta); stage 1 reuses the previous step's terms.
                a1 = (tau1 - rest - (coulomb + f_viscous * dtheta)) / dp
                th = theta + 0.5 * h * dtheta
                dth2 = dtheta + 0.5 * h * a1
                dp2, rest2, _, _, _, _ = _plant_terms(
                    lengths, masses, coms, inertias, basis, offset, face, contact, th, dth2
                )
                a2 = (tau2 - rest2 - (coulomb + f_viscous * dth2)) / dp2
                th = theta + 0.5 * h * dth2
                dth3 = dtheta + 0.5 * h * a2
                dp3, rest3, _, _, _, _ = _plant_terms(
                    lengths, masses, coms, inertias, basis, offset, face, contact, th, dth3
                )
                a3 = (tau2 - rest3 - (coulomb + f_viscous * dth3)) / dp3
                th = theta + h * dth3
                dth4 = dtheta + h * a3
                dp4, rest4, _, _, _, _ = _plant_terms(
                    lengths, masses, coms, inertias, basis, offset, face, contact, th, dth4
                )
                a4 = (tau4 - rest4 - (coulomb + f_viscous * dth4)) / dp4
                theta = theta + h * dtheta + h * h / 6.0 * (a1 + a2 + a3)
                dtheta = dtheta + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
                if has_dry and dtheta * direction <= 0.0:
                    # The sliding velocity changed sign within the step: the joints stick.
                    dtheta = 0.0
                    stuck = True
                dp, rest, force, slope, jx, jy = _plant_terms(
                    lengths, masses, coms, inertias, basis, offset, face, contact, theta, dtheta
                )
            if slipping_allowed:
                velocity, distance = object_step(
                    velocity, distance, f_start, force, m_true, gravity, h
                )
    return 0, n_periods, -1, 0.0


@njit
def _unused_grip_law(*args):
    """Stands in for grip_law in a loop whose controller step is replaced (never called)."""
    return 0.0, 0.0, 0.0


@functools.cache
def _kernel_with(controller_step: Callable) -> Callable:
    """:func:`simulate_kernel` compiled anew with ``controller_step`` in place of ``grip_step``.

    The loop's code is the same object, so every change to the loop applies to both.
    """
    expected = list(inspect.signature(grip_step.py_func).parameters)
    py_func = getattr(controller_step, "py_func", controller_step)
    given = list(inspect.signature(py_func).parameters)
    if given != expected and not any(
        p.kind is inspect.Parameter.VAR_POSITIONAL
        for p in inspect.signature(py_func).parameters.values()
    ):
        raise ValueError(f"controller_step must take grip_step's arguments {expected}, got {given}")
    loop = simulate_kernel.py_func
    namespace = dict(loop.__globals__)
    namespace["grip_step"] = controller_step
    # simulate() never shares the plant's terms with a replacement, so the loop need not carry
    # (and compile) the Python controller beside it.
    namespace["grip_law"] = _unused_grip_law
    swapped = types.FunctionType(
        loop.__code__, namespace, loop.__name__, loop.__defaults__, loop.__closure__
    )
    # nogil, as simulate_kernel: Ctrl-C must reach it. With the runtime, since a replacement may
    # allocate (the exported C controller's wrapper allocates its buffers).
    return njit(swapped, nogil=True)


def _motor_lag_factors(bandwidth_hz: float, step_s: float) -> tuple[float, float]:
    """Decay factors of a first-order motor over half and a whole integration step.

    The applied torque follows the command as ``tau_dot = 2 pi f_c (tau_cmd - tau)``; with the
    command held, ``tau(t + s) = tau_cmd + (tau(t) - tau_cmd) exp(-2 pi f_c s)`` exactly.
    Returns ``(exp(-pi f_c h), exp(-2 pi f_c h))``; ``(0, 0)`` for an infinite bandwidth.
    """
    if math.isinf(bandwidth_hz):
        return 0.0, 0.0
    omega = 2.0 * math.pi * bandwidth_hz
    return math.exp(-0.5 * omega * step_s), math.exp(-omega * step_s)


def simulate(
    plant: GraspPlant,
    controller: GripController,
    options: SimulationOptions,
    controller_step: Callable | None = None,
    sensors: SensorModel | None = None,
) -> SimulationResult:
    """Simulate ``plant`` under ``controller`` and return the recorded run.

    Parameters
    ----------
    plant : GraspPlant
        Including its joint friction and motor bandwidth.
    controller : GripController
        Stepped once per ``controller.control_period_s`` with what ``sensors`` measure.
    options : SimulationOptions
    controller_step : numba-compiled function, or (function, leading arguments), optional
        Replaces the compiled controller step :func:`~bionic_reflex.control.grip.grip_step` in
        the same loop (same arguments, same return value, updates the packed state in place);
        the exported C controller drives the plant this way. A pair passes its leading
        arguments in place of ``controller.kernel_args()`` (one compiled function serves many
        controllers so). The loop is then compiled once per function, uncached.
    sensors : SensorModel, optional
        What the controller measures; default: ideal sensors (the true state).

    Returns
    -------
    SimulationResult

    Raises
    ------
    SimulationError
        If a state or command becomes non-finite or ``theta1`` runs away beyond a full turn; the
        message names the time, the quantity and its value.
    SimulationInterrupted
        If Ctrl-C (KeyboardInterrupt) arrives while the loop runs; the loop stops within one
        control period and the exception holds the time reached.
    ValueError
        If the run would exceed the work bounds (:data:`MAX_CONTROL_PERIODS`,
        :data:`MAX_INTEGRATION_STEPS`, :data:`MAX_RECORDED_SAMPLES`); nothing is allocated.
    """
    if isinstance(controller_step, SensorModel):
        raise TypeError("simulate(): pass the sensor model as sensors=..., not as controller_step")
    period = controller.control_period_s
    n_periods, record_every, n_records = options.grid(period)
    out = np.full((len(RESULT_ROWS), n_records), np.nan)
    lengths, masses, coms, inertias = plant.finger.arrays()
    constraints = plant.constraints
    face = np.zeros(5)
    if plant.face is not None:
        face[:] = (1.0, *plant.face.point_m, *plant.face.normal)
    contact = np.array([plant.contact.stiffness_n_per_m, plant.contact.damping_n_s_per_m])
    mass_t, mass_v = plant.grasped.mass_over_mu_kg.arrays()
    actuation_gain = float(plant.reduced.actuation_gain(plant.actuation_vector)[0])
    state = controller.packed_state(controller.init(options.initial_in_contact))
    sensors = sensors if sensors is not None else SensorModel()
    sensors.check(period, options.duration_s)
    sensor_filter, sensor_line = sensors.memory(period)
    friction = np.array(plant.joint_friction.reduced(constraints.basis[:, 0]))
    motor_lag = np.array(
        _motor_lag_factors(plant.motor_bandwidth_hz, period / options.integration_substeps)
    )
    step_args = controller.kernel_args()
    if isinstance(controller_step, tuple):  # a shared step bound to its own leading arguments
        controller_step, step_args = controller_step
    kernel = simulate_kernel if controller_step is None else _kernel_with(controller_step)
    # A replacement step computes its own model terms; so does a controller whose model or angle
    # reading differs from the plant's.
    model = controller.impedance.model_arrays()[:6]  # lengths ... offset; not the direction
    share_terms = (
        controller_step is None
        and sensors.theta1.is_ideal
        and all(
            np.array_equal(a, b)
            for a, b in zip(
                model,
                (lengths, masses, coms, inertias, constraints.basis[:, 0], constraints.particular),
                strict=True,
            )
        )
    )
    stop = np.zeros(1, dtype=np.int64)
    status, period_index, quantity, value = call_interruptibly(
        kernel,
        stop,
        step_args,
        state,
        lengths,
        masses,
        coms,
        inertias,
        np.ascontiguousarray(constraints.basis[:, 0]),
        np.ascontiguousarray(constraints.particular),
        face,
        contact,
        actuation_gain,
        float(plant.torque_limit_n_m),
        bool(plant.grasped.can_slip),
        float(plant.grasped.lift_time_s),
        float(plant.grasped.gravity_m_s2),
        mass_t,
        mass_v,
        float(period),
        int(options.integration_substeps),
        int(n_periods),
        int(record_every),
        float(options.initial_angle_rad),
        float(options.initial_rate_rad_s),
        out,
        stop,
        sensors.packed(period),
        sensors.noise(n_periods),
        sensor_filter,
        sensor_line,
        friction,
        motor_lag,
        np.zeros((2, len(CHANNELS))),
        share_terms,
    )
    if status == 2 or stop[0] != 0:  # stopped, or Ctrl-C came as the loop finished
        raise SimulationInterrupted(min(period_index, n_periods - 1) * period)
    if status != 0:
        raise SimulationError(
            f"simulation diverged at t = {period_index * period:.6g} s: "
            f"{divergence(_CHECKED[quantity], value)}; reduce the control period or check "
            "the gains"
        )
    if controller.reflex is None:
        out[RESULT_ROWS.index("m_over_mu_estimate_kg")] = np.nan
    blank_fixed_object(out, RESULT_ROWS, plant.grasped.can_slip)
    columns = dict(zip(RESULT_ROWS, out, strict=True))
    info = {
        "backend": "builtin",
        "control_period_s": period,
        "integration_step_s": period / options.integration_substeps,
        "record_period_s": period * record_every,
        "sensor_delay_periods": list(sensors.delay_periods(period)),
        "sensor_seed": sensors.seed,
    }
    return SimulationResult(**columns, info=info)


def divergence(quantity: str, value: float) -> str:
    """What diverged, for a message: ``theta1_rad = 7.1 ran away beyond a full turn``."""
    if quantity == "theta1_rad" and np.isfinite(value):
        return f"{quantity} = {value:.6g} ran away beyond a full turn (|theta1| > 2 pi rad)"
    return f"{quantity} became {value}"


# How often the waiting thread wakes to notice Ctrl-C (s), and how long it then waits for the
# loop, which checks its stop flag once per control period, to return.
_POLL_S = 0.05
_STOP_WAIT_S = 0.4


def call_interruptibly(kernel, stop: np.ndarray, *args):
    """Call a compiled loop that releases the GIL in a worker thread, so that Ctrl-C stops it.

    The calling (main) thread waits in short waits, where a KeyboardInterrupt can arrive; it then
    sets ``stop[0] = 1``, which the loop checks once per control period, and waits up to
    ``_STOP_WAIT_S`` for it to return its status (a loop still being compiled is left to finish
    in its daemon thread).

    Parameters
    ----------
    kernel : numba dispatcher
        Compiled with ``nogil=True``; called as ``kernel(*args)`` (``stop`` among ``args``).
    stop : numpy.ndarray of int64, shape (1,)
        The flag the loop polls.

    Returns
    -------
    Whatever ``kernel`` returns. A KeyboardInterrupt is re-raised if the loop could not report
    the time it reached (then as :class:`SimulationInterrupted` at 0 s).
    """
    outcome: dict[str, object] = {}
    # An Event, not Thread.join: a join interrupted by Ctrl-C can report a live thread as done.
    done = threading.Event()

    def work() -> None:
        try:
            outcome["value"] = kernel(*args)
        except BaseException as exc:  # handed to the caller's thread
            outcome["error"] = exc
        finally:
            done.set()

    threading.Thread(target=work, name="bionic-reflex-loop", daemon=True).start()
    try:
        while not done.wait(_POLL_S):
            pass
    except KeyboardInterrupt:
        stop[0] = 1
        if not done.wait(_STOP_WAIT_S):
            raise SimulationInterrupted(0.0) from None
    if "error" in outcome:
        raise outcome["error"]  # type: ignore[misc]
    return outcome["value"]

"""Closed-loop simulation of the grasp plant under a grip controller.

The controller runs at its own period ``T``; the plant is integrated with the classical
fourth-order Runge-Kutta method at ``T / integration_substeps`` with the actuator torque held
(zero-order hold) over the period. The object's stick-slip is advanced after each integration
step with the normal force taken linear over the step
(:func:`~bionic_reflex.model.friction.object_step`).

The whole loop is compiled (numba, :mod:`bionic_reflex.sim.kernel`, taking the named records of
:mod:`bionic_reflex.sim.records`) and calls the same compiled controller step as
:meth:`bionic_reflex.control.GripController.step`, so one implementation of the equations
serves every use. When the controller's model is the plant's and it reads the angle exactly, the
loop calls that step's :func:`~bionic_reflex.control.grip.grip_law` with the model terms the
integrator computed at the same angle, which the step would compute again (the same numbers).
"""

from __future__ import annotations

import functools
import inspect
import math
import sys
import types
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from bionic_reflex._validation import finite, positive
from bionic_reflex.conditions.sensors import CHANNELS, SensorModel
from bionic_reflex.control.grip import GripController, grip_step
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.sim.interrupt import (
    SimulationError,
    SimulationInterrupted,
    call_interruptibly,
    divergence,
)
from bionic_reflex.sim.kernel import _CHECKED, RESULT_ROWS, RUNAWAY_ANGLE_RAD, simulate_kernel
from bionic_reflex.sim.records import (
    ActuationRecord,
    ControllerRecord,
    PlantRecord,
    RecordingRecord,
    SensorRecord,
)
from bionic_reflex.sim.result import SimulationResult, blank_fixed_object

__all__ = [
    "MAX_CONTROL_PERIODS",
    "MAX_INTEGRATION_STEPS",
    "MAX_RECORDED_SAMPLES",
    "RESULT_ROWS",
    "RUNAWAY_ANGLE_RAD",
    "SimulationError",
    "SimulationInterrupted",
    "SimulationOptions",
    "call_interruptibly",
    "divergence",
    "simulate",
    "simulate_kernel",
]


# The work of one run is bounded, so that no input can make it run for days or exhaust the memory.
# The recorded samples hold every column in float64: 1e7 samples are about 1 GB.
MAX_CONTROL_PERIODS = 100_000_000
MAX_INTEGRATION_STEPS = 1_000_000_000
MAX_RECORDED_SAMPLES = 10_000_000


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


@njit
def _unused_grip_law(*args: object) -> tuple[float, float, float]:
    """Stands in for grip_law in a loop whose controller step is replaced (never called)."""
    return 0.0, 0.0, 0.0


@functools.cache
def _kernel_with(controller_step: Callable[..., Any]) -> Callable[..., Any]:
    """:func:`simulate_kernel` compiled anew with ``controller_step`` in place of ``grip_step``.

    The loop's code is the same object, so every change to the loop applies to both. Cached on
    disk per step (:func:`_step_source`), so only the first process compiles it.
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
    source = _step_source(controller_step)
    if source is None:
        return njit(swapped, nogil=True)
    # Cached on disk under a name of its own (numba names the cache files by the qualified
    # name), keyed on the step's module and what it imports besides the loop's
    # (bionic_reflex._numba_locator): a second process loads it instead of compiling it.
    step_name = f"{py_func.__module__}.{py_func.__qualname__}".replace(".", "_")
    swapped.__qualname__ = f"{loop.__qualname__}__with__{step_name}"
    swapped.bionic_reflex_sources = (source,)  # type: ignore[attr-defined]
    return njit(swapped, nogil=True, cache=True)


def _step_source(controller_step: Callable[..., Any]) -> str | None:
    """The source file of a step the swapped loop can be cached with, else None.

    That is a numba function defined at the top level of a module with a source file, without
    a closure: its module and qualified name then name it across processes, and its file's
    content (with what it imports) is its code.
    """
    py_func = getattr(controller_step, "py_func", None)
    if py_func is None or py_func.__closure__ is not None or "<" in py_func.__qualname__:
        return None
    module = sys.modules.get(py_func.__module__)
    if getattr(module, py_func.__qualname__, None) is not controller_step:
        return None
    try:
        return inspect.getfile(py_func)
    except TypeError:  # defined without a source file
        return None


def motor_lag_factors(bandwidth_hz: float, step_s: float) -> tuple[float, float]:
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
    controller_step: Callable[..., Any] | None = None,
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
        controllers so). The loop is then compiled once per function; cached on disk when the
        function is a numba function at the top level of a module (as the exported C step
        and the laws' steps are), else compiled anew in each process.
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
        motor_lag_factors(plant.motor_bandwidth_hz, period / options.integration_substeps)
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
    records = (
        PlantRecord(
            lengths,
            masses,
            coms,
            inertias,
            np.ascontiguousarray(constraints.basis[:, 0]),
            np.ascontiguousarray(constraints.particular),
            face,
            contact,
            bool(plant.grasped.can_slip),
            float(plant.grasped.lift_time_s),
            float(plant.grasped.lift_duration_s),
            float(plant.grasped.gravity_m_s2),
            float(plant.grasped.friction_coefficient),
            mass_t,
            mass_v,
            float(options.initial_angle_rad),
            float(options.initial_rate_rad_s),
        ),
        ActuationRecord(actuation_gain, float(plant.torque_limit_n_m), friction, motor_lag),
        SensorRecord(
            sensors.packed(period),
            sensors.noise(n_periods),
            sensor_filter,
            sensor_line,
            np.zeros((2, len(CHANNELS))),
        ),
        ControllerRecord(step_args, state, bool(share_terms)),
        RecordingRecord(
            float(period),
            int(options.integration_substeps),
            int(n_periods),
            int(record_every),
            out,
            stop,
        ),
    )
    status, period_index, quantity, value = call_interruptibly(kernel, stop, *records)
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

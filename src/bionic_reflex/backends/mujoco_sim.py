"""Closed-loop simulation of the grasp plant in MuJoCo, under the same grip controller.

Each control period ``T`` the loop

1. evaluates the model at the current state with the torque held from the previous period
   (``mj_forward``) and reads the measurement: ``theta1`` and its rate (the independent joint's
   ``qpos`` and ``qvel``), the normal contact force (``mj_contactForce``, normal component, summed
   over the pad-object contacts), the slip velocity (minus the slide joint's velocity: the slide
   axis is +Z and slip is along -Z) and the tangential force (the contacts' own friction force on
   the pad along -Z, from ``mj_contactForce``: :meth:`.MujocoGrasp.tangential_force_n`);
2. calls ``controller.step(state, Measurement(...))`` and clips ``tau_a`` to the torque limit;
3. advances ``integration_substeps`` MuJoCo steps of ``T / integration_substeps`` with the new
   torque held (RK4 by default; with Euler the first step is ``mj_step2``, which reuses the
   evaluation of step 1).

So the measurement at ``t`` is the force at ``t`` before the new command, as in the built-in loop
(with MuJoCo's soft contact the force depends weakly on the torque through the apparent mass
``m_c``; a settled grasp therefore starts from the torque that holds it, not from zero).
The ``m/mu`` schedule is applied at its switching times by changing the object's mass to
``mu m`` (:mod:`.mujoco_model`), then ``mj_setConst`` and a re-calibration of the contact (its
``efc_diagA`` depends on the object's mass).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict

import numpy as np

from bionic_reflex._extras import require
from bionic_reflex.backends.mujoco_contact import independent_joint
from bionic_reflex.backends.mujoco_grasp import MujocoGrasp
from bionic_reflex.backends.mujoco_model import (
    MAX_TIMESTEP_S,
    MujocoSettings,
    build_model,
    check_timestep,
)
from bionic_reflex.conditions.sensors import CHANNELS, SensorModel, sense
from bionic_reflex.control import GripController, Measurement
from bionic_reflex.model.friction import carried_share
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.sim.result import COLUMNS, SimulationResult, blank_fixed_object
from bionic_reflex.sim.simulate import (
    RUNAWAY_ANGLE_RAD,
    SimulationError,
    SimulationInterrupted,
    SimulationOptions,
)

mujoco = require("mujoco", "mujoco")

# Order of the recorded rows: the columns of SimulationResult.
_ROWS = tuple(COLUMNS)


def simulate_mujoco(
    plant: GraspPlant,
    controller: GripController,
    options: SimulationOptions,
    object_angle_rad: float | None = None,
    settings: MujocoSettings | None = None,
    sensors: SensorModel | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> SimulationResult:
    """Simulate ``plant`` in MuJoCo under ``controller``; same columns as the built-in run.

    Parameters
    ----------
    plant : GraspPlant
    controller : GripController
        Stepped once per ``controller.control_period_s``.
    options : SimulationOptions
        The MuJoCo time step is ``control_period_s / integration_substeps`` (<= 5e-4 s).
    object_angle_rad : float, optional
        ``theta1`` (rad) at which the fingertip touches the face; default: found from the face.
    settings : MujocoSettings, optional
        Model choices (contact impedance, friction, integrator, pad size); default: the
        defaults with the plant's ``friction_coefficient``.
    sensors : SensorModel, optional
        What the controller measures, as in the built-in loop (same compiled sensor code, same
        noise for the same seed); default: ideal.
    progress : callable, optional
        Called as ``progress(simulated_s, duration_s)`` about 200 times during the run and at
        its end (e.g. a :class:`bionic_reflex.progress.Progress`).

    Returns
    -------
    SimulationResult
        ``info["backend"] == "mujoco"``, with the time step, the calibration, the wall time (s)
        and ``max_coupling_error_rad``, the largest ``|q_j - L_j theta1 - q0_j|`` over the
        dependent joints and the control periods (rad).

    The object's support (``lift_time_s > 0``) and loading phase (``lift_duration_s > 0``)
    are an upward force on the object's slide joint, applied each control period at the
    period's middle: its whole weight before the lift (gravity cancelled, so the object stays
    where it is and the fingertip's friction carries nothing), then ``(1 - r) m g`` with ``r``
    the share the grasp carries (:func:`~bionic_reflex.model.friction.carried_share`).

    Raises
    ------
    ValueError
        If the time step is too long.
    SimulationInterrupted
        If Ctrl-C (KeyboardInterrupt) arrives during the loop; it holds the time reached.
    SimulationError
        If a measured quantity or command becomes non-finite, ``theta1`` runs away beyond a full
        turn, MuJoCo reports an unstable state, or the fingertip sinks by the pad's radius into
        the object; the message names the time, the quantity and its value.

    An object that slides off the fingertip (its slide beyond the model's object,
    ``object_half_height_m`` less the pad's radius) is dropped: the run ends there, shorter
    than ``options.duration_s``, and ``info["object_slid_off_s"]`` holds the time (s; None for
    a run that lasts its duration). The built-in model's object has no end.
    """
    reached = [0.0]  # the simulated time (s), for the message of an interrupt
    try:  # Ctrl-C stops the run between two MuJoCo calls, at most one control period late
        return _simulate_mujoco(
            plant, controller, options, object_angle_rad, settings, sensors, reached, progress
        )
    except KeyboardInterrupt:
        raise SimulationInterrupted(reached[0]) from None


def _simulate_mujoco(
    plant: GraspPlant,
    controller: GripController,
    options: SimulationOptions,
    object_angle_rad: float | None,
    settings: MujocoSettings | None,
    sensors: SensorModel | None,
    reached: list[float],
    progress: Callable[[float, float], None] | None = None,
) -> SimulationResult:
    """The loop of :func:`simulate_mujoco`; ``reached[0]`` follows the simulated time (s)."""
    period = float(controller.control_period_s)
    substeps = int(options.integration_substeps)
    try:
        dt = check_timestep(period / substeps)
    except ValueError:
        need = math.ceil(period / MAX_TIMESTEP_S - 1e-9)
        raise ValueError(
            "the MuJoCo time step control_period_s / integration_substeps = "
            f"{period / substeps:.3g} s exceeds {MAX_TIMESTEP_S} s; use "
            f"integration_substeps >= {need}"
        ) from None
    if settings is None:  # the fingertip's friction is the plant's
        settings = MujocoSettings(friction_coefficient=plant.grasped.friction_coefficient)
    built = build_model(plant, object_angle_rad, dt, settings)
    grasp = MujocoGrasp(plant, built)
    model, data = grasp.model, grasp.data
    limit = float(plant.torque_limit_n_m)
    n_periods, record_every, n_records = options.grid(period)
    rows = np.full((len(_ROWS), n_records), np.nan)
    schedule = plant.grasped.mass_over_mu_kg
    switch_times = list(schedule.times_s[1:])
    next_switch = 0
    grasp.set_state(float(options.initial_angle_rad), float(options.initial_rate_rad_s))
    # A settled grasp was held by the torque that balances the spring: start from it, so that the
    # first evaluation does not see the finger accelerating out of the object.
    data.ctrl[grasp.actuator] = min(max(grasp.holding_torque_n_m(), -limit), limit)
    state = controller.init(bool(options.initial_in_contact))
    sensors = sensors if sensors is not None else SensorModel()
    sensors.check(period, options.duration_s)
    sensing = not sensors.is_ideal
    sensor_params = sensors.packed(period)
    noise = sensors.noise(n_periods)
    sensor_filter, sensor_line = sensors.memory(period)
    true_values = np.zeros(len(CHANNELS))
    measured = np.zeros(len(CHANNELS))
    lagging = not math.isinf(plant.motor_bandwidth_hz)
    act_adr = int(model.actuator_actadr[grasp.actuator])
    use_reflex = controller.reflex is not None
    ind = independent_joint(plant)
    coupled = [
        (int(grasp.finger_qpos[j]), float(grasp.basis[j]), float(grasp.particular[j]))
        for j in range(grasp.n_joints)
        if j != ind
    ]
    th_q, th_v, act = grasp.theta_qpos, grasp.theta_dof, grasp.actuator
    slide_q, slide_v = grasp.slide_qpos, grasp.slide_dof
    has_object = grasp.has_object
    max_slip = (
        built.settings.object_half_height_m - built.settings.pad_radius_m
        if has_object and slide_q >= 0
        else math.inf
    )
    max_coupling_error = 0.0
    # mj_step2 integrates with Euler when the model's integrator is RK4, so RK4 uses mj_step.
    rk4 = built.settings.integrator == "RK4"
    warnings = [
        (data.warning[w], name)
        for w, name in (
            (mujoco.mjtWarning.mjWARN_BADQACC, "qacc"),
            (mujoco.mjtWarning.mjWARN_BADQVEL, "qvel"),
            (mujoco.mjtWarning.mjWARN_BADQPOS, "qpos"),
        )
    ]
    pad_radius = built.settings.pad_radius_m
    qpos, qvel = data.qpos, data.qvel
    grasped = plant.grasped
    supported = (
        has_object and slide_v >= 0 and (grasped.lift_time_s > 0.0 or grasped.lift_duration_s > 0.0)
    )
    weight_accel = -float(model.opt.gravity[2])
    isfinite = math.isfinite
    col = 0
    slid_off_at: float | None = None
    report_every = math.ceil(n_periods / 200) if progress is not None else 0
    duration = float(options.duration_s)
    wall = time.perf_counter()
    for k in range(n_periods):
        t = reached[0] = k * period
        if report_every and k % report_every == 0 and progress is not None:
            progress(min(t, duration), duration)
        while next_switch < len(switch_times) and t >= switch_times[next_switch] - 0.5 * dt:
            grasp.set_mass_over_mu(float(schedule(switch_times[next_switch])))
            next_switch += 1
        mujoco.mj_forward(model, data)
        theta = float(qpos[th_q])
        rate = float(qvel[th_v])
        force = grasp.contact_force_n() if has_object else 0.0
        velocity = -float(qvel[slide_v]) if slide_v >= 0 else 0.0
        distance = -float(qpos[slide_q]) if slide_q >= 0 else 0.0
        shear = grasp.tangential_force_n() if has_object else 0.0
        sensed: tuple[float, ...] = (theta, rate, force, velocity, shear)
        if sensing:
            true_values[:] = sensed
            sense(sensor_params, noise, k, sensor_filter, sensor_line, true_values, measured)
            sensed = tuple(float(v) for v in measured)
        command, state = controller.step(state, Measurement(t, *sensed))
        f_d = command.desired_force_n
        tau = min(max(command.actuator_torque_n_m, -limit), limit)
        if lagging and k == 0:
            data.act[act_adr] = tau  # the motor starts at rest at the first command
        for qj, bj, pj in coupled:
            err = abs(qpos[qj] - bj * theta - pj)
            if err > max_coupling_error:
                max_coupling_error = err
        if k % record_every == 0:
            rows[:, col] = (
                t, theta, command.setpoint_rad, rate, force, f_d, velocity, distance,
                float(schedule(t)), -1.0 / state.a_hat_per_kg if use_reflex else math.nan,
                tau, 1.0 if state.in_contact else 0.0, *sensed[:4], shear, sensed[4],
            )  # fmt: skip
            col += 1
            if has_object and grasp.penetration_m() >= pad_radius:
                depth = grasp.penetration_m()
                _fail(t, "penetration_m", f"= {depth:.3g} reached the pad radius {pad_radius}")
        if not (
            isfinite(theta) and isfinite(rate) and isfinite(force) and isfinite(velocity)
            and isfinite(tau) and isfinite(f_d)
        ):  # fmt: skip
            for name, value in (
                ("theta1_rad", theta), ("theta1_rate_rad_s", rate), ("contact_force_n", force),
                ("slip_velocity_m_s", velocity), ("actuator_torque_n_m", tau),
                ("desired_force_n", f_d),
            ):  # fmt: skip
                if not isfinite(value):
                    _fail(t, name, f"became {value}")
        if abs(theta) > RUNAWAY_ANGLE_RAD:
            _fail(t, "theta1_rad", f"= {theta:.6g} ran away beyond a full turn (> 2 pi rad)")
        if abs(distance) > max_slip:
            # The object has slid off the fingertip (the model's object ends here; the built-in
            # model's has no end): it is dropped, and the run ends with the records so far.
            slid_off_at = t
            break
        data.ctrl[act] = tau
        if supported:
            middle = t + 0.5 * period
            share = 0.0
            if middle >= grasped.lift_time_s:
                share = carried_share(middle, grasped.lift_time_s, grasped.lift_duration_s)
            mass = float(model.body_mass[grasp.object_body])
            data.qfrc_applied[slide_v] = (1.0 - share) * mass * weight_accel
        if rk4:
            mujoco.mj_step(model, data, nstep=substeps)
        else:
            # mj_forward above did the position and velocity stages of this step.
            mujoco.mj_step2(model, data)
            if substeps > 1:
                mujoco.mj_step(model, data, nstep=substeps - 1)
        for warning, name in warnings:
            if warning.number > 0:
                _fail(t, name, "was reported unstable (non-finite or huge) by MuJoCo")
    wall = time.perf_counter() - wall
    if progress is not None:
        progress(duration, duration)
    if slid_off_at is not None:
        rows = rows[:, :col]
    cal = grasp.calibration
    info = {
        "backend": "mujoco",
        "mujoco_version": mujoco.__version__,
        "control_period_s": period,
        "integration_step_s": dt,
        "record_period_s": period * record_every,
        "wall_time_s": wall,
        "max_coupling_error_rad": max_coupling_error,
        "touch_angle_rad": built.touch_rad,
        "contact_diag_a_per_kg": cal.diag_a if cal is not None else None,
        "contact_solref": list(cal.solref) if cal is not None else None,
        "settings": asdict(built.settings),
        "cone": "elliptic",
        "sensor_delay_periods": list(sensors.delay_periods(period)),
        "sensor_seed": sensors.seed,
        # The time (s) the object slid off the fingertip and the run ended, or None.
        "object_slid_off_s": slid_off_at,
    }
    blank_fixed_object(rows, _ROWS, plant.grasped.can_slip)
    return SimulationResult(**dict(zip(_ROWS, rows, strict=True)), info=info)


def _fail(t: float, quantity: str, what: str) -> None:
    """Raise :class:`SimulationError` naming the time (s), the quantity and its value."""
    raise SimulationError(f"MuJoCo simulation diverged at t = {t:.6g} s: {quantity} {what}")

"""The compiled closed loop: the plant integrated under the grip controller (numba).

:func:`simulate_kernel` takes five named records (:mod:`bionic_reflex.sim.records`): the
plant, its actuation, the sensors, the controller and the recording. It calls the same compiled
controller step as :meth:`bionic_reflex.control.GripController.step`, once per control period,
at one call site per way of calling it (:func:`~bionic_reflex.control.grip.grip_law` with the
integrator's model terms, or :func:`~bionic_reflex.control.grip.grip_step`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from bionic_reflex.conditions.sensors import sense
from bionic_reflex.control.grip import STATE_A_HAT, STATE_IN_CONTACT, grip_law, grip_step
from bionic_reflex.model.contact import spring_normal_force
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.finger_kernels import reduced_terms_1dof
from bionic_reflex.model.friction import carried_share, fingertip_friction_n, object_step
from bionic_reflex.model.schedule import schedule_value
from bionic_reflex.sim.records import (
    ActuationRecord,
    ControllerRecord,
    PlantRecord,
    RecordingRecord,
    SensorRecord,
)
from bionic_reflex.sim.result import COLUMNS

if TYPE_CHECKING:
    from numba.core.decorators import _JITWrapper

# Rows of the recorded output: the CSV columns, in their order (compile-time constants).
RESULT_ROWS = tuple(COLUMNS)
(
    _T, _TH, _TH_D, _DTH, _F, _F_D, _V, _Z, _M, _M_HAT, _TAU, _PHASE,
    _TH_MEAS, _DTH_MEAS, _F_MEAS, _V_MEAS, _FT, _FT_MEAS,
) = (
    RESULT_ROWS.index(name)
    for name in (
        "time_s", "theta1_rad", "theta1_desired_rad", "theta1_rate_rad_s", "contact_force_n",
        "desired_force_n", "slip_velocity_m_s", "slip_distance_m", "m_over_mu_kg",
        "m_over_mu_estimate_kg", "actuator_torque_n_m", "in_contact",
        "theta1_rad_measured", "theta1_rate_rad_s_measured", "contact_force_n_measured",
        "slip_velocity_m_s_measured", "tangential_force_n", "tangential_force_n_measured",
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


@njit(cache=True, inline="always")
def _plant_terms(
    lengths: FloatArray,
    masses: FloatArray,
    coms: FloatArray,
    inertias: FloatArray,
    basis: FloatArray,
    offset: FloatArray,
    face: FloatArray,
    contact: FloatArray,
    theta: float,
    dtheta: float,
) -> tuple[float, float, float, float, float, float]:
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
# controller step cost an atomic increment and decrement every control period, which took half
# the loop's time (numba issues #2345 and #2350; benchmarks/bench_slip.py). The loop therefore
# allocates nothing: its scratch arrays are arguments. The laws and the sensors are called, not
# inlined, and compiled without the runtime too (``bionic_reflex._jit.step_jit``: a quarter of
# the compilation time, the same speed); the plant's small per-substep terms are inlined.
# Typed loosely: ``_nrt`` is a private option numba's stubs do not list; the decorator it makes
# is then typed by hand.
_LOOP_OPTIONS: dict[str, Any] = {"nogil": True, "_nrt": False}
_loop_jit: _JITWrapper = njit(cache=True, **_LOOP_OPTIONS)


@_loop_jit
def simulate_kernel(
    plant: PlantRecord,
    actuation: ActuationRecord,
    sensors: SensorRecord,
    controller: ControllerRecord,
    recording: RecordingRecord,
) -> tuple[int, int, int, float]:
    """Run the loop; fill ``recording.out`` (rows in the order of :data:`RESULT_ROWS`).

    The arguments are the named records of :mod:`bionic_reflex.sim.records`. ``sensors`` is
    the sensor model (:mod:`bionic_reflex.conditions.sensors`; all channels inactive for ideal
    sensors). With ``controller.share_terms`` (the controller's model is the plant's and it
    reads the angle exactly) the model terms the controller needs at the measured angle are
    those the integrator computed at the end of the last step, and are passed to
    :func:`~bionic_reflex.control.grip.grip_law` instead of being computed again.

    Returns ``(status, period, quantity, value)``: status 0 on success, 1 if quantity
    ``quantity`` (index into the checked list) became non-finite or ran away with ``value`` at
    control period ``period``, 2 if ``recording.stop[0]`` was set (checked once per control
    period).
    """
    # Unpacked by name once: the loop's arithmetic reads locals, as before the records.
    lengths, masses, coms, inertias = plant.lengths, plant.masses, plant.coms, plant.inertias
    basis, offset, face, contact = plant.basis, plant.offset, plant.face, plant.contact
    can_slip, lift_time, gravity = plant.can_slip, plant.lift_time, plant.gravity
    lift_duration = plant.lift_duration
    friction_mu = plant.friction_coefficient
    mass_times, mass_values = plant.mass_times, plant.mass_values
    theta0, dtheta0 = plant.theta0, plant.dtheta0
    actuation_gain, torque_limit = actuation.gain, actuation.torque_limit
    friction, motor_lag = actuation.friction, actuation.motor_lag
    sensor_params, noise = sensors.params, sensors.noise
    sensor_filter, sensor_line, sensed = sensors.filter, sensors.line, sensors.sensed
    ctrl_args, state, share_terms = controller.args, controller.state, controller.share_terms
    control_period, substeps = recording.control_period, recording.substeps
    n_periods, record_every = recording.n_periods, recording.record_every
    out, stop = recording.out, recording.stop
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
        m_true = schedule_value(mass_times, mass_values, t)
        # The support holds the object until the lift; then it hangs on the grasp.
        # In a loading phase the support carries a falling share of the weight (the grasp the
        # rest), so the object moves under the carried weight only.
        slipping_allowed = can_slip and t >= lift_time
        shear = fingertip_friction_n(
            velocity, force, m_true, gravity, friction_mu, slipping_allowed,
            carried_share(t, lift_time, lift_duration),
        )  # fmt: skip
        m_theta, m_rate, m_force, m_velocity, m_shear = theta, dtheta, force, velocity, shear
        if sensing:
            true_values[0] = theta
            true_values[1] = dtheta
            true_values[2] = force
            true_values[3] = velocity
            true_values[4] = shear
            sense(sensor_params, noise, k, sensor_filter, sensor_line, true_values, measured)
            m_theta, m_rate = measured[0], measured[1]
            m_force, m_velocity, m_shear = measured[2], measured[3], measured[4]
        if share_terms:
            tau_a, f_d, setpoint = grip_law(
                imp, reflex, use_reflex, sp_t, sp_v, fd_t, fd_v, lim, state,
                t, m_theta, m_rate, m_force, m_velocity, m_shear, dp, slope,
                jx * c_p[0] + jy * c_p[1],
            )  # fmt: skip
        else:
            tau_a, f_d, setpoint = grip_step(
                imp, reflex, use_reflex, c_l, c_m, c_c, c_i, c_b, c_o, c_p, sp_t, sp_v, fd_t,
                fd_v, lim, state, t, m_theta, m_rate, m_force, m_velocity, m_shear,
            )  # fmt: skip
        if tau_a > torque_limit:
            tau_a = torque_limit
        elif tau_a < -torque_limit:
            tau_a = -torque_limit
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
            out[_FT, col] = shear
            out[_FT_MEAS, col] = m_shear
            col += 1
        checks = (theta, dtheta, force, velocity, tau_a, f_d)
        for q in range(6):
            if not np.isfinite(checks[q]):
                return 1, k, q, checks[q]
        if abs(theta) > RUNAWAY_ANGLE_RAD:
            return 1, k, 0, theta
        tau_reduced = actuation_gain * tau_a
        if k == 0:
            motor = tau_reduced  # a lagging motor starts at rest at the first command
        for i in range(substeps):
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
                # The carried weight at the step's middle: exact for the ramp's mean.
                share = carried_share(t + (i + 0.5) * h, lift_time, lift_duration)
                velocity, distance = object_step(
                    velocity, distance, f_start, force, m_true, gravity * share, h
                )
    return 0, n_periods, -1, 0.0

"""The compiled closed loop of the pinch (numba), apart from the single finger's loop.

The plant (:mod:`bionic_reflex.model.pinch_kernels`) is integrated with classical RK4 at
``T / substeps`` (``T / support_substeps`` while the support is under the object) with the
actuator torques held over each control period ``T``; after each
step the contacts' stick states are projected on their friction cones. Every control period
the fingers' controllers and the grasp layer (:mod:`bionic_reflex.control.grasp`) read the
true (ideal) measurements: each finger's actuated angle and rate, its contact's normal force
and the object's slip along that contact, positive downwards, each through that finger's
sensors (:mod:`bionic_reflex.conditions.sensors`; ideal by default).

Each finger's motor follows its command as the single finger's does (an exact first-order lag
over each step, ``motor_lag``), and a finger with dry joint friction is a hybrid system as the
single finger is (:func:`bionic_reflex.model.joint_friction.breakaway` at the start of each
step; a sliding finger whose rate changes sign within a step sticks at its end).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bionic_reflex.conditions.sensors import sense
from bionic_reflex.control.grasp import (
    FingerControl,
    finger_step,
    grasp_demands,
    reflex_demand,
    sideways_offset_m,
)
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.joint_friction import breakaway
from bionic_reflex.model.pinch_kernels import N_CONTACT_OUT, N_OBJECT, pinch_rates, project_stick
from bionic_reflex.model.pinch_plant import (
    JOINT_COULOMB,
    JOINT_FROZEN,
    JOINT_OTHER,
    JOINT_SLIDING,
    JOINT_STATIC,
    FingerRecord,
)
from bionic_reflex.model.schedule import schedule_value
from bionic_reflex.sim.records import SensorRecord

# Rows of the recording, in order.
PINCH_ROWS = (
    "time_s", "finger_theta1_rad", "thumb_theta1_rad", "finger_normal_force_n",
    "thumb_normal_force_n", "finger_tangential_force_n", "thumb_tangential_force_n",
    "finger_slip_velocity_m_s", "thumb_slip_velocity_m_s", "finger_slip_distance_m",
    "thumb_slip_distance_m", "finger_sliding", "thumb_sliding", "object_x_m", "object_y_m",
    "object_angle_rad", "object_rate_rad_s", "finger_desired_force_n", "thumb_desired_force_n",
    "finger_torque_n_m", "thumb_torque_n_m", "finger_estimate_kg", "thumb_estimate_kg",
    "object_mass_kg", "support_on",
)  # fmt: skip
N_ROWS = len(PINCH_ROWS)


@njit(cache=True)
def _slip_down(out: FloatArray) -> float:
    """The object's sliding velocity along the contact relative to the pad, downwards (m/s)."""
    return float(out[2] * out[5])  # -(−v_t t_y) with t_y = n_x


@njit(cache=True)
def _load_up(out: FloatArray) -> float:
    """The friction force the pad exerts on the object, upwards (N): the load it carries."""
    return float(out[1] * out[5])  # F_t t_y with t_y = n_x


@njit(cache=True)
def _measure(
    sensors: SensorRecord, k: int, theta: float, rate: float, force: float, slip: float,
    shear: float,
) -> tuple[float, float, float, float, float]:  # fmt: skip
    """The five channels as one finger's sensors report them at control period ``k``."""
    true_values = sensors.sensed[0]
    measured = sensors.sensed[1]
    true_values[0] = theta
    true_values[1] = rate
    true_values[2] = force
    true_values[3] = slip
    true_values[4] = shear
    sense(sensors.params, sensors.noise, k, sensors.filter, sensors.line, true_values, measured)
    return measured[0], measured[1], measured[2], measured[3], measured[4]


@njit(cache=True)
def _joint_event(
    fr: FingerRecord, stuck: bool, direction: float, tau: float
) -> tuple[bool, float, bool]:
    """A finger's stick-slip at a step's start under actuator torque ``tau`` (N m).

    Sets its record's stuck flag and Coulomb torque; returns ``(stuck, direction, changed)``,
    ``changed`` if the finger's equations differ from those of the rates last computed.
    """
    joint = fr.joint
    net = fr.act[0] * tau + joint[JOINT_OTHER]
    frozen, stuck, direction = breakaway(stuck, direction, net, joint[JOINT_STATIC])
    flag = 1.0 if frozen else 0.0
    sliding = joint[JOINT_COULOMB] * direction
    changed = flag != joint[JOINT_FROZEN] or sliding != joint[JOINT_SLIDING]
    joint[JOINT_FROZEN] = flag
    joint[JOINT_SLIDING] = sliding
    return stuck, direction, changed


@njit(cache=True)
def pinch_kernel(
    finger: FingerRecord, thumb: FingerRecord, shape: FloatArray, contact: FloatArray,
    support: FloatArray, lift_time: float, gravity: float, mass_times: FloatArray,
    mass_values: FloatArray, y0: FloatArray, ctrl_f: FingerControl, ctrl_t: FingerControl,
    grasp: FloatArray, sens_f: SensorRecord, sens_t: SensorRecord, control_period: float,
    substeps: int, support_substeps: int, n_periods: int, record_every: int, out: FloatArray,
    motor_lag: FloatArray,
) -> tuple[int, int]:  # fmt: skip
    """Run the loop; fill ``out`` (rows :data:`PINCH_ROWS`).

    ``substeps`` RK4 steps per control period, ``support_substeps`` while the object rests on
    the support (whose regularised friction is the stiffest term). ``motor_lag`` (2, 4): each
    finger's motor decay over half and a whole step at ``substeps``, then at
    ``support_substeps`` (all 0: an instant motor).

    Returns ``(status, period)``: 0 on success, 1 if the state became non-finite at that control
    period.
    """
    r1 = finger.basis.shape[1]
    r2 = thumb.basis.shape[1]
    o = 2 * r1 + 2 * r2
    y = y0.copy()
    n = y.shape[0]
    k1 = np.zeros(n)
    k2 = np.zeros(n)
    k3 = np.zeros(n)
    k4 = np.zeros(n)
    tmp = np.zeros(n)
    cs = np.zeros((2, N_CONTACT_OUT))
    scratch = np.zeros((2, N_CONTACT_OUT))
    balance = np.zeros(1)
    slip_dist = np.zeros(2)
    gravity_on = grasp[1] > 0.5
    sensing = False
    for c in range(sens_f.params.shape[0]):
        if sens_f.params[c, 5] > 0.5 or sens_t.params[c, 5] > 0.5:
            sensing = True
    # Joint friction (one-coordinate fingers): stuck (exactly still) or sliding in `direction`.
    dry_f = finger.joint[JOINT_COULOMB] > 0.0 or finger.joint[JOINT_STATIC] > 0.0
    dry_t = thumb.joint[JOINT_COULOMB] > 0.0 or thumb.joint[JOINT_STATIC] > 0.0
    stuck_f = dry_f and y[r1] == 0.0
    stuck_t = dry_t and y[2 * r1 + r2] == 0.0
    dir_f = 1.0 if y[r1] >= 0.0 else -1.0
    dir_t = 1.0 if y[2 * r1 + r2] >= 0.0 else -1.0
    lag_f = motor_lag[0, 1] > 0.0
    lag_t = motor_lag[1, 1] > 0.0
    motor_f = 0.0
    motor_t = 0.0
    col = 0
    mass = schedule_value(mass_times, mass_values, 0.0)
    pinch_rates(finger, thumb, shape, contact, support, lift_time > 0.0, gravity,
                mass, 0.0, 0.0, y, k1, cs)  # fmt: skip
    for k in range(n_periods):
        t = k * control_period
        mass = schedule_value(mass_times, mass_values, t)
        support_on = t < lift_time
        n_sub = support_substeps if support_on else substeps
        h = control_period / n_sub
        th_f, dth_f = float(y[0]), float(y[r1])
        th_t, dth_t = float(y[2 * r1]), float(y[2 * r1 + r2])
        f_f, f_t = cs[0, 0], cs[1, 0]
        v_f, v_t = _slip_down(cs[0]), _slip_down(cs[1])
        s_f, s_t = _load_up(cs[0]), _load_up(cs[1])
        # What the controllers read: each finger's five channels through its own sensors.
        m_th_f, m_dth_f, m_f_f, m_v_f, m_s_f = th_f, dth_f, f_f, v_f, s_f
        m_th_t, m_dth_t, m_f_t, m_v_t, m_s_t = th_t, dth_t, f_t, v_t, s_t
        if sensing:
            m_th_f, m_dth_f, m_f_f, m_v_f, m_s_f = _measure(sens_f, k, th_f, dth_f, f_f, v_f, s_f)
            m_th_t, m_dth_t, m_f_t, m_v_t, m_s_t = _measure(sens_t, k, th_t, dth_t, f_t, v_t, s_t)
        dem_f = reflex_demand(ctrl_f, m_v_f, m_f_f, m_s_f)
        dem_t = reflex_demand(ctrl_t, m_v_t, m_f_t, m_s_t)
        off = sideways_offset_m(ctrl_f, m_th_f, ctrl_t, m_th_t)
        fd_f, fd_t = grasp_demands(
            grasp, balance, t, control_period, dem_f, dem_t, m_f_f, m_f_t, off
        )
        tau_f = finger_step(ctrl_f, gravity_on, t, m_th_f, m_dth_f, m_f_f, fd_f)
        tau_t = finger_step(ctrl_t, gravity_on, t, m_th_t, m_dth_t, m_f_t, fd_t)
        if k % record_every == 0:
            row = (
                t, th_f, th_t, f_f, f_t, cs[0, 1], cs[1, 1], v_f, v_t, slip_dist[0],
                slip_dist[1], cs[0, 3], cs[1, 3], y[o], y[o + 1], y[o + 2], y[o + 5], fd_f,
                fd_t, tau_f, tau_t, -1.0 / ctrl_f.rstate[0], -1.0 / ctrl_t.rstate[0], mass,
                1.0 if support_on else 0.0,
            )  # fmt: skip
            for i in range(N_ROWS):
                out[i, col] = row[i]
            col += 1
        for i in range(n):
            if not np.isfinite(y[i]):
                return 1, k
        if k == 0:
            motor_f = tau_f  # a lagging motor starts at rest at the first command
            motor_t = tau_t
        lag = 2 if support_on else 0
        for _ in range(n_sub):
            # Applied torques at the start, middle and end of the step (exact first-order lag).
            a_f, b_f, c_f = tau_f, tau_f, tau_f
            a_t, b_t, c_t = tau_t, tau_t, tau_t
            if lag_f:
                a_f = motor_f
                b_f = tau_f + (motor_f - tau_f) * motor_lag[0, lag]
                c_f = tau_f + (motor_f - tau_f) * motor_lag[0, lag + 1]
                motor_f = c_f
            if lag_t:
                a_t = motor_t
                b_t = tau_t + (motor_t - tau_t) * motor_lag[1, lag]
                c_t = tau_t + (motor_t - tau_t) * motor_lag[1, lag + 1]
                motor_t = c_t
            if dry_f or dry_t:
                changed = False
                if dry_f:
                    stuck_f, dir_f, changed = _joint_event(finger, stuck_f, dir_f, a_f)
                if dry_t:
                    stuck_t, dir_t, changed_t = _joint_event(thumb, stuck_t, dir_t, a_t)
                    changed = changed or changed_t
                if changed:
                    pinch_rates(finger, thumb, shape, contact, support, support_on, gravity,
                                mass, a_f, a_t, y, k1, cs)  # fmt: skip
            for i in range(n):
                tmp[i] = y[i] + 0.5 * h * k1[i]
            pinch_rates(finger, thumb, shape, contact, support, support_on, gravity,
                        mass, b_f, b_t, tmp, k2, scratch)  # fmt: skip
            for i in range(n):
                tmp[i] = y[i] + 0.5 * h * k2[i]
            pinch_rates(finger, thumb, shape, contact, support, support_on, gravity,
                        mass, b_f, b_t, tmp, k3, scratch)  # fmt: skip
            for i in range(n):
                tmp[i] = y[i] + h * k3[i]
            pinch_rates(finger, thumb, shape, contact, support, support_on, gravity,
                        mass, c_f, c_t, tmp, k4, scratch)  # fmt: skip
            for i in range(n):
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            # A sliding finger whose rate changed sign within the step sticks.
            if dry_f and finger.joint[JOINT_FROZEN] < 0.5 and y[r1] * dir_f <= 0.0:
                y[r1] = 0.0
                stuck_f = True
            if dry_t and thumb.joint[JOINT_FROZEN] < 0.5 and y[2 * r1 + r2] * dir_t <= 0.0:
                y[2 * r1 + r2] = 0.0
                stuck_t = True
            # The terms at the step's end serve as the next step's first stage, unless the
            # stick states must be projected on the cones of the normal forces there.
            pinch_rates(finger, thumb, shape, contact, support, support_on, gravity,
                        mass, c_f, c_t, y, k1, cs)  # fmt: skip
            projected = False
            for c in range(2):
                slip_dist[c] += h * _slip_down(cs[c])
                s = y[o + N_OBJECT + c]
                p = project_stick(s, contact, cs[c, 0])
                if p != s:
                    y[o + N_OBJECT + c] = p
                    projected = True
            if projected:
                pinch_rates(finger, thumb, shape, contact, support, support_on,
                            gravity, mass, c_f, c_t, y, k1, cs)  # fmt: skip
    return 0, n_periods

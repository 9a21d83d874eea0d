"""The robust force law's settled touch (``touch_press_ramp_s > 0``; docs/guide/stability.md).

A rebound from the face stops the approach; the free-space law holds the finger with part of its
damping, then a ramped press is added on the resting finger, and the touch starts the contact law
from the force that press holds (:mod:`bionic_reflex.control.robust_force`).
"""

from __future__ import annotations

from bionic_reflex._jit import step_jit
from bionic_reflex.control.robust_force_terms import (
    _ACT_GAIN,
    _B_J,
    _BETA,
    _DT,
    _F_ON,
    _H_E,
    _M_J,
    _T_PRESS,
    _THETA_E,
    APPROACHING,
    approach_reference,
    contact_law,
    position_torque,
)
from bionic_reflex.model.finger import FloatArray

# The model reference's value in the hold and the press.
SETTLING = -2.0
# The settled touch (touch_press_ramp_s > 0). HOLD_RAMPS: the hold after a rebound, in press
# ramps. LATE_TIME_CONSTANTS: the reference past the face, in free-space time constants
# 2 M_j / B_j at the approach speed, after which the finger is taken to be on the face, moving
# or not (held short of it by stiction, or touching below f_on); a still finger is taken to be
# on it after one. HOLD_DAMPING: the share of the free-space law's rate damping kept in the hold
# and the press. A finger bouncing between the face and the free-space law's spring does so at
# 30-50 Hz, where the rate measurement and the motor (5-8 ms late under real-hand's delays)
# put the damping 60-110 deg behind: in full it pumps the bounce (a frictionless finger on a
# 60-90 kN/m face hammered it at 3-8 times the preload), without it nothing damps a soft
# contact's bounce. All three were chosen on seeds 0-1 of 500 design draws of the grasp-and-lift
# Monte Carlo (docs/guide/stability.md, "The settled touch").
HOLD_RAMPS = 0.6
LATE_TIME_CONSTANTS = 5.0
HOLD_DAMPING = 0.5


@step_jit
def settled_touch(
    params: FloatArray, dp: float, slope: float, h: float, theta: float, dtheta: float,
    force: float, desired_force: float, position: float, position_rate: float,
    position_integral: float, filtered_force: float, settling: bool, speed: float,
) -> tuple[float, bool, float, float, float, float, float, bool]:  # fmt: skip
    """The contact phase before the touch with the settled touch (``touch_press_ramp_s > 0``).

    While approaching, ``position`` and ``position_rate`` are the approach's reference (rad,
    rad/s); while settling, the stopped reference (rad) and the press ramp ``p`` (N, negative
    during the hold). The touch is the force through the law's low-pass at ``f_on``.
    """
    dt = params[_DT]
    f_on = params[_F_ON]
    touch_force = filtered_force + params[_BETA] * (force - filtered_force)
    sign = 1.0 if h >= 0.0 else -1.0
    target = desired_force if desired_force > f_on else f_on
    ramp_s = params[_T_PRESS]
    if touch_force >= f_on:
        # The touch: the force law starts from the force the finger's torque presses with.
        pressing = (
            position_torque(
                params, dp, slope, theta, dtheta, position,
                0.0 if settling else position_rate,
                position_integral
                + (params[_H_E] * position_rate if settling and position_rate > 0.0 else 0.0),
                HOLD_DAMPING if settling else 1.0,
            )
            * params[_ACT_GAIN]
            / params[_H_E]
        )  # fmt: skip
        reference = pressing if pressing > 0.0 else 0.0
        if reference > force:
            reference = force
        tau_a, contact, r0, r1, z, f_f, r_m, ready = contact_law(
            params, dtheta, slope, force, desired_force, reference, 0.0, 0.0,
            touch_force, reference,
        )  # fmt: skip
        return tau_a, contact, r0, r1, z, f_f, r_m, ready
    if not settling:
        next_position, rate, position_integral = approach_reference(
            params, sign, speed, theta, position, position_integral
        )
        past = sign * (next_position - params[_THETA_E])
        # A rebound from the face, or a finger that should have reached it long ago.
        servo_time = 2.0 * params[_M_J] / params[_B_J]
        rebound = past > -speed * servo_time and sign * dtheta < -0.5 * speed
        late = past > speed * LATE_TIME_CONSTANTS * servo_time
        resting = past > speed * servo_time and abs(dtheta) < 0.5 * speed
        if not (rebound or late or resting):
            tau_a = position_torque(
                params, dp, slope, theta, dtheta, next_position, rate, position_integral, 1.0
            )
            return (
                tau_a, True, next_position, rate, position_integral, touch_force, APPROACHING,
                True,
            )  # fmt: skip
        position = next_position
        position_rate = 0.0 if resting and not rebound else -HOLD_RAMPS * target
    # The hold, then the press ramp: held while the finger moves toward the face faster than
    # half the approach speed (stiction let go), so that the press does not drive it on.
    ramp = position_rate
    if ramp > target:
        ramp = target
    elif sign * dtheta < 0.5 * speed:
        ramp += dt * target / ramp_s
    press = ramp if ramp > 0.0 else 0.0
    tau_a = position_torque(
        params, dp, slope, theta, dtheta, position, 0.0,
        position_integral + params[_H_E] * press, HOLD_DAMPING,
    )  # fmt: skip
    return tau_a, True, position, ramp, position_integral, touch_force, SETTLING, True

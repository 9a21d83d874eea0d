"""The robust force law's compiled pieces (:mod:`bionic_reflex.control.robust_force`).

Its packed offsets, the free-space torque, the approach's reference and the contact law after
the touch, shared by the law and its settled touch (:mod:`bionic_reflex.control.robust_touch`).
"""

from __future__ import annotations

from bionic_reflex._jit import step_jit
from bionic_reflex.control.impedance import actuator_torque
from bionic_reflex.control.robust_force_gains import LAW_INDEX, ROBUST_FORCE_PARAMS
from bionic_reflex.model.finger import FloatArray

_M_J, _B_J, _K_J, _F_ON, _ACT_GAIN, _TAU_MAX, _THETA_E = ROBUST_FORCE_PARAMS.offsets(
    "m", "b", "k", "f_on", "act_gain", "tau_max", "theta_e"
)
(
    _LAMBDA, _B_D, _DZ, _Z_MAX, _BETA, _A11, _A12, _A21, _A22, _B1, _B2, _DT, _KI_POS, _DZ_POS,
    _F_COMP, _F_COMP_RATE, _GAMMA, _P11, _P12, _P21, _P22, _PB1, _PB2, _K_TOUCH, _W_APPROACH, _H_E,
    _T_PRESS,
) = ROBUST_FORCE_PARAMS.offsets(*ROBUST_FORCE_PARAMS.names[LAW_INDEX + 1 :])  # fmt: skip
# The model reference's value in the contact phase before the touch (a force reference is
# never negative): the law is closing on the face under position control.
APPROACHING = -1.0


@step_jit
def dead_zone(error: float, width: float) -> float:
    """``error`` with the band ``[-width, width]`` taken out: 0 inside, shifted toward 0 outside.

    Keeps the integrators from winding on noise and on the stiction band (units of ``error``).
    """
    if error > width:
        return error - width
    if error < -width:
        return error + width
    return 0.0


@step_jit
def position_torque(
    params: FloatArray, dp: float, slope: float, theta: float, dtheta: float, position: float,
    position_rate: float, position_integral: float, damping_share: float,
) -> float:  # fmt: skip
    """The actuator torque (N m) of the paper's free-space law on a moving reference.

    ``position`` (rad) moving at ``position_rate`` (rad/s), plus the position integral (N m),
    without the paper's cancellation of the measured contact torque (a late force's positive
    feedback); ``damping_share`` of its rate damping (1: the paper's).
    """
    damping = damping_share * params[_B_J]
    u = (damping * (position_rate - dtheta) + params[_K_J] * (position - theta)) / params[_M_J]
    return actuator_torque(params, dp * u + 0.5 * slope * dtheta * dtheta + position_integral)


@step_jit
def approach_reference(
    params: FloatArray, sign: float, speed: float, theta: float, position: float,
    position_integral: float,
) -> tuple[float, float, float]:  # fmt: skip
    """The approach's next reference (rad), its rate (rad/s) and the position integral (N m).

    The reference closes on the face at the rate ``w_a`` of the gap, never slower than
    ``speed`` (rad/s; ``sign`` the direction of the face), and at that speed past it; the
    position integral runs only while the reference is that slow, so that it does not wind up
    on the position loop's lag behind a faster one.
    """
    dt = params[_DT]
    rate = params[_W_APPROACH] * (params[_THETA_E] - position) * sign
    if rate < speed:
        rate = speed
    rate *= sign
    next_position = position + dt * rate
    if abs(rate) <= speed:
        error = dead_zone(next_position - theta, params[_DZ_POS])
        position_integral += params[_KI_POS] * dt * error
    return next_position, rate, position_integral


@step_jit
def contact_law(
    params: FloatArray, dtheta: float, slope: float, force: float,
    desired_force: float, reference: float, reference_rate: float, integral: float,
    filtered_force: float, model_reference: float,
) -> tuple[float, bool, float, float, float, float, float, bool]:  # fmt: skip
    """One period of the contact law after the touch, from its state (module docstring)."""
    dt = params[_DT]
    r = params[_A11] * reference + params[_A12] * reference_rate + params[_B1] * desired_force
    r_dot = params[_A21] * reference + params[_A22] * reference_rate + params[_B2] * desired_force
    filtered_force += params[_BETA] * (force - filtered_force)
    model_reference += params[_GAMMA] * (r - model_reference)
    error = dead_zone(model_reference - filtered_force, params[_DZ])
    integral += params[_LAMBDA] * dt * error
    limit_z = params[_Z_MAX]
    if integral > limit_z:
        integral = limit_z
    elif integral < -limit_z:
        integral = -limit_z
    friction = params[_F_COMP] * r_dot / (abs(r_dot) + params[_F_COMP_RATE])
    # The lever arm at the object angle, not at the measured one: H(theta) at a late, quantised
    # angle is a late position feedback of H' f, which pumps the contact resonance (2/s at
    # 1 kN/m and 5 N). At rest the integrator removes the difference (under 1.5 % at 32 mrad).
    damping = params[_B_D] * dtheta - 0.5 * slope * dtheta * dtheta
    tau_reduced = params[_H_E] * (r + integral) + friction - damping
    tau_a = actuator_torque(params, tau_reduced)
    return tau_a, True, r, r_dot, integral, filtered_force, model_reference, True

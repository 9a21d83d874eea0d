"""Compiled equations of the pinch plant (numba): the fingers, the contacts and the object.

State vector ``y`` (SI): the finger's ``theta`` (r1) and ``theta_d`` (r1), the thumb's (r2, r2),
the object's ``(x, y, phi, v_x, v_y, omega)`` and the two contacts' tangential stick states
``s`` (m). Each finger obeys the reduced Euler-Lagrange equation (paper Eq. (7) with gravity in
the plane and the tip force of the contact)::

    D' theta_dd = L^T r tau_a - L^T (C L theta_d + G) - K_p theta - C_p theta_d + (J L)^T F

``D' = L^T D L``, ``F`` the force the object exerts on the pad centre (world frame, mapped to the
base frame by the mounting) and ``K_p``, ``C_p`` the passive joints' spring-damper. The object:
``m a = m g + sum(-F_i) + F_support`` and ``I omega_d = sum (x_i - c) x (-F_i) + ...``.

**Contact** (pad centre ``p``, object signed distance ``d(p)`` and outward normal ``n``,
surface point ``x_s = p - d n``): penetration ``delta = r_p - d``, normal force
``f_n = max(0, k delta + c delta_d)``. The relative velocity of the pad centre against the
object's material point at ``x_s`` has the tangential part ``v_t = t . v_rel``
(``t = (-n_y, n_x)``). Friction is Coulomb with a stick state: the tangential spring ``s``
(``s_d = v_t`` while sticking, 0 while sliding or apart) gives ``F_t = k_t s + c_t v_t``
while ``|F_t| <= mu f_n`` (stick); beyond it
``F_t = mu f_n sign`` and the contact slides, and after each step ``s`` is projected back
on ``|k_t s| <= mu f_n`` (:func:`project_stick`). The pad gets ``f_n n - F_t t``; the object
the opposite at ``x_s``.

**Joint friction** (a one-coordinate finger, :mod:`bionic_reflex.model.joint_friction`): the
reflected Coulomb torque of the sliding direction the loop set and ``b' theta_d`` oppose the
motion; while the loop holds the joints stuck the finger's acceleration is 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bionic_reflex._jit import step_jit
from bionic_reflex.model import finger_kernels as fk
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.pinch_plant import (
    JOINT_COULOMB,
    JOINT_FROZEN,
    JOINT_OTHER,
    JOINT_SLIDING,
    JOINT_STATIC,
    JOINT_VISCOUS,
    FingerRecord,
)
from bionic_reflex.model.pinch_scalar import (
    ContactTerms,
    contact_terms,
    store_contact,
    support_terms,
    terms_3,
)

# Per-contact outputs of contact_force: normal force, tangential force, slip rate, sliding flag,
# penetration, normal x, normal y, surface point x, y, stick state rate.
N_CONTACT_OUT = 10
N_OBJECT = 6


@njit(cache=True)
def finger_kinematics(
    fr: FingerRecord, theta: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Joint angles ``q`` (n), pad centre (2, world, m) and its Jacobian ``dp/dtheta`` (2, r)."""
    q = fr.basis @ theta + fr.offset
    tip = fk.fingertip_position(fr.lengths, q)
    jac = fk.fingertip_jacobian(fr.lengths, q) @ fr.basis
    cb, sb, mir = fr.frame[2], fr.frame[3], fr.frame[4]
    world = np.empty(2)
    world[0] = fr.frame[0] + cb * tip[0] - sb * mir * tip[1]
    world[1] = fr.frame[1] + sb * tip[0] + cb * mir * tip[1]
    jw = np.empty_like(jac)
    jw[0, :] = cb * jac[0, :] - sb * mir * jac[1, :]
    jw[1, :] = sb * jac[0, :] + cb * mir * jac[1, :]
    return q, world, jw


@njit(cache=True)
def finger_terms(
    fr: FingerRecord, theta: FloatArray, dtheta: FloatArray, gravity: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """A finger's terms ``(D', bias, tip, J)`` at one state.

    The reduced inertia (r, r), the generalised forces other than the actuator and the tip's, ``bias
    = L^T (C dq + G) + K_p theta + C_p theta_d`` (r), the pad centre (2) and its Jacobian (2, r),
    world frame, SI.
    """
    q, tip, jw = finger_kinematics(fr, theta)
    dq = fr.basis @ dtheta
    d = fk.mass_matrix(fr.lengths, fr.masses, fr.coms, fr.inertias, q)
    c = fk.coriolis_matrix(fr.lengths, fr.masses, fr.coms, fr.inertias, q, dq)
    # Gravity (0, -g) in the base frame: rotate back by -beta, then reflect.
    cb, sb, mir = fr.frame[2], fr.frame[3], fr.frame[4]
    g_local = np.empty(2)
    g_local[0] = sb * -gravity
    g_local[1] = mir * (cb * -gravity)
    g = fk.gravity_torque(fr.lengths, fr.masses, fr.coms, q, g_local)
    dp = fr.basis.T @ d @ fr.basis
    bias = fr.basis.T @ (c @ dq + g) + fr.passive_k * theta + fr.passive_c * dtheta
    return dp, bias, tip, jw


@step_jit
def gravity_1dof(
    lengths: FloatArray, masses: FloatArray, coms: FloatArray, basis: FloatArray,
    offset: FloatArray, theta: float, gx: float, gy: float,
) -> float:  # fmt: skip
    """``G' = -sum_i m_i v_i . g`` (N m) of a chain with one independent coordinate.

    ``v_i`` is link ``i``'s centre-of-mass velocity per unit ``theta_d`` (as in
    :func:`~bionic_reflex.model.finger_kernels.reduced_terms_1dof`) and ``g = (gx, gy)``
    gravity in the base frame; one pass, no allocation.
    """
    phi = 0.0
    w = 0.0
    vx = 0.0  # velocity of joint i's origin per unit theta_d
    vy = 0.0
    acc = 0.0
    for i in range(lengths.shape[0]):
        phi += basis[i] * theta + offset[i]
        w += basis[i]
        c = math.cos(phi)
        s = math.sin(phi)
        acc -= masses[i] * ((vx - coms[i] * w * s) * gx + (vy + coms[i] * w * c) * gy)
        vx -= lengths[i] * w * s
        vy += lengths[i] * w * c
    return acc


@step_jit
def finger_terms_1dof(
    fr: FingerRecord, theta: float, gravity: float
) -> tuple[float, float, float, float, float, float, float]:
    """A one-coordinate finger's ``(D', dD'/dtheta, G', tip x, tip y, J x, J y)`` (world, SI).

    The allocation-free path of :func:`finger_terms` for ``r = 1``: the Coriolis term is then
    ``1/2 dD'/dtheta theta_d^2``.
    """
    cb, sb, mir = fr.frame[2], fr.frame[3], fr.frame[4]
    gx = sb * -gravity
    gy = mir * (cb * -gravity)
    if fr.lengths.shape[0] == 3:
        dp, slope, g, tx, ty, jx, jy = terms_3(fr, theta, gx, gy)
    else:
        dp, slope, tx, ty, jx, jy = fk.reduced_terms_1dof(
            fr.lengths, fr.masses, fr.coms, fr.inertias, fr.basis0, fr.offset, theta
        )
        g = gravity_1dof(fr.lengths, fr.masses, fr.coms, fr.basis0, fr.offset, theta, gx, gy)
    px = fr.frame[0] + cb * tx - sb * mir * ty
    py = fr.frame[1] + sb * tx + cb * mir * ty
    return dp, slope, g, px, py, cb * jx - sb * mir * jy, sb * jx + cb * mir * jy


@njit(cache=True)
def contact_force(
    shape: FloatArray, contact: FloatArray, pad: float, tip: FloatArray, v_tip: FloatArray,
    pose: FloatArray, stick: float, out: FloatArray,
) -> tuple[float, float]:  # fmt: skip
    """The force of the object on the pad centre ``(F_x, F_y)`` (N, world).

    Fills ``out`` (:data:`N_CONTACT_OUT` entries) with the contact's normal and tangential
    force, slip rate, sliding flag, penetration, normal, surface point and stick state rate.
    ``pose`` is the object's ``(x, y, phi, v_x, v_y, omega)``.
    """
    return contact_force_xy(
        shape, contact, pad, tip[0], tip[1], v_tip[0], v_tip[1], pose, stick, out
    )


@step_jit
def contact_force_xy(
    shape: FloatArray, contact: FloatArray, pad: float, tip_x: float, tip_y: float,
    v_x: float, v_y: float, pose: FloatArray, stick: float, out: FloatArray,
) -> tuple[float, float]:  # fmt: skip
    """:func:`contact_force` with the pad centre's position and velocity as scalars."""
    terms = contact_terms(
        shape, contact, pad, tip_x, tip_y, v_x, v_y, pose[0], pose[1], pose[2], pose[3],
        pose[4], pose[5], stick,
    )  # fmt: skip
    store_contact(terms, out)
    return terms[0], terms[1]


@step_jit
def project_stick(stick: float, contact: FloatArray, normal_force: float) -> float:
    """The stick state clipped to the friction cone ``|k_t s| <= mu f_n`` (m)."""
    limit = float(contact[4] * normal_force / contact[2])
    if stick > limit:
        return limit
    if stick < -limit:
        return -limit
    return float(stick)


@njit(cache=True)
def support_force(
    shape: FloatArray, support: FloatArray, pose: FloatArray
) -> tuple[float, float, float]:
    """Force ``(F_x, F_y)`` (N) and moment (N m) of the support surface on the object."""
    return support_terms(shape, support, pose[1], pose[2], pose[3], pose[4], pose[5])


@step_jit
def joint_acceleration(
    fr: FingerRecord, tau: float, drive: float, rate: float, inertia: float
) -> float:
    """A one-coordinate finger's ``theta_dd`` (rad/s^2) under its joints' friction.

    ``drive`` is every torque on ``theta1`` but the friction's (N m), ``inertia`` ``D'``. Stores
    the torque other than the actuator's for the loop's breakaway check; frictionless, the
    acceleration is ``drive / D'`` as without the friction's terms.
    """
    joint = fr.joint
    if joint[JOINT_COULOMB] == 0.0 and joint[JOINT_STATIC] == 0.0 and joint[JOINT_VISCOUS] == 0.0:
        return drive / inertia
    joint[JOINT_OTHER] = drive - fr.act[0] * tau
    if joint[JOINT_FROZEN] > 0.5:
        return 0.0
    return float((drive - (joint[JOINT_SLIDING] + joint[JOINT_VISCOUS] * rate)) / inertia)


@step_jit
def _finger_1dof(
    fr: FingerRecord, shape: FloatArray, contact: FloatArray, gravity: float, tau: float,
    theta: float, rate: float, y: FloatArray, o: int, stick: float,
) -> tuple[float, ContactTerms]:  # fmt: skip
    """A one-coordinate finger's acceleration (rad/s^2) and its contact's :func:`contact_terms`."""
    dp1, slope, g1, px, py, jx, jy = finger_terms_1dof(fr, theta, gravity)
    terms = contact_terms(
        shape, contact, fr.pad, px, py, jx * rate, jy * rate, y[o], y[o + 1], y[o + 2],
        y[o + 3], y[o + 4], y[o + 5], stick,
    )  # fmt: skip
    drive = fr.act[0] * tau - 0.5 * slope * rate * rate - g1 + jx * terms[0] + jy * terms[1]
    return joint_acceleration(fr, tau, drive, rate, dp1), terms


@step_jit
def _rates_1dof(
    finger: FingerRecord, thumb: FingerRecord, shape: FloatArray, contact: FloatArray,
    support: FloatArray, support_on: bool, gravity: float, mass: float, tau_f: float,
    tau_t: float, y: FloatArray, dy: FloatArray, contacts: FloatArray,
) -> None:  # fmt: skip
    """:func:`pinch_rates` of two one-coordinate fingers on scalars: no views, no allocation."""
    o = 4
    acc_f, cf = _finger_1dof(finger, shape, contact, gravity, tau_f, y[0], y[1], y, o, y[o + 6])
    acc_t, ct = _finger_1dof(thumb, shape, contact, gravity, tau_t, y[2], y[3], y, o, y[o + 7])
    dy[0] = y[1]
    dy[1] = acc_f
    dy[2] = y[3]
    dy[3] = acc_t
    ox = y[o]
    oy = y[o + 1]
    fx_obj = 0.0
    fy_obj = -mass * gravity
    m_obj = 0.0
    fx_obj -= cf[0]
    fy_obj -= cf[1]
    m_obj -= (cf[9] - ox) * cf[1] - (cf[10] - oy) * cf[0]
    fx_obj -= ct[0]
    fy_obj -= ct[1]
    m_obj -= (ct[9] - ox) * ct[1] - (ct[10] - oy) * ct[0]
    if support_on:
        sx, sy, sm = support_terms(shape, support, oy, y[o + 2], y[o + 3], y[o + 4], y[o + 5])
        fx_obj += sx
        fy_obj += sy
        m_obj += sm
    dy[o] = y[o + 3]
    dy[o + 1] = y[o + 4]
    dy[o + 2] = y[o + 5]
    dy[o + 3] = fx_obj / mass
    dy[o + 4] = fy_obj / mass
    dy[o + 5] = m_obj / (mass * shape[4])
    dy[o + 6] = cf[11]
    dy[o + 7] = ct[11]
    store_contact(cf, contacts[0])
    store_contact(ct, contacts[1])


@njit(cache=True)
def pinch_rates(
    finger: FingerRecord, thumb: FingerRecord, shape: FloatArray, contact: FloatArray,
    support: FloatArray, support_on: bool, gravity: float, mass: float, tau_f: float,
    tau_t: float, y: FloatArray, dy: FloatArray, contacts: FloatArray,
) -> None:  # fmt: skip
    """The state's time derivative ``dy`` at ``y``.

    For actuator torques ``tau_f``, ``tau_t`` (N m) and object mass ``mass`` (kg); ``contacts`` (2,
    :data:`N_CONTACT_OUT`) receives the contacts' outputs.
    """
    r1 = finger.basis.shape[1]
    r2 = thumb.basis.shape[1]
    if r1 == 1 and r2 == 1:
        _rates_1dof(finger, thumb, shape, contact, support, support_on, gravity, mass, tau_f,
                    tau_t, y, dy, contacts)  # fmt: skip
        return
    o = 2 * r1 + 2 * r2
    pose = y[o : o + N_OBJECT]
    inertia = mass * shape[4]
    fx_obj = 0.0
    fy_obj = -mass * gravity
    m_obj = 0.0
    base = 0
    for k in range(2):
        fr = finger if k == 0 else thumb
        r = r1 if k == 0 else r2
        tau = tau_f if k == 0 else tau_t
        stick = y[o + N_OBJECT + k]
        if r == 1:  # the usual finger: scalar terms, no allocation
            dp1, slope, g1, px, py, jx, jy = finger_terms_1dof(fr, y[base], gravity)
            rate = y[base + 1]
            fx, fy = contact_force_xy(
                shape, contact, fr.pad, px, py, jx * rate, jy * rate, pose, stick, contacts[k]
            )
            dy[base] = rate
            drive = fr.act[0] * tau - 0.5 * slope * rate * rate - g1 + jx * fx + jy * fy
            dy[base + 1] = joint_acceleration(fr, tau, drive, rate, dp1)
        else:
            theta = y[base : base + r]
            dtheta = y[base + r : base + 2 * r]
            dp, bias, tip, jw = finger_terms(fr, theta, dtheta, gravity)
            v_tip = jw @ dtheta
            fx, fy = contact_force(shape, contact, fr.pad, tip, v_tip, pose, stick, contacts[k])
            rhs = fr.act * tau - bias + jw[0, :] * fx + jw[1, :] * fy
            dy[base : base + r] = dtheta
            dy[base + r : base + 2 * r] = np.linalg.solve(dp, rhs)
        fx_obj -= fx
        fy_obj -= fy
        m_obj -= (contacts[k, 7] - pose[0]) * fy - (contacts[k, 8] - pose[1]) * fx
        dy[o + N_OBJECT + k] = contacts[k, 9]
        base += 2 * r
    if support_on:
        sx, sy, sm = support_force(shape, support, pose)
        fx_obj += sx
        fy_obj += sy
        m_obj += sm
    dy[o] = pose[3]
    dy[o + 1] = pose[4]
    dy[o + 2] = pose[5]
    dy[o + 3] = fx_obj / mass
    dy[o + 4] = fy_obj / mass
    dy[o + 5] = m_obj / inertia

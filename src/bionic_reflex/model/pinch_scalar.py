"""Scalar parts of the pinch plant (numba): no array views, no allocation.

The pad contact and the support on the object's pose as scalars, and a three-link finger's
reduced terms with its gravity torque in one pass; :mod:`bionic_reflex.model.pinch_kernels`
builds the rates of two one-coordinate fingers from them, and its array-based functions
wrap them (the equations are documented there).
"""

from __future__ import annotations

import math

import numpy as np

from bionic_reflex._jit import step_jit
from bionic_reflex.model import finger_kernels as fk
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.pinch_plant import FingerRecord
from bionic_reflex.model.pinch_shapes import shape_distance, support_point

# What the scalar contact returns: the force on the pad (x, y), then the contact's outputs
# (pinch_kernels.N_CONTACT_OUT of them).
ContactTerms = tuple[float, ...]


@step_jit
def terms_3(
    fr: FingerRecord, theta: float, gx: float, gy: float
) -> tuple[float, float, float, float, float, float, float]:
    """A three-link chain's ``(D', dD'/dtheta, G', tip x, tip y, J x, J y)`` (base frame, SI).

    :func:`~bionic_reflex.model.finger_kernels.reduced_terms_1dof` and
    :func:`~bionic_reflex.model.pinch_kernels.gravity_1dof` in one pass on the same sines and
    cosines: the same arithmetic, bit for bit.
    """
    b, off, m, cm, ii, ln = fr.basis0, fr.offset, fr.masses, fr.coms, fr.inertias, fr.lengths
    w0 = 0.0 + b[0]
    w1 = w0 + b[1]
    w2 = w1 + b[2]
    phi0 = 0.0 + (b[0] * theta + off[0])
    phi1 = phi0 + (b[1] * theta + off[1])
    phi2 = phi1 + (b[2] * theta + off[2])
    c0, s0 = np.cos(phi0), np.sin(phi0)
    c1, s1 = np.cos(phi1), np.sin(phi1)
    c2, s2 = np.cos(phi2), np.sin(phi2)
    # G' = -sum m_i v_i . g with v_i link i's centre velocity from the running sums (vx, vy).
    g = 0.0 - m[0] * ((0.0 - cm[0] * w0 * s0) * gx + (0.0 + cm[0] * w0 * c0) * gy)
    px, py, vx, vy, ax, ay, dp, slope = fk._link_sums(
        m[0], cm[0], ii[0], ln[0], w0, c0, s0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    )
    g -= m[1] * ((vx - cm[1] * w1 * s1) * gx + (vy + cm[1] * w1 * c1) * gy)
    px, py, vx, vy, ax, ay, dp, slope = fk._link_sums(
        m[1], cm[1], ii[1], ln[1], w1, c1, s1, px, py, vx, vy, ax, ay, dp, slope
    )
    g -= m[2] * ((vx - cm[2] * w2 * s2) * gx + (vy + cm[2] * w2 * c2) * gy)
    px, py, vx, vy, ax, ay, dp, slope = fk._link_sums(
        m[2], cm[2], ii[2], ln[2], w2, c2, s2, px, py, vx, vy, ax, ay, dp, slope
    )
    return dp, slope, g, px, py, vx, vy


@step_jit
def store_contact(terms: ContactTerms, out: FloatArray) -> None:
    """The outputs of :func:`contact_terms` into the 1-D ``out``."""
    out[0] = terms[2]
    out[1] = terms[3]
    out[2] = terms[4]
    out[3] = terms[5]
    out[4] = terms[6]
    out[5] = terms[7]
    out[6] = terms[8]
    out[7] = terms[9]
    out[8] = terms[10]
    out[9] = terms[11]


@step_jit
def contact_terms(
    shape: FloatArray, contact: FloatArray, pad: float, tip_x: float, tip_y: float,
    v_x: float, v_y: float, ox: float, oy: float, phi: float, ovx: float, ovy: float,
    omega: float, stick: float,
) -> ContactTerms:  # fmt: skip
    """The contact on scalars: ``(F_x, F_y)`` on the pad, then the contact's 10 outputs."""
    c = math.cos(phi)
    s = math.sin(phi)
    rx = tip_x - ox
    ry = tip_y - oy
    d, nbx, nby, _ = shape_distance(shape, c * rx + s * ry, -s * rx + c * ry)
    nx = c * nbx - s * nby
    ny = s * nbx + c * nby
    xs = tip_x - d * nx
    ys = tip_y - d * ny
    # Velocity of the pad centre relative to the object's material point at x_s.
    vrx = v_x - (ovx - omega * (ys - oy))
    vry = v_y - (ovy + omega * (xs - ox))
    delta = pad - d
    tx = -ny
    ty = nx
    v_t = tx * vrx + ty * vry
    f_n = 0.0
    if delta > 0.0:
        f_n = contact[0] * delta - contact[1] * (nx * vrx + ny * vry)
        if f_n < 0.0:
            f_n = 0.0
    cap = contact[4] * f_n
    f_t = contact[2] * stick + contact[3] * v_t
    sliding = 0.0
    if f_n <= 0.0:
        f_t = 0.0  # out of contact: no friction, and no slip to report
    elif f_t > cap:
        f_t = cap
        sliding = 1.0
    elif f_t < -cap:
        f_t = -cap
        sliding = 1.0
    # The stick spring stretches only while the contact sticks; out of contact or sliding it
    # holds (and the loop's projection relaxes it onto the cone).
    return (
        f_n * nx - f_t * tx, f_n * ny - f_t * ty, f_n, f_t, v_t if sliding > 0.5 else 0.0,
        sliding, delta, nx, ny, xs, ys, v_t if f_n > 0.0 and sliding < 0.5 else 0.0,
    )  # fmt: skip


@step_jit
def support_terms(
    shape: FloatArray, support: FloatArray, oy: float, phi: float, ovx: float, ovy: float,
    omega: float,
) -> tuple[float, float, float]:  # fmt: skip
    """:func:`support_force` on the object's height, angle and velocities as scalars."""
    c = math.cos(phi)
    s = math.sin(phi)
    # Lowest point: the support point along world -Y, (-s, -c) in the body frame, rotated back.
    bx, by = support_point(shape, -s, -c)
    px = c * bx - s * by
    py = s * bx + c * by
    pen = support[0] - (oy + py)
    if pen <= 0.0:
        return 0.0, 0.0, 0.0
    vx = ovx - omega * py
    vy = ovy + omega * px
    f_n = support[1] * pen - support[2] * vy
    if f_n < 0.0:
        f_n = 0.0
    f_t = -support[3] * f_n * math.tanh(vx / support[4])
    return f_t, f_n, px * f_n - py * f_t

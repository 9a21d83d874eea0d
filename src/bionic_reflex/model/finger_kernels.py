"""Compiled closed-form kernels of the planar chain: kinematics, mass matrix and its derivative.

These pure functions over float64 arrays are the single implementation of the finger's equations.
:class:`bionic_reflex.PlanarFinger` wraps them for users, the reduced model contracts them with the
constraint basis, and the simulation loop and the controllers call them from compiled code.

Notation (all in the base frame, the finger plane X-Y): ``phi[i]`` is the absolute angle of link
``i``, ``o[k]`` the origin of joint ``k``, ``p_c[i]`` the centre of mass of link ``i`` and
``R`` the rotation by +90 deg, ``R (x, y) = (-y, x)``. Then

* the linear-velocity Jacobian of ``p_c[i]`` has columns ``R (p_c[i] - o[k])`` for ``k <= i``;
* ``D[k, l] = sum_{i >= max(k, l)} m_i (p_c[i] - o[k]) . (p_c[i] - o[l]) + I_i``;
* rotating joint ``m`` moves every point distal to it by ``R (p - o[m])``, which gives
  ``dD/dq`` in closed form (see :func:`mass_matrix_derivative`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

# numba ignores the annotations: they are for the type checker and the reader.
_Array = npt.NDArray[np.float64]
_Terms = tuple[float, float, float, float, float, float]


@njit(cache=True)
def chain_points(lengths: _Array, coms: _Array, q: _Array) -> tuple[_Array, _Array]:
    """Joint origins (n + 1, 2) (the last row is the fingertip) and centres of mass (n, 2), m."""
    n = lengths.shape[0]
    origins = np.zeros((n + 1, 2))
    centres = np.zeros((n, 2))
    phi = 0.0
    for i in range(n):
        phi += q[i]
        c = np.cos(phi)
        s = np.sin(phi)
        centres[i, 0] = origins[i, 0] + coms[i] * c
        centres[i, 1] = origins[i, 1] + coms[i] * s
        origins[i + 1, 0] = origins[i, 0] + lengths[i] * c
        origins[i + 1, 1] = origins[i, 1] + lengths[i] * s
    return origins, centres


@njit(cache=True)
def fingertip_position(lengths: _Array, q: _Array) -> _Array:
    """Fingertip position in the base frame (2,), m."""
    x = 0.0
    y = 0.0
    phi = 0.0
    for i in range(lengths.shape[0]):
        phi += q[i]
        x += lengths[i] * np.cos(phi)
        y += lengths[i] * np.sin(phi)
    return np.array([x, y])


@njit(cache=True)
def fingertip_jacobian(lengths: _Array, q: _Array) -> _Array:
    """Fingertip Jacobian d(tip)/dq (2, n), m/rad: column k is R (tip - o[k])."""
    n = lengths.shape[0]
    origins, _ = chain_points(lengths, lengths * 0.5, q)
    jac = np.zeros((2, n))
    for k in range(n):
        dx = origins[n, 0] - origins[k, 0]
        dy = origins[n, 1] - origins[k, 1]
        jac[0, k] = -dy
        jac[1, k] = dx
    return jac


@njit(cache=True)
def com_jacobians(lengths: _Array, coms: _Array, q: _Array) -> _Array:
    """Linear-velocity Jacobians of the link centres of mass (n, 2, n), m/rad."""
    n = lengths.shape[0]
    origins, centres = chain_points(lengths, coms, q)
    jac = np.zeros((n, 2, n))
    for i in range(n):
        for k in range(i + 1):
            jac[i, 0, k] = -(centres[i, 1] - origins[k, 1])
            jac[i, 1, k] = centres[i, 0] - origins[k, 0]
    return jac


@njit(cache=True)
def mass_matrix(
    lengths: _Array, masses: _Array, coms: _Array, inertias: _Array, q: _Array
) -> _Array:
    """Joint-space mass matrix D(q) (n, n), kg m^2."""
    n = lengths.shape[0]
    origins, centres = chain_points(lengths, coms, q)
    d = np.zeros((n, n))
    for k in range(n):
        for l in range(k, n):
            acc = 0.0
            for i in range(l, n):
                ax = centres[i, 0] - origins[k, 0]
                ay = centres[i, 1] - origins[k, 1]
                bx = centres[i, 0] - origins[l, 0]
                by = centres[i, 1] - origins[l, 1]
                acc += masses[i] * (ax * bx + ay * by) + inertias[i]
            d[k, l] = acc
            d[l, k] = acc
    return d


@njit(cache=True)
def mass_matrix_derivative(
    lengths: _Array, masses: _Array, coms: _Array, inertias: _Array, q: _Array
) -> _Array:
    """Partial derivatives of the mass matrix, ``out[m] = dD/dq_m`` (n, n, n), kg m^2/rad.

    With ``a = p_c[i] - o[k]``, ``d a / d q_m = R (p_c[i] - o[max(m, k)])`` for ``m <= i`` (zero
    otherwise), and ``R u . w = u x w`` (the scalar cross product), so
    ``dD[k, l]/dq_m = sum_{i >= max(k, l, m)} m_i [(p_c[i] - o[max(m,k)]) x (p_c[i] - o[l])
    + (p_c[i] - o[max(m,l)]) x (p_c[i] - o[k])]``.
    """
    n = lengths.shape[0]
    origins, centres = chain_points(lengths, coms, q)
    out = np.zeros((n, n, n))
    for m in range(n):
        for k in range(n):
            mk = max(m, k)
            for l in range(k, n):
                ml = max(m, l)
                acc = 0.0
                for i in range(max(l, m), n):
                    cx = centres[i, 0]
                    cy = centres[i, 1]
                    ux = cx - origins[mk, 0]
                    uy = cy - origins[mk, 1]
                    wx = cx - origins[l, 0]
                    wy = cy - origins[l, 1]
                    ax = cx - origins[k, 0]
                    ay = cy - origins[k, 1]
                    bx = cx - origins[ml, 0]
                    by = cy - origins[ml, 1]
                    acc += masses[i] * ((ux * wy - uy * wx) + (bx * ay - by * ax))
                out[m, k, l] = acc
                out[m, l, k] = acc
    return out


@njit(cache=True)
def coriolis_matrix(
    lengths: _Array, masses: _Array, coms: _Array, inertias: _Array, q: _Array, dq: _Array
) -> _Array:
    """Coriolis/centripetal matrix C(q, dq) in Christoffel form (n, n), kg m^2/s.

    ``C[k, j] = sum_i 1/2 (dD[k,j]/dq_i + dD[k,i]/dq_j - dD[i,j]/dq_k) dq_i``, which makes
    ``dD/dt - 2 C`` skew-symmetric.
    """
    n = lengths.shape[0]
    dd = mass_matrix_derivative(lengths, masses, coms, inertias, q)
    c = np.zeros((n, n))
    for k in range(n):
        for j in range(n):
            acc = 0.0
            for i in range(n):
                acc += 0.5 * (dd[i, k, j] + dd[j, k, i] - dd[k, i, j]) * dq[i]
            c[k, j] = acc
    return c


@njit(cache=True)
def gravity_torque(
    lengths: _Array, masses: _Array, coms: _Array, q: _Array, gravity_xy: _Array
) -> _Array:
    """Joint torques that balance gravity, G(q) = -sum_i m_i Jv_i^T g (n,), N m."""
    jac = com_jacobians(lengths, coms, q)
    n = lengths.shape[0]
    g = np.zeros(n)
    for i in range(n):
        for k in range(n):
            g[k] -= masses[i] * (jac[i, 0, k] * gravity_xy[0] + jac[i, 1, k] * gravity_xy[1])
    return g


@njit(cache=True, inline="always")
def _link_sums(
    mass: float, com: float, inertia: float, length: float, w: float, c: float, s: float,
    px: float, py: float, vx: float, vy: float, ax: float, ay: float, dp: float, slope: float,
) -> tuple[float, float, float, float, float, float, float, float]:  # fmt: skip
    """Add link i to the running sums of :func:`reduced_terms_1dof` (c, s: cos and sin phi_i)."""
    cvx = vx - com * w * s
    cvy = vy + com * w * c
    cax = ax - com * w * w * c
    cay = ay - com * w * w * s
    dp += mass * (cvx * cvx + cvy * cvy) + inertia * w * w
    slope += 2.0 * mass * (cvx * cax + cvy * cay)
    px += length * c
    py += length * s
    vx -= length * w * s
    vy += length * w * c
    ax -= length * w * w * c
    ay -= length * w * w * s
    return px, py, vx, vy, ax, ay, dp, slope


@njit(cache=True, inline="always")
def _reduced_terms_3(
    lengths: _Array,
    masses: _Array,
    coms: _Array,
    inertias: _Array,
    basis: _Array,
    offset: _Array,
    theta: float,
) -> _Terms:
    """:func:`reduced_terms_1dof` of a three-link chain, unrolled: the same arithmetic, bit for bit.

    The three angles' sines and cosines are taken first, so the running sums need not be saved
    and restored around each call to the trigonometric functions, as the loop must.
    """
    w0 = 0.0 + basis[0]
    w1 = w0 + basis[1]
    w2 = w1 + basis[2]
    phi0 = 0.0 + (basis[0] * theta + offset[0])
    phi1 = phi0 + (basis[1] * theta + offset[1])
    phi2 = phi1 + (basis[2] * theta + offset[2])
    c0 = np.cos(phi0)
    s0 = np.sin(phi0)
    c1 = np.cos(phi1)
    s1 = np.sin(phi1)
    c2 = np.cos(phi2)
    s2 = np.sin(phi2)
    px, py, vx, vy, ax, ay, dp, slope = _link_sums(
        masses[0], coms[0], inertias[0], lengths[0], w0, c0, s0,
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    )  # fmt: skip
    px, py, vx, vy, ax, ay, dp, slope = _link_sums(
        masses[1], coms[1], inertias[1], lengths[1], w1, c1, s1, px, py, vx, vy, ax, ay, dp, slope
    )
    px, py, vx, vy, ax, ay, dp, slope = _link_sums(
        masses[2], coms[2], inertias[2], lengths[2], w2, c2, s2, px, py, vx, vy, ax, ay, dp, slope
    )
    return dp, slope, px, py, vx, vy


@njit(cache=True, inline="always")
def reduced_terms_1dof(
    lengths: _Array,
    masses: _Array,
    coms: _Array,
    inertias: _Array,
    basis: _Array,
    offset: _Array,
    theta: float,
) -> _Terms:
    """Allocation-free reduced terms of a chain with one independent coordinate.

    The simulation loop calls this at every integrator stage, so it computes in one O(n) pass,
    without forming ``D``: with ``w_i = sum_{j<=i} L_j`` the absolute angular rate of link ``i``
    per unit ``theta_d``, the centre-of-mass velocity per unit ``theta_d`` is
    ``v_i = sum_{j<i} l_j w_j (-sin phi_j, cos phi_j) + c_i w_i (-sin phi_i, cos phi_i)`` and its
    derivative ``a_i = dv_i/dtheta`` is the same sum with ``w^2 (-cos phi, -sin phi)``. Then
    ``D' = sum_i m_i |v_i|^2 + I_i w_i^2`` (the kinetic energy on the constraint manifold is
    ``1/2 D' theta_d^2``) and ``dD'/dtheta = 2 sum_i m_i v_i . a_i``. The tests check both against
    ``L^T D L`` of the full model. A three-link chain, the usual finger, takes an unrolled path
    that does the same arithmetic.

    Returns
    -------
    tuple of float
        ``(D', dD'/dtheta, tip_x, tip_y, (J L)_x, (J L)_y)`` in kg m^2, kg m^2/rad, m, m, m/rad,
        m/rad.
    """
    if lengths.shape[0] == 3:
        dp, slope, px, py, vx, vy = _reduced_terms_3(
            lengths, masses, coms, inertias, basis, offset, theta
        )
    else:
        dp, slope, px, py, vx, vy = _reduced_terms_chain(
            lengths, masses, coms, inertias, basis, offset, theta
        )
    return dp, slope, px, py, vx, vy


@njit(cache=True, inline="always")
def _reduced_terms_chain(
    lengths: _Array,
    masses: _Array,
    coms: _Array,
    inertias: _Array,
    basis: _Array,
    offset: _Array,
    theta: float,
) -> _Terms:
    """:func:`reduced_terms_1dof` of a chain of any length: one pass over the links."""
    phi = 0.0
    w = 0.0
    # Running sums over the links proximal to link i (position, velocity and its slope).
    px = 0.0
    py = 0.0
    vx = 0.0
    vy = 0.0
    ax = 0.0
    ay = 0.0
    dp = 0.0
    slope = 0.0
    for i in range(lengths.shape[0]):
        phi += basis[i] * theta + offset[i]
        w += basis[i]
        px, py, vx, vy, ax, ay, dp, slope = _link_sums(
            masses[i], coms[i], inertias[i], lengths[i], w, np.cos(phi), np.sin(phi),
            px, py, vx, vy, ax, ay, dp, slope,
        )  # fmt: skip
    return dp, slope, px, py, vx, vy

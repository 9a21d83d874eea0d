"""Physics tests of :class:`bionic_reflex.PlanarFinger`, the planar serial chain (paper Eq. (1)).

Nothing here re-runs the code under test to get an expected value. The oracles are:

* forward kinematics written again in this file (:func:`_chain`), from the convention in
  ``finger.py`` (relative joint angles about +Z, ``q = 0`` along +X);
* finite differences (central, written here) of positions, of ``mass_matrix`` and of the
  potential energy, which check every analytic derivative of the model;
* the mass matrix rebuilt from centre-of-mass Jacobians, ``D = sum m Jv^T Jv + I Jw^T Jw``;
* Lagrange's equations, textbook properties (symmetry, positive definiteness, skew-symmetry of
  ``dD/dt - 2 C``), a closed-form one-link rod, and energy conservation of the free chain.
"""

from __future__ import annotations

from collections.abc import Callable

import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import assume, given, settings
from scipy.integrate import solve_ivp

from bionic_reflex import FingerParams, PlanarFinger

MAX_LINKS = 6
SETTINGS = settings(max_examples=60, deadline=None)

# --------------------------------------------------------------------------------------------
# Independent helpers
# --------------------------------------------------------------------------------------------


def _chain(params: FingerParams, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint origins (n + 1, 2) and centres of mass (n, 2), written independently of src."""
    phi = np.cumsum(q)
    u = np.column_stack([np.cos(phi), np.sin(phi)])  # unit vector along each link
    steps = np.array(params.link_lengths_m)[:, None] * u
    origins = np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])
    centres = origins[:-1] + np.array(params.com_distances_m)[:, None] * u
    return origins, centres


def _potential(params: FingerParams, q: np.ndarray, g_xy: np.ndarray) -> float:
    """V = -sum_i m_i g . p_c[i] from the independent kinematics (J)."""
    _, centres = _chain(params, q)
    return -float(np.sum(np.array(params.link_masses_kg) * (centres @ g_xy)))


def _jacobian_fd(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float) -> np.ndarray:
    """Central-difference derivative of ``f`` at ``x``: result[..., k] = d f / d x_k."""
    cols = []
    for k in range(x.shape[0]):
        e = np.zeros_like(x)
        e[k] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2.0 * h))
    return np.stack(cols, axis=-1)


def _directional_fd(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, v: np.ndarray, h: float
) -> np.ndarray:
    """Central-difference derivative of ``f`` at ``x`` along ``v``: d/ds f(x + s v) at s = 0."""
    return (np.asarray(f(x + h * v)) - np.asarray(f(x - h * v))) / (2.0 * h)


def _mass_scale(finger: PlanarFinger) -> float:
    """A scale of the mass-matrix entries, sum_i (m_i L^2 + I_i) with L the total reach."""
    lengths, masses, _, inertias = finger.params.arrays()
    reach = float(np.sum(lengths)) + float(np.max(np.abs(finger.params.com_distances_m)))
    return float(np.sum(masses) * reach**2 + np.sum(inertias))


# --------------------------------------------------------------------------------------------
# Strategies
# --------------------------------------------------------------------------------------------

_angle = st.floats(-np.pi, np.pi, allow_subnormal=False)
_rate = st.floats(-10.0, 10.0, allow_subnormal=False)


@st.composite
def finger_params(draw: st.DrawFn, definite: bool = False) -> FingerParams:
    """Random chains: 1-6 links of 5-100 mm, 0-50 g (positive total), optional com and inertia.

    With ``definite`` every link has a positive rotational inertia (masses >= 0.5 g with the
    default inertia, or explicit inertias >= 1e-9 kg m^2), which makes D positive definite.
    """
    n = draw(st.integers(1, MAX_LINKS))
    lengths = draw(st.lists(st.floats(0.005, 0.1), min_size=n, max_size=n))
    m_min = 5e-4 if definite else 0.0
    masses = draw(st.lists(st.floats(m_min, 0.05, allow_subnormal=False), min_size=n, max_size=n))
    assume(sum(masses) > 1e-4)
    coms = None
    if draw(st.booleans()):
        fractions = draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n))
        coms = tuple(f * v for f, v in zip(fractions, lengths, strict=True))
    inertias = None
    if draw(st.booleans()):
        i_min = 1e-9 if definite else 0.0
        inertias = tuple(
            draw(st.lists(st.floats(i_min, 5e-5, allow_subnormal=False), min_size=n, max_size=n))
        )
    # FingerParams rejects a distal link with neither mass nor inertia (singular D).
    distal_inertia = inertias[-1] if inertias is not None else masses[-1] * lengths[-1] ** 2 / 12
    assume(masses[-1] > 0.0 or distal_inertia > 0.0)
    return FingerParams(
        link_lengths_m=tuple(lengths),
        link_masses_kg=tuple(masses),
        com_distances_m=coms,
        link_inertias_kg_m2=inertias,
    )


@st.composite
def states(draw: st.DrawFn, definite: bool = False) -> tuple[PlanarFinger, np.ndarray, np.ndarray]:
    """A random finger with random joint angles q (rad) and rates dq (rad/s)."""
    finger = PlanarFinger(draw(finger_params(definite=definite)))
    n = finger.n_joints
    q = np.array(draw(st.lists(_angle, min_size=n, max_size=n)))
    dq = np.array(draw(st.lists(_rate, min_size=n, max_size=n)))
    return finger, q, dq


# --------------------------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------------------------


@SETTINGS
@given(states())
def test_kinematics_match_independent_chain(state: tuple[PlanarFinger, np.ndarray, np.ndarray]):
    """Joint, centre-of-mass and fingertip positions equal the forward kinematics written here.

    Fails on a wrong angle convention (absolute vs relative angles), a com measured from the
    wrong joint, or a fingertip that is not the last joint origin.
    """
    finger, q, _ = state
    origins, centres = _chain(finger.params, q)
    np.testing.assert_allclose(finger.joint_positions(q), origins, rtol=0, atol=1e-14)
    np.testing.assert_allclose(finger.com_positions(q), centres, rtol=0, atol=1e-14)
    np.testing.assert_allclose(finger.fingertip_position(q), origins[-1], rtol=0, atol=1e-14)


def test_straight_finger_lies_along_x() -> None:
    """At q = 0 the paper finger lies along +X with its tip at x = 90 mm; +90 deg at the base
    turns it to +Y (counter-clockwise about +Z).

    Fails if the zero configuration or the direction of positive rotation differ from the
    documented frame.
    """
    finger = PlanarFinger(FingerParams.paper())
    np.testing.assert_allclose(finger.fingertip_position([0.0, 0.0, 0.0]), [0.09, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        finger.fingertip_position([np.pi / 2, 0.0, 0.0]), [0.0, 0.09], atol=1e-15
    )


@SETTINGS
@given(states())
def test_fingertip_jacobian_matches_finite_differences(
    state: tuple[PlanarFinger, np.ndarray, np.ndarray],
) -> None:
    """fingertip_jacobian equals central differences of fingertip_position (h = 1e-6 rad).

    Fails on a sign error, a transposed Jacobian or a column measured from the wrong joint.
    """
    finger, q, _ = state
    jac = finger.fingertip_jacobian(q)
    assert jac.shape == (2, finger.n_joints)
    fd = _jacobian_fd(finger.fingertip_position, q, 1e-6)
    reach = float(np.sum(finger.params.link_lengths_m))
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-8 * reach)


# --------------------------------------------------------------------------------------------
# Mass matrix
# --------------------------------------------------------------------------------------------


@SETTINGS
@given(states())
def test_mass_matrix_symmetric_positive_semidefinite(
    state: tuple[PlanarFinger, np.ndarray, np.ndarray],
) -> None:
    """D(q) is symmetric, positive semi-definite, and 1/2 dq^T D dq is at least the rotational
    kinetic energy 1/2 sum_i I_i w_i^2 (w_i = sum_{j<=i} dq_j): the translational part >= 0.

    This holds for every valid chain, including massless links; fails on a wrong sign or a
    missing term in D.
    """
    finger, q, dq = state
    d = finger.mass_matrix(q)
    scale = _mass_scale(finger)
    np.testing.assert_array_equal(d, d.T)
    assert np.linalg.eigvalsh(d).min() >= -1e-12 * scale
    w = np.cumsum(dq)
    rotational = float(np.sum(np.array(finger.params.link_inertias_kg_m2) * w**2))
    assert float(dq @ d @ dq) >= rotational - 1e-12 * scale * float(dq @ dq)


@SETTINGS
@given(states(definite=True))
def test_mass_matrix_positive_definite(state: tuple[PlanarFinger, np.ndarray, np.ndarray]):
    """With a positive rotational inertia on every link, D(q) is positive definite.

    Reason: dq^T D dq >= sum_i I_i w_i^2 and the absolute rates w = T dq (T lower-triangular
    ones) vanish only for dq = 0, so lambda_min(D) >= min_i I_i * sigma_min(T)^2. Fails if D loses
    definiteness (Cholesky fails) or its smallest eigenvalue is below that bound.
    """
    finger, q, _ = state
    d = finger.mass_matrix(q)
    np.linalg.cholesky(d)
    n = finger.n_joints
    t = np.tril(np.ones((n, n)))
    bound = min(finger.params.link_inertias_kg_m2) * np.linalg.svd(t, compute_uv=False).min() ** 2
    assert np.linalg.eigvalsh(d).min() >= bound * (1.0 - 1e-6)


@SETTINGS
@given(states())
def test_mass_matrix_matches_com_jacobian_oracle(
    state: tuple[PlanarFinger, np.ndarray, np.ndarray],
) -> None:
    """D equals sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i, with Jv_i from central differences of
    the centre-of-mass positions computed in this file and Jw_i = [1, ..., 1, 0, ..., 0] (the
    absolute angle of link i is q_0 + ... + q_i).

    Fails on any error in the closed-form sum of the kernel (index ranges, missing inertia).
    """
    finger, q, _ = state
    n = finger.n_joints
    masses = np.array(finger.params.link_masses_kg)
    inertias = np.array(finger.params.link_inertias_kg_m2)
    jv = _jacobian_fd(lambda x: _chain(finger.params, x)[1], q, 1e-6)  # (n, 2, n)
    oracle = np.zeros((n, n))
    for i in range(n):
        jw = np.zeros(n)
        jw[: i + 1] = 1.0
        oracle += masses[i] * jv[i].T @ jv[i] + inertias[i] * np.outer(jw, jw)
    np.testing.assert_allclose(
        finger.mass_matrix(q), oracle, rtol=0, atol=1e-9 * _mass_scale(finger)
    )


@SETTINGS
@given(states())
def test_mass_matrix_derivative_matches_finite_differences(
    state: tuple[PlanarFinger, np.ndarray, np.ndarray],
) -> None:
    """mass_matrix_derivative()[m] equals the central difference of mass_matrix along q_m.

    Fails on a wrong index order ([m, k, l] vs [k, l, m]) or an error in the closed form.
    """
    finger, q, _ = state
    n = finger.n_joints
    dd = finger.mass_matrix_derivative(q)
    assert dd.shape == (n, n, n)
    fd = np.moveaxis(_jacobian_fd(finger.mass_matrix, q, 1e-5), -1, 0)
    np.testing.assert_allclose(dd, fd, rtol=0, atol=1e-8 * _mass_scale(finger))


def test_single_uniform_rod_closed_form() -> None:
    """One uniform rod of mass m, length l about its end: D = m l^2 / 3 for every q, C = 0,
    G = m g (l/2) cos q for gravity (0, -g), and tau gives qdd = 3 tau / (m l^2).

    Fails on a wrong parallel-axis term (m l^2/4 + m l^2/12) or a spurious velocity term.
    """
    m, length, g = 0.012, 0.07, 9.81
    finger = PlanarFinger(FingerParams(link_lengths_m=(length,), link_masses_kg=(m,)))
    for q in (-2.0, 0.0, 0.3, 1.7):
        assert finger.mass_matrix([q])[0, 0] == pytest.approx(m * length**2 / 3.0, rel=1e-14)
        assert finger.coriolis_matrix([q], [5.0])[0, 0] == 0.0
        assert finger.mass_matrix_derivative([q])[0, 0, 0] == pytest.approx(0.0, abs=1e-18)
        g_torque = finger.gravity_torque([q], [0.0, -g])[0]
        assert g_torque == pytest.approx(m * g * length / 2.0 * np.cos(q), rel=1e-13, abs=1e-18)
        qdd = finger.forward_dynamics([q], [3.0], [0.02])[0]
        assert qdd == pytest.approx(3.0 * 0.02 / (m * length**2), rel=1e-13)


@SETTINGS
@given(st.floats(0.005, 0.1), st.floats(1e-4, 0.05), _angle, _rate)
def test_single_rod_random(length: float, m: float, q: float, dq: float) -> None:
    """For any one-link uniform rod D = m l^2 / 3 and C = 0 (D does not depend on q).

    Fails if the default com or inertia of a rod are wrong for some l and m.
    """
    finger = PlanarFinger(FingerParams(link_lengths_m=(length,), link_masses_kg=(m,)))
    assert finger.mass_matrix([q])[0, 0] == pytest.approx(m * length**2 / 3.0, rel=1e-13)
    assert finger.coriolis_matrix([q], [dq])[0, 0] == 0.0


def test_tip_force_sign_convention() -> None:
    """f_e is the force the tip exerts on the environment: pushing up (+Y) with a straight rod
    along +X makes the reaction push the finger down, so qdd = -l f / (m l^2 / 3) < 0.

    Fails if the reaction is applied with the wrong sign (J^T f added instead of subtracted).
    """
    m, length, f = 0.01, 0.05, 0.4
    finger = PlanarFinger(FingerParams(link_lengths_m=(length,), link_masses_kg=(m,)))
    qdd = finger.forward_dynamics([0.0], [0.0], [0.0], tip_force_n=[0.0, f])[0]
    assert qdd == pytest.approx(-length * f / (m * length**2 / 3.0), rel=1e-13)


# --------------------------------------------------------------------------------------------
# Coriolis matrix
# --------------------------------------------------------------------------------------------


@SETTINGS
@given(states())
def test_ddot_minus_2c_skew_symmetric(state: tuple[PlanarFinger, np.ndarray, np.ndarray]):
    """N = dD/dt - 2 C is skew-symmetric, with dD/dt = d/ds D(q + s dq) taken by central
    differences of mass_matrix (independent of the analytic derivative).

    Fails if C is not in Christoffel form (e.g. a transposed C or a factor of 2 missing), which
    would break passivity-based reasoning about the controllers.
    """
    finger, q, dq = state
    d_dot = _directional_fd(finger.mass_matrix, q, dq, 1e-6)
    c = finger.coriolis_matrix(q, dq)
    n_mat = d_dot - 2.0 * c
    tol = 1e-8 * _mass_scale(finger) * (1.0 + float(np.abs(dq).max()))
    np.testing.assert_allclose(n_mat + n_mat.T, 0.0, rtol=0, atol=tol)


@SETTINGS
@given(states())
def test_coriolis_term_from_lagrange_equations(state: tuple[PlanarFinger, np.ndarray, np.ndarray]):
    """C(q, dq) dq = dD/dt dq - 1/2 d/dq (dq^T D(q) dq), the velocity term of Lagrange's equations
    for L = 1/2 dq^T D dq, with both derivatives from central differences of mass_matrix.
    Also C is linear in dq.

    Skew-symmetry alone leaves C undetermined up to a skew part; this pins the torque C dq.
    """
    finger, q, dq = state
    d_dot = _directional_fd(finger.mass_matrix, q, dq, 1e-6)
    grad = _jacobian_fd(lambda x: np.asarray(dq @ finger.mass_matrix(x) @ dq), q, 1e-5)
    expected = d_dot @ dq - 0.5 * grad
    c = finger.coriolis_matrix(q, dq)
    vmax = 1.0 + float(np.abs(dq).max())
    np.testing.assert_allclose(c @ dq, expected, rtol=0, atol=1e-8 * _mass_scale(finger) * vmax**2)
    other = np.roll(dq, 1) - 0.5
    combo = finger.coriolis_matrix(q, 2.0 * dq - 3.0 * other)
    linear = 2.0 * c - 3.0 * finger.coriolis_matrix(q, other)
    np.testing.assert_allclose(combo, linear, rtol=0, atol=1e-12 * _mass_scale(finger) * vmax * 4)


# --------------------------------------------------------------------------------------------
# Gravity
# --------------------------------------------------------------------------------------------

_gravity_xy = st.tuples(st.floats(-20.0, 20.0), st.floats(-20.0, 20.0))


@SETTINGS
@given(states(), _gravity_xy)
def test_gravity_torque_is_gradient_of_potential(
    state: tuple[PlanarFinger, np.ndarray, np.ndarray], g: tuple[float, float]
) -> None:
    """G(q) = dV/dq with V = -sum m_i g . p_c[i] computed here (central differences), and
    potential_energy equals that V.

    Fails on a sign error in G (gravity would pump energy in) or a wrong com Jacobian.
    """
    finger, q, _ = state
    g_xy = np.array(g)
    scale = float(np.sum(finger.params.link_masses_kg)) * (
        float(np.sum(finger.params.link_lengths_m)) * (1.0 + float(np.abs(g_xy).max()))
    )
    assert finger.potential_energy(q, g_xy) == pytest.approx(
        _potential(finger.params, q, g_xy), rel=1e-12, abs=1e-14 * scale
    )
    fd = _jacobian_fd(lambda x: np.asarray(_potential(finger.params, x, g_xy)), q, 1e-6)
    np.testing.assert_allclose(finger.gravity_torque(q, g_xy), fd, rtol=0, atol=1e-8 * scale)


@SETTINGS
@given(states(), st.floats(-20.0, 20.0))
def test_gravity_along_z_gives_zero(state: tuple[PlanarFinger, np.ndarray, np.ndarray], gz: float):
    """Gravity normal to the finger plane ((0, 0, g_z), the paper's -Z) gives exactly zero torque
    and zero potential energy: it does no work on a planar motion.

    Fails if the Z component leaks into the planar model.
    """
    finger, q, _ = state
    assert np.all(finger.gravity_torque(q, (0.0, 0.0, gz)) == 0.0)
    assert finger.potential_energy(q, (0.0, 0.0, gz)) == 0.0


@SETTINGS
@given(states(), _gravity_xy, st.floats(-20.0, 20.0))
def test_gravity_two_and_three_vectors_agree(
    state: tuple[PlanarFinger, np.ndarray, np.ndarray], g: tuple[float, float], gz: float
) -> None:
    """A 2-vector (gx, gy) and a 3-vector (gx, gy, gz) give the same gravity torque and energy.

    Fails if either form is rejected or the Z entry is mistaken for an in-plane one.
    """
    finger, q, _ = state
    np.testing.assert_array_equal(finger.gravity_torque(q, g), finger.gravity_torque(q, (*g, gz)))
    assert finger.potential_energy(q, g) == finger.potential_energy(q, (*g, gz))


def test_paper_gravity_is_zero() -> None:
    """The paper's setting (finger in X-Y, gravity (0, 0, -9.81)) gives G = 0 at any angles.

    Fails if the paper's remark "we have neglected the gravity term" does not hold in the model.
    """
    finger = PlanarFinger(FingerParams.paper())
    for q in ([0.0, 0.0, 0.0], [0.5, 0.625, 0.4167], [1.2, -0.3, 2.0]):
        assert np.all(finger.gravity_torque(q, (0.0, 0.0, -9.81)) == 0.0)


# --------------------------------------------------------------------------------------------
# Forward dynamics
# --------------------------------------------------------------------------------------------


@SETTINGS
@given(
    states(definite=True),
    st.lists(st.floats(-1.0, 1.0), min_size=MAX_LINKS, max_size=MAX_LINKS),
    st.tuples(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0)),
    _gravity_xy,
)
def test_forward_dynamics_residual(
    state: tuple[PlanarFinger, np.ndarray, np.ndarray],
    tau_all: list[float],
    tip_force: tuple[float, float],
    g: tuple[float, float],
) -> None:
    """The accelerations satisfy Eq. (1) without constraints, D qdd + C dq + G + J^T f = tau,
    with a tip force and in-plane gravity.

    Fails if a term is dropped or has the wrong sign in forward_dynamics.
    """
    finger, q, dq = state
    n = finger.n_joints
    tau = np.array(tau_all[:n])
    f = np.array(tip_force)
    qdd = finger.forward_dynamics(q, dq, tau, tip_force_n=f, gravity_m_s2=g)
    d = finger.mass_matrix(q)
    terms = [
        d @ qdd,
        finger.coriolis_matrix(q, dq) @ dq,
        finger.gravity_torque(q, g),
        finger.fingertip_jacobian(q).T @ f,
    ]
    residual = sum(terms) - tau
    size = sum(float(np.abs(t).max()) for t in terms) + float(np.abs(tau).max())
    size += float(np.abs(d).max() * np.abs(qdd).max())
    np.testing.assert_allclose(residual, 0.0, rtol=0, atol=1e-10 * size)


def test_forward_dynamics_defaults_mean_no_load() -> None:
    """Omitting tip force and gravity equals a zero tip force and gravity along -Z.

    Fails if a default silently applies a load (e.g. Earth gravity in the plane).
    """
    finger = PlanarFinger(FingerParams.paper())
    q, dq, tau = [0.2, 0.4, 0.1], [1.0, -2.0, 0.5], [1e-3, -2e-3, 5e-4]
    np.testing.assert_array_equal(
        finger.forward_dynamics(q, dq, tau),
        finger.forward_dynamics(q, dq, tau, tip_force_n=[0.0, 0.0], gravity_m_s2=[0, 0, -9.81]),
    )


# --------------------------------------------------------------------------------------------
# Energy conservation of the free chain
# --------------------------------------------------------------------------------------------


def _energy_drift(finger: PlanarFinger, q0: np.ndarray, dq0: np.ndarray, t_end: float) -> float:
    """Max |E(t) - E(0)| / max_t KE(t) of the unactuated chain under gravity (0, -9.81)."""
    n = finger.n_joints
    g = np.array([0.0, -9.81])
    zero = np.zeros(n)

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[n:], finger.forward_dynamics(x[:n], x[n:], zero, None, g)])

    sol = solve_ivp(
        rhs,
        (0.0, t_end),
        np.concatenate([q0, dq0]),
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        t_eval=np.linspace(0.0, t_end, 401),
    )
    assert sol.success, sol.message
    kinetic = np.array([finger.kinetic_energy(x[:n], x[n:]) for x in sol.y.T])
    potential = np.array([finger.potential_energy(x[:n], g) for x in sol.y.T])
    total = kinetic + potential
    # The motion must actually exchange energy, else the check would be vacuous.
    assert np.ptp(kinetic) > 0.1 * kinetic.max()
    return float(np.abs(total - total[0]).max() / kinetic.max())


def test_energy_conserved_paper_finger() -> None:
    """The unactuated, frictionless paper finger (3 links, no coupling) swinging under in-plane
    gravity (0, -9.81) for 1 s conserves KE + V. Integrated with DOP853 (rtol 1e-11, atol 1e-12)
    from q = (0.3, 0.5, 0.4) rad, dq = (2, -3, 4) rad/s. Measured drift: 6.9e-12 of the peak
    kinetic energy (4.2e-11 over 3 s); tolerance 1e-9.

    Fails if C or G are inconsistent with D and V (a wrong Coriolis term or a gravity torque that
    is not the gradient of V creates or destroys energy).
    """
    finger = PlanarFinger(FingerParams.paper())
    drift = _energy_drift(finger, np.array([0.3, 0.5, 0.4]), np.array([2.0, -3.0, 4.0]), 1.0)
    assert drift < 1e-9


def test_energy_conserved_random_five_link_chain() -> None:
    """A fixed random 5-link chain (seeded; 10-80 mm, 1-20 g, random com and inertia) conserves
    KE + V over 1 s under gravity (0, -9.81). Measured drift: 1.4e-11 of the peak kinetic energy;
    tolerance 1e-9.

    Fails for the same reasons as the paper case, in a chain with off-centre masses.
    """
    rng = np.random.default_rng(20240611)
    n = 5
    lengths = rng.uniform(0.01, 0.08, n)
    masses = rng.uniform(1e-3, 20e-3, n)
    params = FingerParams(
        link_lengths_m=tuple(lengths),
        link_masses_kg=tuple(masses),
        com_distances_m=tuple(rng.uniform(0.1, 0.9, n) * lengths),
        link_inertias_kg_m2=tuple(rng.uniform(0.02, 0.15, n) * masses * lengths**2),
    )
    finger = PlanarFinger(params)
    drift = _energy_drift(finger, rng.uniform(-1.0, 1.0, n), rng.uniform(-3.0, 3.0, n), 1.0)
    assert drift < 1e-9


# --------------------------------------------------------------------------------------------
# Bad inputs
# --------------------------------------------------------------------------------------------

_Q_METHODS: dict[str, Callable[[PlanarFinger, object], object]] = {
    "joint_positions": lambda f, q: f.joint_positions(q),
    "com_positions": lambda f, q: f.com_positions(q),
    "fingertip_position": lambda f, q: f.fingertip_position(q),
    "fingertip_jacobian": lambda f, q: f.fingertip_jacobian(q),
    "mass_matrix": lambda f, q: f.mass_matrix(q),
    "mass_matrix_derivative": lambda f, q: f.mass_matrix_derivative(q),
    "coriolis_matrix": lambda f, q: f.coriolis_matrix(q, [0.0, 0.0, 0.0]),
    "gravity_torque": lambda f, q: f.gravity_torque(q, [0.0, -9.81]),
    "kinetic_energy": lambda f, q: f.kinetic_energy(q, [0.0, 0.0, 0.0]),
    "potential_energy": lambda f, q: f.potential_energy(q, [0.0, -9.81]),
    "forward_dynamics": lambda f, q: f.forward_dynamics(q, [0.0] * 3, [0.0] * 3),
}


@pytest.fixture
def paper_finger() -> PlanarFinger:
    return PlanarFinger(FingerParams.paper())


@pytest.mark.parametrize("method", sorted(_Q_METHODS))
@pytest.mark.parametrize("q", [[0.1, 0.2], [0.1, 0.2, 0.3, 0.4]])
def test_wrong_length_q_rejected(paper_finger: PlanarFinger, method: str, q: list[float]):
    """Every method taking q raises ValueError naming "q" and the expected count for a wrong
    number of joint angles.

    Fails if a short q is silently padded or a long one truncated by the compiled kernels.
    """
    with pytest.raises(
        ValueError, match=rf"^q must have 3 entries \(one per joint\), got {len(q)}"
    ):
        _Q_METHODS[method](paper_finger, q)


@pytest.mark.parametrize("method", sorted(_Q_METHODS))
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_q_rejected(paper_finger: PlanarFinger, method: str, bad: float) -> None:
    """A nan or inf joint angle raises ValueError naming "q".

    Fails if nan propagates silently through the kernels into a simulation.
    """
    with pytest.raises(ValueError, match=r"^q must hold finite numbers"):
        _Q_METHODS[method](paper_finger, [0.1, bad, 0.3])


def test_non_numeric_and_badly_shaped_q_rejected(paper_finger: PlanarFinger) -> None:
    """A non-numeric q, a batch with the wrong number of columns or a 3-D q raise ValueError
    naming "q"; batches of q and dq of different sizes are rejected.

    Fails if numpy's own conversion error leaks out without the argument name.
    """
    with pytest.raises(ValueError, match=r"^q must be numeric"):
        paper_finger.mass_matrix(["a", 0.0, 0.0])
    with pytest.raises(ValueError, match=r"^q must have 3 columns \(one per joint\)"):
        paper_finger.mass_matrix([[0.0, 0.0]])
    with pytest.raises(ValueError, match=r"^q must have 1 dimension\(s\), got shape \(1, 1, 3\)"):
        paper_finger.mass_matrix([[[0.0, 0.0, 0.0]]])
    with pytest.raises(ValueError, match=r"^q, dq must hold the same number of states"):
        paper_finger.coriolis_matrix(np.zeros((2, 3)), np.zeros((3, 3)))


@given(st.integers(1, 8), st.integers(0, 2**32 - 1))
@settings(max_examples=20, deadline=None)
def test_batched_evaluation_equals_one_state_at_a_time(m: int, seed: int) -> None:
    """Every batched method, given (m, n) states, returns the stack of its one-state results.

    Fails if a batch is mis-indexed (rows mixed up, q paired with the wrong dq).
    """
    finger = PlanarFinger(FingerParams.paper())
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.5, 1.5, (m, 3))
    dq = rng.uniform(-3.0, 3.0, (m, 3))
    g = (0.3, -9.81)
    batched = {
        "tip": finger.fingertip_position(q),
        "jac": finger.fingertip_jacobian(q),
        "D": finger.mass_matrix(q),
        "dD": finger.mass_matrix_derivative(q),
        "C": finger.coriolis_matrix(q, dq),
        "G": finger.gravity_torque(q, g),
    }
    for i in range(m):
        np.testing.assert_array_equal(batched["tip"][i], finger.fingertip_position(q[i]))
        np.testing.assert_array_equal(batched["jac"][i], finger.fingertip_jacobian(q[i]))
        np.testing.assert_array_equal(batched["D"][i], finger.mass_matrix(q[i]))
        np.testing.assert_array_equal(batched["dD"][i], finger.mass_matrix_derivative(q[i]))
        np.testing.assert_array_equal(batched["C"][i], finger.coriolis_matrix(q[i], dq[i]))
        np.testing.assert_array_equal(batched["G"][i], finger.gravity_torque(q[i], g))


def test_wrong_dq_tau_tip_force_gravity_rejected(paper_finger: PlanarFinger) -> None:
    """Wrong-length or non-finite dq, tau, tip force and gravity raise ValueError naming each.

    Fails if any argument of forward_dynamics is used unchecked.
    """
    q, z = [0.1, 0.2, 0.3], [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match=r"^dq must have 3 entries"):
        paper_finger.forward_dynamics(q, [0.0, 0.0], z)
    with pytest.raises(ValueError, match=r"^dq must hold finite numbers"):
        paper_finger.coriolis_matrix(q, [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match=r"^tau must have 3 entries"):
        paper_finger.forward_dynamics(q, z, [0.0] * 4)
    with pytest.raises(ValueError, match=r"^tip_force_n must have 2 entries \(planar\), got 3"):
        paper_finger.forward_dynamics(q, z, z, tip_force_n=[1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"^tip_force_n must hold finite numbers"):
        paper_finger.forward_dynamics(q, z, z, tip_force_n=[1.0, np.inf])
    for g in ([9.81], [0.0, 0.0, -9.81, 0.0]):
        with pytest.raises(
            ValueError, match=rf"^gravity_m_s2 must have 2 or 3 entries, got {len(g)}"
        ):
            paper_finger.gravity_torque(q, g)
    with pytest.raises(ValueError, match=r"^gravity_m_s2 must hold finite numbers"):
        paper_finger.forward_dynamics(q, z, z, gravity_m_s2=[0.0, np.nan])


@pytest.mark.parametrize("bad", [None, {"link_lengths_m": (0.04,)}, (0.04, 0.03), "paper"])
def test_non_params_rejected(bad: object) -> None:
    """PlanarFinger(x) for anything but a FingerParams raises TypeError naming the type.

    Fails if duck-typed input is accepted and breaks later inside a compiled kernel.
    """
    with pytest.raises(
        TypeError, match=rf"params must be a FingerParams, got {type(bad).__name__}"
    ):
        PlanarFinger(bad)  # type: ignore[arg-type]

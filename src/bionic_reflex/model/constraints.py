"""Holonomic linear joint coupling ``A q = c`` and the finger model reduced by it.

The paper couples the joints by Eqs. (2)-(3), ``theta1 - 4/5 theta2 = 0`` and
``theta1 - 6/5 theta3 = 0``. Every admissible configuration is ``q = L theta + q0`` where the
columns of ``L`` span the null space of ``A`` and ``theta`` are the independent coordinates.
Because ``L`` is constant, ``q_d = L theta_d`` and ``q_dd = L theta_dd`` (Eq. (6)); projecting
Eq. (1) on ``L`` removes the constraint force (``L^T A^T = 0``) and gives Eq. (7)::

    L^T D L theta_dd + L^T C L theta_d + L^T G + L^T J^T f_e = L^T tau

The printed Eq. (5), ``L = [1/5, 4/5, 5/6]``, is a misprint: the null space of Eqs. (2)-(3) is
spanned by ``[1, 5/4, 5/6]``, which is what :meth:`CouplingConstraints.paper` derives.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np
import scipy.linalg

from bionic_reflex._validation import as_float_array, as_real_array
from bionic_reflex.model.finger import FloatArray, PlanarFinger


@dataclass(frozen=True, eq=False)
class CouplingConstraints:
    """Linear holonomic joint coupling ``A q = c``.

    Parameters
    ----------
    matrix : array_like, shape (m, n)
        Constraint matrix ``A`` (dimensionless: it couples angles).
    offset_rad : array_like, shape (m,), optional
        Right-hand side ``c`` (rad). Default zero.
    independent : sequence of int, optional
        Joint indices used as independent coordinates ``theta``; there must be ``n - m`` of them.
        Default: the first ``n - m`` joints.
    rtol : float
        Relative tolerance of the rank decisions.

    Attributes
    ----------
    basis : numpy.ndarray, shape (n, n - m)
        ``L``, scaled so that ``L[independent] = I``: ``q = L theta + particular``.
    particular : numpy.ndarray, shape (n,)
        ``q0``, the solution of ``A q0 = c`` with ``q0[independent] = 0`` (rad).
    """

    matrix: FloatArray
    offset_rad: FloatArray | None = None
    independent: Sequence[int] | None = None
    rtol: float = 1e-10
    basis: FloatArray = field(init=False, repr=False)
    particular: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        a = as_float_array("matrix", self.matrix, 2)
        m, n = a.shape
        if m < 1 or n < 1:
            raise ValueError(f"matrix must have at least one row and column, got shape {a.shape}")
        c = (
            np.zeros(m)
            if self.offset_rad is None
            else as_float_array("offset_rad", self.offset_rad, 1)
        )
        if c.shape[0] != m:
            raise ValueError(
                f"offset_rad must have {m} entries (one per row of A), got {c.shape[0]}"
            )
        sv = np.linalg.svd(a, compute_uv=False)
        rank = int(np.sum(sv > self.rtol * max(1.0, sv[0])))
        if rank < m:
            aug = np.column_stack([a, c])
            sva = np.linalg.svd(aug, compute_uv=False)
            rank_aug = int(np.sum(sva > self.rtol * max(1.0, sva[0])))
            if rank_aug > rank:
                raise ValueError(
                    f"matrix: inconsistent constraints A q = c (rank of A is {rank}, rank of "
                    f"[A | c] is {rank_aug}): no configuration satisfies them"
                )
            raise ValueError(
                f"matrix: redundant constraints, rank of A is {rank} but it has {m} rows; "
                "remove the dependent rows"
            )
        if rank >= n:
            raise ValueError(
                f"matrix: over-determined, rank of A is {rank} with {n} joints: no joint is left "
                "free to move"
            )
        n_free = n - rank
        idx = tuple(range(n_free)) if self.independent is None else tuple(self.independent)
        if (
            len(idx) != n_free
            or len(set(idx)) != n_free
            or any(
                isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < n
                for i in idx
            )
        ):
            raise ValueError(
                f"independent must name {n_free} distinct joint indices in [0, {n}), got "
                f"{self.independent!r}"
            )
        null = scipy.linalg.null_space(a, rcond=self.rtol)
        block = null[list(idx), :]
        if np.linalg.matrix_rank(block, tol=self.rtol * max(1.0, np.abs(block).max())) < n_free:
            raise ValueError(
                f"independent: joints {idx} cannot serve as independent coordinates, the "
                "constraints fix them relative to each other"
            )
        basis = null @ np.linalg.inv(block)
        basis[list(idx), :] = np.eye(n_free)
        # Particular solution with the independent joints at zero.
        dep = [i for i in range(n) if i not in idx]
        q0 = np.zeros(n)
        q0[dep] = np.linalg.solve(a[:, dep], c) if dep else 0.0
        # Read-only, like the frozen fields around them: one coupling may serve many plants.
        for name, value in (("matrix", a), ("offset_rad", c), ("basis", basis), ("particular", q0)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "independent", idx)

    @classmethod
    def paper(cls) -> CouplingConstraints:
        """Eqs. (2)-(3): ``theta1 - 4/5 theta2 = 0``, ``theta1 - 6/5 theta3 = 0``."""
        return cls(matrix=np.array([[1.0, -4.0 / 5.0, 0.0], [1.0, 0.0, -6.0 / 5.0]]))

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return int(self.matrix.shape[1])

    @property
    def n_independent(self) -> int:
        """Number of independent coordinates ``n - m``."""
        return int(self.basis.shape[1])

    def joint_angles(self, theta: object) -> FloatArray:
        """Full joint angles ``q = L theta + q0`` (rad) for independent coordinates ``theta``."""
        th: FloatArray = np.atleast_1d(as_real_array("theta", theta))
        if th.shape != (self.n_independent,) or not np.all(np.isfinite(th)):
            raise ValueError(f"theta must hold {self.n_independent} finite value(s), got {theta!r}")
        return self.basis @ th + self.particular

    def residual(self, q: object) -> FloatArray:
        """Constraint violation ``A q - c`` (rad)."""
        q_: FloatArray = as_float_array("q", q, 1)
        if q_.shape[0] != self.n_joints:
            raise ValueError(f"q must have {self.n_joints} entries, got {q_.shape[0]}")
        # __post_init__ sets offset_rad (zeros by default): never None once constructed.
        return self.matrix @ q_ - cast("FloatArray", self.offset_rad)

    def reduce(self, finger: PlanarFinger) -> ReducedFinger:
        """Return ``finger`` reduced to the independent coordinate(s) of this coupling."""
        return ReducedFinger(finger, self)


class ReducedFinger:
    """The finger reduced to the independent coordinates of a linear coupling (paper Eq. (7)).

    Parameters
    ----------
    finger : PlanarFinger
    constraints : CouplingConstraints
    """

    def __init__(self, finger: PlanarFinger, constraints: CouplingConstraints) -> None:
        if constraints.n_joints != finger.n_joints:
            raise ValueError(
                f"constraints couple {constraints.n_joints} joints but the finger has "
                f"{finger.n_joints}"
            )
        self.finger = finger
        self.constraints = constraints
        self.basis = constraints.basis

    def _theta(self, name: str, value: object) -> FloatArray:
        th = np.atleast_1d(as_real_array(name, value))
        if th.shape != (self.constraints.n_independent,) or not np.all(np.isfinite(th)):
            raise ValueError(
                f"{name} must hold {self.constraints.n_independent} finite value(s), got {value!r}"
            )
        return th

    def joint_angles(self, theta: object) -> FloatArray:
        """Full joint angles ``q = L theta + q0`` (rad)."""
        return self.constraints.joint_angles(self._theta("theta", theta))

    def joint_rates(self, dtheta: object) -> FloatArray:
        """Full joint rates ``dq = L dtheta`` (rad/s)."""
        return self.basis @ self._theta("dtheta", dtheta)

    def inertia(self, theta: object) -> FloatArray:
        """Reduced inertia ``D' = L^T D(q) L`` (r, r), kg m^2."""
        return self.basis.T @ self.finger.mass_matrix(self.joint_angles(theta)) @ self.basis

    def inertia_derivative(self, theta: object) -> FloatArray:
        """``dD'/dtheta_j = L^T (sum_m L[m, j] dD/dq_m) L``, shape (r, r, r) indexed ``[j]``.

        Exact (from the closed-form ``dD/dq``), kg m^2/rad.
        """
        dd = self.finger.mass_matrix_derivative(self.joint_angles(theta))
        out: FloatArray = np.einsum("mj,mkl,ka,lb->jab", self.basis, dd, self.basis, self.basis)
        return out

    def velocity_matrix(self, theta: object, dtheta: object) -> FloatArray:
        """Reduced velocity matrix ``C' = L^T C(q, L dtheta) L`` (r, r), kg m^2/s."""
        q = self.joint_angles(theta)
        dq = self.joint_rates(dtheta)
        return self.basis.T @ self.finger.coriolis_matrix(q, dq) @ self.basis

    def velocity_torque(self, theta: object, dtheta: object) -> FloatArray:
        """Reduced velocity term ``C' dtheta`` (r,), N m."""
        return self.velocity_matrix(theta, dtheta) @ self._theta("dtheta", dtheta)

    def gravity_torque(self, theta: object, gravity_m_s2: object) -> FloatArray:
        """Reduced gravity term ``G' = L^T G(q)`` (r,), N m."""
        return self.basis.T @ self.finger.gravity_torque(self.joint_angles(theta), gravity_m_s2)

    def fingertip_position(self, theta: object) -> FloatArray:
        """Fingertip position at ``q = L theta + q0`` (2,), m."""
        return self.finger.fingertip_position(self.joint_angles(theta))

    def fingertip_jacobian(self, theta: object) -> FloatArray:
        """Fingertip Jacobian with respect to ``theta``, ``J L`` (2, r), m/rad."""
        return self.finger.fingertip_jacobian(self.joint_angles(theta)) @ self.basis

    def actuation_gain(self, actuation_vector: object) -> FloatArray:
        """Actuation mapping ``L^T r`` (r,): ``tau' = L^T r tau_a`` for ``tau = r tau_a``."""
        r: FloatArray = as_float_array("actuation_vector", actuation_vector, 1)
        if r.shape[0] != self.finger.n_joints:
            raise ValueError(
                f"actuation_vector must have {self.finger.n_joints} entries, got {r.shape[0]}"
            )
        return self.basis.T @ r

    def contact_gain(self, theta: object, direction: object) -> FloatArray:
        """Contact gain ``H = L^T J^T p`` (r,), m/rad, for a unit force direction ``p`` (Eq. (9)).

        ``H f`` is the generalised force of a fingertip force of magnitude ``f`` (N) along ``p``.
        """
        p: FloatArray = as_float_array("direction", direction, 1)
        norm = float(np.linalg.norm(p))
        if p.shape[0] != 2 or abs(norm - 1.0) > 1e-9:
            raise ValueError(f"direction must be a unit 2-vector, got {direction!r}")
        return self.fingertip_jacobian(theta).T @ p

    def forward_dynamics(
        self,
        theta: object,
        dtheta: object,
        tau: object,
        tip_force_n: object | None = None,
        gravity_m_s2: object | None = None,
    ) -> FloatArray:
        """Accelerations of the independent coordinates (r,), rad/s^2, for joint torques ``tau``.

        Solves ``D' theta_dd = L^T (tau - C L dtheta - G - J^T f_e)``.
        """
        q = self.joint_angles(theta)
        dq = self.joint_rates(dtheta)
        # The full model checks tau, the tip force and gravity and returns D^-1 (tau - ...);
        # projecting D q_dd on L gives the reduced right-hand side.
        qdd_free = self.finger.forward_dynamics(q, dq, tau, tip_force_n, gravity_m_s2)
        rhs = self.finger.mass_matrix(q) @ qdd_free
        # float64 in, float64 out: numpy's stubs type solve() as returning any floating dtype.
        return cast("FloatArray", np.linalg.solve(self.inertia(theta), self.basis.T @ rhs))

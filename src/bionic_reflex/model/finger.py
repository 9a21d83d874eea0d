"""The planar finger: Euler-Lagrange model of a serial chain of revolute joints about Z.

Equation of motion (paper Eq. (1), without the constraint term)::

    D(q) q_dd + C(q, q_d) q_d + G(q) + J(q)^T f_e = tau

``f_e`` is the force the fingertip exerts on the environment (N, base frame), so its reaction
``-f_e`` acts on the finger. Frames: the base frame has the first joint at its origin, the finger
moves in its X-Y plane, ``q = 0`` is the straight finger along +X and positive angles curl the
finger counter-clockwise about +Z.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np
import numpy.typing as npt

from bionic_reflex._validation import as_float_array, as_real_array
from bionic_reflex.model import finger_kernels as fk
from bionic_reflex.model.params import FingerParams

# The float64 arrays the finger's methods take and return.
FloatArray = npt.NDArray[np.float64]


class PlanarFinger:
    """Kinematics and dynamics of a planar finger with exact closed-form expressions.

    Parameters
    ----------
    params : FingerParams
        Link lengths, masses, centre-of-mass distances and inertias (SI).

    Notes
    -----
    All methods are pure functions of their arguments; the object holds only ``params``.
    """

    def __init__(self, params: FingerParams) -> None:
        if not isinstance(params, FingerParams):
            raise TypeError(f"params must be a FingerParams, got {type(params).__name__}")
        self.params = params
        self._lengths, self._masses, self._coms, self._inertias = params.arrays()
        self._inertial = (self._lengths, self._masses, self._coms, self._inertias)

    def __repr__(self) -> str:
        return f"PlanarFinger({self.params!r})"

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return self.params.n_links

    def _vec(self, name: str, value: object) -> FloatArray:
        arr = as_float_array(name, value, 1)
        if arr.shape[0] != self.n_joints:
            raise ValueError(
                f"{name} must have {self.n_joints} entries (one per joint), got {arr.shape[0]}"
            )
        return arr

    def _states(self, *named: tuple[str, object]) -> tuple[list[FloatArray], bool]:
        """Validate one state ``(n,)`` or a batch ``(m, n)`` per name; all of one batch size."""
        arrays = []
        for name, value in named:
            arr = as_real_array(name, value)
            if arr.ndim == 2:
                if arr.shape[1] != self.n_joints:
                    raise ValueError(
                        f"{name} must have {self.n_joints} columns (one per joint), got "
                        f"shape {arr.shape}"
                    )
                if not np.all(np.isfinite(arr)):
                    raise ValueError(f"{name} must hold finite numbers")
            else:
                arr = self._vec(name, value)[None, :]
            arrays.append(np.ascontiguousarray(arr))
        sizes = {a.shape[0] for a in arrays}
        if len(sizes) > 1:
            names = ", ".join(n for n, _ in named)
            raise ValueError(f"{names} must hold the same number of states, got {sorted(sizes)}")
        single = all(np.ndim(cast("npt.ArrayLike", v)) == 1 for _, v in named)  # checked above
        return arrays, single

    def _each(
        self,
        kernel: Callable[..., FloatArray],
        fixed: tuple[FloatArray, ...],
        *named: tuple[str, object],
    ) -> FloatArray:
        """``kernel(*fixed, *state)`` for one state or stacked over a batch of states."""
        arrays, single = self._states(*named)
        rows = [kernel(*fixed, *(a[i] for a in arrays)) for i in range(arrays[0].shape[0])]
        if not rows:  # an empty batch: no states, results of the shape one state would give
            shape = np.shape(kernel(*fixed, *(np.zeros(self.n_joints) for _ in arrays)))
            return np.empty((0, *shape))
        return rows[0] if single else np.stack(rows)

    def joint_positions(self, q: object) -> FloatArray:
        """Joint origins and fingertip in the base frame, shape (n + 1, 2), m."""
        origins, _ = fk.chain_points(self._lengths, self._coms, self._vec("q", q))
        return origins

    def com_positions(self, q: object) -> FloatArray:
        """Link centres of mass in the base frame, shape (n, 2), m."""
        _, centres = fk.chain_points(self._lengths, self._coms, self._vec("q", q))
        return centres

    # The methods below take one state, shape (n,), or a batch, shape (m, n), and then return
    # the results stacked along a leading axis of length m.

    def fingertip_position(self, q: object) -> FloatArray:
        """Fingertip position in the base frame, shape (2,) (or (m, 2)), m."""
        return self._each(fk.fingertip_position, (self._lengths,), ("q", q))

    def fingertip_jacobian(self, q: object) -> FloatArray:
        """Fingertip Jacobian ``J = d tip / d q``, shape (2, n) (or (m, 2, n)), m/rad."""
        return self._each(fk.fingertip_jacobian, (self._lengths,), ("q", q))

    def mass_matrix(self, q: object) -> FloatArray:
        """Joint-space mass matrix ``D(q)``, shape (n, n) (or (m, n, n)), kg m^2.

        Symmetric; positive definite unless the geometry leaves a joint without inertia.
        """
        return self._each(fk.mass_matrix, self._inertial, ("q", q))

    def mass_matrix_derivative(self, q: object) -> FloatArray:
        """Partial derivatives ``dD/dq_m``, shape (n, n, n) indexed ``[m, k, l]``, kg m^2/rad."""
        return self._each(fk.mass_matrix_derivative, self._inertial, ("q", q))

    def coriolis_matrix(self, q: object, dq: object) -> FloatArray:
        """Coriolis/centripetal matrix ``C(q, dq)`` in Christoffel form, (n, n), kg m^2/s."""
        return self._each(fk.coriolis_matrix, self._inertial, ("q", q), ("dq", dq))

    def gravity_torque(self, q: object, gravity_m_s2: object) -> FloatArray:
        """Gravity torque ``G(q)`` (n,) (or (m, n)), N m, for a gravity vector in the base frame.

        Parameters
        ----------
        q : array_like, shape (n,) or (m, n)
            Joint angles, rad.
        gravity_m_s2 : array_like, shape (2,) or (3,)
            Gravitational acceleration in the base frame, m/s^2. Only its X-Y part acts on the
            planar finger: the paper's gravity along -Z gives zero.
        """
        g = as_float_array("gravity_m_s2", gravity_m_s2, 1)
        if g.shape[0] not in (2, 3):
            raise ValueError(f"gravity_m_s2 must have 2 or 3 entries, got {g.shape[0]}")
        fixed = (self._lengths, self._masses, self._coms)
        g_xy = np.ascontiguousarray(g[:2])
        return self._each(
            lambda lengths, masses, coms, q_: fk.gravity_torque(lengths, masses, coms, q_, g_xy),
            fixed,
            ("q", q),
        )

    def kinetic_energy(self, q: object, dq: object) -> float:
        """Kinetic energy ``1/2 dq^T D(q) dq``, J."""
        dq_ = self._vec("dq", dq)
        return 0.5 * float(dq_ @ self.mass_matrix(q) @ dq_)

    def potential_energy(self, q: object, gravity_m_s2: object) -> float:
        """Gravitational potential energy ``-sum_i m_i g . p_c[i]`` (J), zero at the base."""
        g = as_float_array("gravity_m_s2", gravity_m_s2, 1)
        if g.shape[0] not in (2, 3):
            raise ValueError(f"gravity_m_s2 must have 2 or 3 entries, got {g.shape[0]}")
        g = g[:2]
        return -float(self._masses @ (self.com_positions(q) @ g))

    def forward_dynamics(
        self,
        q: object,
        dq: object,
        tau: object,
        tip_force_n: object | None = None,
        gravity_m_s2: object | None = None,
    ) -> FloatArray:
        """Joint accelerations of the unconstrained chain, (n,), rad/s^2.

        Solves ``D q_dd = tau - C dq - G - J^T f_e``.

        Parameters
        ----------
        q, dq : array_like, shape (n,)
            Joint angles (rad) and rates (rad/s).
        tau : array_like, shape (n,)
            Joint torques, N m.
        tip_force_n : array_like, shape (2,), optional
            Force the fingertip exerts on the environment, base frame, N.
        gravity_m_s2 : array_like, shape (2,) or (3,), optional
            Gravity in the base frame, m/s^2 (default: none in the finger plane).
        """
        q_ = self._vec("q", q)
        dq_ = self._vec("dq", dq)
        rhs = self._vec("tau", tau) - self.coriolis_matrix(q_, dq_) @ dq_
        if gravity_m_s2 is not None:
            rhs = rhs - self.gravity_torque(q_, gravity_m_s2)
        if tip_force_n is not None:
            f = as_float_array("tip_force_n", tip_force_n, 1)
            if f.shape[0] != 2:
                raise ValueError(f"tip_force_n must have 2 entries (planar), got {f.shape[0]}")
            rhs = rhs - self.fingertip_jacobian(q_).T @ f
        # float64 in, float64 out: numpy's stubs type solve() as returning any floating dtype.
        return cast("FloatArray", np.linalg.solve(self.mass_matrix(q_), rhs))

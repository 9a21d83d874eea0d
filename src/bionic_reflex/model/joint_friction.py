"""Joint friction of the finger: Coulomb friction with stiction, and viscous friction, per joint.

Each joint ``j`` resists its motion with a viscous torque ``b_j dq_j`` and a dry friction that
holds it still up to the breakaway (static) torque ``s_j`` and opposes sliding with the Coulomb
torque ``c_j <= s_j``. Under the coupling ``q = L theta + q0`` all joints move together, so they
stick or slide together, and the friction reflects onto ``theta1`` through ``L`` (its work is the
same in both coordinates, ``tau_f' dtheta = sum_j tau_f,j dq_j``)::

    viscous   b' = sum_j L_j^2 b_j     (N m s/rad)
    Coulomb   c' = sum_j |L_j| c_j     (N m)
    static    s' = sum_j |L_j| s_j     (N m)

The stick-slip is a hybrid (event) model, not a smooth stand-in: a sticking joint stays exactly
still while the other torques on it, ``|tau' - C' dtheta - H f_e|``, stay within ``s'``; it breaks
away in the direction of that torque when they exceed ``s'``; a sliding joint whose velocity
changes sign within an integration step sticks at the end of that step
(:func:`bionic_reflex.sim.simulate.simulate` integrates it; the pinch's loop,
:func:`bionic_reflex.sim.pinch_kernel.pinch_kernel`, decides it per finger with :func:`breakaway`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from bionic_reflex._validation import Range, as_float_tuple, check_field_ranges, param


@dataclass(frozen=True)
class JointFriction:
    """Friction at each joint of the finger (all zero: frictionless, the paper's finger).

    Parameters
    ----------
    coulomb_n_m : tuple of float
        Sliding (Coulomb) friction torque ``c_j`` of each joint (N m), >= 0.
    static_n_m : tuple of float
        Breakaway (static) friction torque ``s_j`` of each joint (N m), ``>= c_j``.
    viscous_n_m_s_per_rad : tuple of float
        Viscous friction coefficient ``b_j`` of each joint (N m s/rad), >= 0.

    An empty tuple means zero at every joint.
    """

    coulomb_n_m: tuple[float, ...] = param((), range=Range(0.0, 10.0))
    static_n_m: tuple[float, ...] = param((), range=Range(0.0, 10.0))
    viscous_n_m_s_per_rad: tuple[float, ...] = param((), range=Range(0.0, 100.0))

    def __post_init__(self) -> None:
        for name in ("coulomb_n_m", "static_n_m", "viscous_n_m_s_per_rad"):
            values = as_float_tuple(name, getattr(self, name))
            for v in values:
                if v < 0.0:
                    raise ValueError(f"{name} must be >= 0 at every joint, got {values!r}")
            object.__setattr__(self, name, values)
        for j, (c, s) in enumerate(zip(self.coulomb_n_m, self.static_n_m, strict=False)):
            if s < c:
                raise ValueError(
                    f"static_n_m must be >= coulomb_n_m at every joint (stiction), got "
                    f"{s!r} < {c!r} at joint {j + 1}"
                )
        if len(self.static_n_m) < len(self.coulomb_n_m) and any(self.coulomb_n_m):
            raise ValueError(
                "static_n_m must be given with coulomb_n_m (one breakaway torque per joint), got "
                f"{self.static_n_m!r}"
            )
        check_field_ranges(self)

    def per_joint(self, n_joints: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(c, s, b)`` as arrays of ``n_joints`` entries (an empty tuple gives zeros).

        Raises
        ------
        ValueError
            If a non-empty tuple does not have ``n_joints`` entries; the message names it.
        """
        out = []
        for name in ("coulomb_n_m", "static_n_m", "viscous_n_m_s_per_rad"):
            values = getattr(self, name)
            if not values:
                out.append(np.zeros(n_joints))
                continue
            if len(values) != n_joints:
                raise ValueError(
                    f"{name} must have {n_joints} entries (one per joint), got {values!r}"
                )
            out.append(np.array(values, dtype=float))
        return out[0], out[1], out[2]

    def reduced(self, basis: np.ndarray) -> tuple[float, float, float]:
        """Friction reflected onto the independent joint, ``(c', s', b')`` (N m, N m, N m s/rad).

        Parameters
        ----------
        basis : numpy.ndarray
            ``L`` (n,): ``dq = L dtheta``.
        """
        ell = np.asarray(basis, dtype=float)
        c, s, b = self.per_joint(ell.shape[0])
        return (
            float(np.dot(np.abs(ell), c)),
            float(np.dot(np.abs(ell), s)),
            float(np.dot(ell * ell, b)),
        )

    @property
    def is_frictionless(self) -> bool:
        """True if every joint is frictionless."""
        return not any(
            any(v > 0.0 for v in getattr(self, name))
            for name in ("coulomb_n_m", "static_n_m", "viscous_n_m_s_per_rad")
        )


@njit(cache=True)
def breakaway(
    stuck: bool, direction: float, net_n_m: float, static_n_m: float
) -> tuple[bool, bool, float]:
    """The stick-slip event at the start of an integration step: ``(frozen, stuck, direction)``.

    A sticking joint (``stuck``) stays exactly still while the net torque of everything else on
    it, ``|net_n_m|``, is within the breakaway torque ``static_n_m`` (reflected, N m); beyond it
    the joint breaks away and slides in the direction of ``net_n_m``. A sliding joint keeps its
    ``direction`` (+1 or -1); it sticks again when its velocity changes sign within a step.
    """
    if not stuck:
        return False, False, direction
    if abs(net_n_m) <= static_n_m:
        return True, True, direction
    return False, False, 1.0 if net_n_m > 0.0 else -1.0

"""The object face and the spring contact between it and the fingertip.

The face is a straight line in the finger plane through ``point_m`` with unit normal
``normal``, pointing into the object (the direction in which the fingertip presses). The
fingertip's penetration is ``delta = (tip - point) . normal``; the normal force the finger exerts
on the object is ``f_e = k_e delta + c_e delta_d`` while ``delta > 0``, and never pulls
(``f_e >= 0``). The paper's contact is a linear spring of 10 kN/m (Sec. IV-B), unknown to the
controller.

Default geometry: the face the fingertip meets at the object angle ``theta1e``, with its normal
along the fingertip's path there, ``p = J L / |J L|``. Then the contact gain of Eq. (9),
``H = L^T J^T p``, equals ``|J L|`` at ``theta1e``: the fingertip's path length per radian.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from bionic_reflex._validation import (
    Range,
    as_float_tuple,
    check_field_ranges,
    finite,
    non_negative,
    param,
    positive,
)
from bionic_reflex.model.constraints import ReducedFinger


@dataclass(frozen=True)
class ContactFace:
    """A flat object face in the finger plane (base frame).

    Parameters
    ----------
    point_m : tuple of float, shape (2,)
        A point on the face, m.
    normal : tuple of float, shape (2,)
        Unit normal pointing into the object (the fingertip presses along it).
    """

    point_m: tuple[float, float]
    normal: tuple[float, float]

    def __post_init__(self) -> None:
        point = as_float_tuple("point_m", self.point_m)
        normal = as_float_tuple("normal", self.normal)
        if len(point) != 2:
            raise ValueError(f"point_m must have 2 entries (planar), got {point!r}")
        if len(normal) != 2:
            raise ValueError(f"normal must have 2 entries (planar), got {normal!r}")
        norm = float(np.hypot(*normal))
        if abs(norm - 1.0) > 1e-9:
            raise ValueError(f"normal must be a unit vector, got {normal!r} (norm {norm:.6g})")
        object.__setattr__(self, "point_m", point)
        object.__setattr__(self, "normal", normal)

    @classmethod
    def at_angle(cls, reduced: ReducedFinger, object_angle_rad: float) -> ContactFace:
        """The face the fingertip meets at ``theta1 = object_angle_rad``, normal along its path."""
        theta = finite("object_angle_rad", object_angle_rad)
        tip = reduced.fingertip_position([theta])
        path = reduced.fingertip_jacobian([theta])[:, 0]
        speed = float(np.linalg.norm(path))
        if speed <= 0.0:
            raise ValueError(
                f"object_angle_rad: the fingertip does not move at theta1 = {theta!r} rad, so no "
                "face can be placed there"
            )
        return cls(point_m=(float(tip[0]), float(tip[1])), normal=tuple(path / speed))

    def penetration_m(self, tip_m: np.ndarray) -> float:
        """Signed penetration ``(tip - point) . normal`` (m); positive inside the object."""
        return float(np.dot(np.asarray(tip_m) - self.point_m, self.normal))


@dataclass(frozen=True)
class SpringContact:
    """Linear spring-damper normal contact.

    Parameters
    ----------
    stiffness_n_per_m : float
        Contact stiffness ``k_e`` (N/m), > 0.
    damping_n_s_per_m : float
        Contact damping ``c_e`` (N s/m), >= 0 (the paper: 0).
    """

    stiffness_n_per_m: float = param(10_000.0, range=Range(1.0, 1e8))
    damping_n_s_per_m: float = param(0.0, range=Range(0.0, 1e5))

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "stiffness_n_per_m", positive("stiffness_n_per_m", self.stiffness_n_per_m)
        )
        object.__setattr__(
            self, "damping_n_s_per_m", non_negative("damping_n_s_per_m", self.damping_n_s_per_m)
        )
        check_field_ranges(self)

    def normal_force_n(self, penetration_m: float, penetration_rate_m_s: float = 0.0) -> float:
        """Normal force (N) the finger exerts on the object; zero out of contact, never < 0."""
        return float(
            spring_normal_force(
                penetration_m,
                penetration_rate_m_s,
                self.stiffness_n_per_m,
                self.damping_n_s_per_m,
            )
        )


@njit(cache=True, inline="always")
def spring_normal_force(
    penetration: float, rate: float, stiffness: float, damping: float
) -> float:
    """Spring-damper normal force (N): ``k delta + c delta_d`` while in contact, clipped at 0."""
    if penetration <= 0.0:
        return 0.0
    f = stiffness * penetration + damping * rate
    return f if f > 0.0 else 0.0

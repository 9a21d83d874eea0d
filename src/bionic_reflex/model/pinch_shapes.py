"""Planar object shapes for the pinch: signed distance, outward normal, curvature, support point.

Every shape is described in its body frame (origin at the centre of mass, axes along the
shape's own axes) and packed into a float vector ``(kind, a, b, r)`` for compiled code:

* kind 0, a **rounded box**: the set of points within ``r`` of the rectangle ``|x| <= a``,
  ``|y| <= b``; ``r = 0`` is today's box, and the half-widths of the outline are ``a + r``
  and ``b + r``;
* kind 1, a **cylinder** (a circle in the plane) of radius ``a``.

The signed distance ``d(p)`` is negative inside; its gradient is the outward unit normal ``n``.
The curvature of the outline at the closest point is ``1/r`` on a rounded corner, ``0`` on a flat
side and ``1/a`` on the circle. A point inside the rectangle's core of a rounded box takes the
normal of the nearest side, so ``d`` is continuous everywhere and smooth outside the core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from bionic_reflex._validation import Range, check_field_ranges, param
from bionic_reflex.model.finger import FloatArray

BOX, CIRCLE = 0, 1
# A shape's size (m): from a grain of rice to a can.
SIZE = Range(0.0, 0.5)


@dataclass(frozen=True)
class RoundedBox:
    """A box with rounded corners (``corner_radius_m = 0``: a sharp box).

    Parameters
    ----------
    half_width_m, half_height_m : float
        Half-extents of the outline along the body X and Y axes (m), > 0.
    corner_radius_m : float
        Radius of the rounded corners (m), ``0 <= r <= min(half extents)``.
    """

    half_width_m: float = param(0.02, range=Range(1e-4, 0.5))
    half_height_m: float = param(0.03, range=Range(1e-4, 0.5))
    corner_radius_m: float = param(0.0, range=SIZE)

    def __post_init__(self) -> None:
        check_field_ranges(self)
        smallest = min(self.half_width_m, self.half_height_m)
        if self.corner_radius_m > smallest:
            raise ValueError(
                f"corner_radius_m ({self.corner_radius_m!r}) must not exceed the smaller half "
                f"extent ({smallest!r} m)"
            )

    def packed(self) -> FloatArray:
        """``(kind, a, b, r)`` for compiled code; ``a``, ``b`` are the core's half-extents."""
        r = self.corner_radius_m
        return np.array([BOX, self.half_width_m - r, self.half_height_m - r, r])

    def area_m2(self) -> float:
        """Area of the outline (m^2)."""
        a, b, r = self.half_width_m, self.half_height_m, self.corner_radius_m
        return 4.0 * a * b - (4.0 - math.pi) * r * r

    def unit_inertia_m2(self) -> float:
        """Polar moment of area about the centre over the area (m^2).

        The sharp box's ``(w^2 + h^2)/3`` for half-extents ``w, h`` (the rounding is neglected:
        below 2 % for ``r <= min/2``).
        """
        return (self.half_width_m**2 + self.half_height_m**2) / 3.0


@dataclass(frozen=True)
class Cylinder:
    """A cylinder seen end-on: a circle of ``radius_m`` (m) in the plane."""

    radius_m: float = param(0.02, range=Range(1e-4, 0.5))

    def __post_init__(self) -> None:
        check_field_ranges(self)

    def packed(self) -> FloatArray:
        """``(kind, a, b, r)`` for compiled code."""
        return np.array([CIRCLE, self.radius_m, 0.0, 0.0])

    def area_m2(self) -> float:
        """Area (m^2)."""
        return math.pi * self.radius_m**2

    def unit_inertia_m2(self) -> float:
        """``I / m = r^2 / 2`` of a uniform disc (m^2)."""
        return 0.5 * self.radius_m**2


Shape = RoundedBox | Cylinder

# The shapes a pinch config can name: name -> (class, the fields the name fixes). The config's
# [object] section takes its size keys from these classes' fields (scenario/pinch_sections.py),
# so a shape registered here needs no edit of the config.
SHAPES: dict[str, tuple[type[Shape], dict[str, float]]] = {
    "cylinder": (Cylinder, {}),
    "box": (RoundedBox, {"corner_radius_m": 0.0}),
    "rounded-box": (RoundedBox, {}),
}


@njit(cache=True, inline="always")
def shape_distance(shape: FloatArray, px: float, py: float) -> tuple[float, float, float, float]:
    """Signed distance (m), outward normal ``(nx, ny)`` and curvature (1/m) at body point p."""
    if shape[0] == CIRCLE:
        rho = math.hypot(px, py)
        if rho < 1e-15:
            return -shape[1], 1.0, 0.0, 1.0 / shape[1]
        return rho - shape[1], px / rho, py / rho, 1.0 / shape[1]
    a = shape[1]
    b = shape[2]
    r = shape[3]
    ex = abs(px) - a
    ey = abs(py) - b
    sx = 1.0 if px >= 0.0 else -1.0
    sy = 1.0 if py >= 0.0 else -1.0
    if ex > 0.0 and ey > 0.0:  # nearest the rounded corner
        rho = math.hypot(ex, ey)
        kappa = 1.0 / r if r > 0.0 else math.inf
        return rho - r, sx * ex / rho, sy * ey / rho, kappa
    if ex >= ey:  # nearest a vertical side (also inside the core)
        return ex - r, sx, 0.0, 0.0
    return ey - r, 0.0, sy, 0.0


@njit(cache=True, inline="always")
def support_point(shape: FloatArray, dx: float, dy: float) -> tuple[float, float]:
    """The outline's farthest point along the unit direction ``(dx, dy)`` (body frame, m)."""
    if shape[0] == CIRCLE:
        return shape[1] * dx, shape[1] * dy
    sx = shape[1] if dx >= 0.0 else -shape[1]
    sy = shape[2] if dy >= 0.0 else -shape[2]
    return sx + shape[3] * dx, sy + shape[3] * dy


def distance(shape: Shape, point_m: tuple[float, float]) -> tuple[float, float, float, float]:
    """:func:`shape_distance` of ``shape`` at a body-frame point (m): ``(d, nx, ny, kappa)``."""
    d, nx, ny, kappa = shape_distance(shape.packed(), float(point_m[0]), float(point_m[1]))
    return float(d), float(nx), float(ny), float(kappa)

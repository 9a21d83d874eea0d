"""Planar object shapes for the pinch: signed distance, outward normal, curvature, support point.

Every shape is described in its body frame (origin at the centre of mass, axes along the
shape's own axes) and packed into a float vector ``(kind, a, b, r)`` for compiled code:

* kind 0, a **rounded box**: the set of points within ``r`` of the rectangle ``|x| <= a``,
  ``|y| <= b``; ``r = 0`` is today's box, and the half-widths of the outline are ``a + r``
  and ``b + r``;
* kind 1, a **cylinder** (a circle in the plane) of radius ``a``;
* kind 2, an **ellipse** of semi-axes ``a`` (body X) and ``b`` (body Y).

The signed distance ``d(p)`` is negative inside; its gradient is the outward unit normal ``n``.
The curvature of the outline at the closest point is ``1/r`` on a rounded corner, ``0`` on a flat
side, ``1/a`` on the circle and ``a b / (a^2 sin^2 t + b^2 cos^2 t)^(3/2)`` at the ellipse's
point ``(a cos t, b sin t)``. The ellipse's distance has no closed form: its closest point is the
root of a monotone function found by bisection (Eberly, "Distance from a point to an
ellipse"), robust inside and outside and on the axes. A point inside the rectangle's core of a
rounded box takes the normal of the nearest side, so ``d`` is continuous everywhere and smooth
outside the core.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from bionic_reflex._jit import step_jit
from bionic_reflex._validation import Range, check_field_ranges, param
from bionic_reflex.model.finger import FloatArray

BOX, CIRCLE, ELLIPSE = 0, 1, 2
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

    half_width_m: float = param(0.02, range=Range(1e-4, 0.5), doc="half-extent along X (m)")
    half_height_m: float = param(0.03, range=Range(1e-4, 0.5), doc="half-extent along Y (m)")
    corner_radius_m: float = param(0.0, range=SIZE, doc="radius of the rounded corners (m)")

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

    def half_extents_m(self) -> tuple[float, float]:
        """Half the outline's extent along body X and Y (m)."""
        return self.half_width_m, self.half_height_m


@dataclass(frozen=True)
class Cylinder:
    """A cylinder seen end-on: a circle of ``radius_m`` (m) in the plane."""

    radius_m: float = param(0.02, range=Range(1e-4, 0.5), doc="radius of the circle (m)")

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

    def half_extents_m(self) -> tuple[float, float]:
        """Half the outline's extent along body X and Y (m)."""
        return self.radius_m, self.radius_m


@dataclass(frozen=True)
class Ellipse:
    """An elliptic cylinder seen end-on: an ellipse in the plane.

    Parameters
    ----------
    semi_axis_x_m, semi_axis_y_m : float
        Semi-axes along the body X and Y axes (m), > 0; equal: the cylinder.
    """

    semi_axis_x_m: float = param(0.02, range=Range(1e-4, 0.5), doc="semi-axis along X (m)")
    semi_axis_y_m: float = param(0.03, range=Range(1e-4, 0.5), doc="semi-axis along Y (m)")

    def __post_init__(self) -> None:
        check_field_ranges(self)

    def packed(self) -> FloatArray:
        """``(kind, a, b, r)`` for compiled code."""
        return np.array([ELLIPSE, self.semi_axis_x_m, self.semi_axis_y_m, 0.0])

    def area_m2(self) -> float:
        """Area (m^2)."""
        return math.pi * self.semi_axis_x_m * self.semi_axis_y_m

    def unit_inertia_m2(self) -> float:
        """``I / m = (a^2 + b^2) / 4`` of a uniform elliptic disc (m^2)."""
        return 0.25 * (self.semi_axis_x_m**2 + self.semi_axis_y_m**2)

    def half_extents_m(self) -> tuple[float, float]:
        """Half the outline's extent along body X and Y (m)."""
        return self.semi_axis_x_m, self.semi_axis_y_m


Shape = RoundedBox | Cylinder | Ellipse


@step_jit
def shape_distance(shape: FloatArray, px: float, py: float) -> tuple[float, float, float, float]:
    """Signed distance (m), outward normal ``(nx, ny)`` and curvature (1/m) at body point p."""
    if shape[0] == ELLIPSE:
        return ellipse_distance(shape[1], shape[2], px, py)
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


@step_jit
def support_point(shape: FloatArray, dx: float, dy: float) -> tuple[float, float]:
    """The outline's farthest point along the unit direction ``(dx, dy)`` (body frame, m)."""
    if shape[0] == CIRCLE:
        return shape[1] * dx, shape[1] * dy
    if shape[0] == ELLIPSE:
        ax = shape[1] * shape[1] * dx
        by = shape[2] * shape[2] * dy
        scale = math.sqrt(ax * dx + by * dy)
        return ax / scale, by / scale
    sx = shape[1] if dx >= 0.0 else -shape[1]
    sy = shape[2] if dy >= 0.0 else -shape[2]
    return sx + shape[3] * dx, sy + shape[3] * dy


def distance(shape: Shape, point_m: tuple[float, float]) -> tuple[float, float, float, float]:
    """:func:`shape_distance` of ``shape`` at a body-frame point (m): ``(d, nx, ny, kappa)``."""
    d, nx, ny, kappa = shape_distance(shape.packed(), float(point_m[0]), float(point_m[1]))
    return float(d), float(nx), float(ny), float(kappa)


@step_jit
def _ellipse_root(rm1: float, z0: float, z1: float, g: float) -> float:
    """The root ``u`` of ``((rm1 + 1) z0 / (u + rm1))^2 + (z1 / u)^2 = 1`` by bisection.

    Eberly's root ``s`` shifted, ``u = s + 1``, so that near the major axis inside (``u`` near
    0) it keeps its relative precision. ``z = (y0 / e0, y1 / e1)``, ``rm1 = (e0 / e1)^2 - 1 >=
    0``, ``g = |z|^2 - 1``; the function decreases on the bracket, which is halved until it holds
    no double between its ends.
    """
    n0 = (rm1 + 1.0) * z0
    u0 = z1
    u1 = 1.0 if g < 0.0 else math.hypot(n0, z1)
    u = u0
    for _ in range(1100):  # enough to exhaust a double's bits from any bracket
        u = 0.5 * (u0 + u1)
        if u == u0 or u == u1:
            break
        ratio0 = n0 / (u + rm1)
        ratio1 = z1 / u
        f = ratio0 * ratio0 + ratio1 * ratio1 - 1.0
        if f > 0.0:
            u0 = u
        elif f < 0.0:
            u1 = u
        else:
            break
    return u


@step_jit
def _ellipse_closest(e0: float, e1: float, y0: float, y1: float) -> tuple[float, float]:
    """The closest point of the ellipse ``(x/e0)^2 + (y/e1)^2 = 1`` (``e0 >= e1``), by Eberly.

    To ``(y0, y1)`` in the first quadrant (``y0, y1 >= 0``), inside or outside.
    """
    if y1 > 0.0:
        if y0 > 0.0:
            z0 = y0 / e0
            z1 = y1 / e1
            g = z0 * z0 + z1 * z1 - 1.0
            if g == 0.0:
                return y0, y1
            rm1 = (e0 - e1) * (e0 + e1) / (e1 * e1)
            u = _ellipse_root(rm1, z0, z1, g)
            return (rm1 + 1.0) * y0 / (u + rm1), y1 / u
        return 0.0, e1
    numer0 = e0 * y0
    denom0 = e0 * e0 - e1 * e1
    if numer0 < denom0:  # inside, near the major axis: off the axis
        xde0 = numer0 / denom0
        return e0 * xde0, e1 * math.sqrt(1.0 - xde0 * xde0)
    return e0, 0.0


@njit(cache=True)
def ellipse_distance(a: float, b: float, px: float, py: float) -> tuple[float, float, float, float]:
    """Signed distance (m), outward normal and curvature (1/m) of an ellipse at ``(px, py)``.

    Semi-axes ``a`` (X), ``b`` (Y). The closest point ``x`` by ``_ellipse_closest``; the
    normal is the outline's at ``x`` (the gradient of ``d``, defined also on the outline).
    """
    ux = abs(px)
    uy = abs(py)
    if a >= b:
        cx, cy = _ellipse_closest(a, b, ux, uy)
    else:
        cy, cx = _ellipse_closest(b, a, uy, ux)
    dist = math.hypot(ux - cx, uy - cy)
    if (ux / a) ** 2 + (uy / b) ** 2 < 1.0:
        dist = -dist
    gx = cx / (a * a)
    gy = cy / (b * b)
    norm = math.hypot(gx, gy)
    # At x = (a cos t, b sin t): kappa = a b / (a^2 sin^2 t + b^2 cos^2 t)^(3/2).
    sin_t = cy / b
    cos_t = cx / a
    kappa = a * b / (a * a * sin_t * sin_t + b * b * cos_t * cos_t) ** 1.5
    sx = 1.0 if px >= 0.0 else -1.0
    sy = 1.0 if py >= 0.0 else -1.0
    return dist, sx * gx / norm, sy * gy / norm, kappa


@dataclass(frozen=True)
class ShapeKind:
    """One entry of :data:`SHAPES`: a shape's class, its size keys and the values it fixes.

    The size keys are fields of ``cls``: their defaults, ranges (m) and docs are the class's
    (:func:`size_keys`).
    """

    cls: type[Shape]
    doc: str
    fixed: tuple[tuple[str, float], ...] = ()

    def size_keys(self) -> tuple[str, ...]:
        """The keys that set this shape's size (m), in the class's order."""
        held = dict(self.fixed)
        return tuple(f.name for f in fields(self.cls) if f.name not in held)

    def make(self, sizes: Mapping[str, float]) -> Shape:
        """The shape from ``{key: value}`` (m); extra keys are ignored, missing ones default.

        Raises ValueError naming the key for a value out of range.
        """
        values = {k: float(sizes[k]) for k in self.size_keys() if k in sizes}
        return self.cls(**values, **dict(self.fixed))


# The shapes by the name a scenario gives them. The config's [object] section takes its size keys
# (their defaults, ranges and docs) from these classes' fields (scenario/pinch_sections.py), so a
# shape registered here needs no edit of the config.
SHAPES: dict[str, ShapeKind] = {
    "cylinder": ShapeKind(Cylinder, "a circle of radius_m"),
    "box": ShapeKind(RoundedBox, "a sharp rectangle", fixed=(("corner_radius_m", 0.0),)),
    "rounded-box": ShapeKind(RoundedBox, "a rectangle with corners rounded by corner_radius_m"),
    "ellipse": ShapeKind(Ellipse, "an ellipse of semi-axes semi_axis_x_m, semi_axis_y_m"),
}


def size_keys(name: str) -> dict[str, tuple[float, Range, str]]:
    """Each size key of shape ``name``: ``(default (m), range (m), doc)`` from its class."""
    kind = SHAPES[name]
    default = kind.cls()
    by_name = {f.name: f for f in fields(kind.cls)}
    return {
        key: (float(getattr(default, key)), by_name[key].metadata["range"],
              str(by_name[key].metadata["doc"]))
        for key in kind.size_keys()
    }  # fmt: skip


def make_shape(name: str, sizes: Mapping[str, float]) -> Shape:
    """The shape ``name`` (a key of :data:`SHAPES`) of the given sizes (m).

    Raises ValueError for an unknown name or a size out of range (naming the key).
    """
    if name not in SHAPES:
        raise ValueError(f"shape must be one of {tuple(SHAPES)}, got {name!r}")
    return SHAPES[name].make(sizes)

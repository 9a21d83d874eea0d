"""The ellipse shape against independent oracles: a dense sampling of its outline, the finite-
difference gradient of its distance, the analytic curvature, the circle as its a = b limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bionic_reflex.model.pinch_shapes import (
    SHAPES,
    Cylinder,
    Ellipse,
    make_shape,
    shape_distance,
    size_keys,
    support_point,
)

AXES = [(0.02, 0.03), (0.03, 0.012), (0.025, 0.025), (0.04, 0.004)]
RNG = np.random.default_rng(7)


def _points(a: float, b: float) -> list[tuple[float, float]]:
    """Points inside and outside, on the axes, at the centre and near the outline."""
    pts = [(0.0, 0.0), (0.5 * a, 0.0), (0.0, 0.5 * b), (2 * a, 0.0), (0.0, -2 * b),
           (a, 0.0), (0.0, b), (-0.99 * a, 0.0), (1e-9, 0.3 * b)]  # fmt: skip
    for _ in range(40):
        t = RNG.uniform(0.0, 2 * math.pi)
        scale = RNG.choice([0.2, 0.7, 0.999, 1.001, 1.5, 3.0])
        pts.append((scale * a * math.cos(t), scale * b * math.sin(t)))
    return pts


def _brute(a: float, b: float, p: tuple[float, float]) -> tuple[float, float]:
    """Distance to the outline by sampling it, and the parameter t of the nearest sample.

    2e4 samples, then 2e4 more within two samples of each of the eight nearest local minima
    (the nearest point may be near any of them): the error is below (arc step)^2 / (2 d),
    about 1e-15 m here.
    """
    t = np.linspace(0.0, 2 * math.pi, 20_001)
    dist = np.hypot(a * np.cos(t) - p[0], b * np.sin(t) - p[1])
    step = t[1] - t[0]
    best = (math.inf, 0.0)
    minima = np.flatnonzero((dist <= np.roll(dist, 1)) & (dist <= np.roll(dist, -1)))
    # On a circle about its centre every sample is a minimum: refine the eight nearest only.
    for i in minima[np.argsort(dist[minima], kind="stable")[:8]]:
        fine = np.linspace(t[i] - 2 * step, t[i] + 2 * step, 20_001)
        fd = np.hypot(a * np.cos(fine) - p[0], b * np.sin(fine) - p[1])
        j = int(np.argmin(fd))
        best = min(best, (float(fd[j]), float(fine[j])))
    return best


@pytest.mark.parametrize(("a", "b"), AXES)
def test_distance_matches_a_dense_sampling_of_the_outline(a: float, b: float) -> None:
    shape = Ellipse(a, b).packed()
    for p in _points(a, b):
        d = shape_distance(shape, *p)[0]
        brute, _ = _brute(a, b, p)
        inside = (p[0] / a) ** 2 + (p[1] / b) ** 2 < 1.0
        assert abs(abs(d) - brute) < 1e-12
        assert (d < 0.0) == inside or abs(d) < 1e-12


@pytest.mark.parametrize(("a", "b"), AXES)
def test_normal_is_the_gradient_of_the_distance(a: float, b: float) -> None:
    shape = Ellipse(a, b).packed()
    h = 1e-7 * max(a, b)
    checked = 0
    for p in _points(a, b):
        _, nx, ny, _ = shape_distance(shape, *p)
        assert math.hypot(nx, ny) == pytest.approx(1.0, abs=1e-12)
        if abs(p[0]) < 1e-3 * a or abs(p[1]) < 1e-3 * b:
            continue  # the medial axis inside (and the axes) may be a kink of d
        gx = shape_distance(shape, p[0] + h, p[1])[0] - shape_distance(shape, p[0] - h, p[1])[0]
        gy = shape_distance(shape, p[0], p[1] + h)[0] - shape_distance(shape, p[0], p[1] - h)[0]
        assert (gx / (2 * h), gy / (2 * h)) == pytest.approx((nx, ny), abs=1e-5)
        checked += 1
    assert checked > 20


@pytest.mark.parametrize(("a", "b"), AXES)
def test_curvature_is_the_analytic_one_at_the_closest_point(a: float, b: float) -> None:
    shape = Ellipse(a, b).packed()
    for p in _points(a, b):
        _, _, _, kappa = shape_distance(shape, *p)
        _, t = _brute(a, b, p)
        expected = a * b / (a * a * math.sin(t) ** 2 + b * b * math.cos(t) ** 2) ** 1.5
        if p == (0.0, 0.0) or (abs(p[1]) < 1e-12 and abs(p[0]) < a - b * b / a):
            continue  # on the medial axis the closest point is not unique
        assert kappa == pytest.approx(expected, rel=1e-4)


def test_a_circle_is_the_cylinder() -> None:
    r = 0.02
    ellipse, circle = Ellipse(r, r).packed(), Cylinder(r).packed()
    for p in _points(r, r):
        if math.hypot(*p) < 1e-6:
            continue
        got = shape_distance(ellipse, *p)
        want = shape_distance(circle, *p)
        assert got == pytest.approx(want, abs=1e-12)
    assert Ellipse(r, r).unit_inertia_m2() == pytest.approx(Cylinder(r).unit_inertia_m2())


def test_support_point_is_the_farthest_point_along_a_direction() -> None:
    a, b = 0.03, 0.012
    t = np.linspace(0.0, 2 * math.pi, 200_001)
    outline = np.column_stack([a * np.cos(t), b * np.sin(t)])
    for angle in (0.0, 0.4, 1.3, -math.pi / 2, 2.9):
        d = (math.cos(angle), math.sin(angle))
        x, y = support_point(Ellipse(a, b).packed(), *d)
        assert (x / a) ** 2 + (y / b) ** 2 == pytest.approx(1.0)
        assert x * d[0] + y * d[1] == pytest.approx(float(np.max(outline @ d)), abs=1e-9)


def test_inertia_of_a_uniform_elliptic_disc() -> None:
    # Polar moment over the area by a midpoint sum on a grid: an independent quadrature.
    a, b = 0.03, 0.012
    n = 801
    x = (np.arange(n) + 0.5) / n * 2 * a - a
    y = (np.arange(n) + 0.5) / n * 2 * b - b
    xx, yy = np.meshgrid(x, y)
    inside = (xx / a) ** 2 + (yy / b) ** 2 <= 1.0
    unit = float(np.mean((xx**2 + yy**2)[inside]))
    assert Ellipse(a, b).unit_inertia_m2() == pytest.approx(unit, rel=2e-3)
    assert Ellipse(a, b).area_m2() == pytest.approx(inside.mean() * 4 * a * b, rel=2e-3)


def test_registry_lists_each_shape_with_its_size_keys() -> None:
    assert set(SHAPES) == {"cylinder", "box", "rounded-box", "ellipse"}
    assert set(size_keys("ellipse")) == {"semi_axis_x_m", "semi_axis_y_m"}
    assert set(size_keys("box")) == {"half_width_m", "half_height_m"}
    default, allowed, doc = size_keys("ellipse")["semi_axis_x_m"]
    assert default == Ellipse().semi_axis_x_m and allowed.contains(default) and "(m)" in doc
    assert make_shape("ellipse", {"semi_axis_x_m": 0.01, "radius_m": 9.0}) == Ellipse(0.01)
    assert make_shape("box", {"half_width_m": 0.01}).packed()[3] == 0.0
    with pytest.raises(ValueError, match="semi_axis_y_m"):
        make_shape("ellipse", {"semi_axis_y_m": -1.0})
    with pytest.raises(ValueError, match="shape must be one of"):
        make_shape("egg", {})

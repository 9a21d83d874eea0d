"""The pinch plant against physics: energy, impulse, contact normals, rolling of a cylinder."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bionic_reflex.model.constraints import CouplingConstraints
from bionic_reflex.model.params import FingerParams
from bionic_reflex.model.pinch_geometry import contact_angle, mount, plant_energy
from bionic_reflex.model.pinch_kernels import N_CONTACT_OUT, contact_force, pinch_rates
from bionic_reflex.model.pinch_plant import PinchContact, PinchFinger, PinchObject, PinchPlant
from bionic_reflex.model.pinch_shapes import Cylinder, RoundedBox, shape_distance
from bionic_reflex.model.schedule import Schedule

RADIUS = 0.02
PAD = 0.005
MASS = 0.05


def _plant(contact: PinchContact, links: int = 3) -> PinchPlant:
    if links == 3:
        fp, cc = FingerParams.paper(), CouplingConstraints.paper()
    else:  # two independent joints: the first actuated, the second passive
        fp = FingerParams((0.04, 0.03, 0.02, 0.01), (6e-3, 5e-3, 3e-3, 2e-3))
        cc = CouplingConstraints(
            np.array([[1.0, -0.8, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]]), independent=(0, 2)
        )
    fingers = []
    for mirrored, side in ((False, -1.0), (True, 1.0)):
        x, y, beta = mount(fp, cc, 0.5, (side * (RADIUS + PAD), 0.0), (-side, 0.0), mirrored)
        act = (1.0,) + (0.0,) * (fp.n_links - 1)
        fingers.append(
            PinchFinger(
                fp,
                cc,
                act,
                base_x_m=x,
                base_y_m=y,
                base_angle_rad=beta,
                mirrored=mirrored,
                pad_radius_m=PAD,
                passive_damping_n_m_s_per_rad=0.0,
            )
        )
    grasped = PinchObject(Cylinder(RADIUS), Schedule((0.0,), (MASS,)))
    return PinchPlant(fingers[0], fingers[1], grasped, contact, support=None)


def _rates(plant: PinchPlant, y: np.ndarray, tau: float = 0.0) -> np.ndarray:
    dy = np.zeros_like(y)
    sup, _ = plant.support_record()
    pinch_rates(plant.finger.record(), plant.thumb.record(), plant.object_record(),
                plant.contact.packed(), sup, False, plant.gravity_m_s2, MASS, tau, tau, y, dy,
                np.zeros((2, N_CONTACT_OUT)))  # fmt: skip
    return dy


def _rk4(plant: PinchPlant, y: np.ndarray, h: float, steps: int) -> tuple[np.ndarray, float]:
    e0 = plant_energy(plant, y, MASS, False)
    drift = 0.0
    for _ in range(steps):
        k1 = _rates(plant, y)
        k2 = _rates(plant, y + 0.5 * h * k1)
        k3 = _rates(plant, y + 0.5 * h * k2)
        k4 = _rates(plant, y + h * k3)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        drift = max(drift, abs(plant_energy(plant, y, MASS, False) - e0))
    return y, drift


@pytest.mark.parametrize("links", [3, 4])
def test_energy_is_conserved_without_damping_or_friction_and_the_drift_shrinks(links: int) -> None:
    plant = _plant(PinchContact(damping_n_s_per_m=0.0, tangential_damping_n_s_per_m=0.0,
                                friction_coefficient=0.0), links)  # fmt: skip
    r = plant.finger.n_independent
    y = np.zeros(4 * r + 8)
    y[0] = 0.5003  # both pads pressed into the cylinder: it is squeezed and falls meanwhile
    y[2 * r] = 0.5002
    y[3 * r] = -0.3  # the thumb closing
    drifts = [_rk4(plant, y.copy(), h, round(0.01 / h))[1] for h in (1e-4, 5e-5)]
    contact_energy = 0.5 * 1e4 * (3e-4 * 0.07) ** 2  # the squeeze at the start, J
    assert drifts[0] < 5e-2 * contact_energy
    # Halving the step shrinks the drift: by 16 for smooth motion, by about 2 here, where the
    # contact force's slope jumps at touch and release.
    assert drifts[1] < 0.6 * drifts[0]


def test_energy_is_conserved_to_round_off_out_of_contact() -> None:
    plant = _plant(PinchContact())
    y = np.zeros(12)
    y[:4] = (0.3, 1.0, 0.3, 0.0)  # open fingers swinging under gravity, the object falling
    _, drift = _rk4(plant, y, 1e-4, 100)
    assert drift < 1e-12


def test_object_momentum_change_equals_the_impulse_of_gravity_and_contacts() -> None:
    plant = _plant(PinchContact(damping_n_s_per_m=0.5, friction_coefficient=0.5))
    y = np.zeros(12)
    y[0], y[2], y[6] = 0.5004, 0.5001, 0.002  # an off-centre cylinder, squeezed unevenly
    h, steps = 2e-5, 300
    impulse = np.zeros(2)
    cs = np.zeros((2, N_CONTACT_OUT))
    p0 = MASS * y[9:11].copy()
    for _ in range(steps):
        stages = []
        forces = []
        for frac, prev in ((0.0, None), (0.5, 0), (0.5, 1), (1.0, 2)):
            yy = y if prev is None else y + frac * h * stages[prev]
            dy = np.zeros_like(y)
            pinch_rates(plant.finger.record(), plant.thumb.record(), plant.object_record(),
                        plant.contact.packed(), plant.support_record()[0], False, 9.81, MASS,
                        0.0, 0.0, yy, dy, cs)  # fmt: skip
            stages.append(dy)
            forces.append(MASS * dy[9:11])
        impulse += h / 6.0 * (forces[0] + 2 * forces[1] + 2 * forces[2] + forces[3])
        y = y + h / 6.0 * (stages[0] + 2 * stages[1] + 2 * stages[2] + stages[3])
    p1 = MASS * y[9:11]
    assert np.allclose(p1 - p0, impulse, rtol=1e-9, atol=1e-12)
    assert np.linalg.norm(impulse) > 1e-4  # the contacts did push


@pytest.mark.parametrize(
    "shape", [Cylinder(0.02), RoundedBox(0.02, 0.03, 0.005), RoundedBox(0.02, 0.03, 0.0)]
)
def test_contact_normal_is_the_gradient_of_the_signed_distance(shape) -> None:
    packed = shape.packed()
    rng = np.random.default_rng(3)
    eps = 1e-7
    for _ in range(50):
        p = rng.uniform(-0.05, 0.05, 2)
        d, nx, ny, _ = shape_distance(packed, p[0], p[1])
        if abs(d) < 1e-4:
            continue
        gx = (
            shape_distance(packed, p[0] + eps, p[1])[0]
            - shape_distance(packed, p[0] - eps, p[1])[0]
        ) / (2 * eps)
        gy = (
            shape_distance(packed, p[0], p[1] + eps)[0]
            - shape_distance(packed, p[0], p[1] - eps)[0]
        ) / (2 * eps)
        if d > 0.0 or isinstance(shape, Cylinder):  # inside a box the distance has ridges
            assert math.hypot(gx - nx, gy - ny) < 1e-5
            assert math.hypot(nx, ny) == pytest.approx(1.0)


def test_force_on_the_pad_is_along_the_normal_of_the_curved_surface() -> None:
    shape = np.append(Cylinder(0.02).packed(), 0.0)
    contact = PinchContact(damping_n_s_per_m=0.0).packed()
    out = np.zeros(N_CONTACT_OUT)
    for angle in np.linspace(-math.pi, math.pi, 13):
        tip = np.array([0.0243 * math.cos(angle), 0.0243 * math.sin(angle)]) + 0.001
        pose = np.array([0.001, 0.001, 0.3, 0.0, 0.0, 0.0])
        fx, fy = contact_force(shape, contact, PAD, tip, np.zeros(2), pose, 0.0, out)
        assert out[4] == pytest.approx(PAD - (0.0243 - 0.02), abs=1e-12)
        assert math.hypot(fx, fy) == pytest.approx(1e4 * out[4])
        assert fx * math.sin(angle) - fy * math.cos(angle) == pytest.approx(0.0, abs=1e-9)
        assert fx * math.cos(angle) + fy * math.sin(angle) > 0.0  # pushes the pad out


def test_cylinder_spins_up_under_a_tangential_force_as_i_alpha_equals_r_f() -> None:
    shape = np.append(Cylinder(RADIUS).packed(), 0.5 * RADIUS**2)
    # A sticking contact at the cylinder's right (a slight penetration, a vertical tangent)
    # with a stretched stick spring: a tangential pull on the rim, and a normal push through
    # the centre, which has no moment.
    contact = PinchContact(damping_n_s_per_m=0.0, tangential_damping_n_s_per_m=0.0,
                           friction_coefficient=1.0).packed()  # fmt: skip
    out = np.zeros(N_CONTACT_OUT)
    tip = np.array([RADIUS + PAD - 1e-4, 0.0])
    pose = np.zeros(6)
    _, fy = contact_force(shape, contact, PAD, tip, np.zeros(2), pose, 1e-5, out)
    f_t = out[1]
    assert f_t == pytest.approx(contact[2] * 1e-5)
    torque = RADIUS * (-fy)  # the object gets (-fx, -fy) at (R, 0)
    alpha = torque / (MASS * shape[4])
    assert alpha == pytest.approx(RADIUS * f_t / (0.5 * MASS * RADIUS**2))


def test_pads_close_on_the_object_at_the_design_angle() -> None:
    plant = _plant(PinchContact())
    assert contact_angle(plant, 0, 0.2) == pytest.approx(0.5, abs=1e-6)
    assert contact_angle(plant, 1, 0.2) == pytest.approx(0.5, abs=1e-6)


@pytest.mark.parametrize("theta", [0.1, 0.5, 0.9])
def test_the_one_coordinate_path_matches_the_general_finger_terms(theta: float) -> None:
    from bionic_reflex.model.pinch_kernels import finger_terms, finger_terms_1dof

    plant = _plant(PinchContact())
    for pf in (plant.finger, plant.thumb):
        fr = pf.record()
        rate = 0.7
        dp, bias, tip, jw = finger_terms(fr, np.array([theta]), np.array([rate]), 9.81)
        dp1, slope, g1, px, py, jx, jy = finger_terms_1dof(fr, theta, 9.81)
        assert dp1 == pytest.approx(dp[0, 0], rel=1e-12)
        assert 0.5 * slope * rate**2 + g1 == pytest.approx(bias[0], rel=1e-10)
        assert (px, py) == pytest.approx(tuple(tip), abs=1e-15)
        assert (jx, jy) == pytest.approx(tuple(jw[:, 0]), abs=1e-15)

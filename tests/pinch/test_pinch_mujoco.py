"""The pinch's generated MJCF: MuJoCo loads it and its kinematics are the built-in model's."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from bionic_reflex.backends.mujoco_pinch import pinch_mjcf  # noqa: E402
from bionic_reflex.model.pinch_kernels import finger_kinematics  # noqa: E402
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch  # noqa: E402


@pytest.mark.parametrize("name", sorted(PINCH_REGISTRY))
@pytest.mark.parametrize("theta", [0.2, 0.5, 0.8])
def test_mujoco_places_both_pads_where_the_built_in_model_does(name: str, theta: float) -> None:
    plant = build_pinch(PINCH_REGISTRY[name]).plant
    model = mujoco.MjModel.from_xml_string(pinch_mjcf(plant))
    data = mujoco.MjData(model)
    for label, pf in (("finger", plant.finger), ("thumb", plant.thumb)):
        q = pf.coupling.basis[:, 0] * theta + pf.coupling.particular
        for j, value in enumerate(q):
            data.qpos[model.joint(f"{label}_j{j + 1}").qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    for label, pf in (("finger", plant.finger), ("thumb", plant.thumb)):
        _, tip, _ = finger_kinematics(pf.record(), np.array([theta]))
        site = data.site(f"{label}_tip").xpos
        assert site[:2] == pytest.approx(tuple(tip), abs=1e-12)
        assert site[2] == pytest.approx(0.0, abs=1e-12)
    # Every dependent joint of the paper's coupling is tied to the first by an equality.
    assert model.neq == 4
    assert model.body("object").mass[0] == pytest.approx(plant.grasped.mass_kg.values[0])


def test_export_mjcf_writes_the_pinch_model(tmp_path, capsys) -> None:
    from bionic_reflex import cli

    target = tmp_path / "pinch.xml"
    assert cli.main(["export-mjcf", "pinch-lift", str(target)]) == 0
    model = mujoco.MjModel.from_xml_path(str(target))
    assert {model.body(i).name for i in range(model.nbody)} >= {
        "object",
        "finger_base",
        "thumb_base",
    }
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pinch.xml"]


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (0.001, -0.002, 0.3), (-0.002, 0.001, -1.1)])
def test_mujoco_contact_on_the_ellipse_matches_its_grown_hull_and_the_built_in_distance(
    pose,
) -> None:
    from dataclasses import replace

    from bionic_reflex.backends.mujoco_pinch import PAD_CORE_M
    from bionic_reflex.model.pinch_geometry import contact_angle
    from bionic_reflex.model.pinch_shapes import ellipse_distance, shape_distance

    a, b = 0.02, 0.03
    config = PINCH_REGISTRY["pinch-lift"].with_overrides(
        {"object.shape": "ellipse", "object.semi_axis_x_m": a, "object.semi_axis_y_m": b}
    )
    built = build_pinch(config).plant
    x, y, phi = pose
    plant = replace(built, grasped=replace(built.grasped, x_m=x, y_m=y, angle_rad=phi))
    # The MJCF's object at (x, y), turned by its hinge (its angle in the file is 0).
    placed = replace(built, grasped=replace(built.grasped, x_m=x, y_m=y))
    model = mujoco.MjModel.from_xml_string(pinch_mjcf(placed))
    data = mujoco.MjData(model)
    data.qpos[model.joint("object_phi").qposadr[0]] = phi
    fingers = (("finger", plant.finger), ("thumb", plant.thumb))
    touch = [contact_angle(plant, which, 0.2) for which in (0, 1)]
    assert None not in touch
    for past in (1e-3, 5e-3):  # rad past the touch: penetrations of some 10 to 50 um
        for which, (label, pf) in enumerate(fingers):
            q = pf.coupling.basis[:, 0] * (touch[which] + past) + pf.coupling.particular
            for j, value in enumerate(q):
                data.qpos[model.joint(f"{label}_j{j + 1}").qposadr[0]] = value
        mujoco.mj_forward(model, data)
        for which, (label, pf) in enumerate(fingers):
            _, tip, _ = finger_kinematics(pf.record(), np.array([touch[which] + past]))
            c, s = np.cos(phi), np.sin(phi)
            rx, ry = tip[0] - x, tip[1] - y
            bx, by = c * rx + s * ry, -s * rx + c * ry
            d, _, _, _ = shape_distance(plant.object_record(), bx, by)
            assert d < pf.pad_radius_m
            core = model.geom(f"{label}_pad_core").id
            hits = [k for k in range(data.ncon) if core in data.contact[k].geom[:]]
            assert len(hits) == 1
            con = data.contact[hits[0]]
            # MuJoCo's gap is the core's against the ellipse grown on both semi-axes ...
            grow = pf.pad_radius_m - PAD_CORE_M
            hull_d, nx, ny, _ = ellipse_distance(a + grow, b + grow, bx, by)
            assert con.dist == pytest.approx(hull_d - PAD_CORE_M, abs=1e-9)
            normal = con.frame[:3] if con.geom[1] == core else -con.frame[:3]
            assert normal[:2] == pytest.approx((c * nx - s * ny, s * nx + c * ny), abs=1e-4)
            # ... which lies inside the offset curve, by at most 84 um for this ellipse (the
            # guide), and meets it on the axes: exact on the grasp line of the unturned pose.
            excess = con.dist - (d - pf.pad_radius_m)
            assert -1e-9 <= excess <= 85e-6
            if phi == 0.0:
                assert excess == pytest.approx(0.0, abs=1e-9)
            else:
                assert excess > 1e-6  # off the axes: the hull's error, not round-off


def _four_link_plant():  # type: ignore[no-untyped-def]
    """The pinch plant with two independent coordinates per finger: the second passive."""
    from bionic_reflex.model.pinch_plant import PinchContact

    from .test_pinch_plant import _plant

    return _plant(PinchContact(), links=4)


def test_passive_joints_have_the_built_in_spring_and_damper() -> None:
    from dataclasses import replace

    from bionic_reflex.model.pinch_kernels import N_CONTACT_OUT, pinch_rates

    plant = _four_link_plant()
    plant = replace(plant, finger=replace(plant.finger, passive_damping_n_m_s_per_rad=0.003))
    model = mujoco.MjModel.from_xml_string(pinch_mjcf(plant))
    data = mujoco.MjData(model)
    # The passive coordinate theta_2 is joint 3 (independent = (0, 2)); joint 4 is tied to it.
    theta, rate = np.array([0.4, 0.3]), np.array([0.0, -0.7])
    cc = plant.finger.coupling
    for j, (q, dq) in enumerate(
        zip(cc.basis @ theta + cc.particular, cc.basis @ rate, strict=True)
    ):
        data.qpos[model.joint(f"finger_j{j + 1}").qposadr[0]] = q
        data.qvel[model.joint(f"finger_j{j + 1}").dofadr[0]] = dq
    mujoco.mj_forward(model, data)
    # The couplings hold in MuJoCo's model (joint 2 on joint 1, joint 4 on joint 3).
    assert np.all(np.abs(data.efc_pos[data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY])
                  < 1e-12)  # fmt: skip
    dof = [model.joint(f"finger_j{j + 1}").dofadr[0] for j in range(4)]
    passive = data.qfrc_spring[dof] + data.qfrc_damper[dof]
    # The built-in model's generalised passive force on theta: -K_p theta - C_p theta_d on the
    # passive coordinate, nothing on the actuated one; MuJoCo's, on theta = L^T (joint forces).
    k, c = plant.finger.passive_stiffness_n_m_per_rad, plant.finger.passive_damping_n_m_s_per_rad
    assert cc.basis.T @ passive == pytest.approx([0.0, -k * theta[1] - c * rate[1]], abs=1e-15)
    # The whole finger against the built-in rates at this state (the fingers open, off the
    # object; gravity in the plane): MuJoCo's joint accelerations, on the couplings made
    # nearly hard, are the built-in L theta_dd, the passive spring and damper included.
    model.eq_solref[:] = (1e-4, 1.0)
    model.eq_solimp[:] = (0.9999, 0.9999, 0.001, 0.5, 2.0)
    model.opt.timestep = 1e-5
    mujoco.mj_forward(model, data)
    r = 2
    y = np.zeros(4 * r + 8)
    y[0:2], y[2:4] = theta, rate
    y[4:6] = [0.2, 0.0]  # the thumb open too
    for j, q in enumerate(plant.thumb.coupling.basis @ y[4:6] + plant.thumb.coupling.particular):
        data.qpos[model.joint(f"thumb_j{j + 1}").qposadr[0]] = q
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
    dy = np.zeros_like(y)
    sup, _ = plant.support_record()
    pinch_rates(plant.finger.record(), plant.thumb.record(), plant.object_record(),
                plant.contact.packed(), sup, False, plant.gravity_m_s2,
                float(plant.grasped.mass_kg.values[0]), 0.0, 0.0, y, dy,
                np.zeros((2, N_CONTACT_OUT)))  # fmt: skip
    expected = cc.basis @ dy[2:4]
    assert data.qacc[dof] == pytest.approx(expected, rel=1e-3, abs=1e-3 * np.abs(expected).max())
    # Without its spring and damper MuJoCo's passive joint accelerates otherwise: they matter.
    passive_joint = model.joint("finger_j3")
    model.jnt_stiffness[passive_joint.id] = 0.0
    model.dof_damping[passive_joint.dofadr[0]] = 0.0
    mujoco.mj_forward(model, data)
    assert abs(data.qacc[dof[2]] - expected[2]) > 0.1 * abs(expected[2])


def test_a_dependent_joint_on_a_passive_coordinate_is_held_by_a_tendon() -> None:
    from dataclasses import replace

    from bionic_reflex.model.constraints import CouplingConstraints

    plant = _four_link_plant()
    cc = CouplingConstraints(
        np.array([[1.0, -0.8, 0.0, 0.0], [0.0, 0.5, 1.0, -1.0]]), independent=(0, 2)
    )
    plant = replace(plant, finger=replace(plant.finger, coupling=cc))
    model = mujoco.MjModel.from_xml_string(pinch_mjcf(plant))
    data = mujoco.MjData(model)
    theta = np.array([0.4, 0.3])
    for j, q in enumerate(cc.basis @ theta + cc.particular):
        data.qpos[model.joint(f"finger_j{j + 1}").qposadr[0]] = q
    mujoco.mj_forward(model, data)
    residual = data.efc_pos[data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]
    assert model.ntendon == 1 and np.all(np.abs(residual) < 1e-12)
    data.qpos[model.joint("finger_j4").qposadr[0]] += 1e-3  # off the coupling: seen
    mujoco.mj_forward(model, data)
    residual = data.efc_pos[data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]
    assert np.max(np.abs(residual)) == pytest.approx(1e-3, rel=1e-9)


@pytest.mark.parametrize("angle", [0.0, 0.4, -1.1])
def test_the_object_starts_at_its_initial_angle(angle: float) -> None:
    from dataclasses import replace

    from bionic_reflex.model.pinch_shapes import shape_distance

    config = PINCH_REGISTRY["pinch-box-load-steps"]
    built = build_pinch(config).plant
    plant = replace(built, grasped=replace(built.grasped, angle_rad=angle))
    model = mujoco.MjModel.from_xml_string(pinch_mjcf(plant))
    data = mujoco.MjData(model)  # MuJoCo's initial state, qpos0: nothing set by hand
    mujoco.mj_forward(model, data)
    phi = model.joint("object_phi").qposadr[0]
    assert data.qpos[phi] == pytest.approx(angle, abs=1e-15)
    rot = data.geom("object").xmat.reshape(3, 3)
    assert np.arctan2(rot[1, 0], rot[0, 0]) == pytest.approx(angle, abs=1e-12)
    # The box's corner where the built-in model puts it: the world point at the corner's
    # body coordinates is on the outline (distance 0) for both.
    hw, hh = plant.grasped.shape.half_width_m, plant.grasped.shape.half_height_m
    corner = rot[:2, :2] @ np.array([hw, hh]) + data.geom("object").xpos[:2]
    c, s = np.cos(angle), np.sin(angle)
    rx, ry = corner[0] - plant.grasped.x_m, corner[1] - plant.grasped.y_m
    d = shape_distance(plant.object_record(), c * rx + s * ry, -s * rx + c * ry)[0]
    assert d == pytest.approx(0.0, abs=1e-12)
    # The slides stay along the world's axes: moving object_x moves the object along X.
    data.qpos[model.joint("object_x").qposadr[0]] = 0.01
    mujoco.mj_forward(model, data)
    assert data.geom("object").xpos[:2] - np.array([plant.grasped.x_m, plant.grasped.y_m]) == (
        pytest.approx([0.01, 0.0], abs=1e-12)
    )


def _pad_force_sliding(tau_f: float, speed_m_s: float) -> float:
    """MuJoCo's finger-pad normal force (N) with the object sliding down past both pads."""
    from bionic_reflex.backends import mujoco_pinch_sim as sim

    built = build_pinch(PINCH_REGISTRY["pinch-lift"])
    plant = built.plant
    model = mujoco.MjModel.from_xml_string(pinch_mjcf(plant, timestep_s=sim.TIMESTEP_S))
    model.pair_solref[:] = sim.CONTACT_SOLREF
    model.pair_solimp[:] = sim.CONTACT_SOLIMP
    model.pair_solreffriction[:] = (tau_f, 1.0)
    model.eq_solref[:] = (sim.COUPLING_TIMECONST_S, 1.0)
    model.geom_pos[model.geom("support").id, 1] -= 1.0
    data = mujoco.MjData(model)
    for label, pf, touch in zip(
        ("finger", "thumb"), (plant.finger, plant.thumb), built.contact_angles_rad, strict=True
    ):
        q = pf.coupling.basis[:, 0] * (touch + 1.4e-3) + pf.coupling.particular
        for j, value in enumerate(q):
            data.qpos[model.joint(f"{label}_j{j + 1}").qposadr[0]] = value
    data.qvel[model.joint("object_y").dofadr[0]] = -speed_m_s
    mujoco.mj_forward(model, data)
    pad = model.geom("finger_pad_core").id
    force = np.zeros(6)
    for i in range(data.ncon):
        if pad in (data.contact[i].geom1, data.contact[i].geom2):
            mujoco.mj_contactForce(model, data, i, force)
            return float(force[0])
    raise AssertionError("no pad contact")


def test_mujocos_sliding_pad_presses_harder_in_proportion_to_the_friction_reference() -> None:
    # With MuJoCo's own pad friction (the exported model's; the closed loop applies the
    # built-in law instead) the real-hand pinch was dropped: in the soft elliptic cone the
    # normal force of a sliding contact grows with the sliding speed through the friction rows'
    # reference -v / tau_f, so the slope scales with 1 / tau_f (the pinch guide).
    from bionic_reflex.backends.mujoco_pinch_sim import FRICTION_TIMECONST_S

    slopes = []
    for tau_f in (FRICTION_TIMECONST_S, 100 * FRICTION_TIMECONST_S):
        rest = _pad_force_sliding(tau_f, 0.0)
        slopes.append((_pad_force_sliding(tau_f, 0.01) - rest) / 0.01)
    assert 5.0 < slopes[0] < 20.0  # N per m/s: 0.05 to 0.2 N more at 10 mm/s
    assert slopes[0] / slopes[1] == pytest.approx(100.0, rel=0.2)

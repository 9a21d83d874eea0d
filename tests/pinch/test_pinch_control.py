"""The pinch's grasp layer and closed loop: balance, holding the load, rotation reported."""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.analysis.pinch_metrics import pinch_metrics
from bionic_reflex.control.grasp import GraspBalance, balance_step
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch

MU = 0.5
G = 9.81


def test_no_force_is_demanded_before_the_grasp_command() -> None:
    grasp = GraspBalance(grasp_time_s=0.2).packed()
    balance = np.array([0.3])
    assert balance_step(grasp, balance, 0.1, 1e-3, 1.0, 2.0, 0.5, 0.4) == (0.0, 0.0)
    assert balance[0] == 0.0


def test_the_larger_demand_sets_the_grip_and_the_balance_removes_a_difference() -> None:
    grasp = GraspBalance(balance_gain_per_s=10.0, grasp_time_s=0.0).packed()
    balance = np.zeros(1)
    f_f, f_t = balance_step(grasp, balance, 1.0, 1e-3, 0.6, 0.9, 0.5, 0.5)
    assert (f_f, f_t) == (0.9, 0.9)  # equal forces: nothing to balance
    # The finger presses harder than the thumb: its demand goes down, the thumb's up, by the
    # integral of the difference, symmetrically about the grip.
    for _ in range(100):
        f_f, f_t = balance_step(grasp, balance, 1.0, 1e-3, 0.6, 0.9, 0.7, 0.5)
    assert balance[0] == pytest.approx(100 * 10.0 * 1e-3 * 0.2)
    assert f_f < 0.9 < f_t
    assert 0.5 * (f_f + f_t) == pytest.approx(0.9)


@pytest.fixture(scope="module")
def lift_run():
    config = PINCH_REGISTRY["pinch-lift"].with_overrides(
        {"simulation.duration_s": 7.0, "simulation.record_period_s": 0.002}
    )
    built = build_pinch(config)
    return built, built.simulate()


def test_the_lifted_cylinder_is_held_through_a_load_step_by_friction(lift_run) -> None:
    built, r = lift_run
    t = r["time_s"]
    lift = built.plant.support.lift_time_s
    metrics = pinch_metrics(r, lift)
    assert metrics["outcome"] == "held"
    # Held by friction alone after the lift: the two contacts' capacity carries the weight,
    # and the tangential forces carry it (each about half).
    for when in (4.9, 6.9):
        k = int(np.searchsorted(t, when))
        mass = r["object_mass_kg"][k]
        capacity = MU * (r["finger_normal_force_n"][k] + r["thumb_normal_force_n"][k])
        assert capacity >= mass * G
        # (the rest is the normal forces' vertical part: the cylinder sits a little below the
        # pads' line, so its curved surface tilts the normals)
        carried = abs(r["finger_tangential_force_n"][k]) + abs(r["thumb_tangential_force_n"][k])
        assert carried == pytest.approx(mass * G, rel=0.05)
    # The load step at 5 s raised the grip (the reflex), and no net push remains.
    k5, k7 = np.searchsorted(t, [4.9, 6.9])
    assert r["finger_normal_force_n"][k7] > 1.2 * r["finger_normal_force_n"][k5]
    assert metrics["net_push_max_after_lift_n"] < 0.01 * r["finger_normal_force_n"][k7]


def test_the_support_carries_the_cylinder_until_the_lift(lift_run) -> None:
    built, r = lift_run
    t = r["time_s"]
    before = (t > 0.6) & (t < built.plant.support.lift_time_s)
    assert np.all(r["support_on"][before] == 1.0)
    assert np.ptp(r["object_y_m"][before]) < 1e-6  # resting, not sliding down the pads


def test_object_rotation_is_reported_when_the_grasp_is_off_centre() -> None:
    # A box whose thumb pad sits higher than the finger's (a tilted grasp): the squeeze has a
    # moment about the centre and the box turns a little until the contacts hold it.
    config = PINCH_REGISTRY["pinch-box-load-steps"].with_overrides(
        {"simulation.duration_s": 1.6, "thumb.grasp_height_m": 0.01}
    )
    r = build_pinch(config).simulate()
    metrics = pinch_metrics(r, 1.0)
    assert metrics["object_rotation_max_rad"] > 1e-4
    assert metrics["object_rotation_max_rad"] == pytest.approx(
        np.max(np.abs(r["object_angle_rad"]))
    )


def test_the_robust_force_law_holds_the_lift_with_the_paper_gains() -> None:
    # The paper's target impedance (M = 1 kg along the normal): the paper's law drops the
    # cylinder at the lift, the robust law (its integral action on the force error) holds it.
    paper_gains = {
        "impedance.desired_inertia": 1.0,
        "impedance.desired_damping": 190.0,
        "impedance.desired_stiffness": 9025.0,
        "simulation.duration_s": 2.0,
    }
    outcomes = {}
    for law in ("paper", "robust"):
        config = PINCH_REGISTRY["pinch-lift"].with_overrides(
            {**paper_gains, "finger.force_law": law, "thumb.force_law": law}
        )
        outcomes[law] = pinch_metrics(build_pinch(config).simulate(), 1.0)["outcome"]
    assert outcomes == {"paper": "dropped", "robust": "held"}


def test_a_rounded_box_is_lifted_too() -> None:
    config = PINCH_REGISTRY["pinch-box-load-steps"].with_overrides(
        {"object.shape": "rounded-box", "object.corner_radius_m": 0.01,
         "simulation.duration_s": 2.0}
    )  # fmt: skip
    built = build_pinch(config)
    r = built.simulate()
    metrics = pinch_metrics(r, built.plant.support.lift_time_s)
    assert metrics["outcome"] == "held"
    k = -1
    capacity = MU * (r["finger_normal_force_n"][k] + r["thumb_normal_force_n"][k])
    assert capacity >= r["object_mass_kg"][k] * G

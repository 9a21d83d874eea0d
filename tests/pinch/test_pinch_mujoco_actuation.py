"""Each pinch finger's joint friction and motor lag on MuJoCo: the model, a held finger, a run."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from bionic_reflex.analysis.pinch_metrics import pinch_metrics  # noqa: E402
from bionic_reflex.backends.mujoco_pinch import pinch_mjcf  # noqa: E402
from bionic_reflex.backends.mujoco_pinch_sim import simulate_pinch_mujoco  # noqa: E402
from bionic_reflex.pinch_runner import pinch_config  # noqa: E402
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch  # noqa: E402

L_PAPER = (1.0, 1.25, 1.0 / 1.2)  # the paper's coupling q = L theta1
HELD_COMMAND_N_M = 0.27019842  # a finger held at 0.2 rad before the grasp (test_pinch_actuation)


def test_the_mjcf_carries_each_fingers_joint_friction_and_motor_lag() -> None:
    config = PINCH_REGISTRY["pinch-lift"].with_overrides(
        {
            "finger.joint_coulomb_friction_n_m": (1e-3, 2e-3, 3e-3),
            "finger.joint_static_friction_n_m": (1e-3, 2e-3, 3e-3),
            "finger.joint_viscous_friction_n_m_s_per_rad": (4e-4, 5e-4, 6e-4),
            "thumb.motor_bandwidth_hz": 25.0,
        }
    )
    root = ET.fromstring(pinch_mjcf(build_pinch(config).plant))
    joints = {j.get("name"): j for j in root.iter("joint") if j.get("type") == "hinge"}
    for j, (c, b) in enumerate(((1e-3, 4e-4), (2e-3, 5e-4), (3e-3, 6e-4))):
        joint = joints[f"finger_j{j + 1}"]
        assert float(joint.get("frictionloss")) == pytest.approx(c)
        assert float(joint.get("damping")) == pytest.approx(b)
        assert joints[f"thumb_j{j + 1}"].get("frictionloss") is None  # the thumb's frictionless
    actuators = {a.get("name"): a for a in root.find("actuator")}
    assert actuators["finger_motor"].tag == "motor"
    thumb = actuators["thumb_motor"]
    assert thumb.tag == "general" and thumb.get("dyntype") == "filterexact"
    assert float(thumb.get("dynprm")) == pytest.approx(1.0 / (2.0 * math.pi * 25.0))


@pytest.mark.parametrize("margin", [1.05, 0.95])
def test_a_friction_loss_above_the_command_holds_the_finger_on_mujoco(margin: float) -> None:
    """MuJoCo's friction loss has one level (breakaway = Coulomb) and is a soft constraint."""
    per_joint = margin * HELD_COMMAND_N_M / sum(L_PAPER)
    config = PINCH_REGISTRY["pinch-lift"].with_overrides(
        {
            "simulation.duration_s": 0.15,
            **{
                f"{name}.{key}": (per_joint,) * 3
                for name in ("finger", "thumb")
                for key in ("joint_coulomb_friction_n_m", "joint_static_friction_n_m")
            },
        }
    )
    built = build_pinch(config)
    plant = replace(built.plant, gravity_m_s2=1e-9)  # the actuator's torque alone on the finger
    r = simulate_pinch_mujoco(plant, built.controller, built.options, built.sensors)
    travel = float(np.ptp(r["finger_theta1_rad"]))
    if margin > 1.0:
        assert travel < 1e-3  # it creeps (6e-4 rad, most of it in the first 10 ms)
    else:
        assert travel > 1e-2  # it closes (until its command falls below the friction)


# Not queued first (marker slow): it needs the pinch loop, whose first compilation (by the
# pinch export tests, queued first) would keep this worker waiting for it.
def test_the_real_hand_pinch_holds_on_both_backends_with_joint_friction_and_motor_lag() -> None:
    # Seed 0 through the 70 g step, brought forward from 5 s to 2.5 s (the grip has settled
    # after the 1 s lift by then; half the run time). With the friction the backends differ by
    # more than the sensors-only tolerances (the drop 0.73 mm built in against 0.58 mm on
    # MuJoCo: MuJoCo's breakaway is its Coulomb torque and its friction a soft constraint);
    # what they agree on is the outcome, the squeeze and the estimates (within 3 %).
    keys = {"simulation.duration_s": 2.8, "object.mass_times_s": [0.0, 2.5, 10.0]}
    built = build_pinch(pinch_config("pinch-lift-real-hand-robust", keys))
    assert built.plant.finger.motor_bandwidth_hz == 50.0
    builtin = built.simulate()
    mj = simulate_pinch_mujoco(built.plant, built.controller, built.options, built.sensors)
    mb, mm = pinch_metrics(builtin, 1.0), pinch_metrics(mj, 1.0)
    assert mb["outcome"] == mm["outcome"] == "held"
    assert mb["object_drop_m"] < 1e-3 and mm["object_drop_m"] < 1e-3
    for key in ("internal_force_final_n", "finger_estimate_final_kg", "thumb_estimate_final_kg"):
        assert mm[key] == pytest.approx(mb[key], rel=0.1)
    # Both took the step: their estimates rose from the 50 g load toward the 70 g one.
    for metrics in (mb, mm):
        assert metrics["finger_estimate_final_kg"] > 0.06
        assert metrics["thumb_estimate_final_kg"] > 0.06

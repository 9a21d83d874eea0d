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

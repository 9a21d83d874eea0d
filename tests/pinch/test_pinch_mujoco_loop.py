"""The pinch loop on MuJoCo: its files, its grip after the grasp, and what does not hold."""

from __future__ import annotations

import json

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from bionic_reflex import cli  # noqa: E402
from bionic_reflex.backends.mujoco_pinch_sim import simulate_pinch_mujoco  # noqa: E402
from bionic_reflex.pinch_runner import pinch_config  # noqa: E402
from bionic_reflex.scenario.pinch_build import build_pinch  # noqa: E402
from bionic_reflex.sim.pinch_kernel import PINCH_ROWS  # noqa: E402


def _both(duration_s: float):  # type: ignore[no-untyped-def]
    built = build_pinch(pinch_config("pinch-lift", {"simulation.duration_s": duration_s}))
    mj = simulate_pinch_mujoco(built.plant, built.controller, built.options)
    return built, built.simulate(), mj


def _squeeze(result, start_s: float, end_s: float) -> float:  # type: ignore[no-untyped-def]
    t = result["time_s"]
    window = (t >= start_s) & (t < end_s)
    return float(
        np.minimum(result["finger_normal_force_n"], result["thumb_normal_force_n"])[window].mean()
    )


def test_mujoco_run_writes_the_mujoco_files(tmp_path, capsys) -> None:
    args = ["run", "pinch-lift", "--backend", "mujoco", "--out", str(tmp_path),
            "--set", "simulation.duration_s=0.25"]  # fmt: skip
    assert cli.main(args) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "pinch-lift--mujoco.csv", "pinch-lift--mujoco.json", "pinch-lift--mujoco.png",
    ]  # fmt: skip
    data = np.genfromtxt(tmp_path / "pinch-lift--mujoco.csv", delimiter=",", names=True)
    assert tuple(data.dtype.names) == PINCH_ROWS
    payload = json.loads((tmp_path / "pinch-lift--mujoco.json").read_text())
    assert payload["run"]["backend"] == "mujoco"
    assert "(mujoco)" in capsys.readouterr().out


def test_compare_writes_the_table_of_both_backends(tmp_path, capsys) -> None:
    args = ["compare", "pinch-lift", "--out", str(tmp_path), "--set", "simulation.duration_s=0.25"]
    assert cli.main(args) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "pinch-lift-compare.csv", "pinch-lift-compare.json",
    ]  # fmt: skip
    lines = (tmp_path / "pinch-lift-compare.csv").read_text().splitlines()
    assert lines[0] == "metric,builtin,mujoco"
    assert "outcome,held,held" in lines
    payload = json.loads((tmp_path / "pinch-lift-compare.json").read_text())
    assert set(payload) == {"scenario", "builtin", "mujoco"}


def test_mujoco_closes_both_fingers_on_the_object_and_squeezes_it() -> None:
    # Just after the grasp command (0.2 s), before the loop's trouble (below): both pads touch
    # the object, the squeeze is of the built-in run's order and the object stays on its support.
    _, builtin, mj = _both(0.25)
    squeeze_b, squeeze_m = _squeeze(builtin, 0.22, 0.25), _squeeze(mj, 0.22, 0.25)
    assert squeeze_b > 0.3
    assert 0.5 * squeeze_b < squeeze_m < 2.0 * squeeze_b  # a coarse band, not a tolerance
    assert abs(mj["object_y_m"][-1] - builtin["object_y_m"][-1]) < 1e-4
    assert np.all(np.abs(mj["object_x_m"]) < 1e-3)


@pytest.mark.xfail(
    strict=True,
    reason="on MuJoCo the squeeze oscillates and grows from the grasp on, the reflexes escalate "
    "and the object is lost near 0.35 s (cause not found)",
)
def test_mujoco_holds_the_grip_on_the_support_like_the_built_in_model() -> None:
    _, builtin, mj = _both(0.6)
    assert _squeeze(mj, 0.4, 0.6) == pytest.approx(_squeeze(builtin, 0.4, 0.6), rel=0.2)
    assert np.max(np.abs(mj["object_y_m"] - builtin["object_y_m"])) < 1e-3

"""The pinch loop on MuJoCo: its files, its grip after the grasp and through the lift."""

from __future__ import annotations

import json

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from bionic_reflex import cli  # noqa: E402
from bionic_reflex.analysis.pinch_metrics import pinch_metrics  # noqa: E402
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


@pytest.fixture(scope="module")
def lift_runs():  # type: ignore[no-untyped-def]
    """pinch-lift to 0.6 s after the lift, on both backends."""
    return _both(1.6)


def test_mujoco_closes_both_fingers_on_the_object_and_squeezes_it(lift_runs) -> None:
    # Before the lift both pads press with about the built-in run's force (MuJoCo's settles
    # more slowly and 11 % lower by 0.9 s), and the object stays where it was.
    _, builtin, mj = lift_runs
    squeeze_b, squeeze_m = _squeeze(builtin, 0.8, 0.95), _squeeze(mj, 0.8, 0.95)
    assert squeeze_b > 0.3
    assert squeeze_m == pytest.approx(squeeze_b, rel=0.15)
    before = mj["time_s"] < 0.95
    assert np.max(np.abs(mj["object_y_m"] - builtin["object_y_m"])[before]) < 1e-4
    assert np.all(np.abs(mj["object_x_m"]) < 1e-6)  # symmetric: no net push


def test_mujoco_holds_the_lift_like_the_built_in_model(lift_runs) -> None:
    # The tolerances come from MuJoCo's own spread over its steps 5e-5 to 6.25e-6 s (the pinch
    # guide's convergence study): held at every step, but the drop (0.09 to 0.71 mm), the slip
    # per contact (0.1 to 0.36 mm), the final squeeze (0.50 to 1.13 N) and the reflexes'
    # estimates (0.054 to 0.113 kg) move without a trend: the slip at the lift is an event.
    built, builtin, mj = lift_runs
    lift = built.plant.support.lift_time_s if built.plant.support else 0.0
    mb, mm = pinch_metrics(builtin, lift), pinch_metrics(mj, lift)
    assert mb["outcome"] == mm["outcome"] == "held"
    assert mm["object_drop_m"] == pytest.approx(mb["object_drop_m"], abs=7.5e-4)
    for key in ("finger_slip_m", "thumb_slip_m"):
        assert mm[key] == pytest.approx(mb[key], abs=3.5e-4)
    for key in ("internal_force_final_n", "finger_estimate_final_kg", "thumb_estimate_final_kg"):
        assert 0.5 * mb[key] < mm[key] < 2.0 * mb[key]
    assert mm["object_rotation_max_rad"] < 1e-9  # symmetric grasp: no torsional slip


def test_the_robust_loop_holds_past_the_first_load_step_on_mujoco() -> None:
    # With the paper's law MuJoCo's squeeze sits under the demand and the object is lost at
    # 3.4 s; the robust loop's integral action removes that error. The tolerances are MuJoCo's
    # own spread over its steps 1e-4 to 1.25e-5 s to 6 s (the pinch guide's convergence study):
    # drop 0.41 to 0.45 mm against the built-in 0.30, slip per contact 0.18 to 0.24 mm against
    # 0.24, squeeze and estimates 1.2 to 1.5 times the built-in run's (the paper reflex sees
    # more slip at MuJoCo's load step).
    built = build_pinch(pinch_config("pinch-lift-robust", {"simulation.duration_s": 6.0}))
    lift = built.plant.support.lift_time_s if built.plant.support else 0.0
    mb = pinch_metrics(built.simulate(), lift)
    mm = pinch_metrics(simulate_pinch_mujoco(built.plant, built.controller, built.options), lift)
    assert mb["outcome"] == mm["outcome"] == "held"
    assert mm["object_drop_m"] == pytest.approx(mb["object_drop_m"], abs=2e-4)
    for key in ("finger_slip_m", "thumb_slip_m"):
        assert mm[key] == pytest.approx(mb[key], abs=1e-4)
    for key in ("internal_force_final_n", "finger_estimate_final_kg", "thumb_estimate_final_kg"):
        assert 0.8 * mb[key] < mm[key] < 1.6 * mb[key]

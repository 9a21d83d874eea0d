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

# The real-hand variants' joint friction and motor lag off: real-hand's sensors alone.
SENSORS_ONLY = {
    f"{name}.{key}": value
    for name in ("finger", "thumb")
    for key, value in (
        ("joint_coulomb_friction_n_m", (0.0,) * 3),
        ("joint_static_friction_n_m", (0.0,) * 3),
        ("joint_viscous_friction_n_m_s_per_rad", (0.0,) * 3),
        ("motor_bandwidth_hz", float("inf")),
    )
}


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
        "pinch-lift-compare.csv", "pinch-lift-compare.json", "pinch-lift-compare.png",
    ]  # fmt: skip
    assert (tmp_path / "pinch-lift-compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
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
    # Before the lift both pads press with the built-in run's force (the paper's law meets its
    # demand on both: each pad touches the object at its centre), and the object stays put.
    _, builtin, mj = lift_runs
    squeeze_b, squeeze_m = _squeeze(builtin, 0.8, 0.95), _squeeze(mj, 0.8, 0.95)
    assert squeeze_b > 0.3
    assert squeeze_m == pytest.approx(squeeze_b, rel=0.02)
    before = mj["time_s"] < 0.95
    assert np.max(np.abs(mj["object_y_m"] - builtin["object_y_m"])[before]) < 1e-4
    assert np.all(np.abs(mj["object_x_m"]) < 1e-6)  # symmetric: no net push


def _agree(built, builtin, mj, rel: float) -> None:  # type: ignore[no-untyped-def]
    """The outcome equal; drop and slip per contact within 0.15 mm; squeeze, estimates ``rel``."""
    lift = built.plant.support.lift_time_s if built.plant.support else 0.0
    mb, mm = pinch_metrics(builtin, lift), pinch_metrics(mj, lift)
    assert mb["outcome"] == mm["outcome"] == "held"
    assert mm["object_drop_m"] == pytest.approx(mb["object_drop_m"], abs=1.5e-4)
    for key in ("finger_slip_m", "thumb_slip_m"):
        assert mm[key] == pytest.approx(mb[key], abs=1.5e-4)
    for key in ("internal_force_final_n", "finger_estimate_final_kg", "thumb_estimate_final_kg"):
        assert mm[key] == pytest.approx(mb[key], rel=rel)
    assert mm["object_rotation_max_rad"] < 1e-9  # symmetric grasp: no torsional slip


def test_mujoco_holds_the_lift_like_the_built_in_model(lift_runs) -> None:
    # MuJoCo's metrics converge with its step (the pinch guide: to 1e-4 relative over 1e-4 to
    # 6.25e-6 s), so the tolerances are the two models' difference, not MuJoCo's numerics:
    # MuJoCo's friction has no stick spring, and its contacts creep below the 0.1 mm/s at which
    # the reflex sees a slip, so at the lift its reflexes hardly raise their estimates (12 %
    # below the built-in run's at 1.6 s), and its slip is 0.01 mm per contact against 0.1.
    _agree(*lift_runs, rel=0.2)


def test_mujoco_holds_past_the_first_load_step_like_the_built_in_model() -> None:
    # Past the 5 s step (the paper's law lost the object at 3.4 s when the pads' friction acted
    # on their surfaces): 9 % below the built-in squeeze and estimates at 6 s.
    _agree(*_both(6.0), rel=0.2)


def test_the_overlay_figure_draws_both_backends_on_every_panel() -> None:
    from bionic_reflex.plots.pinch import OVERLAY_PANELS, pinch_overlay_figure
    from bionic_reflex.plots.style import plt

    _, builtin, mj = _both(0.3)
    fig = pinch_overlay_figure([builtin, mj], "pinch-lift", [(0.2, "grasp")])
    try:
        axes = fig.axes
        assert [ax.get_ylabel() for ax in axes] == [label for label, _ in OVERLAY_PANELS]
        for ax, (_, lines) in zip(axes, OVERLAY_PANELS, strict=True):
            drawn = {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}
            for column, _, scale in lines:
                for run in (builtin, mj):
                    line = drawn[f"{column}:{run.info['backend']}"]
                    assert np.array_equal(line.get_ydata(), scale * run[column])
        # The two backends' lines differ in style: the built-in solid, MuJoCo dashed.
        first = {line.get_gid(): line for line in axes[0].get_lines()}
        assert first["finger_normal_force_n:builtin"].get_linestyle() == "-"
        assert first["finger_normal_force_n:mujoco"].get_linestyle() == "--"
        assert "finger_desired_force_n" in first
    finally:
        plt.close(fig)


# Not queued first (marker slow): it needs the pinch loop, whose first compilation (by the
# pinch export tests, queued first) would keep this worker waiting for it.
def test_mujoco_holds_the_real_hand_pinch_through_the_first_load_step_like_the_built_in_model():
    # On MuJoCo's own pad friction this run (seed 0) was dropped 87 ms after the 70 g step at
    # 5 s: its pads never slipped at the lift, so the robust reflex met the step unprimed, and
    # sliding pressed them harder until the fingers opened off the object (the pinch guide).
    # The sensors alone, as when it was measured: the joint friction and motor lag move the two
    # backends apart by more than these tolerances (tests/pinch/test_pinch_mujoco_actuation.py).
    name = "pinch-lift-real-hand-robust"
    built = build_pinch(pinch_config(name, {"simulation.duration_s": 5.3, **SENSORS_ONLY}))
    builtin = built.simulate()
    mj = simulate_pinch_mujoco(built.plant, built.controller, built.options, built.sensors)
    mb, mm = pinch_metrics(builtin, 1.0), pinch_metrics(mj, 1.0)
    assert mb["outcome"] == mm["outcome"] == "held"
    # The lift primes both reflexes alike (built in 58.6 g from 50 g): the estimate before the step.
    for run in (builtin, mj):
        k = int(np.argmin(np.abs(run["time_s"] - 4.9)))
        assert run["finger_estimate_kg"][k] > 0.055 and run["thumb_estimate_kg"][k] > 0.055
    # The ideal runs' tolerances (the pinch guide), under the sensors' noise.
    assert mm["object_drop_m"] == pytest.approx(mb["object_drop_m"], abs=1.5e-4)
    for key in ("finger_slip_m", "thumb_slip_m"):
        assert mm[key] == pytest.approx(mb[key], abs=1.5e-4)
    for key in ("internal_force_final_n", "finger_estimate_final_kg", "thumb_estimate_final_kg"):
        assert mm[key] == pytest.approx(mb[key], rel=0.2)

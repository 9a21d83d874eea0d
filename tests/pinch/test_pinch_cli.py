"""`bionic-reflex run` of the pinch scenarios: the files of a run, and bad input as one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bionic_reflex import cli
from bionic_reflex.sim.pinch_kernel import PINCH_ROWS


def test_a_pinch_run_writes_csv_png_and_json(tmp_path, capsys) -> None:
    args = ["run", "pinch-lift", "--out", str(tmp_path), "--set", "simulation.duration_s=0.3"]
    assert cli.main(args) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "pinch-lift.csv", "pinch-lift.json", "pinch-lift.png",
    ]  # fmt: skip
    data = np.genfromtxt(tmp_path / "pinch-lift.csv", delimiter=",", names=True)
    assert tuple(data.dtype.names) == PINCH_ROWS
    assert data["time_s"][-1] == pytest.approx(0.299)
    payload = json.loads((tmp_path / "pinch-lift.json").read_text())
    assert payload["metrics"]["outcome"] == "held"  # still on the support
    assert payload["metrics"]["internal_force_final_n"] == pytest.approx(
        min(data["finger_normal_force_n"][-1], data["thumb_normal_force_n"][-1]), rel=1e-6
    )
    assert "outcome" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("setting", "key"),
    [
        ("object.radius_m=0.08", "object.radius_m"),  # does not fit between the open fingers
        ("finger.coupling_matrix=[[1.0, -0.8]]", "finger.coupling_matrix"),  # wrong shape
        ("thumb.coupling_matrix=[[1.0, -0.8, 0.0], [2.0, -1.6, 0.0]]", "thumb.coupling_matrix"),
        ("finger.max_angle_rad=0.4", "finger.max_angle_rad"),  # cannot close on the object
        ("object.shape='egg'", "object.shape"),
        ("contact.friction_coefficient=-1.0", "contact.friction_coefficient"),
        ("thumb.force_law='fuzzy'", "thumb.force_law"),
    ],
)
def test_bad_input_is_one_line_naming_the_key_and_writes_nothing(
    tmp_path, capsys, setting: str, key: str
) -> None:
    assert cli.main(["run", "pinch-lift", "--out", str(tmp_path), "--set", setting]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert key in err[0]
    assert list(tmp_path.iterdir()) == []


def test_pinch_and_single_finger_scenarios_are_run_apart(tmp_path, capsys) -> None:
    assert cli.main(["run", "pinch-lift", "slip-reflex", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "pinch-lift" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_the_pinch_scenarios_are_listed(capsys) -> None:
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert "pinch-lift" in out
    assert "pinch-box-load-steps" in out


def test_real_hand_conditions_feed_each_finger_its_own_sensors(tmp_path) -> None:
    args = ["run", "pinch-lift", "--out", str(tmp_path), "--set", "simulation.duration_s=0.3"]
    assert cli.main([*args, "--conditions", "real-hand"]) == 0
    assert cli.main(args) == 0
    noisy = np.genfromtxt(tmp_path / "pinch-lift--real-hand.csv", delimiter=",", names=True)
    ideal = np.genfromtxt(tmp_path / "pinch-lift.csv", delimiter=",", names=True)
    # Before the grasp command the fingers close under position control on their own
    # (quantised, delayed, noisy) angle readings: the true motion differs from the ideal run's
    # and the finger's differs from the thumb's, whose noise is its own.
    early = noisy["time_s"] < 0.2
    assert not np.array_equal(noisy["finger_theta1_rad"][early], ideal["finger_theta1_rad"][early])
    assert not np.array_equal(noisy["finger_theta1_rad"][early], noisy["thumb_theta1_rad"][early])
    assert np.array_equal(ideal["finger_theta1_rad"], ideal["thumb_theta1_rad"])  # mirror twins
    # The same seed gives the same run.
    first = (tmp_path / "pinch-lift--real-hand.csv").read_bytes()
    assert cli.main([*args, "--conditions", "real-hand"]) == 0
    assert (tmp_path / "pinch-lift--real-hand.csv").read_bytes() == first


def test_unknown_conditions_are_one_line(tmp_path, capsys) -> None:
    assert cli.main(["run", "pinch-lift", "--out", str(tmp_path), "--conditions", "robust"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert list(tmp_path.iterdir()) == []

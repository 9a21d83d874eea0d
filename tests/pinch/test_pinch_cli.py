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
        ("object.shape='ellipse'", "object.shape"),
        ("contact.friction_coefficient=-1.0", "contact.friction_coefficient"),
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

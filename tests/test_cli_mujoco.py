"""The MuJoCo commands of the CLI: run --backend mujoco, compare and export-mjcf (issue 4)."""

from __future__ import annotations

import csv
import json

import mujoco
import numpy as np

from bionic_reflex.cli import main


def test_run_with_mujoco_backend_writes_its_own_files(tmp_path, capsys):
    """`run step-response --backend mujoco` writes NAME-mujoco.csv/.png/.json with the backend
    recorded, and the step response meets Fig. 3's critically damped settling (about 61 ms).

    Fails if the backend option is ignored (files named as the builtin run, backend "builtin")
    or the MuJoCo run does not follow the same controller.
    """
    assert main(["run", "step-response", "--backend", "mujoco", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "step-response-mujoco.csv",
        "step-response-mujoco.json",
        "step-response-mujoco.png",
    ]
    record = json.loads((tmp_path / "step-response-mujoco.json").read_text())
    assert record["run"]["backend"] == "mujoco"
    settling = record["metrics"]["step"]["settling_time_2pct_s"]
    assert abs(settling - 0.0614) < 0.005
    assert "step-response" in capsys.readouterr().out


def test_compare_writes_table_overlay_and_difference(tmp_path, capsys):
    """`compare step-response` writes a metric table with one column per backend, the overlay
    and the difference figure; the two backends agree on the step's settling time within 2 ms.

    Fails if a backend is missing from the table or the files are not written.
    """
    assert main(["compare", "step-response", "--out", str(tmp_path)]) == 0
    stem = "step-response-compare"
    for suffix in (".csv", ".json", ".png", "-diff.png"):
        assert (tmp_path / f"{stem}{suffix}").stat().st_size > 0
    with open(tmp_path / f"{stem}.csv", newline="") as handle:
        rows = {r["metric"]: r for r in csv.DictReader(handle)}
    settle = rows["step.settling_time_2pct_s"]
    assert abs(float(settle["builtin"]) - float(settle["mujoco"])) <= 0.002
    assert "builtin" in capsys.readouterr().out


def test_export_mjcf_writes_a_model_mujoco_loads(tmp_path):
    """`export-mjcf slip-reflex FILE` writes MJCF that MuJoCo compiles: three hinges, one slide
    joint for the object, one actuator and gravity along -Z.

    Fails if the exported file is not the generated model or is not valid MJCF.
    """
    path = tmp_path / "finger.xml"
    assert main(["export-mjcf", "slip-reflex", str(path)]) == 0
    model = mujoco.MjModel.from_xml_path(str(path))
    types = list(model.jnt_type)
    assert types.count(mujoco.mjtJoint.mjJNT_HINGE) == 3
    assert types.count(mujoco.mjtJoint.mjJNT_SLIDE) == 1
    assert model.nu == 1
    np.testing.assert_allclose(model.opt.gravity, [0.0, 0.0, -9.81])


def test_export_mjcf_of_unknown_scenario_is_a_user_error(tmp_path, capsys):
    """An unknown scenario exits with status 2, one line on stderr, and writes no file.

    Fails if the name is not checked before writing or a traceback escapes.
    """
    path = tmp_path / "finger.xml"
    assert main(["export-mjcf", "no-such-scenario", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no-such-scenario" in err[0]
    assert not path.exists()

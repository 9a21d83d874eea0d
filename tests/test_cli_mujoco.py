"""The MuJoCo commands of the CLI: run --backend mujoco, compare and export-mjcf."""

from __future__ import annotations

import csv
import json

import mujoco
import numpy as np
import pytest

from bionic_reflex.cli import main
from bionic_reflex.runner import run_scenario


def test_run_with_mujoco_backend_writes_its_own_files(tmp_path, capsys):
    """`run step-response --backend mujoco` writes NAME--mujoco.csv/.png/.json with the backend
    recorded, and the step response meets Fig. 3's critically damped settling (about 61 ms).

    Fails if the backend option is ignored (files named as the builtin run, backend "builtin")
    or the MuJoCo run does not follow the same controller.
    """
    assert main(["run", "step-response", "--backend", "mujoco", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "step-response--mujoco.csv",
        "step-response--mujoco.json",
        "step-response--mujoco.png",
    ]
    record = json.loads((tmp_path / "step-response--mujoco.json").read_text())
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


# --------------------------------------------------------------------------------------------
# The registered paper scenarios on MuJoCo, through the CLI and at the contact stiffnesses the
# controller does not know. Tolerances are those of tests/test_paper_figures.py; the MuJoCo-
# specific differences (soft coupling, soft contact) are within them, see
# test_mujoco_backend.py, whose module runs Figs. 3-7 on MuJoCo over the paper's full schedules.
# Here the steps come closer together than the paper's 5 s: the loop is at rest within 0.3 s of
# a step (the claims below), so each window sees the same response and rest as in the paper's
# run, in a third of the simulated time.
# --------------------------------------------------------------------------------------------

# Force steps of Figs. 4-5 (2 N at 1 s, 5 N) 1.5 s apart rather than 5 s.
FORCE_STEPS = {"force_times_s": [0.0, 1.0, 2.5]}
FORCE_END_S = 4.0
# The load steps of Figs. 6-7 (70 g, 80 g) at 1 s and 3 s rather than 5 s and 10 s.
LOAD_STEPS_S = (1.0, 3.0)
LOAD_END_S = 5.0


def _window(t: np.ndarray, start: float, stop: float) -> np.ndarray:
    return (t >= start) & (t < stop)


# Among the slowest tests: queued first (tests/conftest.py), and spread over the workers
# (pyproject: --dist loadgroup; this module has no module fixture).
@pytest.mark.slow
@pytest.mark.parametrize("stiffness", [3_000.0, 30_000.0], ids=lambda k: f"k={k:g}")
def test_force_tracking_on_mujoco_meets_figs_4_5(stiffness):
    """Figs. 4-5 on MuJoCo at 3 and 30 kN/m, same gains: within 1 % of 2 N and 5 N over the
    last 0.5 s before each next step, 2 % settling within 300 ms of each step, and the
    fingertip never leaves the object once pressing. (The paper's 10 kN/m is run over its
    full schedule by test_mujoco_backend.py, with the same bounds.)

    Fails if the MuJoCo contact calibration or the coupling makes the force loop miss the
    paper's claims for the stiffness the controller does not know.
    """
    run = run_scenario(
        "force-tracking",
        backend="mujoco",
        contact={"stiffness_n_per_m": stiffness},
        command=FORCE_STEPS,
        simulation={"duration_s": FORCE_END_S},
    )
    res = run.result
    t = res.time_s
    steps = run.metrics["force"]["force_steps"]
    assert len(steps) == 2
    for stop, target in ((FORCE_STEPS["force_times_s"][2], 2.0), (FORCE_END_S, 5.0)):
        tail = _window(t, stop - 0.5, stop)
        assert np.mean(res.contact_force_n[tail]) == pytest.approx(target, rel=0.01)
    for step in steps:
        assert step["settling_time_2pct_s"] <= 0.3
    assert np.all(res.contact_force_n[t >= 1.01] > 0.0)


@pytest.mark.slow
def test_cli_run_slip_reflex_on_mujoco_meets_figs_6_7(tmp_path):
    """`bionic-reflex run slip-reflex --backend mujoco`: held before the first load step, slip
    below 1 mm/s within 300 ms of each load step and until the next, m_hat within 3 % of m/mu
    before each next step, and the run's three files written under the tagged name.

    Fails if the reflex does not hold the object on MuJoCo's friction, or the files are not
    written.
    """
    first, second = LOAD_STEPS_S
    argv = ["run", "slip-reflex", "--backend", "mujoco", "--out", str(tmp_path)]
    argv += ["--set", f"object.mass_over_mu_times_s=[0.0, {first}, {second}]"]
    argv += ["--set", f"simulation.duration_s={LOAD_END_S}"]
    assert main(argv) == 0
    (json_path,) = tmp_path.glob("slip-reflex--mujoco*.json")
    for suffix in (".csv", ".png"):
        assert json_path.with_suffix(suffix).stat().st_size > 0
    reflex = json.loads(json_path.read_text())["metrics"]["reflex"]
    assert reflex["initial_interval"]["peak_slip_velocity_m_s"] < 1e-3
    assert len(reflex["load_steps"]) == 2
    for event in reflex["load_steps"]:
        assert event["slip_arrest_time_s"] <= 0.3
        assert event["held"]
        assert abs(event["estimate_error_pct"]) < 3.0
    with open(json_path.with_suffix(".csv"), newline="") as handle:
        rows = list(csv.DictReader(handle))
    t = np.array([float(r["time_s"]) for r in rows])
    v = np.array([float(r["slip_velocity_m_s"]) for r in rows])
    assert v[_window(t, first, first + 0.05)].max() > 1e-2  # it did slip
    for start, stop in ((first, second), (second, LOAD_END_S)):
        assert np.all(v[_window(t, start + 0.3, stop)] < 1e-3)


def test_the_paper_law_under_real_hand_conditions_drops_the_object_on_mujoco_too(tmp_path, capsys):
    """`run slip-reflex-real-hand --backend mujoco` (the paper's law, which the real-hand
    conditions defeat by design): the object slides off the fingertip after the load step, and
    the run ends there with exit 0, its files, the outcome dropped, and one line saying when.

    The load step comes at 1 s rather than 5 s. Fails if the slide off the model's object is
    reported as a failed (diverged) simulation, as it was, or the outcome differs from the
    built-in model's.
    """
    argv = ["run", "slip-reflex-real-hand", "--backend", "mujoco", "--out", str(tmp_path)]
    argv += ["--set", "object.mass_over_mu_times_s=[0.0, 1.0, 3.0]"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    (line,) = [s for s in out.splitlines() if "slid off the fingertip" in s]
    record = json.loads(next(tmp_path.glob("slip-reflex-real-hand--mujoco*.json")).read_text())
    slid_off = record["run"]["object_slid_off_s"]
    assert 1.0 < slid_off < 3.0 and f"t = {slid_off:.3f} s" in line
    assert record["metrics"]["grasp"]["outcome"] == "dropped"
    builtin = run_scenario(
        "slip-reflex-real-hand", object={"mass_over_mu_times_s": [0.0, 1.0, 3.0]}
    )
    assert builtin.metrics["grasp"]["outcome"] == "dropped"

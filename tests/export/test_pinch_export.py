"""The C export of the pinch (export/pinch_export.py, pinch_grasp.py) against Python.

Over a recorded pinch run's measurements (each finger's angle, its rate, its normal force and
the grasp layer's demand), the compiled C controller (double) of each finger gives the torque
and the state of the Python step the pinch runs (``control.grasp.finger_command``) to 1e-12
relative; the compiled C grasp layer gives, from each contact's recorded slip and normal force,
the demands the run itself recorded, and each finger's gravity torque as Python. ``export-c
PINCH DIR`` writes all the files.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from dataclasses import replace

import numpy as np
import pytest

from bionic_reflex import cli
from bionic_reflex.control.base import Measurement
from bionic_reflex.control.grasp import finger_command, gravity_torque_1
from bionic_reflex.export.c_export import HEADER_NAME, SOURCE_NAME
from bionic_reflex.export.native import STRICT_FLAGS, CController, compile_shared
from bionic_reflex.export.pinch_export import FINGERS, export_pinch, pinch_targets, write_pinch
from bionic_reflex.export.pinch_grasp import GRASP_SOURCE, N_GRASP_STATE
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch
from bionic_reflex.sim.pinch_simulate import base_gravity

pytestmark = [
    pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler"),
    pytest.mark.xdist_group("pinch_export"),
    pytest.mark.slow,
]

# Through the grasp command (0.2 s), the lift (1 s) and the first load step (5 s).
DURATION_S = 6.0


def _python_replay(built, which, t, theta, rate, force, desired):
    """The torques and packed states of the pinch's own Python step for finger ``which``."""
    plant = built.plant
    finger = plant.finger if which == 0 else plant.thumb
    fc = built.controller.finger_control(which, base_gravity(finger, plant.gravity_m_s2))
    torques = np.zeros(len(t))
    states = np.zeros((len(t), len(fc.state)))
    for k in range(len(t)):
        torques[k] = finger_command(
            fc.imp, fc.reflex, fc.model, fc.direction, fc.sp_times, fc.sp_values, fc.fd_times,
            fc.fd_values, fc.limits, fc.state, t[k], theta[k], rate[k], force[k], desired[k],
        )  # fmt: skip
        states[k] = fc.state
    return torques, states


def _c_replay(controller, t, theta, rate, force, desired):
    """The same steps through the compiled C controller, the demand written into a copy of its
    config (``bionic_reflex_config`` is const: the host steps with its own copy)."""
    controller.params = controller.params_type.from_buffer_copy(controller.params)
    state = controller.init(False)
    torques = np.zeros(len(t))
    states = []
    for k in range(len(t)):
        controller.params.fd_values[0] = desired[k]
        command, state = controller.step(
            state, Measurement(t[k], theta[k], rate[k], force[k], 0.0, 0.0)
        )
        torques[k] = command.actuator_torque_n_m
        states.append(controller.python_controller.packed_state(state))
    return torques, np.array(states)


@pytest.mark.parametrize(
    "name, force_law",
    [
        ("pinch-lift", "paper"),
        ("pinch-box-load-steps", "paper"),
        ("pinch-lift", "robust"),
        ("pinch-lift-real-hand-load", "robust"),  # a grasp layer the export does not carry
    ],
)
def test_each_fingers_c_controller_gives_the_python_steps(tmp_path, name, force_law):
    config = PINCH_REGISTRY[name]
    config = replace(
        config,
        simulation=replace(config.simulation, duration_s=DURATION_S),
        finger=replace(config.finger, force_law=force_law),
        thumb=replace(config.thumb, force_law=force_law),
    )
    built = build_pinch(config)
    run = built.simulate()
    exported = export_pinch(built, name, "test")
    write_pinch(exported, tmp_path)
    t = run["time_s"]
    for which, finger in enumerate(FINGERS):
        theta = run[f"{finger}_theta1_rad"]
        rate = np.gradient(theta, t)  # the rate is not recorded; any sequence serves
        force = run[f"{finger}_normal_force_n"]
        desired = run[f"{finger}_desired_force_n"]
        assert np.max(desired) > 0.3 and np.max(force) > 0.3  # it grasped and held
        grip = getattr(built.controller, finger)
        library = compile_shared(tmp_path / finger, "double")
        c = CController(library, exported.fingers[finger], grip, "double")
        want, want_states = _python_replay(built, which, t, theta, rate, force, desired)
        got, got_states = _c_replay(c, t, theta, rate, force, desired)
        assert np.all(np.abs(got - want) <= 1e-12 * np.abs(want)), finger
        scale = np.maximum(np.abs(want_states), 1e-300)
        assert np.all(np.abs(got_states - want_states) <= 1e-12 * scale), finger
        # The command follows the demand: not a constant the test would pass on.
        assert np.ptp(want[t > 0.5]) > 1e-3


def _grasp_library(directory, precision):
    library = directory / f"libgrasp_{precision}.so"
    command = ["cc", *STRICT_FLAGS, "-O2", "-fPIC", "-shared", f"-DBIONIC_REFLEX_{precision}"]
    command += ["-o", str(library), str(directory / GRASP_SOURCE), "-lm"]
    subprocess.run(command, check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(library))
    real = ctypes.c_double if precision == "DOUBLE" else ctypes.c_float
    lib.bionic_reflex_grasp_init.argtypes = [ctypes.c_void_p]
    lib.bionic_reflex_grasp_init.restype = None
    lib.bionic_reflex_grasp_step.argtypes = [ctypes.c_void_p, real] + [ctypes.c_void_p] * 3
    lib.bionic_reflex_grasp_step.restype = None
    lib.bionic_reflex_grasp_gravity.argtypes = [ctypes.c_int, real]
    lib.bionic_reflex_grasp_gravity.restype = real
    return lib


# The registered pinches whose grasp layer the C export carries (the paper's reflex, no
# centring: the paper's force law's pinches); the others export their fingers only (test below).
GRASP_EXPORTED = [n for n, c in PINCH_REGISTRY.items() if c.grasp.centring_stiffness_n_per_m == 0]


def test_the_exported_grasp_layers_are_the_ideal_pinches():
    assert len(GRASP_EXPORTED) >= 2 and all("real-hand" not in n for n in GRASP_EXPORTED)
    assert all(PINCH_REGISTRY[n].finger.reflex_law == "paper" for n in GRASP_EXPORTED)


@pytest.mark.parametrize("name", GRASP_EXPORTED)
def test_the_c_grasp_layer_gives_the_runs_demands(tmp_path, name):
    config = PINCH_REGISTRY[name]
    config = replace(config, simulation=replace(config.simulation, duration_s=DURATION_S))
    built = build_pinch(config)
    run = built.simulate()
    write_pinch(export_pinch(built, name, "test"), tmp_path)
    lib = _grasp_library(tmp_path, "DOUBLE")
    state = np.zeros(N_GRASP_STATE)
    lib.bionic_reflex_grasp_init(state.ctypes.data)
    slip, force, desired = np.zeros(2), np.zeros(2), np.zeros((len(run["time_s"]), 2))
    for k, t in enumerate(run["time_s"]):
        slip[:] = run["finger_slip_velocity_m_s"][k], run["thumb_slip_velocity_m_s"][k]
        force[:] = run["finger_normal_force_n"][k], run["thumb_normal_force_n"][k]
        lib.bionic_reflex_grasp_step(
            state.ctypes.data, t, slip.ctypes.data, force.ctypes.data, desired[k].ctypes.data
        )
    for which, finger in enumerate(FINGERS):
        want = run[f"{finger}_desired_force_n"]
        assert np.max(want) > 0.3 and np.ptp(want[run["time_s"] > 1.0]) > 1e-3
        assert np.all(np.abs(desired[:, which] - want) <= 1e-12 * np.abs(want)), finger
        plant = built.plant
        pf = plant.finger if which == 0 else plant.thumb
        fc = built.controller.finger_control(which, base_gravity(pf, plant.gravity_m_s2))
        for theta in run[f"{finger}_theta1_rad"][::50]:
            py = gravity_torque_1(fc.model, fc.gravity_local, theta) / fc.act_gain
            c = lib.bionic_reflex_grasp_gravity(which, theta)
            assert abs(c - py) <= 1e-12 * abs(py) and py != 0.0
    # The float build compiles and agrees to float's resolution.
    single = _grasp_library(tmp_path, "FLOAT")
    theta = float(run["finger_theta1_rad"][-1])
    assert single.bionic_reflex_grasp_gravity(0, theta) == pytest.approx(
        lib.bionic_reflex_grasp_gravity(0, theta), rel=1e-5
    )


def test_export_c_writes_both_fingers(tmp_path, capsys):
    assert cli.main(["export-c", "pinch-lift", str(tmp_path)]) == 0
    exported = export_pinch(build_pinch(PINCH_REGISTRY["pinch-lift"]), "pinch-lift", "test")
    assert (tmp_path / GRASP_SOURCE) in pinch_targets(tmp_path, exported)
    for path in pinch_targets(tmp_path, exported):
        assert path.is_file()
    for finger in FINGERS:
        header = (tmp_path / finger / HEADER_NAME).read_text()
        assert f"pinch-lift, {finger}" in header
        assert "#define BIONIC_REFLEX_CONTROL_PERIOD_S 0.001\n" in header
        assert (
            '#include "bionic_reflex_controller.h"' in (tmp_path / finger / SOURCE_NAME).read_text()
        )
    assert "finger" in capsys.readouterr().out


def test_export_c_of_a_pinch_with_a_bad_override_is_one_line(tmp_path, capsys):
    status = cli.main(["export-c", "pinch-lift", str(tmp_path), "--set", "grasp.nope=1"])
    assert status == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "grasp.nope" in err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    "name, key",
    [
        ("pinch-lift-real-hand-robust", "finger.reflex_law = 'robust'"),
        ("pinch-lift-real-hand-load", "finger.reflex_law = 'load'"),
    ],
)
def test_a_grasp_layer_the_export_does_not_carry_gives_the_fingers_and_says_why(
    tmp_path, capsys, name, key
):
    assert cli.main(["export-c", name, str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"no grasp layer: {key}" in out
    assert not (tmp_path / GRASP_SOURCE).exists()
    for finger in FINGERS:
        assert (tmp_path / finger / SOURCE_NAME).is_file()
    # With the paper's reflex on both contacts, only the centring is left to name.
    status = cli.main(["export-c", name, str(tmp_path / "b"), "--set", "finger.reflex_law='paper'",
                       "--set", "thumb.reflex_law='paper'"])  # fmt: skip
    assert status == 0
    assert "no grasp layer: grasp.centring_stiffness_n_per_m = 20" in capsys.readouterr().out

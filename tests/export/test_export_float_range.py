"""A double export compiled as float cannot command silently from out-of-range parameters.

A parameter that fits double but not float becomes infinite in a ``-DBIONIC_REFLEX_FLOAT``
build: ``bionic_reflex_init`` raises the fault flag and every step commands zero. A NaN or
infinite command from the kernel always raises the fault flag. Compiled with the project's
strict flags and run through ctypes.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import shutil

import pytest

from bionic_reflex.control.base import Measurement
from bionic_reflex.control.grip import MeasurementLimits
from bionic_reflex.export.c_export import export_controller
from bionic_reflex.export.native import CController, compile_shared
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import REGISTRY

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler")


def _reading() -> Measurement:
    """A plausible sensor sample (every field 0.1): not a measurement fault."""
    return Measurement(*([0.1] * len(Measurement._fields)))


def _controller(force_max_n: float):
    """slip-reflex's controller with the force limit set to ``force_max_n`` N.

    The config and MeasurementLimits refuse a limit above 10 kN, so a value beyond float's range
    only reaches an export through an object edited after validation, as a hand-written
    parameter set does; the C side must refuse it all the same.
    """
    built = build(REGISTRY["slip-reflex"])
    limits = MeasurementLimits()
    object.__setattr__(limits, "force_max_n", force_max_n)
    return dataclasses.replace(built.controller, limits=limits)


def _compiled(controller, precision, tmp_path):
    exported = export_controller(controller, "slip-reflex", "test", "double")
    exported.write(tmp_path)
    lib = compile_shared(tmp_path, precision, extra_flags=("-O2", "-Wno-overflow"))
    return CController(lib, exported, controller, precision), exported


def _step(c: CController, params=None):
    params = c.params if params is None else params
    state = c.state_type()
    c._init(ctypes.byref(params), ctypes.byref(state), 1)
    after_init = c._fault(ctypes.byref(state))
    m = c.measurement_type(*_reading())
    cmd = c.command_type()
    commands = []
    for _ in range(3):
        c._step(ctypes.byref(params), ctypes.byref(state), ctypes.byref(m), ctypes.byref(cmd))
        commands.append([float(getattr(cmd, f[0])) for f in c.command_type._fields_])
    return after_init, c._fault(ctypes.byref(state)), commands


def test_a_double_export_over_float_range_faults_in_a_float_build(tmp_path) -> None:
    """Fails where the float build returns +inf (or any command) with the fault flag at 0."""
    c, _ = _compiled(_controller(1e39), "float", tmp_path)
    after_init, after_steps, commands = _step(c)
    assert after_init == 1 and after_steps == 1
    assert all(v == 0.0 for row in commands for v in row), commands


def test_the_same_export_in_double_runs_without_fault(tmp_path) -> None:
    """The other side: in double the value is representable, the controller commands."""
    c, _ = _compiled(_controller(1e39), "double", tmp_path)
    after_init, after_steps, commands = _step(c)
    assert after_init == 0 and after_steps == 0
    assert all(math.isfinite(v) for row in commands for v in row)
    assert any(v != 0.0 for row in commands for v in row), commands


def test_a_parameter_made_nan_at_run_time_faults(tmp_path) -> None:
    """Parameters written at run time are checked too; a NaN command is never silent."""
    c, exported = _compiled(_controller(1e3), "double", tmp_path)
    assert _step(c)[0] == 0
    field = next(f for f in exported.params if f.length > 1)
    i = next(i for i, v in enumerate(field.value) if math.isfinite(v))
    params = c.params_type()  # a writable copy: the exported config is const
    ctypes.memmove(ctypes.addressof(params), ctypes.addressof(c.params), ctypes.sizeof(params))
    getattr(params, field.name)[i] = math.nan
    after_init, after_steps, commands = _step(c, params)
    assert after_init == 1 and after_steps == 1
    assert all(v == 0.0 for row in commands for v in row)


def test_a_nan_command_from_the_step_raises_the_fault_flag(tmp_path) -> None:
    """Initialised with good parameters, stepped with a NaN one: the kernel's command is not
    finite; the step gives zero and the fault flag (fails where it returned NaN silently)."""
    c, exported = _compiled(_controller(1e3), "double", tmp_path)
    state = c.state_type()
    c._init(ctypes.byref(c.params), ctypes.byref(state), 1)
    assert c._fault(ctypes.byref(state)) == 0
    bad = c.params_type()
    ctypes.memmove(ctypes.addressof(bad), ctypes.addressof(c.params), ctypes.sizeof(bad))
    for f in exported.params:
        if f.length > 1 and f.name != "initial_state":
            values = getattr(bad, f.name)
            for i in range(f.length):
                values[i] = math.nan
    m = c.measurement_type(*_reading())
    cmd = c.command_type()
    c._step(ctypes.byref(bad), ctypes.byref(state), ctypes.byref(m), ctypes.byref(cmd))
    assert c._fault(ctypes.byref(state)) == 1
    assert all(float(getattr(cmd, f[0])) == 0.0 for f in c.command_type._fields_)


def test_the_fault_stays_through_the_controller_protocol(tmp_path) -> None:
    """Through ``CController.init``/``step`` (MuJoCo's path), whose state round-trips through a
    ``GripState`` with a bool fault flag, the float build still commands zero at every step.

    Fails where only ``bionic_reflex_init`` checked the parameters: the sticky value 2 became
    ``True``, came back as 1, and the first good measurement cleared it.
    """
    c, _ = _compiled(_controller(1e39), "float", tmp_path)
    state = c.init(in_contact=True)
    for _ in range(3):
        command, state = c.step(state, _reading())
        assert command == (0.0, 0.0, 0.0)
        assert c.fault(state)

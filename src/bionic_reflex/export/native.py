"""Build the exported C controller on this host and drive it from Python (ctypes) and numba.

This is how the export is verified: the system C compiler builds the generated files as a shared
library with the strict flags a firmware build would use, ctypes loads it, and the same C step
then drives the built-in plant (inside the compiled simulation loop, in place of the Python
kernel), MuJoCo (through the :class:`~bionic_reflex.control.Controller` protocol) or a replay of
recorded measurements.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple, cast

import numpy as np
import numpy.typing as npt
from numba import njit

from bionic_reflex.control.base import Measurement
from bionic_reflex.control.grip import STATE_FAULT, GripCommand, GripController, GripState
from bionic_reflex.export.c_export import PRECISIONS, SOURCE_NAME, ExportedController, ExportError
from bionic_reflex.export.translate import ARRAY, REAL
from bionic_reflex.model.finger import FloatArray

# The packed state in the build's real type (float32 or float64).
RealArray = npt.NDArray[np.floating[Any]]

STRICT_FLAGS: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


def compile_shared(
    directory: str | Path,
    precision: str = "double",
    compiler: str = "cc",
    extra_flags: tuple[str, ...] = ("-O2",),
) -> Path:
    """Compile the exported files in ``directory`` into a shared library; return its path.

    Uses :data:`STRICT_FLAGS` (warnings are errors) plus ``extra_flags``; ``precision="float"``
    defines ``BIONIC_REFLEX_FLOAT``.

    Raises
    ------
    ExportError
        No compiler, or the compiler rejected the code (its messages are in the error).
    """
    if precision not in PRECISIONS:
        raise ExportError(f"unknown precision {precision!r} (known: {', '.join(PRECISIONS)})")
    if shutil.which(compiler) is None:
        raise ExportError(f"C compiler {compiler!r} not found")
    out = Path(directory)
    library = out / f"libbionic_reflex_{precision}.so"
    command = [compiler, *STRICT_FLAGS, *extra_flags, "-fPIC", "-shared"]
    command += ["-DBIONIC_REFLEX_FLOAT"] if precision == "float" else ["-DBIONIC_REFLEX_DOUBLE"]
    command += ["-o", str(library), str(out / SOURCE_NAME), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, check=False, cwd=out)
    if done.returncode != 0:
        raise ExportError(f"{' '.join(command)} failed:\n{done.stderr}")
    return library


def _real(precision: str) -> type[ctypes.c_float] | type[ctypes.c_double]:
    return ctypes.c_float if precision == "float" else ctypes.c_double


class CController:
    """The compiled C controller behind the :class:`~bionic_reflex.control.Controller` protocol.

    Parameters
    ----------
    library : path
        Shared library built by :func:`compile_shared`.
    exported : ExportedController
        The export it was built from (for the struct layout).
    controller : GripController
        The Python controller it was exported from: its period and reflex (whether there is
        one) are read by the plants; its equations are not used.
    precision : {"double", "float"}
        The precision the library was built with.

    Notes
    -----
    The parameters come from the library's own ``bionic_reflex_config``, so what is tested is
    what was emitted.
    """

    def __init__(
        self,
        library: str | Path,
        exported: ExportedController,
        controller: GripController,
        precision: str,
    ) -> None:
        self.precision = precision
        self.control_period_s = controller.control_period_s
        self.reflex = controller.reflex
        self.python_controller = controller
        real = _real(precision)
        self.real_dtype = np.float32 if precision == "float" else np.float64
        fields: list[tuple[str, type[Any]]] = []
        for f in exported.params:
            if f.kind == ARRAY:
                fields.append((f.name, real * f.length))
            elif f.kind == REAL:
                fields.append((f.name, real))
            else:
                fields.append((f.name, ctypes.c_int))
        self.n_state = exported.n_state
        self.params_type = cast(
            "type[ctypes.Structure]",
            type("bionic_reflex_params", (ctypes.Structure,), {"_fields_": fields}),
        )
        self.state_type = type(
            "bionic_reflex_state", (ctypes.Structure,), {"_fields_": [("x", real * self.n_state)]}
        )
        self.measurement_type = type(
            "bionic_reflex_measurement",
            (ctypes.Structure,),
            {"_fields_": [(n, real) for n in exported.measurement_fields]},
        )
        self.command_type = type(
            "bionic_reflex_command",
            (ctypes.Structure,),
            {"_fields_": [(n, real) for n in exported.command_fields]},
        )
        self.lib = ctypes.CDLL(str(library))
        self.params = self.params_type.in_dll(self.lib, "bionic_reflex_config")
        self._init = self.lib.bionic_reflex_init
        self._init.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int]
        self._init.restype = None
        self._step = self.lib.bionic_reflex_step
        self._step.argtypes = [ctypes.c_void_p] * 4
        self._step.restype = None
        self._fault = self.lib.bionic_reflex_fault
        self._fault.argtypes = [ctypes.c_void_p]
        self._fault.restype = ctypes.c_int
        # A second handle on the step, with integer addresses, for numba-compiled callers.
        self.raw_step = self.lib["bionic_reflex_step"]
        self.raw_step.argtypes = [ctypes.c_size_t] * 4
        self.raw_step.restype = None
        self.params_address = ctypes.addressof(self.params)

    # --- the Controller protocol, in Python terms -------------------------------------------

    def init_packed(self, in_contact: bool = False) -> np.ndarray:
        """Initial C state as an array of the build's real type."""
        state = self.state_type()
        self._init(ctypes.byref(self.params), ctypes.byref(state), int(bool(in_contact)))
        return np.array(state.x[:], dtype=self.real_dtype)

    def init(self, in_contact: bool = False) -> GripState:
        """Initial state (the same type as :meth:`GripController.init`)."""
        return GripController.unpack_state(self.init_packed(in_contact).astype(float))

    def step(self, state: GripState, measurement: Measurement) -> tuple[GripCommand, GripState]:
        """One control period through the C step; the state is converted both ways."""
        c_state = self.state_type()
        c_state.x[:] = list(GripController.packed_state(state))
        m = self.measurement_type(*(float(v) for v in measurement))
        cmd = self.command_type()
        self._step(
            ctypes.byref(self.params), ctypes.byref(c_state), ctypes.byref(m), ctypes.byref(cmd)
        )
        command = GripCommand(*(float(getattr(cmd, n)) for n in GripCommand._fields))
        return command, GripController.unpack_state(np.array(c_state.x[:], dtype=float))

    def fault(self, state: GripState) -> bool:
        """``bionic_reflex_fault`` of ``state``."""
        c_state = self.state_type()
        c_state.x[:] = list(GripController.packed_state(state))
        return bool(self._fault(ctypes.byref(c_state)))

    # --- compiled callers -------------------------------------------------------------------

    def compiled_step(self) -> BoundStep:
        """The C step for :func:`bionic_reflex.sim.simulate.simulate`'s ``controller_step``.

        Returns the module's one compiled C step (:func:`c_grip_step`) bound to this library:
        the pair ``(function, leading arguments)``. The simulation loop passes the leading
        arguments where it would pass the Python controller's kernel parameters; the C step
        reads this library's step function and parameters from the first of them, ignores the
        rest (the C library has its own parameters), runs the C step on the packed state and
        the measurement, and writes the state back. Since the function is the same for every
        library and precision, and the arguments have the same types, the loop is compiled
        once per process for all exported controllers.
        """
        leading = self.python_controller.kernel_args()
        target = (self.raw_step, self.params_address, self.precision == "float", self.n_state)
        return BoundStep(c_grip_step, (target, *leading[1:]))

    def replay(self, measurements: np.ndarray, in_contact: bool = False) -> tuple[np.ndarray, ...]:
        """Step the C controller through ``measurements`` (n, 5 or 6), from its initial state.

        The columns are :class:`~bionic_reflex.control.base.Measurement`'s fields; without the
        sixth (the tangential force) it reads 0. Returns ``(commands (n, 3), faults (n,),
        states (n, n_state))`` after each step.
        """
        meas = _full_measurements(measurements)
        state = self.init_packed(in_contact)
        return _replay_c(self.raw_step, self.params_address, meas, state, self.n_state)


def _full_measurements(measurements: np.ndarray) -> np.ndarray:
    """``measurements`` with every field of :class:`Measurement` (missing trailing ones 0)."""
    meas = np.ascontiguousarray(measurements, dtype=np.float64)
    n_fields = len(Measurement._fields)
    if meas.ndim == 2 and meas.shape[1] < n_fields:
        meas = np.ascontiguousarray(
            np.hstack([meas, np.zeros((meas.shape[0], n_fields - meas.shape[1]))])
        )
    return meas


class BoundStep(NamedTuple):
    """A compiled controller step bound to the leading arguments it takes.

    They stand where :func:`~bionic_reflex.control.grip.grip_step` takes its kernel parameters.
    """

    function: Callable[..., Any]
    leading_args: tuple[Any, ...]


@njit(cache=True)
def _run_c(
    raw_step: Callable[[int, int, int, int], None],
    params_address: int,
    n_state: int,
    dtype: type[np.float32] | type[np.float64],
    state: FloatArray,
    t: float,
    theta: float,
    dtheta: float,
    force: float,
    velocity: float,
    shear: float,
) -> tuple[float, float, float]:
    """One C step in ``dtype`` on the float64 packed ``state``; returns the command in float64."""
    c_state = np.empty(n_state, dtype)
    for i in range(n_state):
        c_state[i] = state[i]
    meas = np.empty(6, dtype)
    meas[0] = t
    meas[1] = theta
    meas[2] = dtheta
    meas[3] = force
    meas[4] = velocity
    meas[5] = shear
    cmd = np.zeros(3, dtype)
    raw_step(params_address, c_state.ctypes.data, meas.ctypes.data, cmd.ctypes.data)
    for i in range(n_state):
        state[i] = c_state[i]
    return np.float64(cmd[0]), np.float64(cmd[1]), np.float64(cmd[2])


@njit(cache=True)
def c_grip_step(*args: Any) -> tuple[float, float, float]:
    """:func:`~bionic_reflex.control.grip.grip_step`'s arguments, run through an exported C step.

    ``args[0]`` is ``(C step function, parameters' address, whether the build is float, state
    length)`` (:meth:`CController.compiled_step`); the step function is a ctypes pointer passed
    at run time, so one compiled loop serves every library. The other kernel parameters are
    ignored; the last seven arguments are the packed state and the measurement.
    """
    raw_step, params_address, single, n_state = args[0]
    state = args[-7]
    if single:
        return _run_c(
            raw_step, params_address, n_state, np.float32, state,
            args[-6], args[-5], args[-4], args[-3], args[-2], args[-1],
        )  # fmt: skip
    return _run_c(
        raw_step, params_address, n_state, np.float64, state,
        args[-6], args[-5], args[-4], args[-3], args[-2], args[-1],
    )  # fmt: skip


@njit(cache=True)
def _replay_kernel(
    raw_step: Callable[[int, int, int, int], None],
    params_address: int,
    meas: FloatArray,
    state: RealArray,
    n_state: int,
) -> tuple[FloatArray, FloatArray]:
    n = meas.shape[0]
    commands = np.zeros((n, 3))
    states = np.zeros((n, n_state))
    m = np.empty(meas.shape[1], state.dtype)
    cmd = np.zeros(3, state.dtype)
    for k in range(n):
        for j in range(meas.shape[1]):
            m[j] = meas[k, j]
        raw_step(params_address, state.ctypes.data, m.ctypes.data, cmd.ctypes.data)
        for j in range(3):
            commands[k, j] = cmd[j]
        for j in range(n_state):
            states[k, j] = state[j]
    return commands, states


def _replay_c(
    raw_step: Callable[[int, int, int, int], None],
    params_address: int,
    meas: FloatArray,
    state: RealArray,
    n_state: int,
) -> tuple[FloatArray, npt.NDArray[np.bool_], FloatArray]:
    commands, states = _replay_kernel(raw_step, params_address, meas, state, n_state)
    return commands, states[:, STATE_FAULT] > 0.5, states


def replay_python(
    controller: GripController, measurements: np.ndarray, in_contact: bool = False
) -> tuple[np.ndarray, ...]:
    """Step the Python controller through ``measurements`` (n, 5 or 6); as C's replay does."""
    state = controller.init(in_contact)
    n = len(measurements)
    commands = np.zeros((n, 3))
    states = np.zeros((n, len(GripController.packed_state(state))))
    for k, row in enumerate(measurements):
        command, state = controller.step(state, Measurement(*(float(v) for v in row)))
        commands[k] = command
        states[k] = GripController.packed_state(state)
    return commands, states[:, STATE_FAULT] > 0.5, states

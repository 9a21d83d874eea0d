"""C99 export of the grip controller: ``bionic_reflex_controller.h`` and ``.c``.

The C functions are generated from the compiled Python kernels by
:mod:`bionic_reflex.export.translate` (``grip_step`` and everything it calls: the two-phase
impedance law, the reflex with its 1 ms low-passes on ``f_e`` and on the slip acceleration, the
fault check). The parameter struct holds the kernels' packed parameter vectors, filled from the
controller built from a config and written exactly (``%.17g``); the state struct is the packed state
vector the kernels update in place. The state's slot macros, the arrays' sizes and the index
comments of the parameter arrays are generated from the layouts the laws declare
(:mod:`bionic_reflex.control.layout`, :meth:`GripController.kernel_layouts`), so they cannot
disagree with what the kernels index. Nothing else is hand-written except the three entry points
``bionic_reflex_init``, ``bionic_reflex_step`` and ``bionic_reflex_fault``, which pass the structs'
fields to the generated functions in the kernel's parameter order.

The generated code allocates nothing and calls nothing from libc beyond ``math.h``. It is
``double`` by default; ``-DBIONIC_REFLEX_FLOAT`` gives a ``float`` build.
"""

from __future__ import annotations

import inspect
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bionic_reflex.control.base import Measurement
from bionic_reflex.control.grip import GripCommand, GripController, grip_step
from bionic_reflex.control.layout import Layout
from bionic_reflex.export.c_source import (
    HEADER_NAME,
    MATH_PRELUDE,
    SOURCE_NAME,
    Field,
    header_text,
    source_text,
)
from bionic_reflex.export.translate import (
    ARRAY,
    BOOL,
    INT,
    REAL,
    TranslationError,
    Translator,
)
from bionic_reflex.sim.result import atomic_writer, write_file_set

PRECISIONS: tuple[str, ...] = ("double", "float")
_FLT_MAX = float(np.finfo(np.float32).max)
_FLT_MIN = float(np.finfo(np.float32).tiny)


class ExportError(ValueError):
    """The controller cannot be exported; the message names the part."""


@dataclass(frozen=True)
class ExportedController:
    """The generated files and the layout of their structs.

    Attributes
    ----------
    header, source : str
        Text of ``bionic_reflex_controller.h`` and ``.c``.
    params : tuple of Field
        Fields of ``bionic_reflex_params`` in order.
    state_labels : dict of int to str
        Name of each slot of the state vector, by offset (from its layout).
    n_state : int
        Length of the state vector.
    measurement_fields, command_fields : tuple of str
        Fields of ``bionic_reflex_measurement`` and ``bionic_reflex_command`` (all real).
    precision : str
        The default precision of the header (``"double"`` or ``"float"``).
    """

    header: str
    source: str
    params: tuple[Field, ...]
    state_labels: dict[int, str]
    n_state: int
    measurement_fields: tuple[str, ...]
    command_fields: tuple[str, ...]
    precision: str

    def write(self, directory: str | os.PathLike[str]) -> tuple[Path, Path]:
        """Write the header and the source into ``directory`` (which must exist).

        Both appear or neither (:func:`~bionic_reflex.sim.result.write_file_set`), so a header
        never stands beside the source of another export; only regular files are replaced.

        Raises
        ------
        OutputError
            Naming the file that could not be written.
        """

        def text(content: str) -> Callable[[Path], None]:
            def write(path: Path) -> None:
                with atomic_writer(path) as handle:
                    handle.write(content)

            return write

        header, source = write_file_set(
            directory, {HEADER_NAME: text(self.header), SOURCE_NAME: text(self.source)}
        )
        return header, source


def _labels(layout: Layout) -> dict[int, str]:
    return {offset: slot.name for offset, slot in layout.entries()}


def _check_layout(name: str, layout: Layout, size: int) -> None:
    """The array holds what its declared layout says.

    (The kernels index past a paper law's layout in the robust law's branch, which its law id
    never takes, so the indices they use are not checked against it.)
    """
    if size != layout.size:
        raise ExportError(
            f"controller parameter {name!r} holds {size} values; its layout declares "
            f"{layout.size} ({', '.join(layout.names)})"
        )


def _check_float(field: str, value: float) -> None:
    if math.isfinite(value) and (abs(value) > _FLT_MAX or 0.0 < abs(value) < _FLT_MIN):
        raise ExportError(
            f"cannot export for float precision: {field} = {value!r} is outside the range of "
            f"float (normal numbers {_FLT_MIN:.3g} to {_FLT_MAX:.3g})"
        )


def export_controller(
    controller: GripController, scenario: str, version: str, precision: str = "double"
) -> ExportedController:
    """Generate the C99 files of ``controller``.

    Parameters
    ----------
    controller : GripController
        The controller built from a config (:func:`bionic_reflex.scenario.build.build`).
    scenario : str
        Name of the config, quoted in the files' comments.
    version : str
        Package version, quoted in the files' comments.
    precision : {"double", "float"}
        Default real type of the header; ``float`` also checks that every parameter is a
        normal ``float``. Either build can be chosen at compile time (``BIONIC_REFLEX_FLOAT``,
        ``BIONIC_REFLEX_DOUBLE``).

    Raises
    ------
    ExportError
        Unknown precision, a parameter that cannot be represented, or a kernel outside the
        translatable subset (the message names the part).
    """
    if precision not in PRECISIONS:
        raise ExportError(f"unknown precision {precision!r} (known: {', '.join(PRECISIONS)})")
    kernel_args = controller.kernel_args()
    names = list(inspect.signature(grip_step.py_func).parameters)
    n_meas = len(Measurement._fields)
    if len(names) != len(kernel_args) + 1 + n_meas:
        raise ExportError(
            f"grip_step takes {len(names)} arguments; expected the controller's "
            f"{len(kernel_args)} kernel arguments, the state and {n_meas} measurements"
        )
    arg_names = names[: len(kernel_args)]
    state_name = names[len(kernel_args)]
    meas_names = names[len(kernel_args) + 1 :]
    types: dict[str, str] = {}
    for name, value in zip(arg_names, kernel_args, strict=True):
        if isinstance(value, np.ndarray):
            if value.ndim != 1 or value.size == 0 or value.dtype.kind != "f":
                raise ExportError(f"controller parameter {name!r} is not a 1-D float array")
            types[name] = ARRAY
        elif isinstance(value, (bool, np.bool_)):
            types[name] = BOOL
        elif isinstance(value, (int, np.integer)):
            types[name] = INT
        elif isinstance(value, (float, np.floating)):
            types[name] = REAL
        else:
            raise ExportError(f"controller parameter {name!r} of type {type(value).__name__}")
    types[state_name] = ARRAY
    types.update(dict.fromkeys(meas_names, REAL))
    translator = Translator()
    try:
        entry = translator.add(grip_step, types)
        body = translator.emit()
    except TranslationError as exc:
        raise ExportError(f"the controller's equations cannot be exported: {exc}") from None
    if entry.return_types != (REAL,) * len(GripCommand._fields) or not entry.returns_tuple:
        raise ExportError(
            f"grip_step returns {entry.return_types}; expected the {len(GripCommand._fields)} "
            "reals of GripCommand"
        )

    initial = controller.packed_state(controller.init(False))
    layouts = controller.kernel_layouts()
    state_layout = layouts["state"]
    fields = []
    for name, value in zip(arg_names, kernel_args, strict=True):
        layout = layouts.get(name)
        if types[name] == ARRAY:
            labels = {}
            if layout is not None:
                _check_layout(name, layout, value.size)
                labels = _labels(layout)
            fields.append(Field(name, ARRAY, value.size, tuple(map(float, value)), labels, layout))
        elif types[name] == REAL:
            fields.append(Field(name, REAL, 1, (float(value),), {}))
        else:
            fields.append(Field(name, INT, 1, (float(int(value)),), {}))
    _check_layout(state_name, state_layout, initial.size)
    state_labels = _labels(state_layout)
    fields.append(
        Field(
            "initial_state",
            ARRAY,
            initial.size,
            tuple(map(float, initial)),
            state_labels,
            state_layout,
        )
    )
    for f in fields:
        for i, v in enumerate(f.value):
            where = f"params.{f.name}"
            if f.kind == ARRAY:
                where += f"[{i}]" + (f" ({f.labels[i].upper()})" if i in f.labels else "")
            if math.isnan(v):
                raise ExportError(f"cannot export: {where} is NaN")
            if precision == "float" and f.kind != INT:
                _check_float(where, v)

    n_state = state_layout.size
    exported_header = header_text(controller, scenario, version, precision, fields, state_layout)
    exported_source = source_text(scenario, version, fields, body, entry, arg_names, state_name)
    return ExportedController(
        header=exported_header,
        source=exported_source,
        params=tuple(fields),
        state_labels=state_labels,
        n_state=n_state,
        measurement_fields=tuple(Measurement._fields),
        command_fields=tuple(GripCommand._fields),
        precision=precision,
    )


__all__ = [
    "HEADER_NAME",
    "MATH_PRELUDE",
    "PRECISIONS",
    "SOURCE_NAME",
    "ExportError",
    "ExportedController",
    "Field",
    "export_controller",
]

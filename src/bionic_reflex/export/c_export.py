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
from bionic_reflex.export.translate import (
    ARRAY,
    BOOL,
    INT,
    REAL,
    Kernel,
    TranslationError,
    Translator,
)
from bionic_reflex.sim.result import atomic_writer, write_file_set

HEADER_NAME = "bionic_reflex_controller.h"
SOURCE_NAME = "bionic_reflex_controller.c"
PRECISIONS: tuple[str, ...] = ("double", "float")
# The macros the translated kernels use (translate.py): math.h in the build's precision, literals
# and infinity converted to the build's real type.
MATH_PRELUDE: tuple[str, ...] = (
    "#ifdef BIONIC_REFLEX_FLOAT",
    "#define BR_COS cosf",
    "#define BR_SIN sinf",
    "#define BR_EXP expf",
    "#define BR_SQRT sqrtf",
    "#define BR_FABS fabsf",
    "#else",
    "#define BR_COS cos",
    "#define BR_SIN sin",
    "#define BR_EXP exp",
    "#define BR_SQRT sqrt",
    "#define BR_FABS fabs",
    "#endif",
    "#define BR_C(x) ((bionic_reflex_real)(x))",
    "#define BR_INF ((bionic_reflex_real)INFINITY)",
)
_FLT_MAX = float(np.finfo(np.float32).max)
_FLT_MIN = float(np.finfo(np.float32).tiny)


class ExportError(ValueError):
    """The controller cannot be exported; the message names the part."""


@dataclass(frozen=True)
class Field:
    """One field of a generated C struct.

    Attributes
    ----------
    name : str
        C name (the kernel's parameter name).
    kind : str
        ``"real"``, ``"int"`` or ``"array"`` (of reals).
    length : int
        Number of elements (1 for scalars).
    value : tuple of float
        The exported values.
    labels : dict of int to str
        Names of the slots of the array's layout, by offset (arrays with a layout only).
    layout : Layout or None
        The array's declared layout (:mod:`bionic_reflex.control.layout`), if it has one.
    """

    name: str
    kind: str
    length: int
    value: tuple[float, ...]
    labels: dict[int, str]
    layout: Layout | None = None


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


def _macro(name: str) -> str:
    return "BIONIC_REFLEX_" + name.upper()


def _state_macro(name: str) -> str:
    """Macro of a state slot from its layout name (``a_hat``: ``BIONIC_REFLEX_STATE_A_HAT``)."""
    return _macro("STATE_" + name)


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


def _c_number(value: float) -> str:
    """``value`` exactly (``%.17g``); infinities as ``BR_INF``."""
    if math.isinf(value):
        return "(-BR_INF)" if value < 0 else "BR_INF"
    return format(value, ".17g")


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
    exported_header = _header(controller, scenario, version, precision, fields, state_layout)
    exported_source = _source(scenario, version, fields, body, entry, arg_names, state_name)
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


def _banner(scenario: str, version: str, what: str) -> list[str]:
    return [
        f'/* {what}: the grip controller of scenario "{scenario}" (bionic-reflex {version}).',
        " *",
        " * GENERATED FILE, DO NOT EDIT. The functions are translated from the compiled Python",
        " * kernels of bionic_reflex.control and the parameters are the scenario's, written",
        " * exactly (%.17g). Regenerate it from the same scenario or config with",
        " * 'bionic-reflex export-c SCENARIO_OR_CONFIG DIR'.",
        " * C99, no allocation, no libc beyond math.h. double by default; compile with",
        " * -DBIONIC_REFLEX_FLOAT for float.",
        " */",
    ]


def _header(
    controller: GripController,
    scenario: str,
    version: str,
    precision: str,
    fields: list[Field],
    state_layout: Layout,
) -> str:
    out = _banner(scenario, version, HEADER_NAME)
    meas_fields = Measurement._fields
    out += ["#ifndef BIONIC_REFLEX_CONTROLLER_H", "#define BIONIC_REFLEX_CONTROLLER_H", ""]
    if precision == "float":
        out += [
            "/* Exported with --precision float: float unless BIONIC_REFLEX_DOUBLE is defined. */",
            "#if !defined(BIONIC_REFLEX_DOUBLE) && !defined(BIONIC_REFLEX_FLOAT)",
            "#define BIONIC_REFLEX_FLOAT",
            "#endif",
            "",
        ]
    out += [
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        "#ifdef BIONIC_REFLEX_FLOAT",
        "typedef float bionic_reflex_real;",
        "#else",
        "typedef double bionic_reflex_real;",
        "#endif",
        "",
        "/* Period at which bionic_reflex_step must be called (s). */",
        f"#define BIONIC_REFLEX_CONTROL_PERIOD_S {_c_number(controller.control_period_s)}",
        "",
    ]
    out += _state_defines(state_layout)
    out.append("")
    out.append("/* Lengths of the parameter arrays. */")
    out += [f"#define {_macro('N_' + f.name)} {f.length}" for f in fields if f.kind == ARRAY]
    out += ["", "/* Parameters: the packed vectors of the Python controller, in its units (SI). */"]
    out.append("typedef struct {")
    for f in fields:
        if f.layout is not None:
            out += _layout_comment(f.layout)
        if f.kind == ARRAY:
            out.append(f"    bionic_reflex_real {f.name}[{_macro('N_' + f.name)}];")
        elif f.kind == REAL:
            out.append(f"    bionic_reflex_real {f.name};")
        else:
            out.append(f"    int {f.name};")
    out.append("} bionic_reflex_params;")
    out += [
        "",
        "/* Controller state: updated in place by bionic_reflex_step. */",
        "typedef struct {",
        "    bionic_reflex_real x[BIONIC_REFLEX_N_STATE];",
        "} bionic_reflex_state;",
        "",
        "/* One sample of the sensors (SI units, as the names say). */",
        "typedef struct {",
    ]
    out += [f"    bionic_reflex_real {name};" for name in meas_fields]
    out += [
        "} bionic_reflex_measurement;",
        "",
        "/* The command of one control period. */",
        "typedef struct {",
    ]
    out += [f"    bionic_reflex_real {name};" for name in GripCommand._fields]
    out += [
        "} bionic_reflex_command;",
        "",
        "/* The parameters of the exported scenario. */",
        "extern const bionic_reflex_params bionic_reflex_config;",
        "",
        "/* Initial state: free space (in_contact = 0) or contact (1), the reflex's initial",
        " * estimate, no fault, a zero safe command. */",
        "void bionic_reflex_init(const bionic_reflex_params *p, bionic_reflex_state *s,"
        " int in_contact);",
        "",
        "/* One control period: read m, write the command to c, update s. A NaN, infinite or",
        " * out-of-range measurement gives the last safe command and raises the fault flag. */",
        "void bionic_reflex_step(const bionic_reflex_params *p, bionic_reflex_state *s,",
        "                        const bionic_reflex_measurement *m, bionic_reflex_command *c);",
        "",
        "/* 1 if the last measurement was rejected, else 0. */",
        "int bionic_reflex_fault(const bionic_reflex_state *s);",
        "",
        "#ifdef __cplusplus",
        "}",
        "#endif",
        "",
        "#endif /* BIONIC_REFLEX_CONTROLLER_H */",
        "",
    ]
    return "\n".join(out)


def _range_check(fields: list[Field]) -> list[str]:
    """``br_params_in_range``: every real parameter the export gave a finite value is finite.

    A double export compiled with ``-DBIONIC_REFLEX_FLOAT`` whose value exceeds float becomes
    infinite in the build; so does a NaN or infinity written into the parameters at run time.
    ``bionic_reflex_init`` and every ``bionic_reflex_step`` check it (a loop over about a hundred
    values): the fault flag is raised (value ``BR_PARAMS_FAULT``, sticky) and the step commands
    zero.
    """
    out = [
        "/* Fault value of a state whose parameters are out of range (bionic_reflex_init). */",
        "#define BR_PARAMS_FAULT BR_C(2.0)",
        "",
        "static int br_params_in_range(const bionic_reflex_params *p)",
        "{",
        "    int i = 0;",
    ]
    for f in fields:
        if f.kind == INT:
            continue
        infinite = [str(i) for i, v in enumerate(f.value) if math.isinf(v)]
        if f.kind == REAL:
            if not infinite:
                out.append(f"    if (!isfinite(p->{f.name})) return 0;")
            continue
        skip = "".join(f" && i != {i}" for i in infinite)
        out.append(f"    for (i = 0; i < {_macro('N_' + f.name)}; ++i) {{")
        out.append(f"        if (!isfinite(p->{f.name}[i]){skip}) return 0;")
        out.append("    }")
    out += ["    return i >= 0;", "}", ""]
    return out


def _state_defines(layout: Layout) -> list[str]:
    """The state vector's size and each slot's offset (and a block's size), from its layout."""
    out = [
        "/* Slots of the state vector (offsets into bionic_reflex_state.x). */",
        f"#define BIONIC_REFLEX_N_STATE {layout.size}",
    ]
    for offset, slot in layout.entries():
        about = ", ".join(part for part in (slot.unit, slot.doc) if part)
        out.append(
            f"#define {_state_macro(slot.name)} {offset}" + (f" /* {about} */" if about else "")
        )
        if slot.size > 1:
            out.append(f"#define {_state_macro(slot.name)}_SIZE {slot.size}")
    return out


def _layout_comment(layout: Layout) -> list[str]:
    """A struct field's comment: one line per slot of its layout, ``[i] NAME (unit): doc``."""
    lines = [layout.describe(offset, slot) for offset, slot in layout.entries()]
    return ["    /* " + lines[0], *(f"     * {line}" for line in lines[1:]), "     */"]


def _source(
    scenario: str,
    version: str,
    fields: list[Field],
    body: str,
    entry: Kernel,
    arg_names: list[str],
    state_name: str,
) -> str:
    out = _banner(scenario, version, SOURCE_NAME)
    out += [
        "#include <math.h>",
        "",
        f'#include "{HEADER_NAME}"',
        "",
        *MATH_PRELUDE,
        "",
        "const bionic_reflex_params bionic_reflex_config = {",
    ]
    for f in fields:
        if f.kind == ARRAY:
            values = ", ".join(_c_number(v) for v in f.value)
            out.append(f"    /* {f.name} */ {{{values}}},")
        elif f.kind == REAL:
            out.append(f"    /* {f.name} */ {_c_number(f.value[0])},")
        else:
            out.append(f"    /* {f.name} */ {int(f.value[0])},")
    out += ["};", "", body]
    call = []
    for name in arg_names:
        call.append(f"p->{name}")
        if name in entry.needs_length:
            call.append(_macro("N_" + name))
    call.append("s->x")
    if state_name in entry.needs_length:
        call.append("BIONIC_REFLEX_N_STATE")
    call += [f"m->{field}" for field in Measurement._fields]
    call += [f"&c->{field}" for field in GripCommand._fields]
    in_contact = _state_macro("in_contact")
    fault = _state_macro("fault")
    zero = [f"        c->{field} = BR_C(0.0);" for field in GripCommand._fields]
    finite = " && ".join(f"isfinite(c->{field})" for field in GripCommand._fields)
    out += _range_check(fields)
    out += [
        "void bionic_reflex_init(const bionic_reflex_params *p, bionic_reflex_state *s,"
        " int in_contact)",
        "{",
        "    int i;",
        "    for (i = 0; i < BIONIC_REFLEX_N_STATE; ++i) {",
        "        s->x[i] = p->initial_state[i];",
        "    }",
        f"    s->x[{in_contact}] = in_contact ? BR_C(1.0) : BR_C(0.0);",
        "    if (!br_params_in_range(p)) {",
        f"        s->x[{fault}] = BR_PARAMS_FAULT;",
        "    }",
        "}",
        "",
        "void bionic_reflex_step(const bionic_reflex_params *p, bionic_reflex_state *s,",
        "                        const bionic_reflex_measurement *m, bionic_reflex_command *c)",
        "{",
        # Checked at every step too: parameters written after init, and a state that went
        # through a conversion (a bool fault flag) that lost the sticky value, are still caught.
        f"    if (s->x[{fault}] == BR_PARAMS_FAULT || !br_params_in_range(p)) {{",
        "        /* sticky: no command from bad parameters */",
        f"        s->x[{fault}] = BR_PARAMS_FAULT;",
        *zero,
        "        return;",
        "    }",
        f"    {entry.c_name}(",
    ]
    out += [f"        {arg}," for arg in call[:-1]] + [f"        {call[-1]});"]
    out += [f"    if (!({finite})) {{ /* never a silent NaN or infinite command */", *zero]
    out += [f"        s->x[{fault}] = BR_C(1.0);", "    }", "}", ""]
    out += [
        "int bionic_reflex_fault(const bionic_reflex_state *s)",
        "{",
        f"    return s->x[{fault}] > BR_C(0.5);",
        "}",
        "",
    ]
    return "\n".join(out)

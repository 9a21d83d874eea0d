"""The text of the exported C99 files, ``bionic_reflex_controller.h`` and ``.c``.

:func:`header_text` and :func:`source_text` write them from what
:func:`bionic_reflex.export.c_export.export_controller` collected: the parameter struct's
fields (:class:`Field`, with the values and the declared layouts), the state's layout, and the
C of the translated kernels (:mod:`bionic_reflex.export.translate`). The state's slot macros,
the arrays' sizes and the index comments come from the layouts; the three entry points
``bionic_reflex_init``, ``bionic_reflex_step`` and ``bionic_reflex_fault`` pass the structs'
fields to the generated functions in the kernel's parameter order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bionic_reflex.control.base import Measurement
from bionic_reflex.control.grip import GripCommand, GripController
from bionic_reflex.control.layout import Layout
from bionic_reflex.export.subset import ARRAY, INT, REAL, Kernel

HEADER_NAME = "bionic_reflex_controller.h"
SOURCE_NAME = "bionic_reflex_controller.c"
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


def _macro(name: str) -> str:
    return "BIONIC_REFLEX_" + name.upper()


def _state_macro(name: str) -> str:
    """Macro of a state slot from its layout name (``a_hat``: ``BIONIC_REFLEX_STATE_A_HAT``)."""
    return _macro("STATE_" + name)


def _c_number(value: float) -> str:
    """``value`` exactly (``%.17g``); infinities as ``BR_INF``."""
    if math.isinf(value):
        return "(-BR_INF)" if value < 0 else "BR_INF"
    return format(value, ".17g")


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


def header_text(
    controller: GripController,
    scenario: str,
    version: str,
    precision: str,
    fields: list[Field],
    state_layout: Layout,
) -> str:
    """The text of ``bionic_reflex_controller.h``: its types, state slots and entry points."""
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


def source_text(
    scenario: str,
    version: str,
    fields: list[Field],
    body: str,
    entry: Kernel,
    arg_names: list[str],
    state_name: str,
) -> str:
    """The text of ``bionic_reflex_controller.c``: the parameters, the kernels, the entry points."""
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

"""The pinch's grasp layer as C99: both contacts' reflexes, the balance, gravity compensation.

The functions are translated (:mod:`bionic_reflex.export.translate`) from the compiled kernels
the pinch runs (:func:`~bionic_reflex.control.grasp_reflex.paper_contact_reflex`,
:func:`~bionic_reflex.control.grasp.grasp_demands` without centring,
:func:`~bionic_reflex.model.pinch_kernels.gravity_1dof`), with the scenario's parameters as
constants. ``bionic_reflex_grasp.c`` provides:

* ``bionic_reflex_grasp_init(state)``: the layer's state (:data:`N_GRASP_STATE` reals);
* ``bionic_reflex_grasp_step(state, t, slip, force, desired)``: one control period, from each
  contact's slip velocity (m/s) and normal force (N) to each finger's desired force (N), which
  the host writes into that finger's controller config (``fd_values[0]``);
* ``bionic_reflex_grasp_gravity(which, theta)``: the torque (N m) finger ``which`` (0 finger,
  1 thumb) adds to its command for its model's weight (0 when gravity compensation is off).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np

from bionic_reflex.control.grasp import N_REFLEX_STATE, grasp_demands
from bionic_reflex.control.grasp_reflex import paper_contact_reflex as reflex_demand
from bionic_reflex.export.c_source import MATH_PRELUDE
from bionic_reflex.export.subset import ARRAY, C_REAL, REAL, Kernel, TranslationError
from bionic_reflex.export.translate import Translator
from bionic_reflex.model.pinch_kernels import gravity_1dof
from bionic_reflex.scenario.pinch_build import BuiltPinch
from bionic_reflex.sim.pinch_simulate import base_gravity

GRASP_HEADER = "bionic_reflex_grasp.h"
GRASP_SOURCE = "bionic_reflex_grasp.c"
# Both reflexes' states, then the balance u (N).
N_GRASP_STATE = 2 * N_REFLEX_STATE + 1
_MODEL = ("lengths", "masses", "coms", "basis", "offset")


class GraspExportError(ValueError):
    """The grasp layer cannot be exported (the message names the part)."""


class GraspNotExportableError(GraspExportError):
    """The config uses a part of the grasp layer that the C export does not carry.

    The message names the key; the fingers' controllers are exported without the layer.
    """


def exportable_reason(built: BuiltPinch) -> str | None:
    """Why the grasp layer of ``built`` cannot be exported, naming the key; None if it can.

    The C grasp layer carries the paper's reflex on each contact and the balance without
    centring; the robust and load-following reflexes and the centring run in Python only.
    """
    config = built.config
    for name in ("finger", "thumb"):
        law = getattr(config, name).reflex_law
        if law != "paper":
            return (
                f"{name}.reflex_law = {law!r}: the grasp layer's C export carries the paper's "
                "reflex only"
            )
    k = config.grasp.centring_stiffness_n_per_m
    if k > 0.0:
        return (
            f"grasp.centring_stiffness_n_per_m = {k:g}: the grasp layer's C export has no centring"
        )
    return None


def _types(func: Callable[..., Any]) -> dict[str, str]:
    """Every parameter a 1-D real array if named so in the kernel's signature, else real."""
    params = inspect.signature(getattr(func, "py_func", func)).parameters
    arrays = {"grasp", "balance", "reflex", "rstate", *_MODEL}
    return {name: ARRAY if name in arrays else REAL for name in params}


def _array(name: str, values: np.ndarray) -> str:
    """A constant array and its length (``NAME_n``, a macro: unused ones draw no warning)."""
    items = ", ".join(f"BR_C({float(v)!r})" for v in values)
    return (
        f"#define {name}_n {len(values)}\n"
        f"static const {C_REAL} {name}[{len(values)}] = {{{items}}};"
    )


def _call(kernel: Kernel, args: dict[str, str], outs: tuple[str, ...] = ()) -> str:
    """A C call of a translated kernel: arrays with their lengths if it needs them."""
    parts = []
    for name in kernel.params:
        parts.append(args[name])
        if kernel.param_types[name] == ARRAY and name in kernel.needs_length:
            parts.append(f"{args[name]}_n")
    return f"{kernel.c_name}({', '.join([*parts, *outs])})"


def export_grasp(built: BuiltPinch, scenario: str, version: str) -> tuple[str, str]:
    """``(header, source)`` text of the grasp layer of ``built`` (a pinch scenario)."""
    reason = exportable_reason(built)
    if reason is not None:
        raise GraspNotExportableError(reason)
    ctrl = built.controller
    plant = built.plant
    translator = Translator()
    try:
        demand = translator.add(reflex_demand, _types(reflex_demand))
        balance = translator.add(grasp_demands, _types(grasp_demands))
        gravity = translator.add(gravity_1dof, _types(gravity_1dof))
        body = translator.emit()
    except TranslationError as exc:
        raise GraspExportError(f"the grasp layer cannot be exported: {exc}") from None
    period = ctrl.control_period_s
    consts: list[str] = [_array("br_grasp", ctrl.balance.packed())]
    init: list[str] = []
    for which, name in enumerate(("finger", "thumb")):
        finger = plant.finger if which == 0 else plant.thumb
        fc = ctrl.finger_control(which, base_gravity(finger, plant.gravity_m_s2))
        consts.append(_array(f"br_{name}_reflex", fc.reflex))
        lengths, masses, coms, _, basis, offset = fc.model
        for part, values in zip(_MODEL, (lengths, masses, coms, basis, offset), strict=True):
            consts.append(_array(f"br_{name}_{part}", values))
        consts.append(_array(f"br_{name}_gravity", fc.gravity_local))
        consts.append(f"static const {C_REAL} br_{name}_act_gain = BR_C({fc.act_gain!r});")
        init += [f"    state[{which * N_REFLEX_STATE + i}] = BR_C({float(v)!r});"
                 for i, v in enumerate(fc.rstate)]  # fmt: skip
    b = 2 * N_REFLEX_STATE
    step = [
        f"void bionic_reflex_grasp_step({C_REAL} *state, {C_REAL} t, const {C_REAL} *slip,",
        f"    const {C_REAL} *force, {C_REAL} *desired)",
        "{",
        f"    {C_REAL} dem_f = "
        + _call(demand, dict(reflex="br_finger_reflex", rstate="state", velocity="slip[0]",
                             force="force[0]")) + ";",
        f"    {C_REAL} dem_t = "
        + _call(demand, dict(reflex="br_thumb_reflex", rstate="(state + "
                             f"{N_REFLEX_STATE})", velocity="slip[1]", force="force[1]")) + ";",
        "    "
        + _call(balance, dict(grasp="br_grasp", balance=f"(state + {b})", t="t",
                              dt=f"BR_C({period!r})", demand_f="dem_f", demand_t="dem_t",
                              force_f="force[0]", force_t="force[1]", offset_m="BR_C(0.0)"),
                ("&desired[0]", "&desired[1]")) + ";",
        "}",
    ]  # fmt: skip
    grav = [
        f"{C_REAL} bionic_reflex_grasp_gravity(int which, {C_REAL} theta)",
        "{",
        "    if (br_grasp[1] <= BR_C(0.5)) return BR_C(0.0);",
    ]
    for which, name in enumerate(("finger", "thumb")):
        args = {p: f"br_{name}_{p}" for p in _MODEL}
        args.update(theta="theta", gx=f"br_{name}_gravity[0]", gy=f"br_{name}_gravity[1]")
        torque = f"{_call(gravity, args)} / br_{name}_act_gain"
        grav.append(f"    if (which == {which}) return {torque};")
    grav += ["    return BR_C(0.0);", "}"]
    banner = [
        f'/* The grasp layer of the pinch scenario "{scenario}" (bionic-reflex {version}).',
        " * GENERATED FILE, DO NOT EDIT: translated from bionic_reflex.control.grasp; the",
        " * parameters are the scenario's, written exactly. Regenerate it with",
        " * 'bionic-reflex export-c PINCH_SCENARIO DIR'. double by default; -DBIONIC_REFLEX_FLOAT",
        " * for float.",
        " */",
    ]
    header = [
        *banner,
        "#ifndef BIONIC_REFLEX_GRASP_H",
        "#define BIONIC_REFLEX_GRASP_H",
        "",
        "#ifndef BIONIC_REFLEX_CONTROLLER_H /* the controller's header defines the same type */",
        "#ifdef BIONIC_REFLEX_FLOAT",
        "typedef float bionic_reflex_real;",
        "#else",
        "typedef double bionic_reflex_real;",
        "#endif",
        "#endif",
        "",
        f"#define BIONIC_REFLEX_GRASP_N_STATE {N_GRASP_STATE}",
        "",
        f"void bionic_reflex_grasp_init({C_REAL} *state);",
        f"void bionic_reflex_grasp_step({C_REAL} *state, {C_REAL} t, const {C_REAL} *slip,",
        f"    const {C_REAL} *force, {C_REAL} *desired);",
        f"{C_REAL} bionic_reflex_grasp_gravity(int which, {C_REAL} theta);",
        "",
        "#endif /* BIONIC_REFLEX_GRASP_H */",
        "",
    ]
    source = [
        *banner,
        "#include <math.h>",
        f'#include "{GRASP_HEADER}"',
        "",
        *MATH_PRELUDE,
        "",
        *consts,
        "",
        body,
        f"void bionic_reflex_grasp_init({C_REAL} *state)",
        "{",
        f"    int i;\n    for (i = 0; i < {N_GRASP_STATE}; i++) state[i] = BR_C(0.0);",
        *init,
        "}",
        "",
        *step,
        "",
        *grav,
        "",
    ]
    return "\n".join(header), "\n".join(source)

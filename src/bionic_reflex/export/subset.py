"""The subset of Python the C translator reads: its types, operators and functions.

:mod:`bionic_reflex.export.inference` infers the types of a kernel written in it and
:mod:`bionic_reflex.export.translate` writes the kernel as C99; both share the vocabulary
here: the scalar types and the array type, how two types combine, the operators and the math
functions with their C spelling, and :class:`Kernel`, what is known of one translated function.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

REAL, INT, BOOL, ARRAY = "real", "int", "bool", "array"
_RANK = {BOOL: 0, INT: 1, REAL: 2}
C_REAL = "bionic_reflex_real"

# Python callables the subset knows: C spelling (macros of the generated file) and result type.
MATH_FUNCTIONS: dict[Any, tuple[str, str]] = {
    np.cos: ("BR_COS", REAL),
    np.sin: ("BR_SIN", REAL),
    np.exp: ("BR_EXP", REAL),
    np.sqrt: ("BR_SQRT", REAL),
    math.cos: ("BR_COS", REAL),
    math.sin: ("BR_SIN", REAL),
    math.exp: ("BR_EXP", REAL),
    math.sqrt: ("BR_SQRT", REAL),
    np.isfinite: ("isfinite", BOOL),
    math.isfinite: ("isfinite", BOOL),
    abs: ("BR_FABS", REAL),
}
BINARY_OPERATORS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
COMPARISONS = {
    ast.Lt: "<",
    ast.LtE: "<=",
    ast.Gt: ">",
    ast.GtE: ">=",
    ast.Eq: "==",
    ast.NotEq: "!=",
}


class TranslationError(ValueError):
    """A kernel uses Python outside the translatable subset; the message names where."""


def join_types(a: str | None, b: str) -> str:
    """The type of a name that holds an ``a`` (None: nothing yet) and a ``b``: the wider one."""
    if a is None or a == b:
        return b
    if ARRAY in (a, b):
        raise TranslationError(f"a name is used both as an array and as a {a if b == ARRAY else b}")
    return a if _RANK[a] >= _RANK[b] else b


@dataclass
class Kernel:
    """One translated function: its signature, inferred types and C text."""

    py_func: Callable[..., Any]
    tree: ast.FunctionDef
    params: list[str]
    param_types: dict[str, str]
    c_name: str
    local_types: dict[str, str] = field(default_factory=dict)
    return_types: tuple[str, ...] | None = None
    returns_tuple: bool = False
    mutable: set[str] = field(default_factory=set)
    needs_length: set[str] = field(default_factory=set)
    # Names of the module constants that index each array parameter: {param: {index: name}}.
    index_names: dict[str, dict[int, str]] = field(default_factory=dict)
    source_name: str = ""
    first_line: int = 0
    dummies: int = 0


def is_hashable(value: Any) -> bool:
    """Whether ``value`` can be looked up in :data:`MATH_FUNCTIONS` (a dict)."""
    try:
        hash(value)
    except TypeError:
        return False
    return True

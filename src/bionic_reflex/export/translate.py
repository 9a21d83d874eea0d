"""Translate the controller's compiled kernels, a restricted subset of Python, into C99.

The grip controller's equations exist once, as the numba-compiled functions of
:mod:`bionic_reflex.control` (``grip_step`` and what it calls). This module reads their source
with :mod:`ast` and writes the same operations, in the same order, as C99 functions, so a change
to the law in Python changes the exported C the next time it is generated.

The subset is what the kernels use, and anything outside it is refused with a
:class:`TranslationError` naming the function and the line:

* scalar parameters and locals (float, int, bool) and 1-D float arrays, indexed by integer
  expressions or module-level integer constants (``params[_DT]``); ``a.shape[0]``;
* assignments, augmented assignments, ``if``/``elif``/``else``, ``for i in range(...)``;
* ``return`` of one value or of a tuple (a tuple becomes output pointers), and
  ``a, b = kernel(...)`` to receive one;
* arithmetic ``+ - * /``, comparisons (chained too), ``and``/``or``/``not``, ``x if c else y``;
* ``np.cos``, ``np.sin``, ``np.exp``, ``np.sqrt``, ``np.isfinite``, ``abs``, ``float``, and calls of
  other compiled kernels, translated in turn.

Types are inferred: a name assigned a float anywhere is ``real`` (``double``, or ``float`` in the
``BIONIC_REFLEX_FLOAT`` build), an integer index is ``int``, a comparison is ``bool`` (``int`` in
C). Every floating-point operation is written fully parenthesised in Python's evaluation order
and every literal is exact, so the double build repeats the numba kernels' arithmetic.
"""

from __future__ import annotations

import ast
import inspect
import math
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

REAL, INT, BOOL, ARRAY = "real", "int", "bool", "array"
_RANK = {BOOL: 0, INT: 1, REAL: 2}
C_REAL = "bionic_reflex_real"

# Python callables the subset knows: C spelling (macros of the generated file) and result type.
_MATH: dict[Any, tuple[str, str]] = {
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
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_CMPOPS = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}



class _AnnotationsDropped(ast.NodeTransformer):
    """``x: T = e`` read as ``x = e``; a bare ``x: T`` declares nothing and is dropped.

    An annotation is for the type checker: C takes the type the translator infers from ``e``.
    """

    def visit_AnnAssign(self, node: ast.AnnAssign) -> ast.stmt | None:
        if node.value is None:
            return None
        return ast.copy_location(ast.Assign(targets=[node.target], value=node.value), node)

class TranslationError(ValueError):
    """A kernel uses Python outside the translatable subset; the message names where."""


def _join(a: str | None, b: str) -> str:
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


class Translator:
    """Translate a kernel and, recursively, every kernel it calls.

    Parameters
    ----------
    prefix : str
        Prefix of the generated C functions. They are ``static inline``: the kernels are small
        and each has few callers, so inlined they leave ``bionic_reflex_step`` one frame.
    """

    def __init__(self, prefix: str = "br_") -> None:
        self.prefix = prefix
        self.kernels: dict[Any, Kernel] = {}
        self.order: list[Kernel] = []  # callees before callers

    # --- analysis ------------------------------------------------------------------------

    def add(self, func: Callable[..., Any], param_types: dict[str, str]) -> Kernel:
        """Analyse ``func`` (a numba dispatcher or a plain function) with the given types."""
        py_func = getattr(func, "py_func", func)
        if py_func in self.kernels:
            known = self.kernels[py_func]
            if known.param_types != param_types:
                raise TranslationError(
                    f"{known.source_name} is called with argument types {param_types}, "
                    f"elsewhere with {known.param_types}"
                )
            return known
        source = textwrap.dedent(inspect.getsource(py_func))
        tree = _AnnotationsDropped().visit(ast.parse(source).body[0])
        if not isinstance(tree, ast.FunctionDef):  # pragma: no cover - getsource of a function
            raise TranslationError(f"{py_func.__qualname__} is not a function definition")
        args = tree.args
        if args.vararg or args.kwarg or args.kwonlyargs or args.defaults or args.posonlyargs:
            raise TranslationError(
                f"{py_func.__module__}.{py_func.__qualname__}: only plain positional parameters "
                "can be translated"
            )
        params = [a.arg for a in args.args]
        missing = [p for p in params if p not in param_types]
        if missing:
            raise TranslationError(f"{py_func.__qualname__}: no type for parameters {missing}")
        kernel = Kernel(
            py_func=py_func,
            tree=tree,
            params=params,
            param_types=dict(param_types),
            c_name=self.prefix + py_func.__name__,
            source_name=f"{py_func.__module__}.{py_func.__qualname__}",
            first_line=inspect.getsourcelines(py_func)[1],
        )
        self.kernels[py_func] = kernel
        # Two passes reach the fixed point: a name's type can only rise (bool < int < real).
        for _ in range(2):
            kernel.local_types = {}
            self._infer_block(kernel, tree.body)
        self.order.append(kernel)
        return kernel

    def _fail(self, kernel: Kernel, node: ast.AST, what: str) -> TranslationError:
        line = kernel.first_line + getattr(node, "lineno", 1) - 1
        return TranslationError(f"{kernel.source_name} (line {line}): {what}")

    def _var_type(self, kernel: Kernel, name: str) -> str | None:
        if name in kernel.param_types:
            return kernel.param_types[name]
        return kernel.local_types.get(name)

    def _global(self, kernel: Kernel, node: ast.AST) -> Any:
        """The object a Name or ``module.attr`` expression refers to in the kernel's module."""
        if isinstance(node, ast.Name):
            g = kernel.py_func.__globals__
            if node.id in g:
                return g[node.id]
            builtins = g.get("__builtins__", {})
            if isinstance(builtins, dict) and node.id in builtins:
                return builtins[node.id]
            if hasattr(builtins, node.id):
                return getattr(builtins, node.id)
            raise self._fail(kernel, node, f"unknown name {node.id!r}")
        if isinstance(node, ast.Attribute):
            return getattr(self._global(kernel, node.value), node.attr)
        raise self._fail(kernel, node, f"unsupported callee {ast.unparse(node)!r}")

    def _assign(self, kernel: Kernel, name: str, tp: str, node: ast.AST) -> None:
        if name in kernel.param_types:
            if _join(kernel.param_types[name], tp) != kernel.param_types[name]:
                raise self._fail(kernel, node, f"parameter {name!r} is assigned a {tp}")
            return
        kernel.local_types[name] = _join(kernel.local_types.get(name), tp)

    def _infer_block(self, kernel: Kernel, body: list[ast.stmt]) -> None:
        for stmt in body:
            self._infer_stmt(kernel, stmt)

    def _infer_stmt(self, kernel: Kernel, stmt: ast.stmt) -> None:
        if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant):
            return  # docstring
        if isinstance(stmt, ast.Pass):
            return
        if isinstance(stmt, ast.Assign):
            if len(stmt.targets) != 1:
                raise self._fail(kernel, stmt, "chained assignment")
            target = stmt.targets[0]
            if isinstance(target, ast.Tuple):
                callee, types = self._call_returns(kernel, stmt.value)
                if not callee.returns_tuple or len(types) != len(target.elts):
                    raise self._fail(kernel, stmt, "tuple assignment from a kernel of other arity")
                for elt, tp in zip(target.elts, types, strict=True):
                    if not isinstance(elt, ast.Name):
                        raise self._fail(kernel, elt, "tuple targets must be plain names")
                    if elt.id != "_":
                        self._assign(kernel, elt.id, tp, stmt)
                return
            tp = self._expr_type(kernel, stmt.value)
            if isinstance(target, ast.Name):
                self._assign(kernel, target.id, tp, stmt)
            elif isinstance(target, ast.Subscript):
                self._subscript_target(kernel, target)
            else:
                raise self._fail(kernel, stmt, f"unsupported target {ast.unparse(target)!r}")
            return
        if isinstance(stmt, ast.AugAssign):
            if type(stmt.op) not in _BINOPS:
                raise self._fail(kernel, stmt, f"unsupported operator {ast.unparse(stmt)!r}")
            tp = self._expr_type(kernel, stmt.value)
            if isinstance(stmt.target, ast.Name):
                old = self._var_type(kernel, stmt.target.id)
                if old is None:
                    raise self._fail(kernel, stmt, f"{stmt.target.id!r} used before assignment")
                new = REAL if isinstance(stmt.op, ast.Div) else _join(old, tp)
                self._assign(kernel, stmt.target.id, new, stmt)
            elif isinstance(stmt.target, ast.Subscript):
                self._subscript_target(kernel, stmt.target)
            else:
                raise self._fail(kernel, stmt, "unsupported augmented target")
            return
        if isinstance(stmt, ast.If):
            self._expr_type(kernel, stmt.test)
            self._infer_block(kernel, stmt.body)
            self._infer_block(kernel, stmt.orelse)
            return
        if isinstance(stmt, ast.For):
            if stmt.orelse or not isinstance(stmt.target, ast.Name):
                raise self._fail(kernel, stmt, "only 'for NAME in range(...)' without else")
            for bound in self._range_args(kernel, stmt.iter):
                if self._expr_type(kernel, bound) not in (INT, BOOL):
                    raise self._fail(kernel, stmt, "range() bounds must be integers")
            self._assign(kernel, stmt.target.id, INT, stmt)
            self._infer_block(kernel, stmt.body)
            return
        if isinstance(stmt, ast.Return):
            if stmt.value is None:
                raise self._fail(kernel, stmt, "a kernel must return a value")
            if isinstance(stmt.value, ast.Tuple):
                types = tuple(self._expr_type(kernel, e) for e in stmt.value.elts)
                tuple_return = True
            else:
                types = (self._expr_type(kernel, stmt.value),)
                tuple_return = False
            if ARRAY in types:
                raise self._fail(kernel, stmt, "returning an array")
            if kernel.return_types is None:
                kernel.return_types, kernel.returns_tuple = types, tuple_return
            elif len(kernel.return_types) != len(types) or kernel.returns_tuple != tuple_return:
                raise self._fail(kernel, stmt, "returns of different shapes")
            else:
                kernel.return_types = tuple(
                    _join(a, b) for a, b in zip(kernel.return_types, types, strict=True)
                )
            return
        first = ast.unparse(stmt).splitlines()[0]
        raise self._fail(kernel, stmt, f"unsupported statement {first!r}")

    def _range_args(self, kernel: Kernel, node: ast.expr) -> list[ast.expr]:
        if not (
            isinstance(node, ast.Call)
            and self._global(kernel, node.func) is range
            and 1 <= len(node.args) <= 2
            and not node.keywords
        ):
            raise self._fail(kernel, node, "only range(stop) or range(start, stop) loops")
        return list(node.args)

    def _subscript_target(self, kernel: Kernel, target: ast.Subscript) -> None:
        if not isinstance(target.value, ast.Name) or target.value.id not in kernel.param_types:
            raise self._fail(kernel, target, "only array parameters can be written")
        if kernel.param_types[target.value.id] != ARRAY:
            raise self._fail(kernel, target, f"{target.value.id!r} is not an array")
        kernel.mutable.add(target.value.id)
        self._index(kernel, target)

    def _index(self, kernel: Kernel, node: ast.Subscript) -> None:
        """Type-check an index and remember the constant's name (for the C struct comments)."""
        tp = self._expr_type(kernel, node.slice)
        if tp not in (INT, BOOL):
            raise self._fail(kernel, node, f"index {ast.unparse(node.slice)!r} is not an integer")
        if isinstance(node.slice, ast.Name) and node.slice.id not in kernel.param_types:
            if node.slice.id not in kernel.local_types and isinstance(node.value, ast.Name):
                value = self._global(kernel, node.slice)
                kernel.index_names.setdefault(node.value.id, {})[int(value)] = node.slice.id

    def _call_returns(self, kernel: Kernel, node: ast.expr) -> tuple[Kernel, tuple[str, ...]]:
        if not isinstance(node, ast.Call):
            raise self._fail(kernel, node, "tuple assignment from something other than a call")
        target = self._global(kernel, node.func)
        if not hasattr(target, "py_func"):
            raise self._fail(kernel, node, f"{ast.unparse(node.func)!r} is not a compiled kernel")
        if node.keywords:
            raise self._fail(kernel, node, "keyword arguments")
        callee_params = list(inspect.signature(target.py_func).parameters)
        if len(callee_params) != len(node.args):
            raise self._fail(kernel, node, f"{ast.unparse(node.func)} takes {len(callee_params)}")
        types = {}
        for name, arg in zip(callee_params, node.args, strict=True):
            tp = self._expr_type(kernel, arg)
            if tp == ARRAY and not isinstance(arg, ast.Name):
                raise self._fail(kernel, arg, "arrays are passed by name only")
            types[name] = tp
        callee = self.add(target, types)
        for name, arg in zip(callee_params, node.args, strict=True):
            # An array argument is a Name (checked above).
            if types[name] == ARRAY and isinstance(arg, ast.Name) and arg.id in kernel.param_types:
                if name in callee.mutable:
                    kernel.mutable.add(arg.id)
                if name in callee.needs_length:
                    kernel.needs_length.add(arg.id)
                for index, label in callee.index_names.get(name, {}).items():
                    kernel.index_names.setdefault(arg.id, {}).setdefault(index, label)
        if callee.return_types is None:  # pragma: no cover - a kernel without return fails above
            raise self._fail(kernel, node, "callee returns nothing")
        return callee, callee.return_types

    def _expr_type(self, kernel: Kernel, node: ast.expr) -> str:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool):
                return BOOL
            if isinstance(node.value, int):
                return INT
            if isinstance(node.value, float):
                return REAL
            raise self._fail(kernel, node, f"unsupported constant {node.value!r}")
        if isinstance(node, ast.Name):
            tp = self._var_type(kernel, node.id)
            if tp is not None:
                return tp
            value = self._global(kernel, node)
            if isinstance(value, bool):
                return BOOL
            if isinstance(value, int):
                return INT
            if isinstance(value, float):
                return REAL
            raise self._fail(kernel, node, f"{node.id!r} is not a variable or a numeric constant")
        if isinstance(node, ast.BinOp):
            if type(node.op) not in _BINOPS:
                raise self._fail(kernel, node, f"unsupported operator in {ast.unparse(node)!r}")
            left = self._expr_type(kernel, node.left)
            right = self._expr_type(kernel, node.right)
            if ARRAY in (left, right) or BOOL in (left, right):
                raise self._fail(kernel, node, f"arithmetic on a non-number: {ast.unparse(node)!r}")
            if isinstance(node.op, ast.Div):
                return REAL
            return INT if left == right == INT else REAL
        if isinstance(node, ast.UnaryOp):
            tp = self._expr_type(kernel, node.operand)
            if isinstance(node.op, ast.Not):
                return BOOL
            if isinstance(node.op, (ast.USub, ast.UAdd)) and tp in (INT, REAL):
                return tp
            raise self._fail(kernel, node, f"unsupported unary operator in {ast.unparse(node)!r}")
        if isinstance(node, ast.BoolOp):
            for value in node.values:
                if self._expr_type(kernel, value) != BOOL:
                    raise self._fail(kernel, node, "'and'/'or' operands must be conditions")
            return BOOL
        if isinstance(node, ast.Compare):
            if not all(type(op) in _CMPOPS for op in node.ops):
                raise self._fail(kernel, node, f"unsupported comparison {ast.unparse(node)!r}")
            for operand in (node.left, *node.comparators):
                if self._expr_type(kernel, operand) == ARRAY:
                    raise self._fail(kernel, node, "comparing an array")
            return BOOL
        if isinstance(node, ast.IfExp):
            self._expr_type(kernel, node.test)
            return _join(self._expr_type(kernel, node.body), self._expr_type(kernel, node.orelse))
        if isinstance(node, ast.Subscript):
            if (
                isinstance(node.value, ast.Attribute)
                and node.value.attr == "shape"
                and isinstance(node.value.value, ast.Name)
                and isinstance(node.slice, ast.Constant)
                and node.slice.value == 0
            ):
                name = node.value.value.id
                if self._var_type(kernel, name) != ARRAY or name not in kernel.param_types:
                    raise self._fail(kernel, node, f"{name}.shape of a non-parameter")
                kernel.needs_length.add(name)
                return INT
            array = node.value
            if not isinstance(array, ast.Name) or self._var_type(kernel, array.id) != ARRAY:
                raise self._fail(kernel, node, f"unsupported subscript {ast.unparse(node)!r}")
            self._index(kernel, node)
            return REAL
        if isinstance(node, ast.Call):
            target = self._global(kernel, node.func)
            if target is float:
                if len(node.args) != 1:
                    raise self._fail(kernel, node, "float() takes one argument")
                self._expr_type(kernel, node.args[0])
                return REAL
            if _is_hashable(target) and target in _MATH:
                if len(node.args) != 1 or node.keywords:
                    raise self._fail(kernel, node, f"{ast.unparse(node.func)} takes one argument")
                if self._expr_type(kernel, node.args[0]) not in (REAL, INT):
                    raise self._fail(kernel, node, "math on a non-number")
                return _MATH[target][1]
            callee, types = self._call_returns(kernel, node)
            if callee.returns_tuple:
                raise self._fail(kernel, node, "a tuple-returning kernel used in an expression")
            return types[0]
        raise self._fail(kernel, node, f"unsupported expression {ast.unparse(node)!r}")

    # --- emission ------------------------------------------------------------------------

    def c_signature(self, kernel: Kernel) -> str:
        """The C declaration of a kernel (without the trailing semicolon)."""
        parts = []
        for name in kernel.params:
            tp = kernel.param_types[name]
            if tp == ARRAY:
                const = "" if name in kernel.mutable else "const "
                parts.append(f"{const}{C_REAL} *{name}")
                if name in kernel.needs_length:
                    parts.append(f"int {name}_n")
            else:
                parts.append(f"{_c_type(tp)} {name}")
        assert kernel.return_types is not None
        if kernel.returns_tuple:
            parts += [f"{_c_type(tp)} *ret_{i}" for i, tp in enumerate(kernel.return_types)]
            result = "void"
        else:
            result = _c_type(kernel.return_types[0])
        head = f"static inline {result} {kernel.c_name}("
        if len(head) + sum(len(p) + 2 for p in parts) <= 100:
            return f"{head}{', '.join(parts)})"
        return head + "\n" + ",\n".join(f"    {p}" for p in parts) + ")"

    def emit(self) -> str:
        """C text of every analysed kernel, callees first."""
        return "\n".join(self._emit_kernel(k) for k in self.order)

    def _emit_kernel(self, kernel: Kernel) -> str:
        doc = ast.get_docstring(kernel.tree) or ""
        summary = doc.strip().splitlines()[0] if doc.strip() else ""
        summary = summary.replace("*/", "* /")
        lines = [
            f"/* {kernel.source_name} (line {kernel.first_line}): {summary} */",
            self.c_signature(kernel),
            "{",
        ]
        kernel.dummies = 0
        body = self._emit_block(kernel, kernel.tree.body, 1)
        decls = [
            f"    {_c_type(tp)} {name} = 0;" for name, tp in sorted(kernel.local_types.items())
        ]
        dummies = self._dummy_types(kernel)
        decls += [f"    {_c_type(tp)} br_unused_{i} = 0;" for i, tp in enumerate(dummies)]
        lines += decls + body + ["}", ""]
        return "\n".join(lines)

    def _dummy_types(self, kernel: Kernel) -> list[str]:
        """Types of the discarded ``_`` targets (declared as unused locals), in order."""
        out: list[str] = []
        for node in ast.walk(kernel.tree):
            if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Tuple):
                assert isinstance(node.value, ast.Call)
                callee = self.kernels[self._global(kernel, node.value.func).py_func]
                assert callee.return_types is not None
                for elt, tp in zip(node.targets[0].elts, callee.return_types, strict=True):
                    if isinstance(elt, ast.Name) and elt.id == "_":
                        out.append(tp)
        return out

    def _emit_block(self, kernel: Kernel, body: list[ast.stmt], depth: int) -> list[str]:
        out: list[str] = []
        for stmt in body:
            out += self._emit_stmt(kernel, stmt, depth)
        return out

    def _emit_stmt(self, kernel: Kernel, stmt: ast.stmt, depth: int) -> list[str]:
        pad = "    " * depth
        if isinstance(stmt, (ast.Pass,)) or (
            isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant)
        ):
            return []
        if isinstance(stmt, ast.Assign):
            target = stmt.targets[0]
            if isinstance(target, ast.Tuple):
                call = stmt.value
                assert isinstance(call, ast.Call)
                outs = []
                for elt in target.elts:
                    assert isinstance(elt, ast.Name)
                    if elt.id == "_":
                        outs.append(f"&br_unused_{kernel.dummies}")
                        kernel.dummies += 1
                    else:
                        outs.append(f"&{elt.id}")
                return [f"{pad}{self._call(kernel, call, outs)};"]
            return [f"{pad}{self._expr(kernel, target)} = {self._expr(kernel, stmt.value)};"]
        if isinstance(stmt, ast.AugAssign):
            op = _BINOPS[type(stmt.op)]
            lvalue = self._expr(kernel, stmt.target)
            return [f"{pad}{lvalue} = ({lvalue} {op} {self._expr(kernel, stmt.value)});"]
        if isinstance(stmt, ast.If):
            out = [f"{pad}if ({self._cond(kernel, stmt.test)}) {{"]
            out += self._emit_block(kernel, stmt.body, depth + 1)
            orelse = stmt.orelse
            while len(orelse) == 1 and isinstance(orelse[0], ast.If):
                out.append(f"{pad}}} else if ({self._cond(kernel, orelse[0].test)}) {{")
                out += self._emit_block(kernel, orelse[0].body, depth + 1)
                orelse = orelse[0].orelse
            if orelse:
                out.append(f"{pad}}} else {{")
                out += self._emit_block(kernel, orelse, depth + 1)
            out.append(f"{pad}}}")
            return out
        if isinstance(stmt, ast.For):
            assert isinstance(stmt.target, ast.Name)
            bounds = [self._expr(kernel, b) for b in self._range_args(kernel, stmt.iter)]
            start, stop = ("0", bounds[0]) if len(bounds) == 1 else (bounds[0], bounds[1])
            i = stmt.target.id
            out = [f"{pad}for ({i} = {start}; {i} < {stop}; ++{i}) {{"]
            out += self._emit_block(kernel, stmt.body, depth + 1)
            out.append(f"{pad}}}")
            return out
        if isinstance(stmt, ast.Return):
            assert stmt.value is not None
            if kernel.returns_tuple:
                assert isinstance(stmt.value, ast.Tuple)
                out = [
                    f"{pad}*ret_{i} = {self._expr(kernel, e)};"
                    for i, e in enumerate(stmt.value.elts)
                ]
                return [*out, f"{pad}return;"]
            return [f"{pad}return {self._expr(kernel, stmt.value)};"]
        raise self._fail(kernel, stmt, "unsupported statement")  # pragma: no cover - inferred

    def _cond(self, kernel: Kernel, node: ast.expr) -> str:
        text = self._expr(kernel, node)
        return text[1:-1] if text.startswith("(") and _balanced(text[1:-1]) else text

    def _call(self, kernel: Kernel, node: ast.Call, outs: list[str]) -> str:
        target = self._global(kernel, node.func)
        callee = self.kernels[target.py_func]
        args = []
        for name, arg in zip(callee.params, node.args, strict=True):
            args.append(self._expr(kernel, arg))
            if callee.param_types[name] == ARRAY and name in callee.needs_length:
                assert isinstance(arg, ast.Name)
                args.append(f"{arg.id}_n")
        return f"{callee.c_name}({', '.join(args + outs)})"

    def _expr(self, kernel: Kernel, node: ast.expr) -> str:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool):
                return "1" if node.value else "0"
            if isinstance(node.value, int):
                return str(node.value)
            return _real_literal(cast(float, node.value))
        if isinstance(node, ast.Name):
            if self._var_type(kernel, node.id) is not None:
                return node.id
            value = self._global(kernel, node)
            if isinstance(value, bool):
                return "1" if value else "0"
            if isinstance(value, int):
                return str(value)
            return _real_literal(float(value))
        if isinstance(node, ast.BinOp):
            left = self._expr(kernel, node.left)
            right = self._expr(kernel, node.right)
            if isinstance(node.op, ast.Div) and (
                self._expr_type(kernel, node.left) != REAL
                and self._expr_type(kernel, node.right) != REAL
            ):
                left = f"(({C_REAL}){left})"
            return f"({left} {_BINOPS[type(node.op)]} {right})"
        if isinstance(node, ast.UnaryOp):
            operand = self._expr(kernel, node.operand)
            if isinstance(node.op, ast.Not):
                return f"(!{operand})"
            return f"({'-' if isinstance(node.op, ast.USub) else '+'}{operand})"
        if isinstance(node, ast.BoolOp):
            op = " && " if isinstance(node.op, ast.And) else " || "
            return "(" + op.join(self._expr(kernel, v) for v in node.values) + ")"
        if isinstance(node, ast.Compare):
            terms = []
            lhs = node.left
            for cmp, rhs in zip(node.ops, node.comparators, strict=True):
                terms.append(
                    f"({self._expr(kernel, lhs)} {_CMPOPS[type(cmp)]} {self._expr(kernel, rhs)})"
                )
                lhs = rhs
            return terms[0] if len(terms) == 1 else "(" + " && ".join(terms) + ")"
        if isinstance(node, ast.IfExp):
            return (
                f"({self._expr(kernel, node.test)} ? {self._expr(kernel, node.body)} : "
                f"{self._expr(kernel, node.orelse)})"
            )
        if isinstance(node, ast.Subscript):
            if isinstance(node.value, ast.Attribute):
                assert isinstance(node.value.value, ast.Name)
                return f"{node.value.value.id}_n"
            index = self._expr(kernel, node.slice)
            if isinstance(node.slice, ast.Name) and self._var_type(kernel, node.slice.id) is None:
                index = f"{index} /* {node.slice.id} */"
            return f"{self._expr(kernel, node.value)}[{index}]"
        if isinstance(node, ast.Call):
            target = self._global(kernel, node.func)
            if target is float:
                return f"(({C_REAL}){self._expr(kernel, node.args[0])})"
            if _is_hashable(target) and target in _MATH:
                return f"{_MATH[target][0]}({self._expr(kernel, node.args[0])})"
            return self._call(kernel, node, [])
        raise self._fail(kernel, node, "unsupported expression")  # pragma: no cover - inferred


def _is_hashable(value: Any) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True


def _balanced(text: str) -> bool:
    depth = 0
    for ch in text:
        depth += ch == "("
        depth -= ch == ")"
        if depth < 0:
            return False
    return depth == 0


def _c_type(tp: str) -> str:
    return C_REAL if tp == REAL else "int"


def _real_literal(value: float) -> str:
    """An exact C literal of ``value``, converted to the build's real type."""
    if math.isinf(value):
        return "(-BR_INF)" if value < 0 else "BR_INF"
    if math.isnan(value):
        raise TranslationError("a NaN literal cannot be exported")
    return f"BR_C({value!r})"

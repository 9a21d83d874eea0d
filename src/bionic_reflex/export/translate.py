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

import ast
import math
from typing import cast

from bionic_reflex.export.inference import TypeInference
from bionic_reflex.export.subset import (
    ARRAY,
    BINARY_OPERATORS,
    BOOL,
    C_REAL,
    COMPARISONS,
    INT,
    MATH_FUNCTIONS,
    REAL,
    Kernel,
    TranslationError,
    is_hashable,
)


class Translator(TypeInference):
    """Translate a kernel and, recursively, every kernel it calls.

    :meth:`add` (of :class:`~bionic_reflex.export.inference.TypeInference`) analyses a kernel
    and its callees; :meth:`emit` writes them as C.

    Parameters
    ----------
    prefix : str
        Prefix of the generated C functions. They are ``static inline``: the kernels are small
        and each has few callers, so inlined they leave ``bionic_reflex_step`` one frame.
    """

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
            op = BINARY_OPERATORS[type(stmt.op)]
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
            return f"({left} {BINARY_OPERATORS[type(node.op)]} {right})"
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
                op = COMPARISONS[type(cmp)]
                terms.append(f"({self._expr(kernel, lhs)} {op} {self._expr(kernel, rhs)})")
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
            if is_hashable(target) and target in MATH_FUNCTIONS:
                return f"{MATH_FUNCTIONS[target][0]}({self._expr(kernel, node.args[0])})"
            return self._call(kernel, node, [])
        raise self._fail(kernel, node, "unsupported expression")  # pragma: no cover - inferred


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


__all__ = [
    "ARRAY",
    "BOOL",
    "C_REAL",
    "INT",
    "REAL",
    "Kernel",
    "TranslationError",
    "Translator",
]

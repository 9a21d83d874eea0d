"""Type inference of the kernels the C translator reads (:mod:`bionic_reflex.export.subset`).

:class:`TypeInference` reads a kernel's source with :mod:`ast`, infers the type of every
parameter, local and return value, and follows the kernels it calls, refusing anything outside
the subset with a :class:`~bionic_reflex.export.subset.TranslationError` that names the
function and the line. :class:`~bionic_reflex.export.translate.Translator` extends it with the
emission of C.
"""

from __future__ import annotations

import ast
import inspect
import textwrap
from collections.abc import Callable
from typing import Any

from bionic_reflex.export.subset import (
    ARRAY,
    BINARY_OPERATORS,
    BOOL,
    COMPARISONS,
    INT,
    MATH_FUNCTIONS,
    REAL,
    Kernel,
    TranslationError,
    is_hashable,
    join_types,
)


class _AnnotationsDropped(ast.NodeTransformer):
    """``x: T = e`` read as ``x = e``; a bare ``x: T`` declares nothing and is dropped.

    An annotation is for the type checker: C takes the type the translator infers from ``e``.
    """

    def visit_AnnAssign(self, node: ast.AnnAssign) -> ast.stmt | None:
        if node.value is None:
            return None
        return ast.copy_location(ast.Assign(targets=[node.target], value=node.value), node)


class TypeInference:
    """Infer the types of a kernel and, recursively, of every kernel it calls.

    Parameters
    ----------
    prefix : str
        Prefix of the kernels' C names (:attr:`Kernel.c_name`).
    """

    def __init__(self, prefix: str = "br_") -> None:
        self.prefix = prefix
        self.kernels: dict[Any, Kernel] = {}
        self.order: list[Kernel] = []  # callees before callers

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
            if join_types(kernel.param_types[name], tp) != kernel.param_types[name]:
                raise self._fail(kernel, node, f"parameter {name!r} is assigned a {tp}")
            return
        kernel.local_types[name] = join_types(kernel.local_types.get(name), tp)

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
            if type(stmt.op) not in BINARY_OPERATORS:
                raise self._fail(kernel, stmt, f"unsupported operator {ast.unparse(stmt)!r}")
            tp = self._expr_type(kernel, stmt.value)
            if isinstance(stmt.target, ast.Name):
                old = self._var_type(kernel, stmt.target.id)
                if old is None:
                    raise self._fail(kernel, stmt, f"{stmt.target.id!r} used before assignment")
                new = REAL if isinstance(stmt.op, ast.Div) else join_types(old, tp)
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
                    join_types(a, b) for a, b in zip(kernel.return_types, types, strict=True)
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
            if type(node.op) not in BINARY_OPERATORS:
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
            if not all(type(op) in COMPARISONS for op in node.ops):
                raise self._fail(kernel, node, f"unsupported comparison {ast.unparse(node)!r}")
            for operand in (node.left, *node.comparators):
                if self._expr_type(kernel, operand) == ARRAY:
                    raise self._fail(kernel, node, "comparing an array")
            return BOOL
        if isinstance(node, ast.IfExp):
            self._expr_type(kernel, node.test)
            body, orelse = self._expr_type(kernel, node.body), self._expr_type(kernel, node.orelse)
            return join_types(body, orelse)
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
            if is_hashable(target) and target in MATH_FUNCTIONS:
                if len(node.args) != 1 or node.keywords:
                    raise self._fail(kernel, node, f"{ast.unparse(node.func)} takes one argument")
                if self._expr_type(kernel, node.args[0]) not in (REAL, INT):
                    raise self._fail(kernel, node, "math on a non-number")
                return MATH_FUNCTIONS[target][1]
            callee, types = self._call_returns(kernel, node)
            if callee.returns_tuple:
                raise self._fail(kernel, node, "a tuple-returning kernel used in an expression")
            return types[0]
        raise self._fail(kernel, node, f"unsupported expression {ast.unparse(node)!r}")

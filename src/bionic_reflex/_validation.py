"""Small validators shared by the parameter dataclasses.

Every check raises :class:`ValueError` whose message names the field and the offending value, so
that a user who mistyped a config key or a number sees at once what to change.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def _is_complex(value: object) -> bool:
    return isinstance(value, (complex, np.complexfloating)) or (
        isinstance(value, np.ndarray) and np.iscomplexobj(value)
    )


def as_float_tuple(name: str, values: Iterable[float]) -> tuple[float, ...]:
    """Return ``values`` as a tuple of finite floats, or raise naming ``name``.

    Complex numbers are refused, never truncated to their real part.
    """
    if isinstance(values, (str, bytes)):
        raise ValueError(f"{name} must be a sequence of numbers, got {values!r}")
    try:
        items = tuple(values)
    except TypeError:
        raise ValueError(f"{name} must be a sequence of numbers, got {values!r}") from None
    if _is_complex(values) or any(_is_complex(v) for v in items):
        raise ValueError(f"{name} must hold real numbers, got {values!r}")
    try:
        out = tuple(float(v) for v in items)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of numbers, got {values!r}") from None
    for v in out:
        if not math.isfinite(v):
            raise ValueError(f"{name} must hold finite numbers, got {v!r} in {out!r}")
    return out


def finite(name: str, value: float) -> float:
    """Return ``value`` as a finite float (never the real part of a complex), or raise."""
    if _is_complex(value):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return v


def positive(name: str, value: float) -> float:
    """Return ``value`` if finite and > 0, or raise naming ``name``."""
    v = finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {v!r}")
    return v


def non_negative(name: str, value: float) -> float:
    """Return ``value`` if finite and >= 0, or raise naming ``name``."""
    v = finite(name, value)
    if v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {v!r}")
    return v


def as_float_array(name: str, value: object, ndim: int) -> np.ndarray:
    """Return ``value`` as a finite float64 array with ``ndim`` dimensions, or raise."""
    arr = as_real_array(name, value)
    if arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must hold finite numbers, got {value!r}")
    return arr


def as_real_array(name: str, value: object) -> np.ndarray:
    """Return ``value`` as a float64 array, refusing text, ragged lists and complex numbers."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {value!r}") from None
    if np.iscomplexobj(raw):
        raise ValueError(f"{name} must hold real numbers, got complex values (dtype {raw.dtype})")
    try:
        return np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {value!r}") from None


# Deepest nesting of tables and arrays a TOML input may have: a config or a spec needs four
# levels (table, key, inline table, array); deeper input is hostile, and the parser and the
# writers recurse once a level.
MAX_TOML_DEPTH = 16


def toml_loads(
    text: str, source: str, error: type[Exception] = ValueError, max_depth: int = MAX_TOML_DEPTH
) -> dict:
    """``tomllib.loads(text)``, refusing nesting deeper than ``max_depth`` with ``error``.

    The text's brackets are counted before it is parsed (outside strings and comments, a
    conservative bound), so a deep input is refused before it can exhaust the recursion; the
    parsed data's depth (dotted keys nest too) is then checked without recursion.
    """
    import re
    import tomllib

    bare = re.sub(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'', "", text)
    bare = re.sub(r"#[^\n]*", "", bare)
    depth = deepest = 0
    for ch in re.findall(r"[\[\]{}]", bare):
        depth = depth + 1 if ch in "[{" else max(depth - 1, 0)
        deepest = max(deepest, depth)
    if deepest <= max_depth:
        data = tomllib.loads(text)
        stack: list[tuple[object, int]] = [(data, 1)]
        while stack and deepest <= max_depth:
            value, level = stack.pop()
            deepest = max(deepest, level)
            if isinstance(value, dict):
                stack.extend((v, level + 1) for v in value.values())
            elif isinstance(value, list):
                stack.extend((v, level + 1) for v in value)
    if deepest > max_depth:
        raise error(f"{source} nests tables or arrays deeper than {max_depth} levels")
    return data

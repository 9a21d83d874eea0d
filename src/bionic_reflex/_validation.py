"""Small validators shared by the parameter dataclasses, and the declaration of a parameter.

Every check raises :class:`ValueError` whose message names the field and the offending value, so
that a user who mistyped a config key or a number sees at once what to change.

A parameter is declared once, on its dataclass, with :func:`param`: its default, its physical
:class:`Range` and (where the class docstring does not say it) its doc. The class checks the
range at construction (:func:`check_field_ranges`) and the scenario config derives its keys,
defaults, ranges and notes from the same fields (:mod:`bionic_reflex.scenario.schema`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from typing import Any

import numpy as np


@dataclasses.dataclass(frozen=True)
class Range:
    """The physical range of a numeric key (each entry, for a list): ``low <= value <= high``.

    ``low_open`` excludes ``low`` itself (a rate or a length must be > 0). Ranges are wide, to
    admit any plausible finger, object or controller, and finite where a huge value would only
    make the run diverge or exhaust the machine.
    """

    low: float
    high: float
    low_open: bool = False

    def describe(self) -> str:
        """The interval in mathematical notation, e.g. ``(0, 1]``."""
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the range (NaN never does)."""
        above = value > self.low if self.low_open else value >= self.low
        return bool(above and value <= self.high)


# Ranges several parameters share (each written here once).
REACH = Range(-math.pi, math.pi)  # an angle within a half turn (rad)
TIME = Range(0.0, 1e6)  # a time within a run (s); the work bound of a run is the real limit
OPEN_RATE = Range(0.0, math.inf, low_open=True)  # a bandwidth or cut-off (Hz); inf: none


def param(
    default: Any = dataclasses.MISSING,
    *,
    range: Range | None = None,
    doc: str = "",
    **kwargs: Any,
) -> Any:
    """A dataclass field with its physical ``range`` and ``doc`` in its metadata.

    ``doc`` may be left empty where the class docstring's Parameters section describes the
    field; ``kwargs`` go to :func:`dataclasses.field` (e.g. ``default_factory``).
    """
    metadata: dict[str, object] = {"doc": doc}
    if range is not None:
        metadata["range"] = range
    return dataclasses.field(default=default, metadata=metadata, **kwargs)


def _flatten(value: Any) -> list[Any]:
    if isinstance(value, tuple | list):
        return [v for item in value for v in _flatten(item)]
    return [value]


def range_error(key: str, value: Any, allowed: Range) -> str | None:
    """The one-line message for the first entry of ``value`` outside ``allowed``, or None."""
    entries = _flatten(value)
    for i, v in enumerate(entries):
        if not allowed.contains(v):
            where = f"{key}[{i}]" if isinstance(value, tuple | list) else key
            return f"{where} must be in {allowed.describe()}, got {v!r}"
    return None


def check_field_ranges(obj: Any, keys: dict[str, str] | None = None) -> None:
    """Check every field of the dataclass ``obj`` that declares a range; None is not checked.

    Raises
    ------
    ValueError
        Naming the field (or its name in ``keys``), the entry, the value and the range.
    """
    for f in dataclasses.fields(obj):
        allowed = f.metadata.get("range")
        value = getattr(obj, f.name)
        if allowed is None or value is None:
            continue
        name = keys.get(f.name, f.name) if keys else f.name
        message = range_error(name, value, allowed)
        if message is not None:
            raise ValueError(message)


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
        v = float(value)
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
) -> dict[str, Any]:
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

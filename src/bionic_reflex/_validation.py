"""Small validators shared by the parameter dataclasses.

Every check raises :class:`ValueError` whose message names the field and the offending value, so
that a user who mistyped a config key or a number sees at once what to change.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def as_float_tuple(name: str, values: Iterable[float]) -> tuple[float, ...]:
    """Return ``values`` as a tuple of finite floats, or raise naming ``name``."""
    if isinstance(values, (str, bytes)):
        raise ValueError(f"{name} must be a sequence of numbers, got {values!r}")
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of numbers, got {values!r}") from None
    for v in out:
        if not math.isfinite(v):
            raise ValueError(f"{name} must hold finite numbers, got {v!r} in {out!r}")
    return out


def finite(name: str, value: float) -> float:
    """Return ``value`` as a finite float, or raise naming ``name``."""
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
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {value!r}") from None
    if arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must hold finite numbers, got {value!r}")
    return arr

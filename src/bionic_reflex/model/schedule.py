"""Piecewise-constant schedules of a quantity over time (set-points, desired force, m/mu)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit

from bionic_reflex._validation import as_float_tuple


@dataclass(frozen=True)
class Schedule:
    """A quantity that holds ``values[i]`` from ``times_s[i]`` until ``times_s[i + 1]``.

    Parameters
    ----------
    times_s : tuple of float
        Switching times (s), strictly increasing, the first one 0.
    values : tuple of float
        Value held from each switching time on, in the unit of the quantity scheduled.
    name : str
        What is scheduled, for error messages (for example ``"command.force_n"``).
    """

    times_s: tuple[float, ...]
    values: tuple[float, ...]
    name: str = "schedule"

    def __post_init__(self) -> None:
        times = as_float_tuple(f"{self.name} times", self.times_s)
        values = as_float_tuple(f"{self.name} values", self.values)
        if len(times) == 0:
            raise ValueError(f"{self.name}: a schedule needs at least one entry, got none")
        if len(times) != len(values):
            raise ValueError(f"{self.name}: {len(times)} switching times but {len(values)} values")
        if times[0] != 0.0:
            raise ValueError(f"{self.name}: the first switching time must be 0 s, got {times[0]}")
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ValueError(f"{self.name}: switching times must increase strictly, got {times}")
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "values", values)

    @classmethod
    def constant(cls, value: float, name: str = "schedule") -> Schedule:
        """A schedule that holds ``value`` for all time."""
        return cls((0.0,), (float(value),), name)

    def __call__(self, t_s: float | np.ndarray) -> float | np.ndarray:
        """Value at time(s) ``t_s`` (s)."""
        idx = np.searchsorted(np.asarray(self.times_s), t_s, side="right") - 1
        return np.asarray(self.values)[np.maximum(idx, 0)]

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) as float64 arrays for compiled code."""
        return np.array(self.times_s, dtype=float), np.array(self.values, dtype=float)

    @property
    def step_times_s(self) -> tuple[float, ...]:
        """Times (s) at which the value changes."""
        return tuple(
            t
            for t, a, b in zip(self.times_s[1:], self.values, self.values[1:], strict=False)
            if a != b
        )


@njit(cache=True, inline="always")
def schedule_value(
    times: npt.NDArray[np.float64], values: npt.NDArray[np.float64], t: float
) -> float:
    """Value of a piecewise-constant schedule at time ``t`` (compiled)."""
    k = 0
    for i in range(times.shape[0]):
        if t >= times[i]:
            k = i
    value: float = values[k]
    return value

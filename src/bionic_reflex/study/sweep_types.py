"""A sweep spec as data: :class:`SweepSpec`, its random axes and its runs.

:mod:`~bionic_reflex.study.sweep_spec` reads specs; :mod:`~bionic_reflex.study.grid` expands them.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

DEFAULT_MAX_RUNS = 10_000
# No sweep, even confirmed with --yes, has more runs: its records would not fit in memory. The
# count is computed from the spec before any axis is allocated.
MAX_RUNS_CEILING = 1_000_000
DEFAULT_REPLICATE_KEY = "sensors.seed"
DISTRIBUTIONS = ("uniform", "normal", "loguniform")
GRID_FORMS = ("linspace", "logspace")
_INDEXED = re.compile(r"^([a-z_]+)\.([a-z0-9_]+)(?:\[(\d+)\])?$")
_SCALE_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
SCALE_PREFIX = "scale."
_TOP_KEYS = frozenset(
    "base conditions seed backend max_runs batch_runs set scale grid random replicates".split()
)


@dataclass(frozen=True)
class RandomAxis:
    """One random axis: ``distribution`` in :data:`DISTRIBUTIONS` with its two parameters.

    ``uniform`` and ``loguniform``: ``(low, high)`` with ``low < high`` (``low > 0`` for
    log-uniform); ``normal``: ``(mean, standard deviation > 0)``.
    """

    key: str
    distribution: str
    parameters: tuple[float, float]


@dataclass(frozen=True)
class SweepSpec:
    """A sweep, as read from its TOML file; :func:`expand` lists its runs.

    Attributes
    ----------
    base : str
        A registered scenario name, or the path of a scenario config (TOML).
    conditions : str or None
        A conditions preset applied to the base (``bionic_reflex.scenario.presets``).
    overrides : dict
        Fixed ``section.key`` overrides applied to every run (the spec's ``[set]`` table).
    grid : tuple of (key, values)
        Grid axes in spec order; the run order varies the last axis fastest.
    random : tuple of RandomAxis
        Random axes, drawn jointly ``n_samples`` times from ``numpy.random.default_rng(seed)``.
    replicates, replicate_key, first_replicate_seed
        Replicate ``r`` sets ``replicate_key`` to ``first_replicate_seed + r``.
    scales : tuple of (name, keys)
        Derived factors (the spec's ``[scale]`` table): an axis on ``scale.NAME`` sets every
        key of ``NAME`` to its base value (after the preset and ``[set]``) times the axis
        value, element by element for a list key. Dimensionless.
    backend : {"builtin", "mujoco"}
    max_runs : int
        Larger sweeps need an explicit confirmation (``--yes``).
    batch_runs : int or None
        Runs per task; by default chosen so that a task lasts about a second.
    text : str
        The spec's TOML source, stored with the results.
    """

    base: str
    conditions: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    grid: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    random: tuple[RandomAxis, ...] = ()
    n_samples: int = 1
    seed: int = 0
    replicates: int = 1
    replicate_key: str = DEFAULT_REPLICATE_KEY
    first_replicate_seed: int = 0
    backend: str = "builtin"
    max_runs: int = DEFAULT_MAX_RUNS
    batch_runs: int | None = None
    scales: tuple[tuple[str, tuple[str, ...]], ...] = ()
    text: str = ""

    @property
    def axis_keys(self) -> tuple[str, ...]:
        """The swept keys: grid axes, then random axes (the table's leading columns)."""
        return tuple(k for k, _ in self.grid) + tuple(a.key for a in self.random)

    @property
    def n_runs(self) -> int:
        """Number of runs: grid points x samples x replicates."""
        points = math.prod(len(v) for _, v in self.grid)
        return points * (self.n_samples if self.random else 1) * self.replicates


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its index, swept values, replicate and the overrides to apply."""

    run_id: int
    values: dict[str, Any]
    replicate: int
    overrides: dict[str, Any]


__all__ = [
    "DEFAULT_MAX_RUNS",
    "DEFAULT_REPLICATE_KEY",
    "DISTRIBUTIONS",
    "GRID_FORMS",
    "MAX_RUNS_CEILING",
    "SCALE_PREFIX",
    "RandomAxis",
    "SweepRun",
    "SweepSpec",
]

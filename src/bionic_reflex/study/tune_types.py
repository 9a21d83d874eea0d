"""A tuning spec as data: :class:`TuneSpec`, its parameters and criteria, the named quantities.

:mod:`~bionic_reflex.study.tune_spec` reads and checks specs; :mod:`~bionic_reflex.study.tune`
runs them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from bionic_reflex.study.sweep_types import SweepSpec

SAMPLERS = ("tpe", "cmaes", "random")
DIRECTIONS = ("minimize", "maximize")
DEFAULT_TRIALS = 50
DEFAULT_MAX_RUNS = 100_000
CRUSH_LIMIT = "crush_limit"
_STATISTIC = re.compile(r"^(mean|median|max|min|p(\d{1,2}(?:\.\d+)?))$")
_TUNE_KEYS = frozenset("params objective constraints n_trials sampler max_runs".split())

# Named quantities: name -> the flattened-metric patterns it pools. Each run gives one value
# per matching key (one per load step, say); a trial pools them over its runs.
QUANTITIES: dict[str, tuple[str, ...]] = {
    "slip_per_event_m": (r"reflex\.load_steps\.\d+\.slip_distance_m",),
    "arrest_time_s": (r"reflex\.load_steps\.\d+\.slip_arrest_time_s",),
    "peak_slip_velocity_m_s": (r"reflex\.load_steps\.\d+\.peak_slip_velocity_m_s",),
    "peak_force_n": (r"grasp\.peak_contact_force_n",),
    "grip_overshoot_pct": (
        r"acquisition\.grip_overshoot_pct",
        r"force\.force_steps\.\d+\.overshoot_pct",
    ),
    "force_over_holding": (r"reflex\.load_steps\.\d+\.peak_force_over_holding",),
    "force_settling_s": (r"force\.force_steps\.\d+\.settling_time_2pct_s",),
    # A pinch's: each contact's slip (two values a run), and the squeeze at the end.
    "contact_slip_m": (r"pinch\.(finger|thumb)_slip_m",),
    "internal_force_n": (r"pinch\.internal_force_final_n",),
}
# Fractions of the trial's runs with a given status (one 0/1 value per run).
FRACTIONS = {
    "held_fraction": "held",
    "creeping_fraction": "creeping",
    "slid_fraction": "slid",
    "crushed_fraction": "crushed",
    "dropped_fraction": "dropped",
}


@dataclass(frozen=True)
class Parameter:
    """One tuned key: its range, log or linear, float or integer."""

    key: str
    low: float
    high: float
    log: bool = False
    integer: bool = False


@dataclass(frozen=True)
class Criterion:
    """A statistic of a quantity over a trial's runs, with its bounds (a constraint) or goal.

    ``minimum`` and ``maximum`` bound it (constraints); ``direction`` and ``target`` make it an
    objective.
    """

    metric: str
    statistic: str = "mean"
    minimum: float | None = None
    maximum: float | None = None
    direction: str = "minimize"
    target: float | None = None

    @property
    def label(self) -> str:
        """``statistic(metric)``, e.g. ``p95(slip_per_event_m)``; a fraction's mean by its name."""
        if self.metric in FRACTIONS and self.statistic == "mean":
            return self.metric
        return f"{self.statistic}({self.metric})"


@dataclass(frozen=True)
class TuneSpec:
    """A tuning study, as read from its TOML file.

    Attributes
    ----------
    sweep : SweepSpec
        The runs every trial is scored on (its ``overrides`` get the trial's parameters).
    params : tuple of Parameter
    objective : Criterion
    constraints : tuple of Criterion
    n_trials : int
        The budget: completed trials the study ends with (a rerun resumes up to it).
    sampler : {"tpe", "cmaes", "random"}
    max_runs : int
        Bound on ``n_trials`` x runs per trial; a larger study needs confirmation.
    text : str
        The spec's TOML source.
    """

    sweep: SweepSpec
    params: tuple[Parameter, ...]
    objective: Criterion
    constraints: tuple[Criterion, ...] = ()
    n_trials: int = DEFAULT_TRIALS
    sampler: str = "tpe"
    max_runs: int = DEFAULT_MAX_RUNS
    text: str = ""

    @property
    def runs_per_trial(self) -> int:
        """Runs of one trial: the sweep's grid points x samples x replicates."""
        return self.sweep.n_runs


__all__ = [
    "CRUSH_LIMIT",
    "DEFAULT_MAX_RUNS",
    "DEFAULT_TRIALS",
    "DIRECTIONS",
    "FRACTIONS",
    "QUANTITIES",
    "SAMPLERS",
    "Criterion",
    "Parameter",
    "TuneSpec",
]

"""A trial's score: its runs' metrics reduced to the objective and the constraint values.

The quantities a spec names (:data:`~.tune_spec.QUANTITIES`, :data:`~.tune_spec.FRACTIONS`) are
pooled over a trial's runs and reduced by a statistic (mean, median, max, min or a percentile).
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from bionic_reflex.study.tune_outputs import TRADE_OFF
from bionic_reflex.study.tune_spec import FRACTIONS, QUANTITIES, Criterion, TuneSpec


def statistic(values: np.ndarray, name: str) -> float:
    """``mean``, ``median``, ``max``, ``min`` or ``pNN`` of the finite values (NaN if none)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return math.nan
    if name == "mean":
        return float(np.mean(finite))
    if name == "median":
        return float(np.median(finite))
    if name == "max":
        return float(np.max(finite))
    if name == "min":
        return float(np.min(finite))
    return float(np.percentile(finite, float(name[1:])))


def pooled(records: list[dict[str, Any]], metric: str) -> np.ndarray:
    """The values of a quantity over a trial's runs (one per run and matching metric key)."""
    if metric in FRACTIONS:
        return np.array([float(r["status"] == FRACTIONS[metric]) for r in records])
    patterns = [re.compile(p) for p in QUANTITIES.get(metric, (re.escape(metric),))]
    values = [
        float(v)
        for r in records
        for k, v in r.items()
        if k.startswith("metrics.")
        and any(p.fullmatch(k[8:]) for p in patterns)
        and isinstance(v, (int, float))
        and not isinstance(v, bool)
    ]
    return np.array(values, dtype=float)


def criterion_value(records: list[dict[str, Any]], c: Criterion) -> float:
    """The statistic of a criterion's quantity over the records (NaN if it has no values)."""
    return statistic(pooled(records, c.metric), c.statistic)


def trial_scores(
    records: list[dict[str, Any]], spec: TuneSpec, constraints: tuple[Criterion, ...]
) -> tuple[float, dict[str, float], list[float]]:
    """``(objective, attributes, constraint values)`` of a trial's run records.

    The objective is the statistic of the objective's quantity (or its distance to the target);
    a constraint value is ``min - value`` or ``value - max`` (Optuna's convention: feasible when
    ``<= 0``), the larger of the two for a range, and ``+inf`` when the quantity has no value.
    The attributes hold every criterion's value and the trade-off quantities' maxima.
    """
    objective = criterion_value(records, spec.objective)
    attrs = {spec.objective.label: objective}
    if spec.objective.target is not None and math.isfinite(objective):
        objective = abs(objective - spec.objective.target)
    values: list[float] = []
    for c in constraints:
        v = criterion_value(records, c)
        attrs[c.label] = v
        slack = []
        if c.minimum is not None:
            slack.append(c.minimum - v)
        if c.maximum is not None:
            slack.append(v - c.maximum)
        values.append(max(slack) if math.isfinite(v) else math.inf)
    for name in TRADE_OFF:
        attrs[f"max({name})"] = statistic(pooled(records, name), "max")
    for name in FRACTIONS:
        attrs.setdefault(name, statistic(pooled(records, name), "mean"))
    return objective, attrs, values

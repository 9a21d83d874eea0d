"""What a tuning study will do and why its trials fail: the base trial, constraint verdicts, plan.

* :func:`base_values`: the tuned keys' values in the spec's own config (the base with its fixed
  ``[set]`` overrides), clipped to their ranges, so that the study's first trial scores the
  config the user starts from (:func:`bionic_reflex.study.tune.run_tune` enqueues it);
* :func:`failed_constraints`: for a trial, which constraints failed and by how much, in words;
* :func:`describe`: the lines of ``tune --dry-run`` (trials, search space, objective,
  constraints, the first trial, an estimate of the time), computed without running anything.
"""

from __future__ import annotations

import math
import re
import time
from collections import Counter
from typing import Any

from bionic_reflex.study.grid import _with, base_config, expand, run_config
from bionic_reflex.study.sweep import _duration, estimate_run_s, run_batch, simulate_builtin
from bionic_reflex.study.tune_spec import (
    Criterion,
    Parameter,
    TuneSpec,
    resolved_constraints,
    trial_sweep,
)

BASE_TRIAL = "base_config"  # user attribute of the trial that scores the spec's own config
FAILED = "failed_constraints"  # user attribute: the constraints a trial failed, in words
_INDEXED = re.compile(r"^(?P<key>[^\[\]]+)\[(?P<index>\d+)\]$")


def _config_value(config: Any, key: str) -> Any:
    """The value of dotted ``section.key`` (or ``section.key[i]``) in a config."""
    match = _INDEXED.match(key)
    dotted, index = (match["key"], int(match["index"])) if match else (key, None)
    section, _, name = dotted.partition(".")
    value = getattr(getattr(config, section), name)
    return value[index] if index is not None else value


def base_values(spec: TuneSpec) -> tuple[dict[str, Any], list[str]]:
    """The tuned keys' values in the spec's own config, clipped to the ranges, and notes.

    Returns
    -------
    values : dict
        ``{key: value}`` for every tuned key (integers for integer keys).
    notes : list of str
        One line per key whose own value lies outside its range (and was clipped to it).
    """
    own = _with(base_config(spec.sweep), spec.sweep.overrides)
    values: dict[str, Any] = {}
    notes: list[str] = []
    for p in spec.params:
        raw = float(_config_value(own, p.key))
        clipped = min(max(raw, p.low), p.high)
        values[p.key] = round(clipped) if p.integer else clipped
        if clipped != raw:
            notes.append(
                f"{p.key} = {raw:.6g} in the spec's config is outside [{p.low:.6g}, "
                f"{p.high:.6g}]: the first trial uses {values[p.key]:.6g}"
            )
    return values, notes


def _bounds(c: Criterion) -> str:
    parts = []
    if c.minimum is not None:
        parts.append(f">= {c.minimum:.4g}")
    if c.maximum is not None:
        parts.append(f"<= {c.maximum:.4g}")
    return " and ".join(parts)


def failed_constraints(
    constraints: tuple[Criterion, ...], attrs: dict[str, float], values: list[float]
) -> list[str]:
    """``"held_fraction = 0.5, needs >= 1"`` for every constraint a trial failed.

    ``attrs`` and ``values`` are those of :func:`~bionic_reflex.study.tune.trial_scores`: the
    criteria's values by label, and the constraint values (feasible when ``<= 0``).
    """
    out = []
    for c, v in zip(constraints, values, strict=True):
        if v <= 0.0:
            continue
        measured = attrs.get(c.label, math.nan)
        if measured is None or not math.isfinite(measured):
            out.append(f"{c.label} has no value (no run measured {c.metric}), needs {_bounds(c)}")
        else:
            out.append(f"{c.label} = {measured:.4g}, needs {_bounds(c)}")
    return out


def failure_summary(trials: list[Any]) -> list[str]:
    """Lines on why no trial was feasible: each failed constraint and how many trials it failed."""
    counts: Counter[str] = Counter()
    for t in trials:
        for reason in t.user_attrs.get(FAILED, []) or []:
            counts[reason.split(" = ")[0].split(" has no value")[0]] += 1
    return [f"{label} failed in {n} of {len(trials)} trials" for label, n in counts.most_common()]


def _parameter(p: Parameter, base: Any) -> str:
    scale = "log" if p.log else "linear"
    kind = ", integer" if p.integer else ""
    return f"  {p.key}: {p.low:.6g} .. {p.high:.6g} ({scale}{kind}); the spec's config: {base:.6g}"


def _timed_run_s(spec: TuneSpec) -> float | None:
    """Wall time (s) of the first trial's first run, timed here; None where it would mislead.

    Only on the built-in backend with its kernels compiled and cached: a first compilation
    would be timed instead of the run (and a MuJoCo run can take a minute).
    """
    from bionic_reflex._numba_cache import uncached_kernels
    from bionic_reflex.sim import simulate  # noqa: F401 (its kernels, for the cache check)

    if spec.sweep.backend != "builtin" or uncached_kernels():
        return None
    sweep = trial_sweep(spec, base_values(spec)[0])
    runs = expand(sweep, confirm_large=True, validate=False)
    rep_key = sweep.replicate_key if sweep.replicates > 1 else None
    start = time.perf_counter()
    run_batch(base_config(sweep), runs[:1], simulate_builtin, rep_key)
    return time.perf_counter() - start


def describe(spec: TuneSpec, n_workers: int | None = None, timed: bool = False) -> list[str]:
    """The lines of ``tune --dry-run``: what the study would run, and about how long it takes.

    The time comes from one run of the first trial timed here (``timed``, on the built-in
    backend once its kernels are cached), else from the spec (the runs' simulated steps at the
    backend's cost per step, :func:`~bionic_reflex.study.sweep.estimate_run_s`). Nothing is
    written.
    """
    from bionic_reflex.study.executors import LocalExecutor

    values, notes = base_values(spec)
    sweep = trial_sweep(spec, values)
    runs = expand(sweep, confirm_large=True, validate=False)
    base = base_config(sweep)
    estimates = [estimate_run_s(run_config(base, r), sweep.backend) for r in runs]
    measured = _timed_run_s(spec) if timed else None
    if measured is not None:  # scaled to each run's length by the spec's estimates
        per_trial = measured * sum(estimates) / estimates[0]
        source = "one run timed now"
    else:
        per_trial = sum(estimates)
        source = "estimated from the spec"
    workers = n_workers or LocalExecutor().n_workers
    total = per_trial * spec.n_trials
    lines = [
        f"{spec.n_trials} trials x {spec.runs_per_trial} runs = "
        f"{spec.n_trials * spec.runs_per_trial} runs ({spec.sampler} sampler, seed "
        f"{spec.sweep.seed}, {spec.sweep.backend} backend)",
        "search space:",
    ]
    lines += [_parameter(p, values[p.key]) for p in spec.params]
    target = f", target {spec.objective.target:.4g}" if spec.objective.target is not None else ""
    lines.append(f"objective: {spec.objective.direction} {spec.objective.label}{target}")
    constraints = resolved_constraints(spec)
    if constraints:
        lines.append("constraints (a trial is feasible when all hold):")
        for raw, c in zip(spec.constraints, constraints, strict=True):
            crush = (
                " (the crush limit)" if raw.maximum is not None and math.isinf(raw.maximum) else ""
            )
            lines.append(f"  {c.label} {_bounds(c)}{crush}")
    else:
        lines.append("constraints: none")
    lines.append("first trial: the spec's own config (the values above)")
    lines += [f"  note: {n}" for n in notes]
    lines.append(
        f"estimated time: about {_duration(total / workers)} on {workers} worker(s) "
        f"({_duration(per_trial)} of {spec.sweep.backend} runs a trial, {source}); nothing "
        "written"
    )
    return lines


__all__ = [
    "BASE_TRIAL",
    "FAILED",
    "base_values",
    "describe",
    "failed_constraints",
    "failure_summary",
]

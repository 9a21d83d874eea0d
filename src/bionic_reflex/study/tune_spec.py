"""Tuning specifications: a sweep's scenario set, the parameters to tune, an objective, constraints.

A :class:`TuneSpec` is read from TOML (:func:`load_tune_spec`, :func:`parse_tune_spec`). Its
``base``, ``conditions``, ``seed``, ``backend``, ``[set]``, ``[grid]``, ``[random]`` and
``[replicates]`` entries are those of a sweep spec (:mod:`bionic_reflex.study.sweep_spec`): they
describe the set of runs every trial is scored on (the same runs in every trial, common random
numbers). The tuning entries:

* ``[params]``: ``"section.key" = {low = a, high = b, log = true}`` for every key tuned (any
  numeric dotted config key, or ``section.key[i]``; ``int = true`` for an integer key);
* ``[objective]``: ``metric`` (a quantity of :data:`QUANTITIES` or a flattened metric key),
  ``statistic`` over the trial's runs (``mean``, ``median``, ``max``, ``min`` or ``pNN``),
  ``direction`` and an optional ``target`` (then ``|statistic - target|`` is minimised);
* ``[[constraints]]``: ``metric``, ``statistic`` and ``min`` and/or ``max`` (a number, or
  ``"crush_limit"``: the base's ``object.crush_limit_n``);
* ``n_trials``, ``sampler`` (``tpe``, ``cmaes``, ``random``), ``max_runs`` (the whole study).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

import tomli_w

from bionic_reflex._validation import toml_loads
from bionic_reflex.scenario.config import MAX_CONFIG_BYTES, ConfigError, read_text_file
from bionic_reflex.scenario.kinds import AnyConfig, any_to_toml, build_any, is_pinch
from bionic_reflex.scenario.pinch_config import PinchConfig
from bionic_reflex.study.grid import _key_type, _with, base_config, expand
from bionic_reflex.study.sweep_spec import parse_spec, resolve_base
from bionic_reflex.study.sweep_types import SweepSpec
from bionic_reflex.study.tune_types import (
    _STATISTIC,
    _TUNE_KEYS,
    CRUSH_LIMIT,
    DEFAULT_MAX_RUNS,
    DEFAULT_TRIALS,
    DIRECTIONS,
    FRACTIONS,
    QUANTITIES,
    SAMPLERS,
    Criterion,
    Parameter,
    TuneSpec,
)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def _flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{where} must be true or false, got {value!r}")
    return value


def _parameter(key: str, raw: Any) -> Parameter:
    where = f"params {key!r}"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} must be a table {{low = a, high = b, log = false}}")
    unknown = sorted(set(raw) - {"low", "high", "log", "int"})
    if unknown:
        raise ConfigError(f"{where}: unknown entry {unknown[0]!r} (low, high, log, int)")
    if "low" not in raw or "high" not in raw:
        raise ConfigError(f"{where} needs low and high")
    low, high = _number(raw["low"], f"{where} low"), _number(raw["high"], f"{where} high")
    log = _flag(raw.get("log", False), f"{where} log")
    integer = _flag(raw.get("int", False), f"{where} int")
    if not low < high:
        raise ConfigError(f"{where}: empty range, low must be < high, got [{low!r}, {high!r}]")
    if log and not low > 0.0:
        raise ConfigError(f"{where}: a log range needs low > 0, got {low!r}")
    if integer and (low != round(low) or high != round(high)):
        raise ConfigError(f"{where}: an integer range needs whole bounds, got [{low!r}, {high!r}]")
    return Parameter(key, low, high, log, integer)


def _criterion(raw: Any, where: str, objective: bool) -> Criterion:
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} must be a table, got {raw!r}")
    allowed = {"metric", "statistic"} | ({"direction", "target"} if objective else {"min", "max"})
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown entry {unknown[0]!r} ({', '.join(sorted(allowed))})")
    metric = raw.get("metric")
    if not isinstance(metric, str) or not metric:
        raise ConfigError(f"{where}: metric must be a quantity name or a metric key")
    if (
        metric not in QUANTITIES
        and metric not in FRACTIONS
        and not re.fullmatch(r"[a-z_]+(\.[a-z0-9_]+)+", metric)
    ):
        raise ConfigError(
            f"{where}: unknown metric {metric!r} (known: "
            f"{', '.join([*QUANTITIES, *FRACTIONS])}, or a flattened metric key such as "
            "reflex.load_steps.0.slip_distance_m)"
        )
    statistic = raw.get("statistic", "mean")
    if not isinstance(statistic, str) or not _STATISTIC.fullmatch(statistic):
        raise ConfigError(
            f"{where}: statistic must be mean, median, max, min or pNN (e.g. p95), "
            f"got {statistic!r}"
        )
    if objective:
        direction = raw.get("direction", "minimize")
        if direction not in DIRECTIONS:
            raise ConfigError(f"{where}: direction must be minimize or maximize, got {direction!r}")
        target = raw.get("target")
        if target is not None:
            target = _number(target, f"{where} target")
            direction = "minimize"
        return Criterion(metric, statistic, direction=direction, target=target)
    bounds: dict[str, float | None] = {}
    for name in ("min", "max"):
        value = raw.get(name)
        if value is None or (name == "max" and value == CRUSH_LIMIT):
            bounds[name] = math.inf if value == CRUSH_LIMIT else None
            continue
        bounds[name] = _number(value, f"{where} {name}")
    if bounds["min"] is None and bounds["max"] is None:
        raise ConfigError(f"{where} needs min or max")
    return Criterion(metric, statistic, minimum=bounds["min"], maximum=bounds["max"])


def parse_tune_spec(text: str, source: str = "tune spec") -> TuneSpec:
    """Read a tuning spec from TOML text; ConfigError names the bad entry."""
    try:
        data = toml_loads(text, source, ConfigError)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source} is not valid TOML: {exc}") from None
    sweep_part = {k: v for k, v in data.items() if k not in _TUNE_KEYS}
    sweep = parse_spec(tomli_w.dumps(sweep_part), source)
    params_raw = data.get("params")
    if not isinstance(params_raw, dict) or not params_raw:
        raise ConfigError(f"{source}: [params] must name at least one key to tune")
    params = tuple(_parameter(k, v) for k, v in params_raw.items())
    swept = set(sweep.axis_keys) | ({sweep.replicate_key} if sweep.replicates > 1 else set())
    clash = sorted(swept & {p.key for p in params})
    if clash:
        raise ConfigError(f"{source}: {clash[0]!r} is both tuned and swept")
    if "objective" not in data:
        raise ConfigError(f"{source}: [objective] is missing")
    objective = _criterion(data["objective"], "[objective]", objective=True)
    raw_constraints = data.get("constraints", [])
    if not isinstance(raw_constraints, list):
        raise ConfigError(f"{source}: constraints must be an array of tables [[constraints]]")
    constraints = tuple(
        _criterion(c, f"constraint {i + 1}", objective=False) for i, c in enumerate(raw_constraints)
    )
    n_trials = data.get("n_trials", DEFAULT_TRIALS)
    if isinstance(n_trials, bool) or not isinstance(n_trials, int) or n_trials < 1:
        raise ConfigError(f"n_trials must be an integer >= 1, got {n_trials!r}")
    sampler = data.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise ConfigError(f"sampler must be one of {', '.join(SAMPLERS)}, got {sampler!r}")
    max_runs = data.get("max_runs", DEFAULT_MAX_RUNS)
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise ConfigError(f"max_runs must be an integer >= 1, got {max_runs!r}")
    sweep = replace(sweep, max_runs=max(sweep.n_runs, 1))
    return TuneSpec(sweep, params, objective, constraints, n_trials, sampler, max_runs, text)


def load_tune_spec(path: str | Path) -> TuneSpec:
    """Read a tuning spec file; a relative config path in ``base`` is relative to the file."""
    p = Path(path)
    try:  # regular files of at most 1 MB only: a FIFO or a device would hang or fill memory
        text = read_text_file(p, MAX_CONFIG_BYTES, "tune spec").decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"tune spec {str(p)!r} is not UTF-8 text") from None
    spec = parse_tune_spec(text, f"tune spec {str(p)!r}")
    return replace(spec, sweep=replace(spec.sweep, base=resolve_base(spec.sweep.base, p)))


def with_trials(spec: TuneSpec, n_trials: int) -> TuneSpec:
    """The spec with another budget (``--trials N``)."""
    if isinstance(n_trials, bool) or not isinstance(n_trials, int) or n_trials < 1:
        raise ConfigError(f"--trials must be an integer >= 1, got {n_trials!r}")
    return replace(spec, n_trials=n_trials)


def trial_sweep(spec: TuneSpec, values: dict[str, Any]) -> SweepSpec:
    """The sweep of one trial: the spec's runs with the trial's parameter values set."""
    return replace(spec.sweep, overrides={**spec.sweep.overrides, **values})


def crush_limit_n(spec: TuneSpec) -> float:
    """The base's ``object.crush_limit_n`` (N; 0 if it states none, as a pinch does)."""
    base = base_config(spec.sweep)
    return 0.0 if isinstance(base, PinchConfig) else float(base.object.crush_limit_n)


def resolved_constraints(spec: TuneSpec) -> tuple[Criterion, ...]:
    """The constraints with ``max = "crush_limit"`` replaced by the base's crush limit."""
    limit = crush_limit_n(spec)
    out = []
    for c in spec.constraints:
        if c.maximum is not None and math.isinf(c.maximum):
            if limit <= 0.0:
                raise ConfigError(
                    f"constraint on {c.label}: max = 'crush_limit' but the base states no "
                    "object.crush_limit_n"
                )
            c = replace(c, maximum=limit)
        out.append(c)
    return tuple(out)


def holding_force_check(spec: TuneSpec) -> None:
    """ConfigError if holding some run's heaviest load needs more than its crush limit.

    The least force that holds is ``m g`` with ``m = m'/mu`` the largest load of the run's
    ``object.mass_over_mu_kg``; no gains can hold that object without crushing it when
    ``m g`` exceeds ``object.crush_limit_n``.
    """
    if is_pinch(base_config(spec.sweep)):
        return  # a pinch states no crush limit
    for run in expand(spec.sweep, confirm_large=True, validate=False):
        config = _with(base_config(spec.sweep), run.overrides)
        obj = config.object
        if not obj.can_slip or obj.crush_limit_n <= 0.0:
            continue
        need = max(obj.mass_over_mu_kg) * obj.gravity_m_s2
        if need > obj.crush_limit_n:
            raise ConfigError(
                f"infeasible: holding the heaviest load needs m g / mu = {need:.4g} N, above the "
                f"crush limit {obj.crush_limit_n:.4g} N, so no gains can hold it without "
                "crushing it"
            )


def validate(spec: TuneSpec, confirm_large: bool = False) -> AnyConfig:
    """Check everything that can be checked before a trial runs; return the base config.

    Every tuned key must be a numeric key of the config, and the configs at both ends of every
    range (all lows, all highs) must build; the budget must fit ``max_runs``; holding must be
    possible below the crush limit.
    """
    base = base_config(spec.sweep)
    for p in spec.params:
        tp = _key_type(base, p.key)
        if tp is None:
            _with(base, {p.key: p.low})  # raises naming the section's known keys
            raise ConfigError(f"params: unknown key {p.key!r}")
        if tp not in (int, float):
            raise ConfigError(f"params {p.key!r} is not a numeric key, so it cannot be tuned")
        if (tp is int) != p.integer:
            need = "an integer key: add int = true" if tp is int else "a float key: drop int"
            raise ConfigError(f"params {p.key!r} is {need}")
    for end in ("low", "high"):
        values = {p.key: _value(p, getattr(p, end)) for p in spec.params}
        try:
            build_any(_with(base, trial_sweep(spec, values).overrides))
        except ConfigError as exc:
            raise ConfigError(f"params at their {end} ends: {exc}") from None
    total = spec.n_trials * spec.runs_per_trial
    if total > spec.max_runs and not confirm_large:
        raise ConfigError(
            f"infeasible budget: {spec.n_trials} trials x {spec.runs_per_trial} runs = {total} "
            f"runs, more than max_runs = {spec.max_runs}; lower n_trials (--trials), raise "
            "max_runs or pass --yes"
        )
    runs = expand(spec.sweep, confirm_large=True)
    holding_force_check(spec)
    resolved_constraints(spec)
    check_metrics(spec, _with(base, runs[0].overrides))
    return base


def check_metrics(spec: TuneSpec, config: AnyConfig) -> None:
    """ConfigError unless the objective and every constraint name a metric the scenario has.

    A dry run of ``config`` (the first run of the set, with the base's gains) lists the
    flattened metric keys; a quantity must match one of them, a metric key must be one. A run
    that diverges lists nothing, and nothing is checked then.
    """
    from bionic_reflex.sim.simulate import SimulationError
    from bionic_reflex.study.record import flatten_metrics
    from bionic_reflex.study.sweep import run_metrics

    try:
        keys = set(flatten_metrics(run_metrics(config, build_any(config).simulate())))
    except SimulationError:
        return
    for where, c in (("objective", spec.objective), *(("constraint", c) for c in spec.constraints)):
        if c.metric in FRACTIONS:
            continue
        patterns = [re.compile(q) for q in QUANTITIES.get(c.metric, (re.escape(c.metric),))]
        if not any(p.fullmatch(k) for p in patterns for k in keys):
            like = sorted(k for k in keys if k.split(".")[0] == c.metric.split(".")[0])[:3]
            hint = f"; it has e.g. {', '.join(like)}" if like else ""
            raise ConfigError(
                f"{where} metric {c.metric!r}: the scenario {config.name!r} has no such metric "
                f"(a section it lacks, or a load step index it does not reach){hint}"
            )


def _value(p: Parameter, x: float) -> float | int:
    return round(x) if p.integer else float(x)


def best_config_toml(spec: TuneSpec, values: dict[str, Any]) -> str:
    """The tuned config as TOML for ``run --config``: the base with the fixed and tuned values.

    The spec's swept axes (the scenario distribution) keep the base's values.
    """
    config = _with(base_config(spec.sweep), values)
    return any_to_toml(config)


EXAMPLE_SPEC = """\
# bionic-reflex tune spec: `bionic-reflex tune THIS.toml --out DIR` (rerun to resume).
# The scenario set is a sweep spec's (see `bionic-reflex sweep --example`): every trial is
# scored on the same runs. Keys are the dotted section.key names of `--set`.

base = "fragile-object-ceiling"  # a registered scenario, or a config's path (TOML); trial 0 is it
# conditions = "real-hand"    # optional conditions preset applied to the base
seed = 1                      # seeds the sampler, the random axes and the first replicate
n_trials = 40                 # the budget (--trials N overrides it)
sampler = "tpe"               # "tpe" (with constraints), "cmaes" or "random"
max_runs = 100000             # bound on n_trials x runs per trial (--yes to exceed)

[set]                         # fixed overrides, applied to every run
"simulation.control_rate_hz" = 2000.0

[random]                      # the scenario distribution: n_samples joint draws
n_samples = 4
"contact.stiffness_n_per_m" = { loguniform = [2000.0, 6000.0] }

[params]                      # what to tune: any numeric config key, its range
"reflex.slip_gain_per_s" = { low = 5.0, high = 300.0, log = true }    # b, 1/s
"reflex.adaptive_gain_per_n2_s" = { low = 50.0, high = 2000.0, log = true }  # alpha
# "reflex.safety_margin" = { low = 0.0, high = 0.3 }                  # linear
# "simulation.integration_substeps" = { low = 1, high = 4, int = true }

[objective]                   # a statistic over the trial's runs (and their load steps)
metric = "slip_per_event_m"   # or arrest_time_s, peak_force_n, grip_overshoot_pct, ...
statistic = "p95"             # mean, median, max, min or pNN
direction = "minimize"
# target = 0.005              # minimise |statistic - target| instead

[[constraints]]               # each: statistic(metric) >= min and/or <= max
metric = "dropped_fraction"   # no run drops the object (the base slides 26 mm in all: "slid";
max = 0.0                     # held_fraction >= 1 would also forbid slides past 20 mm)
[[constraints]]
metric = "peak_force_n"
statistic = "max"
max = "crush_limit"           # the base's object.crush_limit_n, or a number (N)
# [[constraints]]
# metric = "grip_overshoot_pct"
# statistic = "max"
# max = 20.0
"""


__all__ = [
    "CRUSH_LIMIT",
    "DEFAULT_MAX_RUNS",
    "DEFAULT_TRIALS",
    "DIRECTIONS",
    "EXAMPLE_SPEC",
    "FRACTIONS",
    "QUANTITIES",
    "SAMPLERS",
    "Criterion",
    "Parameter",
    "TuneSpec",
    "best_config_toml",
    "check_metrics",
    "crush_limit_n",
    "holding_force_check",
    "load_tune_spec",
    "parse_tune_spec",
    "resolved_constraints",
    "trial_sweep",
    "validate",
    "with_trials",
]

"""Expanding a sweep spec into its runs: the base config, the grid, the draws, the replicates.

:func:`expand` lists a :class:`~bionic_reflex.study.sweep_spec.SweepSpec`'s runs in a fixed
order and validates each run's config; :func:`spec_fingerprint` says what decides the results
(the spec's content with its base resolved, and the code), so a store can refuse another sweep.
"""

from __future__ import annotations

import functools
import hashlib
import math
import typing
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from bionic_reflex.control.tuning import DERIVE
from bionic_reflex.scenario.config import ConfigError, ScenarioConfig, field_types
from bionic_reflex.scenario.derive import resolved
from bionic_reflex.scenario.fields import derived_number_type
from bionic_reflex.scenario.kinds import (
    AnyBuilt,
    AnyConfig,
    any_to_toml,
    build_any,
    known_names,
    load_any,
    ranges_of,
    sections_of,
    with_preset,
)
from bionic_reflex.study.sweep_types import (
    _INDEXED,
    SCALE_PREFIX,
    SweepRun,
    SweepSpec,
)

# Validated builds kept for the run (about 15 kB each): the first runs of a large sweep only.
MAX_KEPT_BUILDS = 2048


def base_config(spec: SweepSpec) -> AnyConfig:
    """The base scenario (either kind) with the conditions preset and the fixed overrides."""
    names = known_names()
    if spec.base not in names and not (spec.base.endswith(".toml") or Path(spec.base).exists()):
        raise ConfigError(
            f"base {spec.base!r} is neither a registered scenario ({', '.join(names)}) nor "
            "a config file"
        )
    config = load_any(spec.base)
    if spec.conditions is not None:
        config = with_preset(config, spec.conditions)
    changed: AnyConfig = _with(config, spec.overrides)
    return changed


def _with(config: AnyConfig, overrides: dict[str, Any]) -> Any:
    """Apply dotted overrides, where ``section.key[i]`` replaces element ``i`` of a list.

    The result is of ``config``'s kind (typed ``Any`` so callers of either kind keep theirs).
    """
    plain: dict[str, Any] = {}
    sections = sections_of(config)
    for key, value in overrides.items():
        match = _INDEXED.fullmatch(key)
        if match is None or match.group(1) not in sections:
            raise ConfigError(
                f"unknown key {key!r}: axis keys look like section.key or section.key[i] with "
                f"section one of {', '.join(sections)}"
            )
        section, sub, index = match.groups()
        if index is None:
            plain[key] = value
            continue
        current = getattr(getattr(config, section), sub, None)
        if not isinstance(current, tuple):
            raise ConfigError(f"{section}.{sub} is not a list key, so {key!r} cannot index it")
        i = int(index)
        if i >= len(current):
            raise ConfigError(f"{key!r}: {section}.{sub} has only {len(current)} elements")
        base_list = plain.get(f"{section}.{sub}", list(current))
        base_list = list(base_list)
        base_list[i] = value
        plain[f"{section}.{sub}"] = base_list
    return config.with_overrides(plain) if plain else config


def _key_type(config: AnyConfig, key: str) -> Any:
    """The annotated type of a dotted key (the element type for an indexed key)."""
    match = _INDEXED.fullmatch(key)
    if match is None or match.group(1) not in sections_of(config):
        return None
    section, sub, index = match.groups()
    obj = getattr(config, section)
    if sub not in {f.name for f in fields(obj)}:
        return None
    cls: type = type(obj)
    tp = field_types(cls)[sub]
    if index is not None and typing.get_origin(tp) is tuple:
        return typing.get_args(tp)[0]
    return derived_number_type(tp) or tp  # a "derive" key is numeric


def _as_key_type(config: AnyConfig, key: str, value: Any) -> Any:
    """Turn a generated number into an int for an integer key (linspace of substeps)."""
    if _key_type(config, key) is int and isinstance(value, float):
        if value != round(value):
            raise ConfigError(f"axis {key!r} is an integer key but gets {value!r}")
        return round(value)
    return value


def random_draws(spec: SweepSpec) -> np.ndarray:
    """The ``(n_samples, n_random_axes)`` draws, axis by axis from one generator."""
    rng = np.random.default_rng(spec.seed)
    columns = []
    for axis in spec.random:
        a, b = axis.parameters
        if axis.distribution == "uniform":
            columns.append(rng.uniform(a, b, spec.n_samples))
        elif axis.distribution == "normal":
            columns.append(rng.normal(a, b, spec.n_samples))
        else:
            columns.append(np.exp(rng.uniform(math.log(a), math.log(b), spec.n_samples)))
    return np.column_stack(columns) if columns else np.zeros((1, 0))


def expand(
    spec: SweepSpec,
    confirm_large: bool = False,
    validate: bool = True,
    keep_built: dict[int, AnyBuilt] | None = None,
) -> list[SweepRun]:
    """The sweep's runs, in a fixed order (grid, then sample, then replicate, last fastest).

    Parameters
    ----------
    spec : SweepSpec
    confirm_large : bool
        Allow more than ``spec.max_runs`` runs.
    validate : bool
        Build every run's config, so a bad key or a non-physical value (for instance a normal
        draw that makes a stiffness negative) is a ConfigError before anything runs.
    keep_built : dict, optional
        Filled with the validated builds, by run id, of the first :data:`MAX_KEPT_BUILDS` runs,
        so that running them need not build them again.

    Raises
    ------
    ConfigError
        On an unknown key, a value the config rejects, or too many runs without confirmation.
    """
    if spec.n_runs > spec.max_runs and not confirm_large:
        raise ConfigError(
            f"the sweep has {spec.n_runs} runs, more than max_runs = {spec.max_runs}; "
            "pass --yes (confirm_large=True) or raise max_runs in the spec"
        )
    base = base_config(spec)
    check_random_ranges(spec, base)
    scaled = _scale_bases(base, spec.scales)
    for key in (*spec.axis_keys, *([spec.replicate_key] if spec.replicates > 1 else [])):
        if key.startswith(SCALE_PREFIX):
            continue
        if _key_type(base, key) is None:
            _with(base, {key: 0})  # raises naming the section's known keys
            raise ConfigError(f"unknown key {key!r}")  # pragma: no cover - _with raised
    if spec.replicates > 1 and _key_type(base, spec.replicate_key) is not int:
        raise ConfigError(f"replicates.key {spec.replicate_key!r} must be an integer key")
    grid = [[_as_key_type(base, k, v) for v in values] for k, values in spec.grid]
    draws = random_draws(spec)
    runs: list[SweepRun] = []
    for point in _product(grid):
        for sample in range(draws.shape[0]):
            values = dict(zip((k for k, _ in spec.grid), point, strict=True))
            values.update((axis.key, float(draws[sample, j])) for j, axis in enumerate(spec.random))
            for rep in range(spec.replicates):
                overrides = _scaled(values, scaled)
                if spec.replicates > 1:
                    overrides[spec.replicate_key] = spec.first_replicate_seed + rep
                runs.append(SweepRun(len(runs), values, rep, overrides))
    if validate:
        for run in runs:
            try:
                built = build_any(_with(base, run.overrides))
            except ConfigError as exc:
                raise ConfigError(f"run {run.run_id} ({_describe(run.values)}): {exc}") from None
            if keep_built is not None and len(keep_built) < MAX_KEPT_BUILDS:
                keep_built[run.run_id] = built
    return runs


def _scale_bases(
    base: AnyConfig, scales: tuple[tuple[str, tuple[str, ...]], ...]
) -> dict[str, dict[str, Any]]:
    """Factor name -> {key: base value} of the keys it scales (numbers or lists of numbers)."""
    out: dict[str, dict[str, Any]] = {}
    for name, members in scales:
        values: dict[str, Any] = {}
        for key in members:
            if _key_type(base, key) is None:
                _with(base, {key: 0})  # raises naming the section's known keys
                raise ConfigError(f"unknown key {key!r}")  # pragma: no cover - _with raised
            section, sub, index = _INDEXED.fullmatch(key).groups()  # type: ignore[union-attr]
            value = getattr(getattr(base, section), sub)
            if value == DERIVE and isinstance(base, ScenarioConfig):  # the number it derives
                value = getattr(getattr(resolved(base), section), sub)
            if index is not None:
                if not isinstance(value, tuple) or int(index) >= len(value):
                    _with(base, {key: 0})  # raises: not a list, or too short
                value = value[int(index)]
            items = value if isinstance(value, tuple) else (value,)
            if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in items):
                raise ConfigError(f"[scale] {name}: {key!r} is not a number or list of numbers")
            values[key] = value
        out[name] = values
    return out


def _scaled(values: dict[str, Any], scaled: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """A run's overrides: plain axis values, and each scale factor times its keys' bases."""
    overrides: dict[str, Any] = {}
    for key, value in values.items():
        if not key.startswith(SCALE_PREFIX):
            overrides[key] = value
            continue
        for member, base_value in scaled[key[len(SCALE_PREFIX) :]].items():
            if isinstance(base_value, tuple):
                overrides[member] = [float(v) * value for v in base_value]
            else:
                overrides[member] = _scale_number(base_value, value)
    return overrides


def _scale_number(base_value: float | int, factor: float) -> float | int:
    """``base_value * factor``; an integer key gets the product rounded to an integer."""
    product = float(base_value) * factor
    return round(product) if isinstance(base_value, int) else product


def run_config(base: AnyConfig, run: SweepRun) -> Any:
    """The config of one run: the base with the run's overrides."""
    return _with(base, run.overrides)


def _product(axes: list[list[Any]]) -> list[tuple[Any, ...]]:
    points: list[tuple[Any, ...]] = [()]
    for values in axes:
        points = [(*p, v) for p in points for v in values]
    return points


def _describe(values: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in values.items()) or "the base"


@functools.cache
def code_digest() -> str:
    """SHA-256 of the package's Python sources (paths and contents), computed once a process.

    A sweep resumed by other code would mix the chunks of two programs in one table; the digest
    in the fingerprint makes the store refuse that.
    """
    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode("utf-8") + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def spec_fingerprint(spec: SweepSpec) -> str:
    """What decides a sweep's results, as text: the spec's content, the base config and the code.

    The base enters by its content (the resolved config, as TOML), never by the path that
    named it, so a spec resumed from another directory is the same sweep; batching
    (``batch_runs``, the workers) and ``max_runs`` do not change a result and are left out.
    """
    fixed = (
        f"conditions={spec.conditions!r} set={sorted(spec.overrides.items())!r}"
        f" grid={spec.grid!r} random={spec.random!r} n_samples={spec.n_samples}"
        f" seed={spec.seed} replicates={spec.replicates} key={spec.replicate_key!r}"
        f" first={spec.first_replicate_seed} backend={spec.backend!r}"
        + (f" scale={spec.scales!r}" if spec.scales else "")
    )
    return f"{fixed}\ncode={code_digest()}\n{any_to_toml(base_config(spec))}"


def check_random_ranges(spec: SweepSpec, base: AnyConfig) -> None:
    """ConfigError unless every random axis draws finite values inside its key's range.

    Uniform and log-uniform ends, and a normal's mean, must lie in the key's physical range
    (:data:`~bionic_reflex.scenario.config.RANGES`; an indexed key by its list's range); the
    width ``high - low`` (or ``mean +- 8 std``) must be finite, so no draw overflows.
    """
    for axis in spec.random:
        a, b = axis.parameters
        where = f"random axis {axis.key!r}"
        ends = (a - 8.0 * b, a + 8.0 * b) if axis.distribution == "normal" else (a, b)
        if not all(math.isfinite(v) for v in (*ends, ends[1] - ends[0])):
            raise ConfigError(f"{where}: {axis.distribution} {[a, b]!r} spans more than a float")
        match = _INDEXED.fullmatch(axis.key)
        allowed = ranges_of(base).get(f"{match.group(1)}.{match.group(2)}") if match else None
        checked = (a,) if axis.distribution == "normal" else (a, b)
        bad = next((v for v in checked if allowed is not None and not allowed.contains(v)), None)
        if bad is not None and allowed is not None:  # a bad value implies a range
            raise ConfigError(
                f"{where}: {axis.distribution} {[a, b]!r} reaches {bad!r}, outside the key's "
                f"range {allowed.describe()}"
            )


__all__ = [
    "MAX_KEPT_BUILDS",
    "base_config",
    "check_random_ranges",
    "code_digest",
    "expand",
    "random_draws",
    "run_config",
    "spec_fingerprint",
]

"""Sweep specifications: a base scenario, grid axes, random axes and replicates, as data.

A :class:`SweepSpec` is read from TOML (:func:`load_spec`, :func:`parse_spec`) and expands
deterministically into a list of :class:`SweepRun` (:func:`expand`): the full factorial of the
grid axes, times ``n_samples`` joint draws of the random axes (the same draws at every grid
point: common random numbers), times ``n`` replicates (noise seeds). Axis keys are the dotted
``section.key`` names of ``--set``; ``section.key[i]`` sweeps element ``i`` of a list-valued key
(e.g. ``object.mass_over_mu_kg[1]``, the load after the first step). A ``[scale]`` table
names derived factors: an axis on ``scale.NAME`` multiplies the base values of every key listed
under ``NAME`` by one swept factor (e.g. all sensor-noise channels by one draw).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bionic_reflex._validation import toml_loads
from bionic_reflex.scenario.config import MAX_CONFIG_BYTES, ConfigError, read_text_file
from bionic_reflex.scenario.kinds import known_names

# The expansion lives in study/grid.py; its names stay importable from here, as before.
from bionic_reflex.study.grid import (
    MAX_KEPT_BUILDS,
    base_config,
    check_random_ranges,
    code_digest,
    expand,
    random_draws,
    run_config,
    spec_fingerprint,
)
from bionic_reflex.study.sweep_types import (
    _INDEXED,
    _SCALE_NAME,
    _TOP_KEYS,
    DEFAULT_MAX_RUNS,
    DEFAULT_REPLICATE_KEY,
    DISTRIBUTIONS,
    GRID_FORMS,
    MAX_RUNS_CEILING,
    SCALE_PREFIX,
    RandomAxis,
    SweepRun,
    SweepSpec,
)

# --- reading -------------------------------------------------------------------------------


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def _integer(value: Any, where: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{where} must be an integer >= {low}, got {value!r}")
    return value


def _grid_count(raw: Any) -> int:
    """The number of values of a grid axis, read before any of them is made."""
    if isinstance(raw, dict) and len(raw) == 1 and isinstance(next(iter(raw.values())), list):
        args = next(iter(raw.values()))
        if len(args) == 3 and isinstance(args[2], int) and not isinstance(args[2], bool):
            return max(args[2], 1)
    return max(len(raw), 1) if isinstance(raw, list) else 1


def _grid_values(key: str, raw: Any) -> tuple[Any, ...]:
    """The values of grid axis ``key``: a list, ``{linspace = [a, b, n]}`` or logspace."""
    where = f"grid axis {key!r}"
    if isinstance(raw, list):
        if not raw:
            raise ConfigError(f"{where} is empty")
        return tuple(raw)
    if not isinstance(raw, dict) or len(raw) != 1 or next(iter(raw)) not in GRID_FORMS:
        raise ConfigError(
            f"{where} must be a list of values or {{linspace = [start, stop, n]}} or "
            f"{{logspace = [start, stop, n]}}, got {raw!r}"
        )
    form, args = next(iter(raw.items()))
    if not isinstance(args, list) or len(args) != 3:
        raise ConfigError(f"{where}: {form} takes [start, stop, n], got {args!r}")
    start, stop = _number(args[0], f"{where} {form} start"), _number(args[1], f"{where} stop")
    n = _integer(args[2], f"{where} {form} n", 1)
    if form == "logspace":
        if start <= 0.0 or stop <= 0.0:
            raise ConfigError(f"{where}: logspace start and stop must be > 0, got {args!r}")
        return tuple(float(v) for v in np.geomspace(start, stop, n))
    return tuple(float(v) for v in np.linspace(start, stop, n))


def _random_axis(key: str, raw: Any) -> RandomAxis:
    where = f"random axis {key!r}"
    if not isinstance(raw, dict) or len(raw) != 1 or next(iter(raw)) not in DISTRIBUTIONS:
        raise ConfigError(
            f"{where} must be one of {{uniform = [low, high]}}, {{normal = [mean, std]}}, "
            f"{{loguniform = [low, high]}}, got {raw!r}"
        )
    dist, args = next(iter(raw.items()))
    if not isinstance(args, list) or len(args) != 2:
        raise ConfigError(f"{where}: {dist} takes two numbers, got {args!r}")
    a, b = (_number(v, f"{where} {dist} parameter") for v in args)
    if dist == "normal" and not b > 0.0:
        raise ConfigError(f"{where}: normal standard deviation must be > 0, got {b!r}")
    if dist != "normal" and not a < b:
        raise ConfigError(f"{where}: {dist} needs low < high, got [{a!r}, {b!r}]")
    if dist == "loguniform" and not a > 0.0:
        raise ConfigError(f"{where}: loguniform needs low > 0, got {a!r}")
    return RandomAxis(key, dist, (a, b))


def parse_spec(text: str, source: str = "spec") -> SweepSpec:
    """Read a sweep spec from TOML text; ConfigError names the bad entry."""
    try:
        data = toml_loads(text, source, ConfigError)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source} is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ConfigError(
            f"{source}: unknown entry {unknown[0]!r} (known: {', '.join(sorted(_TOP_KEYS))})"
        )
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{source}: base must be a scenario name or a config path, got {base!r}")
    conditions = data.get("conditions")
    if conditions is not None and not isinstance(conditions, str):
        raise ConfigError(f"conditions must be a preset name, got {conditions!r}")
    seed = _integer(data.get("seed", 0), "seed", 0)
    backend = data.get("backend", "builtin")
    if backend not in ("builtin", "mujoco"):
        raise ConfigError(f"backend must be 'builtin' or 'mujoco', got {backend!r}")
    max_runs = _integer(data.get("max_runs", DEFAULT_MAX_RUNS), "max_runs", 1)
    batch_runs = data.get("batch_runs")
    if batch_runs is not None:
        batch_runs = _integer(batch_runs, "batch_runs", 1)
    fixed = _table(data, "set")
    scales = _scales(_table(data, "scale"))
    rand = dict(_table(data, "random"))
    n_samples = _integer(rand.pop("n_samples", 1), "random.n_samples", 1)
    reps = dict(_table(data, "replicates"))
    n_reps = _integer(reps.pop("n", 1), "replicates.n", 1)
    counts = [_grid_count(v) for v in _table(data, "grid").values()]
    n_runs = math.prod(counts) * (n_samples if rand else 1) * n_reps
    if n_runs > MAX_RUNS_CEILING:
        raise ConfigError(
            f"{source}: the sweep has {n_runs} runs, more than the {MAX_RUNS_CEILING} any sweep "
            f"may have, even with --yes (max_runs = {max_runs})"
        )
    grid = tuple((k, _grid_values(k, v)) for k, v in _table(data, "grid").items())
    random_seed = _integer(rand.pop("seed", seed), "random.seed", 0)
    random = tuple(_random_axis(k, v) for k, v in rand.items())
    if not random and n_samples != 1:
        raise ConfigError("random.n_samples is set but [random] has no axis")
    rep_key = reps.pop("key", DEFAULT_REPLICATE_KEY)
    if not isinstance(rep_key, str):
        raise ConfigError(f"replicates.key must be a dotted key, got {rep_key!r}")
    first = _integer(reps.pop("first_seed", seed), "replicates.first_seed", 0)
    if reps:
        raise ConfigError(f"[replicates]: unknown entry {next(iter(reps))!r} (n, key, first_seed)")
    keys = [k for k, _ in grid] + [a.key for a in random] + ([rep_key] if n_reps > 1 else [])
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise ConfigError(f"key {repeated[0]!r} is swept by more than one axis")
    declared = {SCALE_PREFIX + name for name, _ in scales}
    for key in keys:
        if key.startswith(SCALE_PREFIX) and key not in declared:
            raise ConfigError(f"axis {key!r} names no factor of [scale]")
    for name, members in scales:
        if SCALE_PREFIX + name not in keys:
            raise ConfigError(f"[scale] factor {name!r} is not swept by any axis")
        direct = sorted(set(members) & set(keys))
        if direct:
            raise ConfigError(f"key {direct[0]!r} is both scaled by {name!r} and swept itself")
    return SweepSpec(
        base=base,
        conditions=conditions,
        overrides=fixed,
        grid=grid,
        random=random,
        n_samples=n_samples,
        seed=random_seed,
        replicates=n_reps,
        replicate_key=rep_key,
        first_replicate_seed=first,
        backend=backend,
        max_runs=max_runs,
        batch_runs=batch_runs,
        scales=scales,
        text=text,
    )


def _scales(raw: dict[str, Any]) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """The ``[scale]`` table: factor name -> non-empty list of distinct dotted keys."""
    out: list[tuple[str, tuple[str, ...]]] = []
    seen: dict[str, str] = {}
    for name, members in raw.items():
        if not _SCALE_NAME.fullmatch(name):
            raise ConfigError(f"[scale] factor name {name!r} must be lower_case_with_underscores")
        if (
            not isinstance(members, list)
            or not members
            or not all(isinstance(k, str) and _INDEXED.fullmatch(k) for k in members)
        ):
            raise ConfigError(
                f"[scale] {name} must be a non-empty list of section.key names, got {members!r}"
            )
        for key in members:
            if key in seen:
                raise ConfigError(f"key {key!r} is scaled by both {seen[key]!r} and {name!r}")
            seen[key] = name
        out.append((name, tuple(members)))
    return tuple(out)


def _table(data: dict[str, Any], name: str) -> dict[str, Any]:
    value = data.get(name, {})
    if not isinstance(value, dict):
        raise ConfigError(f"[{name}] must be a table, got {value!r}")
    return value


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep spec file; a relative config path in ``base`` is relative to the file."""
    p = Path(path)
    try:  # regular files of at most 1 MB only: a FIFO or a device would hang or fill memory
        text = read_text_file(p, MAX_CONFIG_BYTES, "sweep spec").decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"sweep spec {str(p)!r} is not UTF-8 text") from None
    spec = parse_spec(text, f"sweep spec {str(p)!r}")
    return replace(spec, base=resolve_base(spec.base, p))


def resolve_base(base: str, spec_path: Path) -> str:
    """A spec's ``base``, resolved against the spec file's directory.

    A registered name or an absolute path stays as given; a relative path becomes the absolute
    path of the file beside the spec, so it names one file from any working directory.
    """
    if base in known_names() or Path(base).is_absolute():
        return base
    candidate = Path(os.path.abspath(spec_path.parent / base))
    looks_like_path = base.endswith(".toml") or "/" in base or candidate.exists()
    return str(candidate) if looks_like_path else base


EXAMPLE_SPEC = """\
# bionic-reflex sweep spec: `bionic-reflex sweep THIS.toml --out DIR`.
# Keys are the dotted section.key names of `--set` (see `bionic-reflex show-config NAME`);
# section.key[i] sweeps element i of a list key.

base = "slip-reflex"          # a registered scenario name, or the path of a config (TOML)
# conditions = "ideal"        # optional conditions preset applied to the base
seed = 1                      # seeds the random axes and the first replicate
backend = "builtin"           # or "mujoco" (slower: suits spot checks)
max_runs = 10000              # a larger sweep needs --yes
# batch_runs = 20             # runs per task (default: about one second of work)

[set]                         # fixed overrides, applied to every run
"simulation.duration_s" = 10.0

# [scale]                     # derived factors: an axis on "scale.NAME" multiplies the base
# noise = ["sensors.contact_force_noise_rms_n", "sensors.slip_velocity_noise_rms_m_s"]
#                             # values (after conditions and [set]) of every key listed; a
#                             # list key element by element; then in [random] or [grid]:
#                             # "scale.noise" = { uniform = [0.5, 1.5] }

[grid]                        # full factorial; the last axis varies fastest
"simulation.control_rate_hz" = [2000.0, 5000.0, 10000.0]
"reflex.slip_gain_per_s" = { linspace = [10.0, 40.0, 4] }      # start, stop, count
# "contact.stiffness_n_per_m" = { logspace = [3000.0, 30000.0, 3] }

[random]                      # n_samples joint draws, the same at every grid point
n_samples = 4
"reflex.initial_estimate_kg" = { uniform = [0.045, 0.055] }    # low, high
# "contact.stiffness_n_per_m" = { loguniform = [3000.0, 30000.0] }
# "object.gravity_m_s2" = { normal = [9.81, 0.01] }             # mean, standard deviation

[replicates]                  # noise seeds per point: key = first_seed, first_seed + 1, ...
n = 1
# key = "sensors.seed"        # the default; any integer key works
"""


__all__ = [
    "DEFAULT_MAX_RUNS",
    "DEFAULT_REPLICATE_KEY",
    "DISTRIBUTIONS",
    "EXAMPLE_SPEC",
    "GRID_FORMS",
    "MAX_KEPT_BUILDS",
    "MAX_RUNS_CEILING",
    "SCALE_PREFIX",
    "RandomAxis",
    "SweepRun",
    "SweepSpec",
    "base_config",
    "check_random_ranges",
    "code_digest",
    "expand",
    "load_spec",
    "parse_spec",
    "random_draws",
    "resolve_base",
    "run_config",
    "spec_fingerprint",
]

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

import functools
import hashlib
import math
import re
import tomllib
import typing
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from bionic_reflex.scenario.build import BuiltScenario, build
from bionic_reflex.scenario.config import (
    MAX_CONFIG_BYTES,
    SECTIONS,
    ConfigError,
    ScenarioConfig,
    field_types,
    load_toml,
    read_text_file,
    to_toml,
)
from bionic_reflex.scenario.presets import preset_overrides
from bionic_reflex.scenario.registry import REGISTRY, get_scenario

DEFAULT_MAX_RUNS = 10_000
# Validated builds kept for the run (about 15 kB each): the first runs of a large sweep only.
MAX_KEPT_BUILDS = 2048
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


# --- reading -------------------------------------------------------------------------------


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def _integer(value: Any, where: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{where} must be an integer >= {low}, got {value!r}")
    return value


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
        data = tomllib.loads(text)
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
    grid = tuple((k, _grid_values(k, v)) for k, v in _table(data, "grid").items())
    rand = dict(_table(data, "random"))
    n_samples = _integer(rand.pop("n_samples", 1), "random.n_samples", 1)
    random_seed = _integer(rand.pop("seed", seed), "random.seed", 0)
    random = tuple(_random_axis(k, v) for k, v in rand.items())
    if not random and n_samples != 1:
        raise ConfigError("random.n_samples is set but [random] has no axis")
    reps = dict(_table(data, "replicates"))
    n_reps = _integer(reps.pop("n", 1), "replicates.n", 1)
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
    if spec.base not in REGISTRY and not Path(spec.base).is_absolute():
        candidate = p.parent / spec.base
        if candidate.exists():
            spec = replace(spec, base=str(candidate))
    return spec


# --- expanding -----------------------------------------------------------------------------


def base_config(spec: SweepSpec) -> ScenarioConfig:
    """The base scenario with the conditions preset and the fixed overrides applied."""
    if spec.base in REGISTRY:
        config = get_scenario(spec.base)
    elif spec.base.endswith(".toml") or Path(spec.base).exists():
        config = load_toml(spec.base, REGISTRY)
    else:
        raise ConfigError(
            f"base {spec.base!r} is neither a registered scenario ({', '.join(REGISTRY)}) nor "
            "a config file"
        )
    if spec.conditions is not None:
        try:
            config = config.with_overrides(preset_overrides(spec.conditions))
        except KeyError as exc:
            raise ConfigError(str(exc.args[0])) from None
    return _with(config, spec.overrides)


def _with(config: ScenarioConfig, overrides: dict[str, Any]) -> ScenarioConfig:
    """Apply dotted overrides, where ``section.key[i]`` replaces element ``i`` of a list."""
    plain: dict[str, Any] = {}
    for key, value in overrides.items():
        match = _INDEXED.fullmatch(key)
        if match is None or match.group(1) not in SECTIONS:
            raise ConfigError(
                f"unknown key {key!r}: axis keys look like section.key or section.key[i] with "
                f"section one of {', '.join(SECTIONS)}"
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


def _key_type(config: ScenarioConfig, key: str) -> Any:
    """The annotated type of a dotted key (the element type for an indexed key)."""
    match = _INDEXED.fullmatch(key)
    if match is None or match.group(1) not in SECTIONS:
        return None
    section, sub, index = match.groups()
    obj = getattr(config, section)
    if sub not in {f.name for f in fields(obj)}:
        return None
    tp = field_types(type(obj))[sub]
    if index is not None and typing.get_origin(tp) is tuple:
        return typing.get_args(tp)[0]
    return tp


def _as_key_type(config: ScenarioConfig, key: str, value: Any) -> Any:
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
    keep_built: dict[int, BuiltScenario] | None = None,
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
                built = build(_with(base, run.overrides))
            except ConfigError as exc:
                raise ConfigError(f"run {run.run_id} ({_describe(run.values)}): {exc}") from None
            if keep_built is not None and len(keep_built) < MAX_KEPT_BUILDS:
                keep_built[run.run_id] = built
    return runs


def _scale_bases(
    base: ScenarioConfig, scales: tuple[tuple[str, tuple[str, ...]], ...]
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


def run_config(base: ScenarioConfig, run: SweepRun) -> ScenarioConfig:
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
    """What makes two sweeps the same: the spec's fields, the base config and the code, as text."""
    fixed = (
        f"base={spec.base!r} conditions={spec.conditions!r} set={sorted(spec.overrides.items())!r}"
        f" grid={spec.grid!r} random={spec.random!r} n_samples={spec.n_samples}"
        f" seed={spec.seed} replicates={spec.replicates} key={spec.replicate_key!r}"
        f" first={spec.first_replicate_seed} backend={spec.backend!r}"
        + (f" scale={spec.scales!r}" if spec.scales else "")
    )
    return f"{fixed}\ncode={code_digest()}\n{to_toml(base_config(spec))}"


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
    "EXAMPLE_SPEC",
    "SCALE_PREFIX",
    "RandomAxis",
    "SweepRun",
    "SweepSpec",
    "base_config",
    "expand",
    "load_spec",
    "parse_spec",
    "random_draws",
    "run_config",
    "spec_fingerprint",
]

"""Run scenarios and write their files: the Python entry point behind the CLI."""

from __future__ import annotations

import errno
import functools
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bionic_reflex.analysis.metrics import scenario_metrics
from bionic_reflex.scenario.build import build, sensor_model
from bionic_reflex.scenario.config import ConfigError, ScenarioConfig, check_ranges, to_toml
from bionic_reflex.scenario.derive import number
from bionic_reflex.scenario.kinds import AnyConfig
from bionic_reflex.scenario.pinch_build import build_pinch
from bionic_reflex.scenario.pinch_config import PinchConfig
from bionic_reflex.scenario.presets import preset_names
from bionic_reflex.scenario.registry import REGISTRY, resolve
from bionic_reflex.sim.pinch_simulate import PinchResult
from bionic_reflex.sim.result import (
    OutputError,
    SimulationResult,
    check_replaceable,
    write_file_set,
    write_json,
)
from bionic_reflex.sim.simulate import simulate
from bionic_reflex.study.sweep import SweepOutcome
from bionic_reflex.study.sweep import run_sweep as study_run_sweep
from bionic_reflex.study.sweep_spec import SweepSpec, base_config, expand, run_config
from bionic_reflex.study.tune import TuneOutcome
from bionic_reflex.study.tune import run_tune as study_run_tune
from bionic_reflex.study.tune_spec import TuneSpec

BACKENDS = ("builtin", "mujoco")


@dataclass(frozen=True)
class ScenarioRun:
    """A finished run: the config used, its result and its metrics."""

    config: ScenarioConfig
    result: SimulationResult
    metrics: dict[str, Any]


def run_scenario(
    name_or_config: str | ScenarioConfig,
    backend: str = "builtin",
    *,
    progress: Callable[[float, float], None] | None = None,
    **overrides: Any,
) -> ScenarioRun:
    """Simulate a registered scenario (or a config) and measure it.

    Parameters
    ----------
    name_or_config : str or ScenarioConfig
        A registered scenario name (``bionic-reflex list``) or a full config.
    backend : {"builtin", "mujoco"}
        The built-in reduced model or the MuJoCo model of the full finger.
    progress : callable, optional
        ``progress(simulated_s, duration_s)``, called during a MuJoCo run (the built-in loop
        runs in compiled code, in well under a second once compiled, and does not call it).
    **overrides
        Section overrides, e.g. ``contact={"stiffness_n_per_m": 3000.0}``.

    Returns
    -------
    ScenarioRun
    """
    config = resolve(name_or_config, **overrides)
    built = build(config)
    check_backend(config, backend)
    if backend == "builtin":
        result = simulate(built.plant, built.controller, built.options, sensors=built.sensors)
    else:
        from bionic_reflex.backends.mujoco import simulate_mujoco

        result = simulate_mujoco(
            built.plant,
            built.controller,
            built.options,
            object_angle_rad=config.contact.object_angle_rad,
            sensors=built.sensors,
            progress=progress,
        )
    return ScenarioRun(config=config, result=result, metrics=scenario_metrics(config, result))


def simulate_config(config: ScenarioConfig, backend: str = "builtin") -> SimulationResult:
    """Simulate a config on ``backend`` (no metrics); the function a sweep's workers call."""
    built = build(config)
    if backend == "builtin":
        return simulate(built.plant, built.controller, built.options, sensors=built.sensors)
    from bionic_reflex.backends.mujoco import simulate_mujoco

    return simulate_mujoco(
        built.plant,
        built.controller,
        built.options,
        object_angle_rad=config.contact.object_angle_rad,
        sensors=built.sensors,
    )


def simulate_any(config: AnyConfig, backend: str = "builtin") -> SimulationResult | PinchResult:
    """:func:`simulate_config` of a scenario of either kind (a pinch on its own plant)."""
    if not isinstance(config, PinchConfig):
        return simulate_config(config, backend)
    built = build_pinch(config)
    if backend == "builtin":
        return built.simulate()
    from bionic_reflex.backends.mujoco_pinch_sim import simulate_pinch_mujoco

    return simulate_pinch_mujoco(built.plant, built.controller, built.options, built.sensors)


def _check_backends(base: AnyConfig, runs: list[Any], backend: str) -> None:
    """check_backend of every run (a pinch runs on either backend as it is)."""
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r} (known: {', '.join(BACKENDS)})")
    if isinstance(base, ScenarioConfig):
        for run in runs:
            check_backend(run_config(base, run), backend)


def run_sweep(spec: SweepSpec, out_dir: str | os.PathLike[str], **options: Any) -> SweepOutcome:
    """Run a sweep on the spec's backend, the built-in model or MuJoCo.

    This is :func:`bionic_reflex.study.sweep.run_sweep` with the backend's simulation;
    ``options`` are that function's (``executor``, ``confirm_large``, ``progress``).
    """
    if spec.backend != "builtin":
        runs = expand(spec, options.get("confirm_large", False), validate=False)
        _check_backends(base_config(spec), runs, spec.backend)
    simulate_fn = functools.partial(simulate_any, backend=spec.backend)
    return study_run_sweep(spec, out_dir, simulate_fn=simulate_fn, **options)


def run_tune(spec: TuneSpec, out_dir: str | os.PathLike[str], **options: Any) -> TuneOutcome:
    """Run (or resume) a tuning study on the spec's backend, the built-in model or MuJoCo.

    This is :func:`bionic_reflex.study.tune.run_tune` with the backend's simulation;
    ``options`` are that function's (``storage``, ``executor``, ``confirm_large``, ...).
    """
    if spec.sweep.backend != "builtin":
        runs = expand(spec.sweep, True, validate=False)
        _check_backends(base_config(spec.sweep), runs, spec.sweep.backend)
    simulate_fn = functools.partial(simulate_any, backend=spec.sweep.backend)
    return study_run_tune(spec, out_dir, simulate_fn=simulate_fn, **options)


def check_backend(config: ScenarioConfig, backend: str) -> None:
    """Reject a backend, or a config the backend cannot run, with a ConfigError."""
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r} (known: {', '.join(BACKENDS)})")
    if backend == "mujoco":
        from bionic_reflex.backends.mujoco_model import MAX_TIMESTEP_S

        check_ranges(config)  # the derived plant step needs a rate in range
        sim = config.simulation
        substeps = int(number(config, "simulation.integration_substeps"))
        step = 1.0 / (sim.control_rate_hz * substeps)
        if step > MAX_TIMESTEP_S:
            need = math.ceil(MAX_TIMESTEP_S**-1 / sim.control_rate_hz - 1e-9)
            raise ConfigError(
                f"simulation.integration_substeps = {substeps} gives a MuJoCo "
                f"time step of {step:.3g} s, above {MAX_TIMESTEP_S} s where the fingertip "
                f"passes through the object; use integration_substeps >= {need}"
            )


def check_file_target(path: str | os.PathLike[str], option: str) -> Path:
    """Check that a file can be written at ``path``, before any work is done.

    The target must be a new path or a regular file (never a directory, device, FIFO, socket or
    symbolic link), its name must fit the filesystem, and its directory must take a new file.

    Raises
    ------
    ConfigError
        Naming ``option`` and the path.
    """
    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    try:
        check_replaceable(target)
    except OutputError as exc:
        raise ConfigError(f"{option} {str(target)!r}: {exc.reason}") from None
    if not parent.is_dir():
        raise ConfigError(f"{option} {str(target)!r}: directory {str(parent)!r} does not exist")
    _check_name_length(target, option)
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=".tmp-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = OutputError.from_os_error(parent, exc).reason
        raise ConfigError(
            f"{option} {str(target)!r}: cannot create a file in {str(parent)!r} ({reason})"
        ) from None
    return target


def _check_name_length(target: Path, option: str) -> None:
    try:
        name_max = os.pathconf(target.parent if str(target.parent) else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    if len(os.fsencode(target.name)) > name_max:
        raise ConfigError(
            f"{option}: file name too long ({len(os.fsencode(target.name))} bytes, the "
            f"filesystem allows {name_max}): {target.name[:40]}..."
        )


def check_output_dir(out_dir: str | os.PathLike[str], option: str = "--out") -> Path:
    """Create ``out_dir`` if needed and check that files can be written there.

    Raises
    ------
    ConfigError
        Naming ``option`` (the command-line name of the directory) and the reason.
    """
    path = Path(out_dir)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".tmp-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = OutputError.from_os_error(path, exc).reason
        if exc.errno == errno.ENOENT:
            existing = next((p for p in path.absolute().parents if p.is_dir()), Path("/"))
            reason = f"{str(existing)!r} does not accept new directories or files"
        raise ConfigError(f"{option} {str(path)!r} is not a writable directory: {reason}") from None
    return path


TAG_SEPARATOR = "--"  # between a scenario's name and the tags of its file names


def result_stem(
    config: ScenarioConfig, backend: str = "builtin", conditions: str | None = None
) -> str:
    """The stem of a run's file names: the scenario's name, then a tag per way it is not default.

    ``NAME[--PRESET][--LAW-force][--LAW-reflex][--BACKEND]``, e.g. ``force-tracking--real-hand``,
    ``slip-reflex--robust-reflex``, ``slip-reflex--mujoco``, ``slip-reflex--real-hand--mujoco``:

    * ``PRESET``: the conditions preset applied (``conditions``, as ``--conditions`` gives it),
      or one whose every key the config carries; not when the registered scenario of that name
      already carries it, nor ``ideal``;
    * ``LAW-force``, ``LAW-reflex``: the contact-phase or the reflex law, when it is not the
      registered scenario's;
    * ``BACKEND``: when not ``builtin``.

    Other changes (``--set``, a config file that keeps a registered name) keep the stem, and
    such a run replaces the files of the same kind of run. A scenario not in the registry (a
    config file with its own name) gets its name and the backend only.
    """
    tags: list[str] = []
    base = REGISTRY.get(config.name)
    if base is not None:
        reference = base
        for preset in preset_names():
            applied = reference.with_conditions(preset)
            if applied == reference:  # "ideal", or the scenario carries the preset already
                continue
            if preset == conditions or config.with_conditions(preset) == config:
                tags.append(preset)
                reference = applied
        for section, role in (("impedance", "force"), ("reflex", "reflex")):
            law = getattr(config, section).law
            if law != getattr(reference, section).law:
                tags.append(f"{law}-{role}")
    if backend != "builtin":
        tags.append(backend)
    return TAG_SEPARATOR.join([config.name, *tags])


RESULT_EXTENSIONS = ("csv", "png", "json")
MEASURED_SUFFIX = "-measured.png"  # the measured-signals figure of a run with non-ideal sensors


def result_paths(out_dir: str | os.PathLike[str], stem: str) -> list[Path]:
    """The files :func:`write_outputs` writes for ``stem``: ``stem.csv``, ``.png``, ``.json``."""
    return [Path(out_dir) / f"{stem}.{ext}" for ext in RESULT_EXTENSIONS]


def result_targets(out_dir: str | os.PathLike[str], stem: str) -> list[Path]:
    """Every file a run's result set may write or replace.

    :func:`result_paths` and the measured-signals figure ``stem-measured.png`` (written with
    non-ideal sensors, removed by an ideal run).
    """
    return [*result_paths(out_dir, stem), Path(out_dir) / f"{stem}{MEASURED_SUFFIX}"]


def check_result_targets(targets: list[Path]) -> None:
    """Raise ConfigError before a run if one of its result files cannot be replaced."""
    for target in targets:
        try:
            check_replaceable(target)
        except OutputError as exc:
            raise ConfigError(str(exc)) from None


def write_outputs(
    run: ScenarioRun, out_dir: str | os.PathLike[str], stem: str | None = None
) -> list[Path]:
    """Write ``NAME.csv``, ``NAME.png`` and ``NAME.json`` for a run; return their paths.

    The three appear together or not at all (:func:`~bionic_reflex.sim.result.write_file_set`):
    an interrupted or failed write leaves the files of an earlier run as they were.

    Raises
    ------
    OutputError
        Naming the file that could not be written.

    With non-ideal sensors it also writes ``NAME-measured.png``, the measured signals against
    the true ones (zoomed on the first load or force step).
    """
    from bionic_reflex import __version__
    from bionic_reflex.plots.paper import measured_figure, save_figure, scenario_figure

    csv_path, png_path, json_path = result_paths(out_dir, stem or run.config.name)
    payload = {
        "scenario": run.config.name,
        "package_version": __version__,
        "run": run.result.info,
        "metrics": run.metrics,
        "config_toml": to_toml(run.config),
    }
    writers = {
        csv_path.name: run.result.write_csv,
        png_path.name: lambda p: save_figure(scenario_figure(run.config, [run.result]), str(p)),
        json_path.name: lambda p: write_json(p, payload),
    }
    measured_name = f"{csv_path.stem}{MEASURED_SUFFIX}"
    if not sensor_model(run.config).is_ideal:
        c = run.config
        mass_steps = c.object.mass_over_mu_times_s[1:] if c.object.can_slip else ()
        steps = [
            t for t in (*mass_steps, *c.command.force_times_s[1:]) if t < c.simulation.duration_s
        ]
        start = min(steps) - 0.05 if steps else 0.0
        writers[measured_name] = lambda p: save_figure(
            measured_figure(run.result, (start, start + 0.4)), str(p)
        )
    # An ideal run writes no measured figure: one left by an earlier run under this name goes.
    return write_file_set(out_dir, writers, stale=(measured_name,))

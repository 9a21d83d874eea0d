"""Sweeps and Monte Carlo: run a spec's runs in batches, store them, and tabulate them.

:func:`run_sweep` expands a :class:`~bionic_reflex.study.sweep_spec.SweepSpec`, runs what the
output directory does not hold yet (in tasks of about a second, on an executor), stores each
finished task atomically, and writes the table (one row per run) with :mod:`sweep_store`.

A row of the table is a run's record (:mod:`~bionic_reflex.study.record` says what it holds:
the swept values, the status, the headline metrics and every metric, flattened).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from importlib import metadata
from pathlib import Path
from typing import Any, cast

import numpy as np

from bionic_reflex.analysis.metrics import scenario_metrics
from bionic_reflex.analysis.pinch_metrics import pinch_metrics
from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.scenario.derive import number
from bionic_reflex.scenario.kinds import AnyBuilt, AnyConfig, build_any
from bionic_reflex.scenario.pinch_config import PinchConfig
from bionic_reflex.sim.pinch_simulate import PinchResult
from bionic_reflex.sim.result import SimulationResult
from bionic_reflex.sim.simulate import SimulationError
from bionic_reflex.study.executors import Executor, LocalExecutor
from bionic_reflex.study.grid import base_config, expand, run_config, spec_fingerprint
from bionic_reflex.study.record import (
    FAILED,
    HEADLINES,
    HELD_FRACTION,
    STATUSES,
    flatten_metrics,
    headline_metrics,
    run_status,
)
from bionic_reflex.study.sweep_spec import SweepRun, SweepSpec
from bionic_reflex.study.sweep_store import SweepStore, assemble_table, write_table

TARGET_TASK_S = 1.0
# Measured on the 2-core development machine (benchmarks/bench_sweep.py): seconds per
# integration step of the built-in loop and of MuJoCo, and per run for build and metrics.
SECONDS_PER_STEP = {"builtin": 0.65e-6, "mujoco": 50e-6}
RUN_OVERHEAD_S = 3e-3
# A pinch's RK4 step (two fingers and a free object) in built-in single-finger steps: about 50
# on the same machine (pinch-lift: 150,000 steps in about 5 s; a noisy figure).
PINCH_STEP_COST = 50.0

SimulateFn = Callable[[AnyConfig], SimulationResult | PinchResult]


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) stopped a sweep; what finished is stored and a rerun resumes."""

    def __init__(self, stored: int, total: int, out_dir: Path) -> None:
        super().__init__(f"interrupted: {stored} of {total} runs stored in {str(out_dir)!r}")
        self.stored, self.total, self.out_dir = stored, total, out_dir


@dataclass(frozen=True)
class SweepOutcome:
    """A finished sweep: its table, the files written and how many runs ran now."""

    table: Any  # pandas.DataFrame
    paths: list[Path]
    n_run_now: int
    n_reused: int
    summary: list[str]


def package_version() -> str:
    """The installed package's version (as ``bionic_reflex.__version__``)."""
    try:
        return metadata.version("bionic-reflex")
    except metadata.PackageNotFoundError:  # a source tree without installation
        return "0.0.0+unknown"


# Run id -> the build its validation made, while run_sweep runs a sweep on this machine.
_PREBUILT: dict[int, AnyBuilt] = {}


def simulate_builtin(config: AnyConfig) -> SimulationResult | PinchResult:
    """Simulate a config (either kind) on the built-in model, with the config's sensors."""
    return build_any(config).simulate()


def run_metrics(config: AnyConfig, result: SimulationResult | PinchResult) -> dict[str, Any]:
    """A run's metrics: a pinch's under ``pinch`` (:func:`pinch_metrics`), else the scenario's."""
    if isinstance(config, PinchConfig):
        return {"pinch": pinch_metrics(cast(PinchResult, result), config.support.lift_time_s)}
    return scenario_metrics(config, cast(SimulationResult, result))


def run_batch(
    base: AnyConfig, runs: list[SweepRun], simulate_fn: SimulateFn, replicate_key: str | None
) -> list[dict[str, Any]]:
    """Run a batch; one record per run. A diverging run is recorded, not raised."""
    records = []
    for run in runs:
        built = _PREBUILT.get(run.run_id) if simulate_fn is simulate_builtin else None
        config = built.config if built is not None else run_config(base, run)
        record: dict[str, Any] = {"run_id": run.run_id, "replicate": run.replicate}
        if replicate_key is not None:
            record[replicate_key] = run.overrides[replicate_key]
        record.update(run.values)
        try:
            result = built.simulate() if built is not None else simulate_fn(config)
        except SimulationError as exc:
            record.update(status="diverged", message=str(exc))
            records.append(record)
            continue
        flat = flatten_metrics(run_metrics(config, result))
        status, message = run_status(flat)
        record.update(status=status, message=message)
        record.update(headline_metrics(flat))
        record.update({f"metrics.{k}": v for k, v in flat.items()})
        records.append(record)
    return records


def estimate_run_s(config: AnyConfig, backend: str) -> float:
    """Estimated wall time of one run on one core (s)."""
    if isinstance(config, PinchConfig):
        p = config.simulation
        steps = PINCH_STEP_COST * p.duration_s / p.control_period_s * p.integration_substeps
        return RUN_OVERHEAD_S + steps * SECONDS_PER_STEP[backend]
    sim = config.simulation
    substeps = number(config, "simulation.integration_substeps")
    steps = sim.duration_s * sim.control_rate_hz * substeps
    return RUN_OVERHEAD_S + steps * SECONDS_PER_STEP[backend]


def make_batches(
    runs: list[SweepRun], estimates: list[float], n_workers: int, batch_runs: int | None
) -> list[list[SweepRun]]:
    """Consecutive runs grouped into tasks of about :data:`TARGET_TASK_S` (or ``batch_runs``).

    Tasks are shorter only when the whole sweep would not give every worker a task.
    """
    if batch_runs is not None:
        return [runs[i : i + batch_runs] for i in range(0, len(runs), batch_runs)]
    target = min(TARGET_TASK_S, sum(estimates) / max(1, n_workers))
    batches: list[list[SweepRun]] = []
    current: list[SweepRun] = []
    elapsed = 0.0
    for run, cost in zip(runs, estimates, strict=True):
        current.append(run)
        elapsed += cost
        if elapsed >= target:
            batches.append(current)
            current, elapsed = [], 0.0
    if current:
        batches.append(current)
    return batches


def plan(spec: SweepSpec, confirm_large: bool = False, n_workers: int | None = None) -> str:
    """One line for ``--dry-run``: the number of runs and an estimate of the time."""
    runs = expand(spec, confirm_large)
    base = base_config(spec)
    seconds = sum(estimate_run_s(run_config(base, r), spec.backend) for r in runs)
    workers = LocalExecutor(n_workers).n_workers
    return (
        f"{len(runs)} runs ({_shape(spec)}), about {_duration(seconds / workers)} on {workers} "
        f"worker(s) ({_duration(seconds)} of {spec.backend} simulation)"
    )


def _shape(spec: SweepSpec) -> str:
    parts = [f"{len(v)} {k}" for k, v in spec.grid]
    if spec.random:
        parts.append(f"{spec.n_samples} samples of {len(spec.random)} random axes")
    if spec.replicates > 1:
        parts.append(f"{spec.replicates} replicates")
    return " x ".join(parts) or "the base alone"


def _duration(seconds: float) -> str:
    if seconds < 120.0:
        return f"{seconds:.1f} s"
    if seconds < 7200.0:
        return f"{seconds / 60.0:.1f} min"
    return f"{seconds / 3600.0:.1f} h"


def _warm_up(base: AnyConfig, simulate_fn: SimulateFn) -> None:
    """Compile (or load) the kernels once here, so forked workers inherit them."""
    tiny: AnyConfig
    if isinstance(base, PinchConfig):
        short = 10.0 * base.simulation.control_period_s
        tiny = replace(base, simulation=replace(base.simulation, duration_s=short))
    else:
        short = 10.0 / base.simulation.control_rate_hz
        tiny = replace(base, simulation=replace(base.simulation, duration_s=short))
    try:
        simulate_fn(tiny)
    except (SimulationError, ConfigError):
        pass


def run_sweep(
    spec: SweepSpec,
    out_dir: str | os.PathLike[str],
    *,
    executor: Executor | None = None,
    confirm_large: bool = False,
    progress: bool = True,
    simulate_fn: SimulateFn | None = None,
    extra_targets: Sequence[str] = (),
) -> SweepOutcome:
    """Run a sweep into ``out_dir`` (resuming what it holds) and write its table.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : path
        The sweep directory; a rerun of the same spec runs only the missing runs.
    executor : LocalExecutor or DaskExecutor, optional
        Default: a :class:`~bionic_reflex.study.executors.LocalExecutor` on all cores.
    confirm_large : bool
        Allow more than ``spec.max_runs`` runs.
    progress : bool
        Show a progress bar (runs done, rate, ETA) on stderr.
    simulate_fn : callable, optional
        ``config -> SimulationResult``; default the built-in model. For ``backend = "mujoco"``
        use :func:`bionic_reflex.runner.run_sweep`, which passes the MuJoCo backend.
    extra_targets : sequence of str
        Names of more files the caller will write into ``out_dir`` (figures): checked with the
        store's own before any run.

    Returns
    -------
    SweepOutcome

    Raises
    ------
    ConfigError
        On bad input or an output path that cannot be written, before anything is written; on
        a directory that another process is writing, or whose store is foreign or corrupt.
    SweepInterrupted
        On Ctrl-C; the finished tasks are stored.
    """
    prebuilt: dict[int, AnyBuilt] = {}
    runs = expand(spec, confirm_large, keep_built=prebuilt)
    if simulate_fn is None:
        if spec.backend != "builtin":
            raise ConfigError(
                f"backend {spec.backend!r}: run the sweep through bionic_reflex.runner.run_sweep "
                "(or pass simulate_fn)"
            )
        simulate_fn = simulate_builtin
    base = base_config(spec)
    store = SweepStore(out_dir, spec_fingerprint(spec), spec.text)
    store.check_writable(extra_targets)
    executor = executor if executor is not None else LocalExecutor()
    rep_key = spec.replicate_key if spec.replicates > 1 else None
    missing = runs
    with store:
        try:
            store.open(runs)
            done = store.done_ids()
            missing = [r for r in runs if r.run_id not in done]
            if missing:
                if isinstance(executor, LocalExecutor):
                    _warm_up(base, simulate_fn)
                estimates = [estimate_run_s(run_config(base, r), spec.backend) for r in missing]
                batches = make_batches(missing, estimates, executor.n_workers, spec.batch_runs)
                tasks = [(base, batch, simulate_fn, rep_key) for batch in batches]
                # The validated builds serve this process and the workers it forks (not remote).
                _PREBUILT.update(prebuilt if simulate_fn is simulate_builtin else {})
                try:
                    _execute(
                        executor, tasks, store, len(missing), len(runs) - len(missing), progress
                    )
                finally:
                    _PREBUILT.clear()
            table, summary, paths = _write_outputs(store, spec, runs, rep_key)
        except SweepInterrupted:
            raise
        except KeyboardInterrupt:  # outside the tasks: what the store holds is kept
            raise SweepInterrupted(store.n_stored(), len(runs), store.path) from None
    return SweepOutcome(table, paths, len(missing), len(runs) - len(missing), summary)


def _write_outputs(
    store: SweepStore, spec: SweepSpec, runs: list[SweepRun], rep_key: str | None
) -> tuple[Any, list[str], list[Path]]:
    """Build the table from the store and write its files; ``(table, summary, paths)``."""
    records = store.records()
    leading = ["run_id", "replicate", *([rep_key] if rep_key else []), *spec.axis_keys]
    leading += ["status", "message"]
    table = assemble_table(records, leading)
    summary = summarize(table, spec)
    counts = {s: int((table["status"] == s).sum()) for s in STATUSES}
    paths = write_table(
        table,
        store.path,
        spec.text,
        package_version(),
        {"n_runs": len(runs), "status_counts": counts, "summary": summary},
    )
    return table, summary, paths


def _execute(
    executor: Executor,
    tasks: Sequence[tuple[AnyConfig, list[SweepRun], SimulateFn, str | None]],
    store: SweepStore,
    n: int,
    before: int,
    bar: bool,
) -> None:
    """Run the tasks, storing each as it finishes, with a progress bar."""
    from tqdm import tqdm

    class Bar(tqdm):  # type: ignore[misc]  # tqdm is unannotated here, so its class is Any
        monitor_interval = 0  # no monitor thread: the pool's workers are forked after the bar

    stored = 0
    with Bar(total=n, unit="run", disable=not bar, dynamic_ncols=True, desc="sweep") as pbar:
        try:
            for _, records in executor.map_unordered(run_batch, tasks):
                store.write_chunk(records)
                stored += len(records)
                pbar.update(len(records))
        except KeyboardInterrupt:
            executor.close()
            raise SweepInterrupted(before + stored, before + n, store.path) from None
        finally:
            if not isinstance(executor, LocalExecutor):
                executor.close()


def summarize(table: Any, spec: SweepSpec) -> list[str]:
    """Console summary lines: status counts, failure rate, and per headline metric.

    Per headline metric: the 5th, 50th and 95th percentiles and the worst run with its swept
    values.
    """
    n = len(table)
    counts = {s: int((table["status"] == s).sum()) for s in STATUSES}
    failed = sum(counts[s] for s in FAILED)
    lines = [
        f"{n} runs: " + ", ".join(f"{counts[s]} {s}" for s in STATUSES if counts[s]),
        f"failure rate ({', '.join(FAILED[:-1])} or {FAILED[-1]}): {failed / n:.1%}"
        if n
        else "no runs",
    ]
    keys = [k for k in spec.axis_keys if k in table.columns]
    for name in HEADLINES:
        if name not in table.columns:
            continue
        col = table[name].to_numpy(dtype=float)
        finite = np.isfinite(col)
        if not finite.any():
            continue
        p5, p50, p95 = np.percentile(col[finite], [5, 50, 95])
        worst = int(np.nanargmax(np.where(finite, col, -np.inf)))
        where = ", ".join(f"{k} = {_short(table[k].iloc[worst])}" for k in keys) or "the base"
        lines.append(
            f"{name}: p5 {p5:.4g}, median {p50:.4g}, p95 {p95:.4g}; worst {col[worst]:.4g} "
            f"(run {int(table['run_id'].iloc[worst])}: {where})"
        )
    return lines


def _short(value: Any) -> str:
    """A swept value for the console: floats to 4 significant digits."""
    return f"{value:.4g}" if isinstance(value, (float, np.floating)) else str(value)


__all__ = [
    "FAILED",
    "HEADLINES",
    "HELD_FRACTION",
    "STATUSES",
    "SweepInterrupted",
    "SweepOutcome",
    "flatten_metrics",
    "headline_metrics",
    "make_batches",
    "plan",
    "run_batch",
    "run_metrics",
    "run_status",
    "run_sweep",
    "simulate_builtin",
    "summarize",
]

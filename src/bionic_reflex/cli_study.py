"""The CLI's study and export subcommands: ``sweep``, ``tune`` and ``export-c``.

:mod:`bionic_reflex.cli` builds the parser (adding these with :func:`add_parsers`) and handles
every error; the commands here return an exit status.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from bionic_reflex import __version__
from bionic_reflex._extras import require
from bionic_reflex.progress import PINCH_KERNELS, compile_notice
from bionic_reflex.runner import check_output_dir, check_result_targets
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import ConfigError, load_toml, parse_override
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY
from bionic_reflex.scenario.registry import REGISTRY
from bionic_reflex.study.tune_spec import TuneSpec

if TYPE_CHECKING:
    from bionic_reflex.study.executors import Executor
    from bionic_reflex.study.sweep_spec import SweepSpec

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a process stopped by Ctrl-C
_Parser = TypeVar("_Parser", bound=argparse.ArgumentParser)  # the CLI's own parser class
_Outcome = TypeVar("_Outcome")  # what a sweep or a study returns


def add_parsers(sub: argparse._SubParsersAction[_Parser]) -> None:
    """Add ``export-c``, ``sweep`` and ``tune`` to the subcommands ``sub``."""
    export_c = sub.add_parser(
        "export-c",
        help="write the grip controller as C99 (bionic_reflex_controller.h and .c)",
    )
    export_c.add_argument(
        "source",
        metavar="SCENARIO_OR_CONFIG",
        help="a registered scenario (a pinch one too) or a TOML config file",
    )
    export_c.add_argument(
        "out_dir",
        metavar="DIR",
        help="directory for the two files (a pinch: the grasp layer's, and finger/ and thumb/)",
    )
    export_c.add_argument(
        "--precision",
        default="double",
        metavar="{double,float}",
        help="default real type of the header; either can be chosen at compile time "
        "(default: %(default)s)",
    )
    export_c.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one key (repeatable; default: none)",
    )

    sweep = sub.add_parser(
        "sweep", help="run a sweep or Monte Carlo spec; write a table, figures and a summary"
    )
    sweep.add_argument(
        "spec", metavar="SPEC.toml", nargs="?", help="sweep spec (see --example for its keys)"
    )
    sweep.add_argument("--example", action="store_true", help="print a commented spec and exit")
    sweep.add_argument(
        "--dry-run", action="store_true", help="print the run count and time; write nothing"
    )
    sweep.add_argument("--out", metavar="DIR", help="sweep directory (default: sweeps/SPEC)")
    _add_executor_options(sweep)
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.add_argument("--no-figures", action="store_true", help="write the table only")

    tune = sub.add_parser(
        "tune", help="tune gains with Optuna; write the best config, trade-offs and a summary"
    )
    tune.add_argument(
        "spec", metavar="SPEC.toml", nargs="?", help="tune spec (see --example for its keys)"
    )
    tune.add_argument("--example", action="store_true", help="print a commented spec and exit")
    tune.add_argument(
        "--dry-run",
        action="store_true",
        help="print the trials, search space, objective, constraints and time; write nothing",
    )
    tune.add_argument("--out", metavar="DIR", help="output directory (default: tunes/SPEC)")
    tune.add_argument(
        "--trials", type=int, metavar="N", help="budget: completed trials (default: the spec's)"
    )
    tune.add_argument(
        "--storage",
        metavar="URL",
        help="Optuna storage URL (default: sqlite:///DIR/study.db; postgresql://... for many "
        "workers)",
    )
    _add_executor_options(tune)
    tune.add_argument("--quiet", action="store_true", help="no line per trial")
    tune.add_argument("--no-figures", action="store_true", help="write the tables only")


def _add_executor_options(p: argparse.ArgumentParser) -> None:
    """Where a sweep's or a tuning study's runs go, and how many a spec may ask for."""
    p.add_argument(
        "--executor",
        default="local",
        choices=("local", "dask"),
        help="local processes or an existing Dask cluster (--scheduler) (default: %(default)s)",
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="Dask scheduler address (with --executor dask; default: none)",
    )
    p.add_argument(
        "--wait-workers",
        type=float,
        metavar="SECONDS",
        help="how long a Dask cluster may have no worker before giving up (default: 30)",
    )
    p.add_argument(
        "--workers", type=int, metavar="N", help="local processes (default: the CPU cores)"
    )
    p.add_argument("--yes", action="store_true", help="allow more runs than the spec's max_runs")


def cmd_export_c(args: argparse.Namespace) -> int:
    """``export-c``: write the controller's C99 header and source."""
    from bionic_reflex.export.c_export import (
        HEADER_NAME,
        SOURCE_NAME,
        ExportError,
        export_controller,
    )

    source = args.source
    if source in PINCH_REGISTRY:
        return _export_pinch_c(args)
    if source in REGISTRY:
        config = REGISTRY[source]
    elif source.endswith(".toml") or Path(source).is_file():
        config = load_toml(source, REGISTRY)
    else:
        raise ConfigError(
            f"{source!r} is neither a registered scenario ({', '.join(REGISTRY)}) nor a TOML file"
        )
    if args.overrides:
        config = config.with_overrides(dict(parse_override(o) for o in args.overrides))
    built = build(config)
    try:
        exported = export_controller(built.controller, config.name, __version__, args.precision)
    except ExportError as exc:
        raise ConfigError(str(exc)) from None
    out = check_output_dir(args.out_dir, "DIR")
    check_result_targets([out / HEADER_NAME, out / SOURCE_NAME])
    header, c_source = exported.write(out)
    print(f"wrote {header}, {c_source} ({config.name}, {args.precision} by default)")
    return 0


def _export_pinch_c(args: argparse.Namespace) -> int:
    """``export-c`` of a pinch scenario: each finger's controller (export/pinch_export.py)."""
    from bionic_reflex.export.c_export import ExportError
    from bionic_reflex.export.pinch_export import export_pinch, pinch_targets, write_pinch
    from bionic_reflex.export.pinch_grasp import GraspExportError
    from bionic_reflex.pinch_runner import pinch_config
    from bionic_reflex.scenario.pinch_build import build_pinch

    overrides = dict(parse_override(o) for o in args.overrides or [])
    built = build_pinch(pinch_config(args.source, overrides))
    try:
        exported = export_pinch(built, args.source, __version__, args.precision)
    except (ExportError, GraspExportError) as exc:
        raise ConfigError(str(exc)) from None
    out = check_output_dir(args.out_dir, "DIR")
    check_result_targets(pinch_targets(out, exported))
    written = write_pinch(exported, out)
    parts = "fingers" if exported.grasp_note else "grasp layer, fingers"
    print(f"wrote {', '.join(str(p) for p in written)} ({args.source}: {parts})")
    if exported.grasp_note:
        print(f"  no grasp layer: {exported.grasp_note}")
    return 0


def _require_executor(args: argparse.Namespace) -> None:
    if args.executor == "dask":
        require("sweep", "distributed")


def cmd_sweep(args: argparse.Namespace) -> int:
    """``sweep``: run (or resume) a sweep spec."""
    from bionic_reflex.runner import run_sweep
    from bionic_reflex.study.executors import make_executor
    from bionic_reflex.study.sweep import SweepInterrupted, plan
    from bionic_reflex.study.sweep_spec import EXAMPLE_SPEC, load_spec

    if args.example:
        sys.stdout.write(EXAMPLE_SPEC)
        return 0
    if not args.spec:
        raise ConfigError("give a sweep spec SPEC.toml (see 'bionic-reflex sweep --example')")
    spec = load_spec(args.spec)
    if args.dry_run:
        print(plan(spec, confirm_large=args.yes, n_workers=args.workers))
        return 0
    for module in ("pyarrow", "pandas"):  # the run store; before anything is written
        require("sweep", module)
    _require_executor(args)
    out = Path(args.out) if args.out else Path("sweeps") / Path(args.spec).stem
    executor = make_executor(args.executor, args.workers, args.scheduler, args.wait_workers)
    print(f"sweep {args.spec} -> {out} ({args.executor}, {executor.n_workers} workers)", flush=True)
    if spec.backend == "builtin":
        compile_notice(exclude=PINCH_KERNELS)
    outcome = _stoppable(
        executor,
        SweepInterrupted,
        lambda: run_sweep(
            spec,
            out,
            executor=executor,
            confirm_large=args.yes,
            progress=not args.no_progress,
            extra_targets=[] if args.no_figures else _figure_names(spec),
        ),
    )
    if outcome is None:
        return EXIT_INTERRUPTED
    paths = list(outcome.paths)
    if not args.no_figures:
        from bionic_reflex.plots.sweep import write_sweep_figures

        paths += write_sweep_figures(outcome.table, spec, out)
    print(f"  ran {outcome.n_run_now} runs, reused {outcome.n_reused} stored")
    for line in outcome.summary:
        print(f"  {line}")
    shown = ", ".join(p.name for p in paths[:4]) + (", ..." if len(paths) > 4 else "")
    print(f"  wrote {len(paths)} files in {out}: {shown}")
    return 0


def _figure_names(spec: SweepSpec) -> list[str]:
    """Every figure a sweep may write (checked with its table's files before any run)."""
    from bionic_reflex.plots.sweep import figure_paths
    from bionic_reflex.study.record import HEADLINES, HELD_FRACTION

    return [p.name for p in figure_paths(spec, [*HEADLINES, HELD_FRACTION], ".")]


def cmd_tune(args: argparse.Namespace) -> int:
    """``tune``: run (or resume) a tuning study, or describe it (``--dry-run``)."""
    from bionic_reflex.study.tune_spec import EXAMPLE_SPEC, load_tune_spec, validate, with_trials

    if args.example:
        sys.stdout.write(EXAMPLE_SPEC)
        return 0
    if not args.spec:
        raise ConfigError("give a tune spec SPEC.toml (see 'bionic-reflex tune --example')")
    spec = load_tune_spec(args.spec)
    if args.trials is not None:
        spec = with_trials(spec, args.trials)
    validate(spec, confirm_large=args.yes)
    if args.dry_run:
        from bionic_reflex.study.tune_plan import describe

        for line in describe(spec, n_workers=args.workers, timed=True):
            print(line)
        return 0
    for module in ("optuna", "pandas", *(("cmaes",) if spec.sampler == "cmaes" else ())):
        require("tune", module)
    _require_executor(args)
    return _run_tune(args, spec)


def _run_tune(args: argparse.Namespace, spec: TuneSpec) -> int:
    from bionic_reflex.runner import run_tune
    from bionic_reflex.study.executors import make_executor
    from bionic_reflex.study.tune import (
        TuneInterrupted,
        importances,
        open_study,
        storage_url,
        trials_table,
    )

    out = Path(args.out) if args.out else Path("tunes") / Path(args.spec).stem
    if args.storage is not None:  # an unreachable database fails before anything is written
        open_study(spec, storage_url(out, args.storage))
    out = check_output_dir(str(out), "--out")
    executor = make_executor(args.executor, args.workers, args.scheduler, args.wait_workers)
    print(
        f"tune {args.spec} -> {out} ({spec.n_trials} trials x {spec.runs_per_trial} runs, "
        f"{spec.sampler}, {args.executor}, {executor.n_workers} workers)",
        flush=True,
    )
    if spec.sweep.backend == "builtin":
        compile_notice(exclude=PINCH_KERNELS)
    outcome = _stoppable(
        executor,
        TuneInterrupted,
        lambda: run_tune(
            spec,
            out,
            storage=args.storage,
            executor=executor,
            confirm_large=args.yes,
            progress=not args.quiet,
        ),
    )
    if outcome is None:
        return EXIT_INTERRUPTED
    paths = list(outcome.paths)
    if not args.no_figures:
        from bionic_reflex.plots.tune import write_tune_figures

        table = trials_table(outcome.study, spec)
        paths += write_tune_figures(table, importances(outcome.study), spec, out)
    print(f"  ran {outcome.n_run_now} trials now")
    for line in outcome.summary:
        print(f"  {line}")
    print(f"  wrote {len(paths)} files in {out}: " + ", ".join(p.name for p in paths))
    return 0


def _stoppable(
    executor: Executor, interrupted: type[KeyboardInterrupt], run: Callable[[], _Outcome]
) -> _Outcome | None:
    """``run()`` with SIGTERM stopping it as Ctrl-C does; None if it was stopped.

    A stopped study says on stderr (one line) that the same command resumes it. The executor is
    closed either way, and the previous SIGTERM handler restored.
    """
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return run()
    except interrupted as exc:
        print(f"bionic-reflex: {exc}; run the same command again to resume", file=sys.stderr)
        return None
    finally:
        signal.signal(signal.SIGTERM, previous)
        executor.close()


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM stops a sweep like Ctrl-C: finished tasks stay stored."""
    raise KeyboardInterrupt


__all__ = ["EXIT_INTERRUPTED", "add_parsers", "cmd_export_c", "cmd_sweep", "cmd_tune"]

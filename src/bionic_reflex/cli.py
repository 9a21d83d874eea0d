"""Command-line interface: a thin layer over scenarios, simulation, metrics and plots.

Exit status: 0 success; 1 a diverging simulation (naming the time, the quantity and its value)
or a fault of the machine (disk full, I/O error, out of memory); 2 bad input (unknown scenario
or key, wrong type, value out of its physical range, work beyond the bound of one run, a target
that cannot be written), reported before anything is computed or written wherever it can be
known then; 130 interrupted (Ctrl-C). Every failure prints one line and no traceback, and leaves
no partial result set.
A sweep stopped by Ctrl-C or SIGTERM keeps its finished runs, says so in one line and exits
with status 130; running it again resumes.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bionic_reflex import __version__
from bionic_reflex.analysis.metrics import metric_rows
from bionic_reflex.runner import (
    check_backend,
    check_file_target,
    check_output_dir,
    check_result_targets,
    result_targets,
    run_scenario,
    write_outputs,
)
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import (
    ConfigError,
    ScenarioConfig,
    load_toml,
    parse_override,
    to_toml,
)
from bionic_reflex.scenario.presets import PRESETS, preset_names
from bionic_reflex.scenario.registry import PAPER_SCENARIOS, REGISTRY, get_scenario
from bionic_reflex.sim.result import OutputError
from bionic_reflex.sim.simulate import SimulationError, SimulationInterrupted
from bionic_reflex.study.executors import ClusterError

EXIT_USAGE = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a process stopped by Ctrl-C


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2, like every other user error
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="bionic-reflex",
        description=(
            "Slip-reflex grip control of kinematically constrained fingers (Narkhede and "
            "Hazarika): simulate the paper's scenarios and write CSV, PNG and JSON results."
        ),
    )
    p.add_argument("--version", action="version", version=f"bionic-reflex {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    sub.add_parser("list", help="list the registered scenarios")

    show = sub.add_parser("show-config", help="print a scenario's full config as TOML")
    show.add_argument("name", metavar="NAME", nargs="?")
    _add_config_options(show)

    model = sub.add_parser("model", help="print the reduced model of a scenario's finger")
    model.add_argument("name", metavar="NAME", nargs="?")
    _add_config_options(model)

    run = sub.add_parser("run", help="run scenarios and write NAME.csv, NAME.png, NAME.json")
    run.add_argument(
        "names", metavar="NAME", nargs="*", help="scenarios to run (default: the paper's)"
    )
    run.add_argument("--out", default="results", metavar="DIR", help="output directory")
    run.add_argument("--backend", default="builtin", choices=("builtin", "mujoco"))
    _add_config_options(run)

    compare = sub.add_parser("compare", help="run both backends; write a table and an overlay")
    compare.add_argument("name", metavar="NAME", nargs="?")
    compare.add_argument("--out", default="results", metavar="DIR")
    _add_config_options(compare)

    export = sub.add_parser("export-mjcf", help="write a scenario's MuJoCo model (MJCF)")
    export.add_argument("name", metavar="SCENARIO", nargs="?")
    export.add_argument("file", metavar="FILE")
    _add_config_options(export)

    export_c = sub.add_parser(
        "export-c",
        help="write the grip controller as C99 (bionic_reflex_controller.h and .c)",
    )
    export_c.add_argument(
        "source", metavar="SCENARIO_OR_CONFIG", help="a registered scenario or a TOML config file"
    )
    export_c.add_argument("out_dir", metavar="DIR", help="directory for the two files")
    export_c.add_argument(
        "--precision",
        default="double",
        metavar="{double,float}",
        help="default real type of the header (either can be chosen at compile time)",
    )
    export_c.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one key (repeatable)",
    )
    sweep = sub.add_parser(
        "sweep", help="run a sweep or Monte Carlo spec; write a table, figures and a summary"
    )
    sweep.add_argument(
        "spec", metavar="SPEC.toml", nargs="?", help="sweep spec (see --example for its keys)"
    )
    sweep.add_argument("--example", action="store_true", help="print a commented spec and exit")
    sweep.add_argument("--dry-run", action="store_true", help="print the run count and time")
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
    tune.add_argument("--out", metavar="DIR", help="output directory (default: tunes/SPEC)")
    tune.add_argument("--trials", type=int, metavar="N", help="budget: completed trials")
    tune.add_argument(
        "--storage",
        metavar="URL",
        help="Optuna storage URL (default: sqlite:///DIR/study.db; postgresql://... for many "
        "workers)",
    )
    _add_executor_options(tune)
    tune.add_argument("--quiet", action="store_true", help="no line per trial")
    tune.add_argument("--no-figures", action="store_true", help="write the tables only")
    return p


def _add_executor_options(p: argparse.ArgumentParser) -> None:
    """Where a sweep's or a tuning study's runs go, and how many a spec may ask for."""
    p.add_argument(
        "--executor",
        default="local",
        choices=("local", "dask"),
        help="local processes (default) or an existing Dask cluster (--scheduler)",
    )
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="Dask scheduler address")
    p.add_argument(
        "--wait-workers",
        type=float,
        metavar="SECONDS",
        help="how long a Dask cluster may have no worker before giving up (default: 30)",
    )
    p.add_argument("--workers", type=int, metavar="N", help="local processes (default: cores)")
    p.add_argument("--yes", action="store_true", help="allow more runs than max_runs")


def _add_config_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--config", metavar="FILE", help="TOML scenario file (keys it omits: its base scenario)"
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one key, e.g. --set contact.stiffness_n_per_m=3000 (repeatable)",
    )
    p.add_argument(
        "--conditions",
        metavar="PRESET",
        help=f"apply a conditions preset before --set ({', '.join(preset_names())})",
    )


def _configs(names: Sequence[str], args: argparse.Namespace) -> list[ScenarioConfig]:
    """Resolve names and --config into configs with --set applied; build each to validate it."""
    configs: list[ScenarioConfig] = []
    if args.config:
        configs.append(load_toml(args.config, REGISTRY))
    configs.extend(get_scenario(n) for n in names)
    if not configs:
        configs = [REGISTRY[n] for n in PAPER_SCENARIOS]
    if args.conditions is not None:
        configs = [c.with_conditions(args.conditions) for c in configs]
    if args.overrides:
        overrides = dict(parse_override(o) for o in args.overrides)
        configs = [c.with_overrides(overrides) for c in configs]
    backend = getattr(args, "backend", "builtin")
    for c in configs:
        build(c)  # every error surfaces before any simulation runs or any file is written
        check_backend(c, "mujoco" if args.command in ("compare", "export-mjcf") else backend)
    names_seen = [c.name for c in configs]
    duplicates = sorted({n for n in names_seen if names_seen.count(n) > 1})
    if duplicates:
        raise ConfigError(
            f"scenario name(s) {', '.join(duplicates)} given more than once: their files would "
            "overwrite each other"
        )
    return configs


def _single_config(args: argparse.Namespace, default: str | None = None) -> ScenarioConfig:
    """The one scenario a command works on: NAME or --config FILE (not both)."""
    if args.name and args.config:
        raise ConfigError("give a scenario NAME or --config FILE, not both")
    if not args.name and not args.config:
        if default is None:
            raise ConfigError("give a scenario NAME or --config FILE (see 'bionic-reflex list')")
        args.name = default
    return _configs([args.name] if args.name else [], args)[0]


def _print_table(title: str, rows: list[tuple[str, str]]) -> None:
    width = max([len(k) for k, _ in rows] + [6])
    print(title)
    for key, value in rows:
        print(f"  {key:<{width}}  {value}")


def _cmd_list() -> None:
    for name, config in REGISTRY.items():
        mark = "*" if name in PAPER_SCENARIOS else " "
        print(f"{mark} {name:<24} {config.description}")
    print("(* run by default with 'bionic-reflex run')")
    print('conditions presets (--conditions PRESET, or conditions = "PRESET" in a config):')
    for name in preset_names():
        print(f"  {name:<22} {PRESETS[name][0]}")


def _cmd_model(config: ScenarioConfig) -> None:
    built = build(config)
    reduced = built.plant.reduced
    th_e = config.contact.object_angle_rad
    imp = built.controller.impedance
    print(
        f"finger: {built.plant.finger.n_links} links, "
        f"lengths (m) {built.plant.finger.link_lengths_m}"
    )
    print(f"coupling basis L (q = L theta1): {np.round(reduced.basis[:, 0], 6).tolist()}")
    print(f"actuation L^T r: {float(reduced.actuation_gain(built.plant.actuation_vector)[0]):.6g}")
    print(f"contact gain H(theta1e = {th_e} rad) = {imp.lever_arm_m_per_rad:.6g} m/rad")
    m_j, b_j, k_j = imp.joint_space_gains
    print(
        f"joint-space impedance ({config.impedance.gain_units}): M = {m_j:.6g} kg m^2, "
        f"B = {b_j:.6g} N m s/rad, K = {k_j:.6g} N m/rad"
    )
    print("theta1 (rad)   D' (kg m^2)    dD'/dtheta1 (kg m^2/rad)   tip (m)")
    for th in (0.0, 0.25, 0.5, 0.75, 1.0):
        d = float(reduced.inertia([th])[0, 0])
        slope = float(reduced.inertia_derivative([th])[0, 0, 0])
        tip = reduced.fingertip_position([th])
        print(f"{th:12.3f}   {d:.6e}   {slope: .6e}                  ({tip[0]:.5f}, {tip[1]:.5f})")


def _cmd_run(args: argparse.Namespace, completed: list[str]) -> None:
    configs = _configs(args.names, args)
    out = check_output_dir(args.out)

    def stem(config: ScenarioConfig) -> str:
        return config.name if args.backend == "builtin" else f"{config.name}-{args.backend}"

    for config in configs:
        check_result_targets(result_targets(out, stem(config)))
    for config in configs:
        start = time.perf_counter()
        print(f"running {config.name} ({args.backend}) ...", flush=True)
        run = run_scenario(config, backend=args.backend)
        paths = write_outputs(run, out, stem(config))
        completed.append(config.name)
        _print_table(
            f"{config.name}: done in {time.perf_counter() - start:.2f} s", metric_rows(run.metrics)
        )
        print("  wrote " + ", ".join(str(p) for p in paths))


def _cmd_compare(args: argparse.Namespace) -> None:
    from bionic_reflex.compare import compare_backends, compare_paths

    config = _single_config(args)
    out = check_output_dir(args.out)
    check_result_targets(compare_paths(out, config.name))
    print(f"comparing {config.name}: builtin and mujoco ...", flush=True)
    rows, paths = compare_backends(config, out)
    width = max(len(r[0]) for r in rows)
    print(f"  {'metric':<{width}}  {'builtin':>12}  {'mujoco':>12}")
    for name, a, b in rows:
        print(f"  {name:<{width}}  {a:>12}  {b:>12}")
    print("  wrote " + ", ".join(str(p) for p in paths))


def _cmd_export(args: argparse.Namespace) -> None:
    from bionic_reflex.backends.mujoco import export_mjcf

    config = _single_config(args)
    target = check_file_target(args.file, "FILE")
    built = build(config)
    export_mjcf(built.plant, config.contact.object_angle_rad, target)
    print(f"wrote {args.file}")


def _cmd_export_c(args: argparse.Namespace) -> None:
    from bionic_reflex.export.c_export import (
        HEADER_NAME,
        SOURCE_NAME,
        ExportError,
        export_controller,
    )

    source = args.source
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


def _cmd_sweep(args: argparse.Namespace) -> int:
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
    out = Path(args.out) if args.out else Path("sweeps") / Path(args.spec).stem
    executor = make_executor(args.executor, args.workers, args.scheduler, args.wait_workers)
    print(f"sweep {args.spec} -> {out} ({args.executor}, {executor.n_workers} workers)", flush=True)
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        outcome = run_sweep(
            spec, out, executor=executor, confirm_large=args.yes, progress=not args.no_progress
        )
    except SweepInterrupted as exc:
        print(f"bionic-reflex: {exc}; run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        signal.signal(signal.SIGTERM, previous)
        executor.close()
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


def _cmd_tune(args: argparse.Namespace) -> int:
    from bionic_reflex.runner import run_tune
    from bionic_reflex.study.executors import make_executor
    from bionic_reflex.study.tune import (
        TuneInterrupted,
        importances,
        open_study,
        storage_url,
        trials_table,
    )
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
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        outcome = run_tune(
            spec,
            out,
            storage=args.storage,
            executor=executor,
            confirm_large=args.yes,
            progress=not args.quiet,
        )
    except TuneInterrupted as exc:
        print(f"bionic-reflex: {exc}; run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        signal.signal(signal.SIGTERM, previous)
        executor.close()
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


def _terminate(signum: int, frame: object) -> None:
    """SIGTERM stops a sweep like Ctrl-C: finished tasks stay stored."""
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``bionic-reflex`` command; returns the exit status."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors (already printed)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    completed: list[str] = []  # scenarios whose result set was written before a failure
    try:
        if args.command is None:
            _parser().print_help()
            return EXIT_USAGE
        if args.command == "list":
            _cmd_list()
        elif args.command == "show-config":
            sys.stdout.write(to_toml(_single_config(args)))
        elif args.command == "model":
            _cmd_model(_single_config(args, default="slip-reflex"))
        elif args.command == "run":
            _cmd_run(args, completed)
        elif args.command == "compare":
            _cmd_compare(args)
        elif args.command == "export-mjcf":
            _cmd_export(args)
        elif args.command == "export-c":
            _cmd_export_c(args)
        elif args.command == "sweep":
            return _cmd_sweep(args)
        elif args.command == "tune":
            return _cmd_tune(args)
    except ConfigError as exc:
        print(f"bionic-reflex: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SimulationError as exc:
        print(f"bionic-reflex: simulation failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except ClusterError as exc:  # a worker or the scheduler died, or no worker came
        print(f"bionic-reflex: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except OutputError as exc:
        kind = "error" if exc.target_error else "write failed"
        print(f"bionic-reflex: {kind}: {exc}{_kept(completed)}", file=sys.stderr)
        return EXIT_USAGE if exc.target_error else EXIT_FAILED
    except KeyboardInterrupt as exc:  # SimulationInterrupted knows the simulated time reached
        at = f" at t = {exc.time_s:.6g} s" if isinstance(exc, SimulationInterrupted) else ""
        print(f"bionic-reflex: interrupted{at}; nothing written{_kept(completed)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except MemoryError:
        print("bionic-reflex: out of memory", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:  # a fault of the machine outside the result files
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"bionic-reflex: system error: {exc.strerror or exc}{where}", file=sys.stderr)
        return EXIT_FAILED
    return 0


def _kept(completed: list[str]) -> str:
    """For a failure message: the result sets already written in full by this command."""
    if not completed:
        return ""
    return f" (the result sets of {', '.join(completed)} were written in full before)"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

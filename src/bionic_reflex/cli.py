"""Command-line interface: a thin layer over scenarios, simulation, metrics and plots.

Exit status: 0 success; 1 a diverging simulation (naming the time, the quantity and its value)
or a fault of the machine (disk full, I/O error, out of memory); 2 bad input (unknown scenario
or key, wrong type, value out of its physical range, work beyond the bound of one run, a target
that cannot be written), reported before anything is computed or written wherever it can be
known then, or an optional dependency that is not installed (the message names the extra that
installs it); 130 interrupted (Ctrl-C); 141 the reader of the output went away (a closed pipe,
``run | head``: quietly, as a shell reports a process ended by SIGPIPE). Every failure prints one
line and no traceback, and leaves no partial result set.

``run`` prints a few headline figures per scenario with the paper's claim beside each
(:mod:`bionic_reflex.report`); ``--verbose`` adds every metric. Its files are named by
:func:`bionic_reflex.runner.result_stem`, ``NAME[--PRESET][--LAW-force][--LAW-reflex]``
``[--BACKEND].{csv,png,json}``, so that a run replaces only the files of the same kind of run.
Slow work reports on stderr: a notice before the kernels' first compilation, and progress on a
MuJoCo run.
A sweep stopped by Ctrl-C or SIGTERM keeps its finished runs, says so in one line and exits
with status 130; running it again resumes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bionic_reflex import cli_pinch
from bionic_reflex._extras import MissingExtraError
from bionic_reflex.cli_parser import EXIT_USAGE, parser
from bionic_reflex.cli_study import EXIT_INTERRUPTED, cmd_export_c, cmd_sweep, cmd_tune
from bionic_reflex.progress import PINCH_KERNELS, Progress, compile_notice
from bionic_reflex.report import detail_rows, headline_table, headlines
from bionic_reflex.runner import (
    check_backend,
    check_file_target,
    check_output_dir,
    check_result_targets,
    result_stem,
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
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY
from bionic_reflex.scenario.presets import PRESETS, preset_names
from bionic_reflex.scenario.registry import PAPER_SCENARIOS, REGISTRY, get_scenario
from bionic_reflex.sim.result import OutputError
from bionic_reflex.sim.simulate import SimulationError, SimulationInterrupted
from bionic_reflex.study.executors import ClusterError

EXIT_FAILED = 1
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE, as a shell reports a process ended by a closed pipe
__all__ = ["EXIT_BROKEN_PIPE", "EXIT_FAILED", "EXIT_INTERRUPTED", "EXIT_USAGE", "main"]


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
    for c in configs:  # first: a missing extra is one line, before the compile notice
        check_backend(c, "mujoco" if args.command in ("compare", "export-mjcf") else backend)
    for c in configs:
        build(c)  # every error surfaces before any simulation runs or any file is written
    names_seen = [c.name for c in configs]
    duplicates = sorted({n for n in names_seen if names_seen.count(n) > 1})
    if duplicates:
        raise ConfigError(
            f"scenario name(s) {', '.join(duplicates)} given more than once: their files would "
            "overwrite each other"
        )
    # After the checks, so that a mistake is one line even in a fresh install (building
    # compiles a few small kernels first; the loop's long compilation is still ahead).
    if args.command == "compare" or (args.command == "run" and backend == "builtin"):
        compile_notice(exclude=PINCH_KERNELS)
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


def _cmd_list() -> None:
    for name, config in REGISTRY.items():
        mark = "*" if name in PAPER_SCENARIOS else " "
        print(f"{mark} {name:<24} {config.description}")
    for name, pinch in PINCH_REGISTRY.items():
        print(f"  {name:<24} {pinch.description}")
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
    pinch = cli_pinch.pinch_configs(args, args.names)
    if pinch is not None:
        cli_pinch.cmd_run_pinch(args, pinch, completed)
        return
    configs = _configs(args.names, args)
    out = check_output_dir(args.out)
    stems = [result_stem(c, args.backend, args.conditions) for c in configs]
    if len(set(stems)) < len(stems):
        raise ConfigError("two of the scenarios would write the same files; run them apart")
    for stem in stems:
        check_result_targets(result_targets(out, stem))
    for config, stem in zip(configs, stems, strict=True):
        start = time.perf_counter()
        label = f"{config.name} ({args.backend})"
        print(f"running {label} ...", flush=True)
        progress = Progress(label, config.simulation.duration_s)
        try:
            run = run_scenario(config, backend=args.backend, progress=progress)
        finally:
            progress.close()
        replaced = _earlier_settings(out, stem, config)
        paths = write_outputs(run, out, stem)
        completed.append(config.name)
        title = f"{label}: done in {time.perf_counter() - start:.2f} s"
        for line in headline_table(title, headlines(run.config, run.metrics, run.result)):
            print(line)
        slid_off = run.result.info.get("object_slid_off_s")
        if slid_off is not None:
            print(f"  the object slid off the fingertip at t = {slid_off:.3f} s: the run ends")
        if args.verbose:
            rows = detail_rows(run.metrics)
            width = max([len(k) for k, _ in rows] + [6])
            print("  all metrics:")
            for key, value in rows:
                print(f"    {key:<{width}}  {value}")
        print("  wrote " + ", ".join(str(p) for p in paths))
        if replaced:
            print(f"  (replaced the files of an earlier {stem} run with other settings)")


def _earlier_settings(out: Path, stem: str, config: ScenarioConfig) -> bool:
    """Whether ``stem``'s files in ``out`` hold a run of another config (so a rerun says so)."""
    try:
        earlier = json.loads((out / f"{stem}.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(earlier, dict) and earlier.get("config_toml") not in (None, to_toml(config))


def _cmd_compare(args: argparse.Namespace) -> None:
    from bionic_reflex.compare import compare_backends, compare_paths

    pinch = cli_pinch.single_pinch(args)
    if pinch is not None:
        cli_pinch.cmd_compare_pinch(args, pinch)
        return
    config = _single_config(args)
    out = check_output_dir(args.out)
    stem = result_stem(config, conditions=args.conditions)
    check_result_targets(compare_paths(out, stem))
    print(f"comparing {config.name}: builtin and mujoco ...", flush=True)
    progress = Progress(f"{config.name} (mujoco)", config.simulation.duration_s)
    try:
        rows, paths = compare_backends(config, out, stem=stem, progress=progress)
    finally:
        progress.close()
    width = max(len(r[0]) for r in rows)
    print(f"  {'metric':<{width}}  {'builtin':>12}  {'mujoco':>12}")
    for name, a, b in rows:
        print(f"  {name:<{width}}  {a:>12}  {b:>12}")
    print("  wrote " + ", ".join(str(p) for p in paths))


def _cmd_export(args: argparse.Namespace) -> None:
    pinch = cli_pinch.single_pinch(args)
    if pinch is not None:
        cli_pinch.cmd_export_pinch(args, pinch)
        return
    from bionic_reflex.backends.mujoco import export_mjcf

    config = _single_config(args)
    target = check_file_target(args.file, "FILE")
    built = build(config)
    export_mjcf(built.plant, config.contact.object_angle_rad, target)
    print(f"wrote {args.file}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``bionic-reflex`` command; returns the exit status."""
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors (already printed)
        try:
            sys.stdout.flush()  # argparse ignores a closed pipe; the flush says so
        except BrokenPipeError:
            return _broken_pipe()
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    completed: list[str] = []  # scenarios whose result set was written before a failure
    status = 0
    try:
        if args.command is None:
            parser().print_help()
            status = EXIT_USAGE
        elif args.command == "list":
            _cmd_list()
        elif args.command == "show-config":
            pinch = cli_pinch.single_pinch(args)
            if pinch is not None:
                cli_pinch.cmd_show_pinch(pinch)
            else:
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
            status = cmd_export_c(args)
        elif args.command == "sweep":
            status = cmd_sweep(args)
        elif args.command == "tune":
            status = cmd_tune(args)
        sys.stdout.flush()  # a closed pipe is reported here, not at the interpreter's exit
    except BrokenPipeError:
        return _broken_pipe()
    except MissingExtraError as exc:
        print(f"bionic-reflex: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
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
    return status


def _broken_pipe() -> int:
    """The reader of stdout went away (``run | head``): stop quietly, as on SIGPIPE.

    Python's advice for a closed pipe: point stdout at the null device, so that the flush at
    the interpreter's exit does not raise again, and leave without a message.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):  # stdout has no file descriptor (replaced in a test)
        pass
    return EXIT_BROKEN_PIPE


def _kept(completed: list[str]) -> str:
    """For a failure message: the result sets already written in full by this command."""
    if not completed:
        return ""
    return f" (the result sets of {', '.join(completed)} were written in full before)"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

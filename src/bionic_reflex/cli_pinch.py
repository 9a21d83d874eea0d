"""The pinch scenarios' commands: ``run`` and ``compare`` of a two-finger pinch.

The pinch has its own registry (:data:`~bionic_reflex.scenario.pinch_build.PINCH_REGISTRY`);
:mod:`bionic_reflex.cli` dispatches a pinch name here. Every bad input is one line, raised
before the compile notice and before any file is written.
"""

from __future__ import annotations

import argparse

from bionic_reflex.progress import compile_notice
from bionic_reflex.runner import check_output_dir
from bionic_reflex.scenario.config import ConfigError, parse_override


def cmd_run_pinch(args: argparse.Namespace, completed: list[str]) -> None:
    """``run`` of the pinch scenarios (their own registry, built-in or MuJoCo backend)."""
    if args.config:
        raise ConfigError("--config: not available for the pinch scenarios yet")
    from bionic_reflex.pinch_runner import pinch_config, run_pinch  # matplotlib when it runs
    from bionic_reflex.scenario.pinch_build import build_pinch

    overrides = dict(parse_override(o) for o in args.overrides or [])
    out = check_output_dir(args.out)
    for name in args.names:  # a bad input is one line, before the compile notice
        build_pinch(pinch_config(name, overrides, args.conditions))
    compile_notice()
    completed.extend(run_pinch(args.names, out, overrides, args.backend, args.conditions))


def cmd_compare_pinch(args: argparse.Namespace) -> None:
    """``compare`` of a pinch scenario: its metrics on both backends, side by side."""
    if args.config:
        raise ConfigError("--config: not available for the pinch scenarios yet")
    from bionic_reflex.pinch_runner import compare_pinch, pinch_config
    from bionic_reflex.scenario.pinch_build import build_pinch

    overrides = dict(parse_override(o) for o in args.overrides or [])
    out = check_output_dir(args.out)
    build_pinch(pinch_config(args.name, overrides, args.conditions))  # errors before the notice
    compile_notice()
    print(f"comparing {args.name}: builtin and mujoco ...", flush=True)
    rows, paths = compare_pinch(args.name, out, overrides, args.conditions)
    width = max(len(r[0]) for r in rows)
    print(f"  {'metric':<{width}}  {'builtin':>12}  {'mujoco':>12}")
    for name, a, b in rows:
        print(f"  {name:<{width}}  {a:>12}  {b:>12}")
    print("  wrote " + ", ".join(str(p) for p in paths))

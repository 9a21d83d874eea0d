"""The pinch scenarios' commands: ``show-config``, ``run``, ``compare`` and ``export-mjcf``.

The pinch has its own registry (:data:`~bionic_reflex.scenario.pinch_build.PINCH_REGISTRY`)
and its own TOML (``kind = "pinch"``, :mod:`bionic_reflex.scenario.pinch_config`);
:mod:`bionic_reflex.cli` hands a command here when its NAME or its ``--config FILE`` is a pinch
(:func:`pinch_configs`). ``--conditions`` and ``--set`` apply as for any scenario. Every bad
input is one line, raised before the compile notice and before any file is written.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from bionic_reflex.progress import compile_notice
from bionic_reflex.runner import check_file_target, check_output_dir
from bionic_reflex.scenario.config import ConfigError, parse_override
from bionic_reflex.scenario.kinds import is_pinch, load_any_toml
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch
from bionic_reflex.scenario.pinch_config import PinchConfig, configured, pinch_to_toml


def pinch_configs(args: argparse.Namespace, names: Sequence[str]) -> list[PinchConfig] | None:
    """The pinch scenarios ``names`` and ``--config`` give, built to validate them.

    None when none of them is a pinch; ConfigError if pinch and single-finger scenarios are
    mixed, or two would write the same files.
    """
    loaded = load_any_toml(args.config) if getattr(args, "config", None) else None
    pinch = [n for n in names if n in PINCH_REGISTRY]
    if not pinch and not is_pinch(loaded):
        return None
    others = [n for n in names if n not in PINCH_REGISTRY]
    others += [args.config] if loaded is not None and not is_pinch(loaded) else []
    if others:
        given = [*pinch, *([args.config] if is_pinch(loaded) else [])]
        raise ConfigError(f"run the pinch scenario(s) {', '.join(given)} apart from the others")
    overrides = dict(parse_override(o) for o in args.overrides or [])
    configs = [*([loaded] if is_pinch(loaded) else []), *(PINCH_REGISTRY[n] for n in pinch)]
    configs = [configured(c, overrides, args.conditions) for c in configs]
    seen = [c.name for c in configs]
    twice = sorted({n for n in seen if seen.count(n) > 1})
    if twice:
        raise ConfigError(
            f"scenario name(s) {', '.join(twice)} given more than once: their files would "
            "overwrite each other"
        )
    for c in configs:  # every geometry check, before anything runs or is written
        build_pinch(c)
    return configs


def single_pinch(args: argparse.Namespace) -> PinchConfig | None:
    """The one pinch scenario a command works on (NAME or ``--config``), or None."""
    if args.name and args.config and (args.name in PINCH_REGISTRY):
        raise ConfigError("give a scenario NAME or --config FILE, not both")
    if args.name and args.config:
        return None  # the single-finger path says so too
    configs = pinch_configs(args, [args.name] if args.name else [])
    return configs[0] if configs else None


def cmd_show_pinch(config: PinchConfig) -> None:
    """``show-config`` of a pinch: its complete TOML, which ``run --config`` reads back."""
    sys.stdout.write(pinch_to_toml(config))


def cmd_run_pinch(
    args: argparse.Namespace, configs: list[PinchConfig], completed: list[str]
) -> None:
    """``run`` of pinch scenarios (built-in or MuJoCo backend)."""
    from bionic_reflex.pinch_runner import run_pinch  # matplotlib when it runs

    out = check_output_dir(args.out)
    compile_notice()
    completed.extend(run_pinch(configs, out, {}, args.backend))


def cmd_compare_pinch(args: argparse.Namespace, config: PinchConfig) -> None:
    """``compare`` of a pinch: its metrics on both backends side by side, and their overlay."""
    from bionic_reflex.pinch_runner import compare_pinch

    out = check_output_dir(args.out)
    compile_notice()
    print(f"comparing {config.name}: builtin and mujoco ...", flush=True)
    rows, paths = compare_pinch(config, out, {})
    width = max(len(r[0]) for r in rows)
    print(f"  {'metric':<{width}}  {'builtin':>12}  {'mujoco':>12}")
    for name, a, b in rows:
        print(f"  {name:<{width}}  {a:>12}  {b:>12}")
    print("  wrote " + ", ".join(str(p) for p in paths))


def cmd_export_pinch(args: argparse.Namespace, config: PinchConfig) -> None:
    """``export-mjcf`` of a pinch scenario."""
    from bionic_reflex.pinch_runner import export_pinch_mjcf

    export_pinch_mjcf(config, check_file_target(args.file, "FILE"))
    print(f"wrote {args.file}")

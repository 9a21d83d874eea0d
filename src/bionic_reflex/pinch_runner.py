"""Run the registered pinch scenarios and write their files (CSV, PNG, JSON), like ``run``."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from bionic_reflex.analysis.pinch_metrics import pinch_metrics
from bionic_reflex.runner import TAG_SEPARATOR
from bionic_reflex.scenario.fields import ConfigError
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, BuiltPinch, build_pinch
from bionic_reflex.scenario.pinch_config import PinchConfig, configured
from bionic_reflex.sim.result import write_file_set


def pinch_config(
    name: str, overrides: dict[str, Any] | None = None, conditions: str | None = None
) -> PinchConfig:
    """A registered pinch scenario under ``conditions``, with ``{"section.key": value}`` set."""
    if name not in PINCH_REGISTRY:
        known = ", ".join(PINCH_REGISTRY)
        raise ConfigError(f"unknown pinch scenario {name!r} (one of {known})")
    return configured(PINCH_REGISTRY[name], overrides, conditions)


def pinch_stem(built: BuiltPinch, backend: str = "builtin") -> str:
    """``NAME[--CONDITIONS][--mujoco]``: the stem of a pinch run's files."""
    name = built.config.name
    if built.config.conditions != "ideal":
        name = f"{name}{TAG_SEPARATOR}{built.config.conditions}"
    return name if backend == "builtin" else f"{name}{TAG_SEPARATOR}{backend}"


def simulate_on(built: BuiltPinch, backend: str) -> Any:
    """Run a built pinch on ``backend`` (``builtin`` or ``mujoco``)."""
    if backend == "builtin":
        return built.simulate()
    from bionic_reflex.backends.mujoco_pinch_sim import simulate_pinch_mujoco

    return simulate_pinch_mujoco(built.plant, built.controller, built.options, built.sensors)


def _lift(built: BuiltPinch) -> float:
    return built.plant.support.lift_time_s if built.plant.support else 0.0


def write_pinch(
    built: BuiltPinch, out_dir: Path, metrics: dict[str, Any], result: Any
) -> list[Path]:
    """Write NAME.csv, NAME.png and NAME.json together (or none of them)."""
    from bionic_reflex.plots.pinch import save_pinch_figure

    name = pinch_stem(built, str(result.info["backend"]))
    payload = {"scenario": name, "run": result.info, "metrics": metrics,
               "contact_angles_rad": list(built.contact_angles_rad)}  # fmt: skip
    writers = {
        f"{name}.csv": result.write_csv,
        f"{name}.png": lambda p: save_pinch_figure(result, name, str(p)),
        f"{name}.json": lambda p: p.write_text(json.dumps(payload, indent=2) + "\n"),
    }
    return write_file_set(out_dir, writers)


def run_pinch(
    names: Sequence[str | PinchConfig],
    out: Path,
    overrides: dict[str, Any],
    backend: str,
    conditions: str | None = None,
) -> list[str]:
    """Build every scenario (a name or a config) first, then run and write.

    Every error is raised before anything is written. Under non-ideal conditions the files are
    named ``NAME--CONDITIONS.*``.
    """
    if backend not in ("builtin", "mujoco"):
        raise ConfigError(f"--backend {backend}: the pinch runs on builtin or mujoco")
    built = [
        build_pinch(
            pinch_config(n, overrides, conditions)
            if isinstance(n, str)
            else configured(n, overrides, conditions)
        )
        for n in names
    ]
    lines = []
    for b in built:
        start = time.perf_counter()
        print(f"running {b.config.name} ({backend}, {b.config.conditions}) ...", flush=True)
        result = simulate_on(b, backend)
        metrics = pinch_metrics(result, _lift(b))
        paths = write_pinch(b, out, metrics, result)
        print(f"{b.config.name} ({backend}): done in {time.perf_counter() - start:.2f} s")
        for key, value in metrics.items():
            print(
                f"  {key:<28} {value:.6g}" if isinstance(value, float) else f"  {key:<28} {value}"
            )
        print("  wrote " + ", ".join(str(p) for p in paths))
        lines.append(b.config.name)
    return lines


def export_pinch_mjcf(config: str | PinchConfig, target: Path) -> None:
    """Write a pinch scenario's MJCF to ``target`` (whole, or not at all)."""
    from bionic_reflex.backends.mujoco_pinch import pinch_mjcf

    built = build_pinch(pinch_config(config) if isinstance(config, str) else configured(config))
    text = pinch_mjcf(built.plant)
    partial = target.with_name(f".{target.name}.partial")
    try:
        partial.write_text(text)
        os.replace(partial, target)
    finally:
        partial.unlink(missing_ok=True)


def compare_pinch(
    name: str | PinchConfig, out: Path, overrides: dict[str, Any], conditions: str | None = None
) -> tuple[list[tuple[str, str, str]], list[Path]]:
    """Run a pinch scenario on both backends; write ``STEM-compare.csv``, ``.json`` and ``.png``.

    All three or none. The table has one row per metric (metric, builtin, mujoco); the figure
    is both runs overlaid (:func:`~bionic_reflex.plots.pinch.pinch_overlay_figure`).
    """
    from bionic_reflex.plots.pinch import pinch_overlay_figure
    from bionic_reflex.plots.style import save_figure
    from bionic_reflex.sim.result import atomic_writer, write_json

    config = name if isinstance(name, PinchConfig) else pinch_config(name)
    built = build_pinch(configured(config, overrides, conditions))
    runs = {b: simulate_on(built, b) for b in ("builtin", "mujoco")}
    metrics = {b: pinch_metrics(r, _lift(built)) for b, r in runs.items()}
    rows = [
        (k, _cell(metrics["builtin"].get(k)), _cell(metrics["mujoco"].get(k)))
        for k in dict.fromkeys([*metrics["builtin"], *metrics["mujoco"]])
    ]
    stem = f"{pinch_stem(built)}-compare"

    def write_table(path: Path) -> None:
        with atomic_writer(path) as handle:
            handle.write("metric,builtin,mujoco\n")
            for row in rows:
                handle.write(",".join(row) + "\n")

    payload = {"scenario": built.config.name, **metrics}
    marks = [(built.config.grasp.grasp_time_s, "grasp"), (_lift(built), "lift")]
    times, masses = built.plant.grasped.mass_kg.arrays()
    marks += [(float(t), f"{1e3 * m:g} g") for t, m in zip(times[1:], masses[1:], strict=True)]
    title = f"{pinch_stem(built)}: builtin and mujoco"

    def write_figure(path: Path) -> None:
        figure = pinch_overlay_figure([runs["builtin"], runs["mujoco"]], title, marks)
        save_figure(figure, str(path))

    paths = write_file_set(
        out,
        {
            f"{stem}.csv": write_table,
            f"{stem}.json": lambda p: write_json(p, payload),
            f"{stem}.png": write_figure,
        },
    )
    return rows, paths


def _cell(value: Any) -> str:
    return "" if value is None else f"{value:.6g}" if isinstance(value, float) else str(value)

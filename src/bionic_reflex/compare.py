"""Run one scenario on both backends and put their metrics and curves side by side."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from bionic_reflex.report import detail_rows
from bionic_reflex.runner import ScenarioRun, run_scenario
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.sim.result import atomic_writer, write_file_set, write_json


def compare_backends(
    config: ScenarioConfig,
    out_dir: str | Path,
    stem: str | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> tuple[list[tuple[str, str, str]], list[Path]]:
    """Run ``config`` on the built-in model and on MuJoCo; write a table and an overlay figure.

    Writes ``NAME-compare.csv`` (metric, builtin, mujoco), ``NAME-compare.json``,
    ``NAME-compare.png`` (the scenario's figure with both runs overlaid) and
    ``NAME-compare-diff.png`` (MuJoCo minus built-in against time) in ``out_dir``, all four
    or none (:func:`~bionic_reflex.sim.result.write_file_set`). ``NAME`` is ``stem`` if given
    (the CLI passes :func:`~bionic_reflex.runner.result_stem`), else the scenario's name.
    ``progress(simulated_s, duration_s)`` follows the MuJoCo run.

    Returns
    -------
    rows : list of (metric, builtin value, mujoco value)
    paths : list of Path
        The files written.
    """
    from bionic_reflex.plots.paper import difference_figure, save_figure, scenario_figure

    runs: dict[str, ScenarioRun] = {
        "builtin": run_scenario(config, backend="builtin"),
        "mujoco": run_scenario(config, backend="mujoco", progress=progress),
    }
    left = dict(detail_rows(runs["builtin"].metrics))  # "n/a (no slip)", not "arrested yes"
    right = dict(detail_rows(runs["mujoco"].metrics))
    rows = [(k, left.get(k, ""), right.get(k, "")) for k in dict.fromkeys([*left, *right])]
    stem = f"{stem or config.name}-compare"

    def write_table(path: Path) -> None:
        with atomic_writer(path) as handle:
            handle.write("metric,builtin,mujoco\n")
            for row in rows:
                handle.write(",".join(row) + "\n")

    payload = {
        "scenario": config.name,
        "builtin": {"run": runs["builtin"].result.info, "metrics": runs["builtin"].metrics},
        "mujoco": {"run": runs["mujoco"].result.info, "metrics": runs["mujoco"].metrics},
    }
    both = [runs["builtin"].result, runs["mujoco"].result]
    paths = write_file_set(
        out_dir,
        {
            f"{stem}.csv": write_table,
            f"{stem}.json": lambda p: write_json(p, payload),
            f"{stem}.png": lambda p: save_figure(scenario_figure(config, both), str(p)),
            f"{stem}-diff.png": lambda p: save_figure(difference_figure(both[0], both[1]), str(p)),
        },
    )
    return rows, paths


def compare_paths(out_dir: str | Path, name: str) -> list[Path]:
    """The files :func:`compare_backends` writes for stem (or scenario name) ``name``."""
    stem = f"{name}-compare"
    return [Path(out_dir) / f"{stem}{end}" for end in (".csv", ".json", ".png", "-diff.png")]

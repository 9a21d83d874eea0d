"""The README's sweep figures (``docs/figures/sweeps``) from the specs in ``docs/sweeps``.

Runs each spec into ``WORK/NAME``, or reads the table ``WORK/NAME/sweep.parquet`` of an earlier
run when there is one (to redraw the figures only), then draws the figures the README shows under
their README names::

    .venv/bin/python benchmarks/sweep_figures.py [WORK] [NAME ...]

``WORK`` defaults to ``sweeps``; the names default to every spec below. The two Monte Carlo specs
are 1000 runs each (about 30 s on 2 idle cores), the others 90-132 runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

from bionic_reflex.plots.paper import save_figure
from bionic_reflex.plots.sweep import ecdf_figure, heatmap_figure
from bionic_reflex.study.executors import LocalExecutor
from bionic_reflex.study.sweep import run_sweep
from bionic_reflex.study.sweep_spec import load_spec

SLIP, ARREST = "mean_slip_per_event_m", "worst_arrest_time_s"
RATE, NOISE = "simulation.control_rate_hz", "sensors.slip_velocity_noise_rms_m_s"
GAIN, STIFFNESS = "reflex.slip_gain_per_s", "contact.stiffness_n_per_m"
LOAD, ESTIMATE = "object.mass_over_mu_kg[1]", "reflex.initial_estimate_kg"
FORCE = "metrics.reflex.load_steps.0.peak_force_over_holding"

# spec -> [(figure name, kind, metric, x key, y key)]; an ECDF has no axes keys.
FIGURES: dict[str, list[tuple[str, str, str, str, str]]] = {
    "rate-x-noise": [
        ("rate-x-noise-slip", "heatmap", SLIP, NOISE, RATE),
        ("rate-x-noise-force", "heatmap", FORCE, NOISE, RATE),
    ],
    "rate-x-b": [
        ("rate-x-b-slip", "heatmap", SLIP, GAIN, RATE),
        ("rate-x-b-arrest", "heatmap", ARREST, GAIN, RATE),
    ],
    "load-step-x-estimate": [
        ("load-step-x-estimate-slip", "heatmap", SLIP, ESTIMATE, LOAD),
        ("load-step-x-estimate-arrest", "heatmap", ARREST, ESTIMATE, LOAD),
    ],
    "stiffness-x-b": [
        ("stiffness-x-b-slip", "heatmap", SLIP, GAIN, STIFFNESS),
        ("stiffness-x-b-arrest", "heatmap", ARREST, GAIN, STIFFNESS),
    ],
    "real-hand-monte-carlo-robust": [
        ("real-hand-monte-carlo-robust-slip", "ecdf", SLIP, "", ""),
        ("real-hand-monte-carlo-robust-arrest", "ecdf", ARREST, "", ""),
    ],
    "real-hand-monte-carlo-load": [
        ("real-hand-monte-carlo-load-slip", "ecdf", SLIP, "", ""),
        ("real-hand-monte-carlo-load-arrest", "ecdf", ARREST, "", ""),
    ],
    "real-hand-monte-carlo-paper": [
        ("real-hand-monte-carlo-paper-slip", "ecdf", SLIP, "", ""),
        ("real-hand-monte-carlo-paper-arrest", "ecdf", ARREST, "", ""),
    ],
}


def main() -> None:
    work = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("sweeps")
    names = sys.argv[2:] or list(FIGURES)
    out = Path("docs/figures/sweeps")
    out.mkdir(parents=True, exist_ok=True)
    for name in names:
        stored = work / name / "sweep.parquet"
        if stored.is_file():
            import pandas as pd

            table = pd.read_parquet(stored)
        else:
            spec = load_spec(Path("docs/sweeps") / f"{name}.toml")
            table = run_sweep(spec, work / name, executor=LocalExecutor(), progress=False).table
        for figure, kind, metric, x_key, y_key in FIGURES[name]:
            if kind == "heatmap":
                fig = heatmap_figure(table, x_key, y_key, metric)
            else:
                fig = ecdf_figure(table, metric)
            save_figure(fig, str(out / f"{figure}.png"))
            print(f"{name}: wrote {out / figure}.png", flush=True)


if __name__ == "__main__":
    main()

"""How the paper's law degrades under real-hand conditions: one row per set of conditions.

The conditions are the ``real-hand`` preset taken apart: the paper's world (10 kHz, ideal), the
preset's control rate alone (1 kHz), then at 1 kHz each kind of non-ideality of the preset alone
(sensor noise, bias, quantisation, delay, bandwidth; joint friction; motor lag), then all of
them (``real-hand``). Each row runs ``force-tracking`` and ``slip-reflex`` under those conditions
on the built-in model and reports the force settling, the steady force error, the slip arrest
and distance per load step, ``m_hat`` at the end and the grasp's outcome
(:func:`~bionic_reflex.analysis.metrics.grasp_outcome`).

Run ``python -m bionic_reflex.analysis.degradation`` to print the table (Markdown) that the docs
show (they compute it when they are built); it takes a few seconds once the kernels are compiled.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from bionic_reflex.analysis.metrics import scenario_metrics
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.scenario.presets import preset_overrides
from bionic_reflex.scenario.registry import get_scenario
from bionic_reflex.sim.simulate import SimulationError

RATE_KEY = "simulation.control_rate_hz"
SUBSTEPS_KEY = "simulation.integration_substeps"
SEED_KEY = "sensors.seed"

# Kind of non-ideality -> which dotted keys of a preset belong to it.
KINDS: dict[str, Callable[[str], bool]] = {
    "sensor noise": lambda k: k.startswith("sensors.") and "_noise_rms_" in k,
    "sensor bias": lambda k: k.startswith("sensors.") and "_bias_" in k,
    "quantisation": lambda k: k.startswith("sensors.") and "_quantisation_step_" in k,
    "sensor delay": lambda k: k.startswith("sensors.") and k.endswith("_delay_s"),
    "sensor bandwidth": lambda k: k.startswith("sensors.") and k.endswith("_bandwidth_hz"),
    "joint friction": lambda k: k.startswith("actuation.joint_"),
    "motor lag": lambda k: k == "actuation.motor_bandwidth_hz",
}


def degradation_conditions(preset: str = "real-hand") -> list[tuple[str, dict[str, Any]]]:
    """``(label, overrides)`` of each row: ideal, the rate alone, each kind alone, all."""
    full = preset_overrides(preset)
    # The rate comes with the preset's plant integration step, so every row integrates alike.
    rate = {k: full[k] for k in (RATE_KEY, SUBSTEPS_KEY) if k in full}
    seed = {SEED_KEY: full[SEED_KEY]} if SEED_KEY in full else {}
    rows: list[tuple[str, dict[str, Any]]] = [("ideal (paper, 10 kHz)", {})]
    if rate:
        rows.append((f"{full[RATE_KEY] / 1000:g} kHz control", dict(rate)))
    for kind, belongs in KINDS.items():
        keys = {k: v for k, v in full.items() if belongs(k)}
        if keys:
            rows.append((f"+ {kind}", {**rate, **keys, **seed}))
    rows.append((f"{preset} (all)", dict(full)))
    return rows


def _run(config: ScenarioConfig) -> dict[str, Any] | str:
    try:
        result = build(config).simulate()
    except SimulationError as exc:
        return f"diverged ({exc})"
    return scenario_metrics(config, result)


def degradation_row(overrides: dict[str, Any]) -> dict[str, Any]:
    """The metrics of force-tracking and slip-reflex under ``overrides``, flattened."""
    force = _run(get_scenario("force-tracking").with_overrides(overrides))
    slip = _run(get_scenario("slip-reflex").with_overrides(overrides))
    row: dict[str, Any] = {}
    if isinstance(force, str):
        row["force"] = force
    else:
        steps = force["force"]["force_steps"]
        row["force_settling_2n_s"] = steps[0]["settling_time_2pct_s"]
        row["force_error_rms_n"] = [
            s["steady_state_error_rms_pct"] * s["target_n"] / 100.0 for s in steps
        ]
    if isinstance(slip, str):
        row["slip"] = slip
    else:
        events = slip["reflex"]["load_steps"]
        first = events[0]
        row["slip_arrest_70g_s"] = (
            first["slip_arrest_time_s"] if first["slipped"] and first["arrested"] else None
        )
        row["slipped_70g"] = first["slipped"]
        row["slip_per_event_m"] = [e["slip_distance_m"] for e in events]
        row["m_hat_end_kg"] = slip["grasp"]["m_over_mu_estimate_end_kg"]
        row["outcome"] = slip["grasp"]["outcome"]
    return row


def _ms(value: float | None) -> str:
    return "never" if value is None or math.isnan(value) else f"{value * 1e3:.0f} ms"


def _force(value: float) -> str:
    if value >= 1.0:
        return f"{value:.3g} N"
    return f"{value * 1e3:.3g} mN" if value >= 1e-6 else "< 0.001 mN"


def _mm(value: float) -> str:
    return f"{value * 1e3:.3g}" if value < 1.0 else f"{value:.3g} m"


def degradation_table(preset: str = "real-hand") -> str:
    """The degradation table as Markdown."""
    lines = [
        "| conditions | force settling (2 N) | steady force error RMS, 2 N / 5 N | "
        "slip arrest (70 g) | slip per event, 70 g / 80 g (mm) | m_hat at the end | outcome |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label, overrides in degradation_conditions(preset):
        r = degradation_row(overrides)
        if "force" in r:
            settle, rms = r["force"], ""
        else:
            settle = _ms(r["force_settling_2n_s"])
            rms = " / ".join(_force(v) for v in r["force_error_rms_n"])
        if "slip" in r:
            cells = [r["slip"], "", "", ""]
        else:
            cells = [
                _ms(r["slip_arrest_70g_s"]) if r["slipped_70g"] else "no slip",
                " / ".join(_mm(v) for v in r["slip_per_event_m"]),
                f"{r['m_hat_end_kg'] * 1e3:.4g} g",
                r["outcome"],
            ]
        lines.append("| " + " | ".join([label, settle, rms, *cells]) + " |")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover - a report, run on demand
    print(degradation_table())

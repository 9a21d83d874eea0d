"""Issue 11's targets under the ``real-hand`` preset, paper's law against the robust laws.

Runs every target's scenario over sensor seeds 0-9 (force targets also at 3, 10 and 30 kN/m)
on the built-in model and prints the range of each claim of ``study/real_hand_claims.py``, the
numbers of the README's target table. The robustness map is the sweep
``docs/sweeps/real-hand-monte-carlo-*.toml``. Takes about a minute::

    .venv/bin/python benchmarks/real_hand_targets.py
"""

from __future__ import annotations

import math

from bionic_reflex.analysis import real_hand_claims as claims
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.registry import resolve

SEEDS = range(10)
LAWS = {"paper": "-real-hand", "robust": "-real-hand-robust"}
HOLD = {"object.mass_over_mu_times_s": [0.0]}


def _run(name: str, overrides: dict):
    config = resolve(name).with_overrides(overrides)
    return config, run_scenario(config).result


def _span(values: list[float], scale: float = 1.0, digits: int = 3) -> str:
    finite = [v * scale for v in values if math.isfinite(v)]
    text = f"{min(finite):.{digits}g}-{max(finite):.{digits}g}" if finite else "none"
    missing = len(values) - len(finite)
    return text + (f" ({missing} of {len(values)} never)" if missing else "")


def measure(law: str) -> dict[str, str]:
    suffix = LAWS[law]
    out: dict[str, str] = {}
    settle: list[list[float]] = [[], []]
    rest: list[float] = []
    for stiffness in (3e3, 1e4, 3e4):
        for seed in SEEDS:
            o = {"contact.stiffness_n_per_m": stiffness, "sensors.seed": seed}
            config, result = _run("force-tracking" + suffix, o)
            s = claims.force_settling_claim(config, result).measured
            settle[0].append(s[0])
            settle[1].append(s[1])
            rest.extend(claims.force_rest_error_claim(config, result).measured)
    out["settling 2 N / 5 N (ms)"] = f"{_span(settle[0], 1e3)} / {_span(settle[1], 1e3)}"
    out["rest error RMS (%)"] = _span(rest, 100.0)
    per_step: dict[str, list[list[float]]] = {}
    for seed in SEEDS:
        config, result = _run("slip-reflex" + suffix, {"sensors.seed": seed})
        for name, claim in (
            ("arrest (ms)", claims.slip_arrest_claim),
            ("slip per event (mm)", claims.slip_distance_claim),
            ("overshoot (%)", claims.grip_overshoot_claim),
            ("m_hat error after event (%)", claims.estimate_after_event_claim),
        ):
            values = per_step.setdefault(name, [[], []])
            for i, v in enumerate(claim(config, result).measured):
                values[i].append(v)
    scales = {"arrest (ms)": 1e3, "slip per event (mm)": 1e3}
    for name, (first, second) in per_step.items():
        k = scales.get(name, 100.0)
        out[name + ", +40 % / +14 %"] = f"{_span(first, k)} / {_span(second, k)}"
    bounded, recovery, relax = [], {0.03: [], 0.1: []}, {0.03: [], 0.1: []}
    for seed in SEEDS:
        o = {**HOLD, "object.mass_over_mu_kg": [0.08], "reflex.initial_estimate_kg": 0.08,
             "simulation.duration_s": 60.0, "sensors.seed": seed}  # fmt: skip
        config, result = _run("slip-reflex" + suffix, o)
        bounded.append(claims.estimate_bounded_claim(config, result).measured[0])
        for initial in (0.03, 0.1):
            o = {**HOLD, "object.mass_over_mu_kg": [0.05], "reflex.initial_estimate_kg": initial,
                 "simulation.duration_s": 4.0, "sensors.seed": seed}  # fmt: skip
            config, result = _run("slip-reflex" + suffix, o)
            recovery[initial].append(claims.estimate_recovery_claim(config, result).measured[0])
            relax[initial].append(claims.relaxation_claim(config, result).measured[0])
    out["60 s hold: m_hat error (%)"] = _span(bounded, 100.0)
    for initial in (0.03, 0.1):
        out[f"from {initial * 1e3:g} g: m_hat error (%)"] = _span(recovery[initial], 100.0)
        out[f"from {initial * 1e3:g} g: relaxed within (s)"] = _span(relax[initial])
    return out


def main() -> None:
    paper, robust = measure("paper"), measure("robust")
    print("| target | paper's law | robust laws |\n| --- | --- | --- |")
    for key in robust:
        print(f"| {key} | {paper[key]} | {robust[key]} |")


if __name__ == "__main__":
    main()

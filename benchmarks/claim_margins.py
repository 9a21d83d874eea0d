"""Convergence study behind the margins of the paper-claim checks (``study/claims.py``).

Runs each paper scenario on the built-in model at the registered settings (the reference), with
the integration step halved, and on MuJoCo, and prints every quantity the claims bound: the
three values, the two differences and the margin they justify,
``max(2 max(|halved - ref|, |mujoco - ref|), floor)``, the floor the record resolution (1 ms)
for times and a resolution far below any effect for the rest (1e-3 %, 0.1 um, 1 um/s,
0.1 mN). MuJoCo's slip-reflex run sets ``reflex.slip_threshold_m_s = 1e-7``: below that speed
MuJoCo's soft friction no longer slides like Coulomb friction (README, "Validation on MuJoCo").
Takes about 20 s::

    .venv/bin/python benchmarks/claim_margins.py
"""

from __future__ import annotations

from bionic_reflex.analysis.claims import RECORD_PERIOD_S, check_claims
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.registry import PAPER_SCENARIOS

FLOORS = (  # by the quantity's unit suffix, most specific first
    ("_m_s", 1e-6),
    ("_pct", 1e-3),
    ("_m", 1e-7),
    ("_n", 1e-4),
    ("_s", RECORD_PERIOD_S),
)
MUJOCO_OVERRIDES = {"slip-reflex": {"reflex": {"slip_threshold_m_s": 1e-7}}}


def _measured(scenario: str, **overrides) -> dict[str, float | None]:
    backend = overrides.pop("backend", "builtin")
    run = run_scenario(scenario, backend=backend, **overrides)
    return {
        f"{check.figure}: {b.quantity}": b.measured
        for check in check_claims(scenario, run.result)
        for b in check.bounds
    }


def main() -> None:
    header = f"{'quantity':<58} {'reference':>11} {'halved':>11} {'mujoco':>11} {'margin':>10}"
    print(header)
    for name in PAPER_SCENARIOS:
        ref = _measured(name)
        halved = _measured(name, simulation={"integration_substeps": 2})
        mujoco = _measured(name, backend="mujoco", **MUJOCO_OVERRIDES.get(name, {}))
        for key, value in ref.items():
            h, m = halved[key], mujoco[key]
            if value is None or h is None or m is None:
                print(f"{key:<58} {value!s:>11} {h!s:>11} {m!s:>11}")
                continue
            spread = max(abs(h - value), abs(m - value))
            floor = next(v for suffix, v in FLOORS if key.endswith(suffix))
            margin = max(2.0 * spread, floor)
            print(f"{key:<58} {value:>11.5g} {h:>11.5g} {m:>11.5g} {margin:>10.3g}")


if __name__ == "__main__":
    main()

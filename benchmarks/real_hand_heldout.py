"""The real-hand targets of the robust laws on held-out sensor seeds, as tables.

Runs the registered ``slip-reflex-real-hand-robust`` scenario (its +40 % and +14 % load steps)
and ``force-tracking-real-hand-robust`` (at 3, 10 and 30 kN/m) on every seed of
:data:`bionic_reflex.analysis.seeds.EVALUATION_SEEDS` (or ``--seeds A B``, a range) and
prints, per target, the range of the measured values and the rate met. Nothing is tuned
here; the seeds are the ones no tuning used. About 20 s for the 20 seeds on one core.

    PYTHONPATH=src python benchmarks/real_hand_heldout.py [--seeds 1000 1100]
"""

from __future__ import annotations

import argparse
import sys

from bionic_reflex.analysis import real_hand_claims as claims
from bionic_reflex.analysis.seeds import EVALUATION_SEEDS
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.registry import resolve

SCENARIO = "slip-reflex-real-hand-robust"
TARGETS = (
    ("arrest within 60 ms", claims.slip_arrest_claim, 1e3, "ms"),
    ("slip per event", claims.slip_distance_claim, 1e3, "mm"),
    ("grip overshoot at most 30 %", claims.grip_overshoot_claim, 100.0, "%"),
    ("m_hat within 10 % after the event", claims.estimate_after_event_claim, 100.0, "%"),
)


def measure(seeds: range) -> dict[str, list[tuple[float, ...]]]:
    """Per target, the measured values (one per load step) of each seed's run."""
    out: dict[str, list[tuple[float, ...]]] = {name: [] for name, *_ in TARGETS}
    for seed in seeds:
        config = resolve(SCENARIO, **{"sensors.seed": seed})
        result = run_scenario(config).result
        for name, claim, _, _ in TARGETS:
            out[name].append(claim(config, result).measured)
        print(f"seed {seed} done", file=sys.stderr, flush=True)
    return out


def force_table(seeds: range) -> list[str]:
    """Force tracking at 3, 10 and 30 kN/m on each seed: 2 % settling and RMS error at rest."""
    lines = [
        f"force-tracking-real-hand-robust, sensor seeds {seeds.start}-{seeds.stop - 1} (held out)",
        "| stiffness | 2 % settling | within 60 ms | RMS error at rest | within 1 % |",
        "| --- | --- | --- | --- | --- |",
    ]
    for stiffness in (3e3, 1e4, 3e4):
        settle: list[float] = []
        rest: list[float] = []
        for seed in seeds:
            config = resolve(
                "force-tracking-real-hand-robust",
                **{"sensors.seed": seed, "contact.stiffness_n_per_m": stiffness},
            )
            result = run_scenario(config).result
            settle += claims.force_settling_claim(config, result).measured
            rest += claims.force_rest_error_claim(config, result).measured
        lines.append(
            f"| {stiffness / 1e3:g} kN/m | {min(settle) * 1e3:.0f}-{max(settle) * 1e3:.0f} ms | "
            f"{sum(t <= 0.06 for t in settle)}/{len(settle)} | "
            f"{min(rest) * 100:.2f}-{max(rest) * 100:.2f} % | "
            f"{sum(e <= 0.01 for e in rest)}/{len(rest)} |"
        )
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", nargs=2, type=int, metavar=("FIRST", "STOP"))
    args = parser.parse_args()
    seeds = range(*args.seeds) if args.seeds else EVALUATION_SEEDS
    values = measure(seeds)
    limits = {"arrest within 60 ms": 0.06, "grip overshoot at most 30 %": 0.3,
              "m_hat within 10 % after the event": 0.1, "slip per event": 1e-3}  # fmt: skip
    print(f"{SCENARIO}, sensor seeds {seeds.start}-{seeds.stop - 1} (held out)")
    print("| target | +40 % step: range | met | +14 % step: range | met |")
    print("| --- | --- | --- | --- | --- |")
    for name, _, scale, unit in TARGETS:
        cells = []
        for event in (0, 1):
            v = [m[event] for m in values[name]]
            met = sum(x <= limits[name] for x in v)
            cells += [f"{min(v) * scale:.3g}-{max(v) * scale:.3g} {unit}", f"{met}/{len(v)}"]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print()
    print("\n".join(force_table(seeds)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The registered real-hand pinches on the held-out sensor seeds (analysis/seeds.py).

For each ``pinch-*-real-hand-*`` scenario and each of the 20 EVALUATION_SEEDS: the outcome,
the object's drop, the final squeeze and the squeeze the final load needs at the contacts'
friction (``m g / (2 mu)``). Nothing is tuned on these seeds. About 4 s a run (80 runs).

    PYTHONPATH=src python benchmarks/pinch_real_hand.py [SCENARIO ...]
"""

from __future__ import annotations

import sys

from bionic_reflex.analysis.pinch_metrics import pinch_metrics
from bionic_reflex.analysis.seeds import EVALUATION_SEEDS
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch


def main(names: list[str]) -> None:
    names = names or [n for n in PINCH_REGISTRY if "-real-hand-" in n]
    for name in names:
        config = PINCH_REGISTRY[name]
        need = config.object.mass_kg[-1] * 9.81 / (2.0 * config.contact.friction_coefficient)
        held, drops, ratios = 0, [], []
        print(f"{name} (squeeze the final load needs: {need:.3f} N)")
        for seed in EVALUATION_SEEDS:
            built = build_pinch(config.with_overrides({"simulation.sensor_seed": seed}))
            result = built.simulate()
            m = pinch_metrics(result, config.support.lift_time_s)
            squeeze = float(m["internal_force_final_n"])
            held += m["outcome"] == "held"
            drops.append(float(m["object_drop_m"]))
            ratios.append(squeeze / need)
            print(
                f"  seed {seed}: {m['outcome']:7s} drop {m['object_drop_m'] * 1e3:8.3f} mm  "
                f"squeeze {squeeze:.3f} N ({squeeze / need:.2f} x need)"
            )
        n = len(EVALUATION_SEEDS)
        print(
            f"  held {held}/{n}; drop {min(drops) * 1e3:.3f} .. {max(drops) * 1e3:.3f} mm; "
            f"squeeze {min(ratios):.2f} .. {max(ratios):.2f} x need"
        )


if __name__ == "__main__":
    main(sys.argv[1:])

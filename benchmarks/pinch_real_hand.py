"""The registered real-hand pinches on the held-out sensor seeds (analysis/seeds.py).

For each ``pinch-*-real-hand-*`` scenario and each of the 20 EVALUATION_SEEDS: the outcome,
the object's drop, the final squeeze and the squeeze the final load needs at the contacts'
friction (``m g / (2 mu)``), the largest sideways offset and rotation after the lift. Nothing
is tuned on these seeds. Under a second a run (80 runs). ``SECTION.KEY=VALUE`` arguments
override keys of every scenario (a number), e.g. ``contact.stiffness_n_per_m=2700``.

    PYTHONPATH=src python benchmarks/pinch_real_hand.py [SCENARIO ...] [SECTION.KEY=VALUE ...]
"""

from __future__ import annotations

import sys

import numpy as np

from bionic_reflex.analysis.pinch_metrics import pinch_metrics
from bionic_reflex.analysis.seeds import EVALUATION_SEEDS
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch


def main(args: list[str]) -> None:
    overrides = {a.split("=")[0]: float(a.split("=")[1]) for a in args if "=" in a}
    names = [a for a in args if "=" not in a] or [n for n in PINCH_REGISTRY if "-real-hand-" in n]
    for name in names:
        config = PINCH_REGISTRY[name].with_overrides(overrides)
        need = config.object.mass_kg[-1] * 9.81 / (2.0 * config.contact.friction_coefficient)
        held, drops, ratios, offsets, turns = 0, [], [], [], []
        print(f"{name} {overrides or ''}(squeeze the final load needs: {need:.3f} N)")
        for seed in EVALUATION_SEEDS:
            built = build_pinch(config.with_overrides({"simulation.sensor_seed": seed}))
            result = built.simulate()
            m = pinch_metrics(result, config.support.lift_time_s)
            squeeze = float(m["internal_force_final_n"])
            after = result["time_s"] > config.support.lift_time_s
            offset = float(np.max(np.abs(result["object_x_m"][after])))
            turn = float(np.max(np.abs(result["object_angle_rad"][after])))
            held += m["outcome"] == "held"
            drops.append(float(m["object_drop_m"]))
            ratios.append(squeeze / need)
            offsets.append(offset)
            turns.append(turn)
            print(
                f"  seed {seed}: {m['outcome']:7s} drop {m['object_drop_m'] * 1e3:8.3f} mm  "
                f"squeeze {squeeze:.3f} N ({squeeze / need:.2f} x need)  "
                f"offset {offset * 1e3:.2f} mm  rotation {turn * 1e3:.2f} mrad"
            )
        n = len(EVALUATION_SEEDS)
        print(
            f"  held {held}/{n}; drop {min(drops) * 1e3:.3f} .. {max(drops) * 1e3:.3f} mm; "
            f"squeeze {min(ratios):.2f} .. {max(ratios):.2f} x need; largest offset "
            f"{max(offsets) * 1e3:.2f} mm, rotation {max(turns) * 1e3:.2f} mrad"
        )


if __name__ == "__main__":
    main(sys.argv[1:])

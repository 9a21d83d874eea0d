"""Speed of a 15 s pinch run against the single finger's 15 s run, warm, in one process.

Times ``simulate`` of the registered ``grasp-and-lift`` scenario (one finger, the same 1 ms
control period) and ``pinch-lift`` (two fingers and the free object at 10 integration steps
per period) and prints their ratio, and the pinch at the single finger's integration step.
Timing on a shared machine is noisy: take the best of ``--repeat`` runs.
Run: ``.venv/bin/python benchmarks/bench_pinch.py``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch
from bionic_reflex.scenario.registry import resolve
from bionic_reflex.sim.simulate import simulate


def _best(run: Callable[[], object], repeat: int) -> float:
    run()  # compile and warm up
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    single = resolve("grasp-and-lift", simulation={"duration_s": 15.0})
    built = build(single)
    t_single = _best(lambda: simulate(built.plant, built.controller, built.options), args.repeat)
    steps = single.simulation.integration_substeps
    pinch = build_pinch(PINCH_REGISTRY["pinch-lift"])
    t_pinch = _best(pinch.simulate, args.repeat)
    same = build_pinch(
        PINCH_REGISTRY["pinch-lift"].with_overrides({"simulation.integration_substeps": steps})
    )
    t_same = _best(same.simulate, args.repeat)
    print(f"single finger, grasp-and-lift 15 s ({steps} step/period): {t_single:.3f} s")
    print(f"pinch-lift 15 s (10 steps/period):                  {t_pinch:.3f} s")
    print(f"pinch-lift 15 s ({steps} step/period):                   {t_same:.3f} s")
    print(f"ratio pinch / single at the pinch's step: {t_pinch / t_single:.1f}x")
    print(f"ratio pinch / single at the same step:    {t_same / t_single:.1f}x")


if __name__ == "__main__":
    main()

"""Speed of a 15 s pinch run against the single finger's 15 s run, warm, in one process.

Times ``simulate`` of the registered ``grasp-and-lift`` scenario (one finger, the same 1 ms
control period) and ``pinch-lift`` (two fingers and the free object at its default
integration steps), back to back, ``--repeat`` times, and prints the medians and the median of
the ratios, on the wall clock and the process's CPU time (less sensitive to other processes),
and the pinch at the single finger's integration step.
Timing on a shared machine is noisy: compare ratios measured in one run.
Run: ``.venv/bin/python benchmarks/bench_pinch.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch
from bionic_reflex.scenario.registry import resolve
from bionic_reflex.sim.simulate import simulate


def _timed(run: Callable[[], object]) -> tuple[float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    run()
    return time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    single = resolve("grasp-and-lift", simulation={"duration_s": 15.0})
    built = build(single)
    steps = built.options.integration_substeps
    pinch = build_pinch(PINCH_REGISTRY["pinch-lift"])
    same = build_pinch(
        PINCH_REGISTRY["pinch-lift"].with_overrides({"simulation.integration_substeps": steps})
    )
    runs: dict[str, Callable[[], object]] = {
        "single": lambda: simulate(built.plant, built.controller, built.options),
        "pinch": pinch.simulate,
        "same": same.simulate,
    }
    for run in runs.values():
        run()  # compile and warm up
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in runs}
    for _ in range(args.repeat):
        for name, run in runs.items():
            times[name].append(_timed(run))
    pinch_steps = pinch.options.integration_substeps
    labels = {
        "single": f"single finger, grasp-and-lift 15 s ({steps} step/period)",
        "pinch": f"pinch-lift 15 s ({pinch_steps} steps/period, more on the support)",
        "same": f"pinch-lift 15 s ({steps} step/period, more on the support)",
    }
    for which, clock in ((0, "wall"), (1, "cpu")):
        print(f"-- {clock} clock, median of {args.repeat}")
        for name in runs:
            print(f"{labels[name]}: {statistics.median(t[which] for t in times[name]):.3f} s")
        for name in ("pinch", "same"):
            pairs = zip(times[name], times["single"], strict=True)
            ratios = [p[which] / s[which] for p, s in pairs]
            print(f"ratio {name} / single: {statistics.median(ratios):.2f}x")


if __name__ == "__main__":
    main()

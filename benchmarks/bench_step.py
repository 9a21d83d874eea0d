"""Time of one ``GripController.step`` from Python: the API a real hand's loop calls.

For each law the registered real-hand scenario's controller steps on a fixed measurement, warm,
and the median over ``--repeat`` batches of the time per call is printed (µs). The MuJoCo
backend drives its controller through the same ``step``, once per control period. Timing on a
shared machine is noisy: compare numbers measured in one run, or run a tree against another
(``PYTHONPATH=OLD/src``).
Run: ``.venv/bin/python benchmarks/bench_step.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time

from bionic_reflex.control.base import Measurement
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import REGISTRY

SCENARIOS = ("slip-reflex", "slip-reflex-real-hand-robust", "slip-reflex-real-hand-load")


def per_step_us(name: str, calls: int, repeat: int) -> float:
    """Median time per ``step`` call (µs) of scenario ``name``'s controller."""
    controller = build(REGISTRY[name]).controller
    state = controller.init()
    measurement = Measurement(0.0, 0.5, 0.0, 0.5, 0.0, 0.5)
    controller.step(state, measurement)  # compile and warm up
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        s = state
        for _ in range(calls):
            _, s = controller.step(s, measurement)
        times.append((time.perf_counter() - start) / calls * 1e6)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    for name in SCENARIOS:
        print(f"{name}: {per_step_us(name, args.calls, args.repeat):.1f} µs per step")


if __name__ == "__main__":
    main()

"""Cost of one control step of the robust laws against the paper's (issue 11).

Times, warm and in the same process:

1. the compiled grip step alone (``control.grip.grip_step``), called 1 000 000 times in a
   compiled loop with a slowly varying synthetic measurement, for the paper's laws
   (``slip-reflex-real-hand``) and the robust ones (``slip-reflex-real-hand-robust``):
   nanoseconds per step;
2. the whole 15 s run of each scenario under real-hand conditions (1 kHz control, 10 kHz
   integration, sensors and friction in the loop): milliseconds per run.

Run: ``.venv/bin/python benchmarks/bench_robust.py``.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from bionic_reflex.control.grip import grip_step
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import resolve
from bionic_reflex.sim.simulate import simulate

N_STEPS = 1_000_000


@njit(cache=True)
def _step_loop(args, state, n, period):
    imp, reflex, use_reflex, c_l, c_m, c_c, c_i, c_b, c_o, c_p, sp_t, sp_v, fd_t, fd_v, lim = args
    total = 0.0
    for k in range(n):
        t = k * period
        phase = 2.0 * np.pi * 0.5 * t
        force = 0.6 + 0.1 * np.sin(phase)
        velocity = 0.004 * max(0.0, np.sin(3.0 * phase))
        tau, f_d, _ = grip_step(
            imp, reflex, use_reflex, c_l, c_m, c_c, c_i, c_b, c_o, c_p, sp_t, sp_v, fd_t, fd_v,
            lim, state, t, 0.5008, 0.0, force, velocity,
        )  # fmt: skip
        total += tau + f_d
    return total


def _time(fn, repeat: int = 5) -> float:
    fn()
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    same = {"simulation.integration_substeps": 10}
    rows = []
    for name in ("slip-reflex-real-hand", "slip-reflex-real-hand-robust"):
        built = build(resolve(name).with_overrides(same))
        ctrl = built.controller
        period = ctrl.control_period_s
        args = ctrl.kernel_args()

        def steps(ctrl=ctrl, args=args, period=period):
            state = ctrl.packed_state(ctrl.init(True))
            _step_loop(args, state, N_STEPS, period)

        def run(built=built):
            simulate(built.plant, built.controller, built.options, sensors=built.sensors)

        rows.append((name, _time(steps) / N_STEPS * 1e9, _time(run, repeat=3) * 1e3))
    print(f"{'scenario':<32} {'grip step (ns)':>15} {'15 s run (ms)':>14}")
    for name, ns, ms in rows:
        print(f"{name:<32} {ns:>15.1f} {ms:>14.1f}")
    print(
        f"robust / paper: step {rows[1][1] / rows[0][1]:.2f}x, run {rows[1][2] / rows[0][2]:.2f}x"
    )


if __name__ == "__main__":
    main()

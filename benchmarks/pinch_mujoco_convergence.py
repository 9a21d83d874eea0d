"""The pinch on MuJoCo over MuJoCo's time step, against the built-in run.

Runs a registered pinch (default ``pinch-lift``) to a shortened duration (default 6 s, past its
first load step) on MuJoCo at each time step, and on the built-in backend at its default
numerics and at 10 RK4 steps per control period; prints one row per run: outcome, drop, slip
per contact, final squeeze and estimates. The pinch guide's convergence table is this output.

    PYTHONPATH=src python benchmarks/pinch_mujoco_convergence.py [NAME] [DURATION_S] [STEP ...]

Each MuJoCo run at the finest step takes minutes on one core.
"""

from __future__ import annotations

import sys
import time

STEPS_S = (1e-4, 5e-5, 2.5e-5, 1.25e-5, 6.25e-6)


def main(argv: list[str]) -> None:
    from bionic_reflex.analysis.pinch_metrics import pinch_metrics
    from bionic_reflex.backends.mujoco_pinch_sim import simulate_pinch_mujoco
    from bionic_reflex.pinch_runner import pinch_config
    from bionic_reflex.scenario.pinch_build import build_pinch

    name = argv[0] if argv else "pinch-lift"
    duration = float(argv[1]) if len(argv) > 1 else 6.0
    steps = tuple(float(s) for s in argv[2:]) or STEPS_S
    config = pinch_config(name, {"simulation.duration_s": duration})
    print(
        "| run | outcome | drop (mm) | slip per contact (mm) | squeeze (N) | estimates (kg) "
        "| wall (s) |"
    )
    print("|---|---|---|---|---|---|---|")

    first = build_pinch(config)
    lift_time_s = first.plant.support.lift_time_s if first.plant.support else 0.0

    def row(label: str, run) -> None:  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        result = run()
        wall = time.perf_counter() - t0
        m = pinch_metrics(result, lift_time_s)
        print(
            f"| {label} | {m['outcome']} | {m['object_drop_m'] * 1e3:.3f} "
            f"| {m['finger_slip_m'] * 1e3:.3f} / {m['thumb_slip_m'] * 1e3:.3f} "
            f"| {m['internal_force_final_n']:.4f} "
            f"| {m['finger_estimate_final_kg']:.5f} / {m['thumb_estimate_final_kg']:.5f} "
            f"| {wall:.0f} |",
            flush=True,
        )

    for substeps in (None, 10):
        c = config if substeps is None else pinch_config(
            name, {"simulation.duration_s": duration, "simulation.integration_substeps": substeps}
        )
        built = build_pinch(c)
        label = "built-in, default" if substeps is None else "built-in, 10 steps per period"
        row(label, lambda b=built: b.simulate())
    built = first
    for step in steps:
        row(
            f"MuJoCo {step:g} s",
            lambda s=step: simulate_pinch_mujoco(
                built.plant, built.controller, built.options, built.sensors, timestep_s=s
            ),
        )


if __name__ == "__main__":
    main(sys.argv[1:])

"""Throughput of a sweep of the 15 s slip scenario (issue 10), in control periods per second.

A 256-run sweep (16 contact stiffnesses x 16 slip gains b of the registered ``slip-reflex``
scenario, 10 kHz control and integration, 150 000 periods a run), timed wall-clock, warm:

1. a serial loop over ``build`` + ``simulate`` (no metrics, no files): the baseline;
2. ``run_sweep`` on one worker (in-process) and on all cores (process pool): the whole path,
   expansion and validation, metrics, the run store, the table and its files;
3. a hand-written compiled batch loop of the same equations (``bench_slip.py``'s reference loop,
   called over the same parameter sets from one compiled function), one core.

The cost per run compares 1 and 3 (and 2 on one worker) a few stiffnesses at a time: the
three measurements of each group of ``--group`` rows (64 runs) follow each other, every group
is measured ``--rounds`` times and the best of each is kept. On a shared machine the speed of
a core drifts by 20-30 % over minutes, so a ratio of two long measurements taken at different
times measures the neighbours as much as the code. The parallel speed-up compares whole
sweeps, interleaved in rounds.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--runs 256] [--workers 2] [--rounds 3]
[--group 4]``.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_slip import _accel_jit, _make_loop, _terms_jit
from bionic_reflex.scenario.build import build
from bionic_reflex.sim.simulate import simulate
from bionic_reflex.study.executors import LocalExecutor
from bionic_reflex.study.sweep import run_sweep
from bionic_reflex.study.sweep_spec import base_config, expand, parse_spec, run_config


def _spec(side: int, stiffnesses: list[float] | None = None) -> str:
    """The sweep's spec; with ``stiffnesses``, its rows at those stiffnesses (N/m)."""
    k = f"{{ logspace = [5000.0, 20000.0, {side}] }}"
    if stiffnesses is not None:
        k = "[" + ", ".join(repr(v) for v in stiffnesses) + "]"
    return f"""
base = "slip-reflex"
[grid]
"contact.stiffness_n_per_m" = {k}
"reflex.slip_gain_per_s" = {{ linspace = [10.0, 40.0, {side}] }}
"""


def _reference_args(config):
    """Arguments of the hand-written loop for one config (parameters that vary: k_e, b, theta0)."""
    built = build(config)
    plant, ctrl, opts = built.plant, built.controller, built.options
    cfg = config
    dt = ctrl.control_period_s
    n = round(opts.duration_s / dt) + 1
    rec = round(opts.record_period_s / dt)
    m_j, b_j, _ = ctrl.impedance.joint_space_gains
    face = plant.face
    scalars = (
        face.point_m[0], face.point_m[1], face.normal[0], face.normal[1],
        plant.contact.stiffness_n_per_m, m_j, b_j, cfg.contact.object_angle_rad,
    )  # fmt: skip
    rest = (
        cfg.reflex.adaptive_gain_per_n2_s, cfg.reflex.slip_gain_per_s, cfg.object.gravity_m_s2,
        cfg.reflex.estimate_min_kg, cfg.reflex.estimate_max_kg, cfg.reflex.slip_threshold_m_s,
        cfg.reflex.derivative_filter_time_s, dt, n, rec, opts.initial_angle_rad,
        cfg.reflex.initial_estimate_kg,
    )  # fmt: skip
    arrays = (np.array(cfg.object.mass_over_mu_times_s), np.array(cfg.object.mass_over_mu_kg))
    return scalars, arrays, rest, (n - 1) // rec + 1


def _cpu_s() -> float:
    """CPU seconds used so far by this process and its finished children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=256, help="a square number")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3, help="rounds of every measurement")
    parser.add_argument("--group", type=int, default=4, help="stiffnesses measured together")
    args = parser.parse_args()
    side = math.isqrt(args.runs)
    spec = parse_spec(_spec(side))
    base = base_config(spec)
    configs = [run_config(base, r) for r in expand(spec)]  # b varies fastest
    n_runs = len(configs)
    periods = n_runs * (round(base.simulation.duration_s * base.simulation.control_rate_hz) + 1)
    size = side * args.group
    rows = [range(i, min(i + size, n_runs)) for i in range(0, n_runs, size)]
    row_specs = [
        parse_spec(_spec(side, [configs[i].contact.stiffness_n_per_m for i in r[::side]]))
        for r in rows
    ]
    load_before = os.getloadavg()[0]

    warm = build(configs[0])
    simulate(warm.plant, warm.controller, warm.options)

    def serial(indices) -> None:
        for i in indices:
            built = build(configs[i])
            simulate(built.plant, built.controller, built.options)

    def sweep(row_spec, workers: int) -> None:
        with tempfile.TemporaryDirectory() as out:
            run_sweep(row_spec, out, executor=LocalExecutor(workers), progress=False)

    loop = njit(_make_loop(_terms_jit, _accel_jit))
    params = [_reference_args(c) for c in configs]
    scalars = np.array([p[0] for p in params])
    rest = params[0][2]
    theta0 = np.array([build(c).options.initial_angle_rad for c in configs])
    k_e = scalars[:, 4]
    b = np.array([c.reflex.slip_gain_per_s for c in configs])
    m_times, m_values = params[0][1]
    out = np.zeros((5, params[0][3]))

    @njit
    def batch(scalars, k_e, b, theta0, m_times, m_values, out):
        total = 0.0
        for i in range(k_e.shape[0]):
            s = scalars[i]
            loop(s[0], s[1], s[2], s[3], k_e[i], s[5], s[6], s[7], m_times, m_values,
                 rest[0], b[i], rest[2], rest[3], rest[4], rest[5], rest[6], rest[7],
                 rest[8], rest[9], theta0[i], rest[11], out)  # fmt: skip
            total += out[3, -1]
        return total

    def reference(indices) -> None:
        sl = slice(indices[0], indices[-1] + 1)
        batch(scalars[sl], k_e[sl], b[sl], theta0[sl], m_times, m_values, out)

    reference(rows[0][:1])  # compile
    sweep(parse_spec(_spec(1)), 1)  # warm the sweep path

    def timed(job, *job_args) -> float:
        start = time.perf_counter()
        job(*job_args)
        return time.perf_counter() - start

    # Cost per run: the three measurements of a row back to back, best of the rounds per row.
    kinds = ("serial", "sweep1", "reference")
    best = {kind: [math.inf] * len(rows) for kind in kinds}
    for _ in range(args.rounds):
        for j, (indices, row_spec) in enumerate(zip(rows, row_specs, strict=True)):
            for kind, job, job_args in (
                ("serial", serial, (indices,)),
                ("sweep1", sweep, (row_spec, 1)),
                ("reference", reference, (indices,)),
            ):
                best[kind][j] = min(best[kind][j], timed(job, *job_args))
    total = {kind: sum(best[kind]) for kind in kinds}

    # Parallel speed-up: whole sweeps, the serial loop and the pool alternating.
    whole = {"serial": math.inf, "pool": math.inf}
    cpu_pool = 0.0
    for _ in range(args.rounds):
        whole["serial"] = min(whole["serial"], timed(serial, range(n_runs)))
        cpu0 = _cpu_s()
        t = timed(sweep, spec, args.workers)
        if t < whole["pool"]:
            whole["pool"], cpu_pool = t, _cpu_s() - cpu0

    def line(name: str, seconds: float, extra: str = "") -> str:
        return (
            f"{name:<48} {seconds:8.2f} s {periods / seconds / 1e6:7.2f} M periods/s "
            f"{seconds / n_runs * 1e3:7.1f} ms/run{extra}"
        )

    print(f"{n_runs} runs x {periods // n_runs} control periods (slip-reflex, 15 s at 10 kHz)")
    print(
        f"load average before: {load_before:.2f} on {os.cpu_count()} cores; "
        f"best of {args.rounds} rounds"
    )
    print(line("serial loop over build + simulate (by group)", total["serial"]))
    print(line("run_sweep, 1 worker, in-process (by group)", total["sweep1"]))
    print(line("hand-written compiled batch loop (by group)", total["reference"]))
    print(line("serial loop over build + simulate (whole)", whole["serial"]))
    print(
        line(
            f"run_sweep, {args.workers} worker processes (whole)",
            whole["pool"],
            f"  (CPU {cpu_pool:.2f} s)",
        )
    )
    print(f"parallel speed-up over the serial loop : {whole['serial'] / whole['pool']:.2f}x")
    print(
        "cost per run, sweep (1 worker) / hand-written batch : "
        f"{total['sweep1'] / total['reference']:.2f}"
    )
    print(
        "cost per run, simulate / hand-written batch         : "
        f"{total['serial'] / total['reference']:.2f}"
    )


if __name__ == "__main__":
    main()

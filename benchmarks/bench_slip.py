"""Speed of the 15 s slip-reflex scenario at 10 kHz control and integration (issue 3).

Times, warm and in the same process:

1. ``simulate`` of the registered ``slip-reflex`` scenario (the code every user runs);
2. a hand-written compiled scalar loop of the same equations for the paper's 3-link finger only
   (closed-form reduced terms, RK4 with zero-order hold, the same impedance law, reflex and
   stick-slip), as the reference of what compiled scalar code can do. It evaluates the reduced
   terms four times per step (the controller and RK4's first stage share the terms computed at
   the end of the previous step); so does ``simulate`` when the controller's model is the
   plant's and it reads the angle exactly (otherwise five times: the controller computes its
   own model terms);
3. optionally (``--python``) the same hand-written loop as plain Python;
4. the cost of the real-hand conditions (issue 9): ``slip-reflex-real-hand`` against the ideal
   ``slip-reflex`` at the same control rate, at its 1 kHz and at 10 kHz. Sensors, joint
   friction and motor lag run inside the compiled loop; the time includes drawing the noise.

``--scenarios`` instead reports the loop's throughput (integration steps per second, median of
``--repeat`` warm runs, interleaved) for each paper scenario; ``--against OLD/src`` runs that in
fresh processes alternately on this tree and on another checkout's (e.g. one from before a
change to the loop) and prints the medians over ``--rounds`` rounds and their ratio.

It also checks that the reference reproduces ``simulate``'s slip distance and estimate, so that
the comparison is of the same work. Run: ``.venv/bin/python benchmarks/bench_slip.py``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import resolve
from bionic_reflex.sim.simulate import simulate

# Paper finger (Sec. IV-A), coupling basis [1, 5/4, 5/6], uniform rods; r = (1, 0, 0).
L1, L2, L3 = 0.040, 0.030, 0.020
M1, M2, M3 = 6.9580e-3, 5.2185e-3, 3.4790e-3
B2, B3 = 1.25, 5.0 / 6.0


def _terms(theta: float) -> tuple[float, float, float, float, float, float]:
    """D', dD'/dtheta, tip (x, y) and J L (x, y) of the paper finger, written out by hand."""
    w1, w2, w3 = 1.0, 1.0 + B2, 1.0 + B2 + B3
    p1, p2, p3 = theta, w2 * theta, w3 * theta
    c1, s1, c2, s2, c3, s3 = (
        math.cos(p1),
        math.sin(p1),
        math.cos(p2),
        math.sin(p2),
        math.cos(p3),
        math.sin(p3),
    )
    # Centre-of-mass velocities per unit theta_dot (v) and their slopes (a).
    v1x, v1y = -0.5 * L1 * w1 * s1, 0.5 * L1 * w1 * c1
    a1x, a1y = -0.5 * L1 * w1 * w1 * c1, -0.5 * L1 * w1 * w1 * s1
    j1x, j1y = -L1 * w1 * s1, L1 * w1 * c1
    k1x, k1y = -L1 * w1 * w1 * c1, -L1 * w1 * w1 * s1
    v2x, v2y = j1x - 0.5 * L2 * w2 * s2, j1y + 0.5 * L2 * w2 * c2
    a2x, a2y = k1x - 0.5 * L2 * w2 * w2 * c2, k1y - 0.5 * L2 * w2 * w2 * s2
    j2x, j2y = j1x - L2 * w2 * s2, j1y + L2 * w2 * c2
    k2x, k2y = k1x - L2 * w2 * w2 * c2, k1y - L2 * w2 * w2 * s2
    v3x, v3y = j2x - 0.5 * L3 * w3 * s3, j2y + 0.5 * L3 * w3 * c3
    a3x, a3y = k2x - 0.5 * L3 * w3 * w3 * c3, k2y - 0.5 * L3 * w3 * w3 * s3
    i1, i2, i3 = M1 * L1 * L1 / 12.0, M2 * L2 * L2 / 12.0, M3 * L3 * L3 / 12.0
    dp = (
        M1 * (v1x * v1x + v1y * v1y) + i1 * w1 * w1
        + M2 * (v2x * v2x + v2y * v2y) + i2 * w2 * w2
        + M3 * (v3x * v3x + v3y * v3y) + i3 * w3 * w3
    )  # fmt: skip
    slope = 2.0 * (
        M1 * (v1x * a1x + v1y * a1y) + M2 * (v2x * a2x + v2y * a2y) + M3 * (v3x * a3x + v3y * a3y)
    )
    tx = L1 * c1 + L2 * c2 + L3 * c3
    ty = L1 * s1 + L2 * s2 + L3 * s3
    jx = j2x - L3 * w3 * s3
    jy = j2y + L3 * w3 * c3
    return dp, slope, tx, ty, jx, jy


_terms_jit = njit(inline="always")(_terms)


def _accel_py(tau, dth, dp, sl, tx, ty, jx, jy, fx, fy, nx, ny, k_e):
    """Reduced acceleration with the spring contact force (rad/s^2)."""
    pen = (tx - fx) * nx + (ty - fy) * ny
    f = k_e * pen if pen > 0.0 else 0.0
    return (tau - 0.5 * sl * dth * dth - (jx * nx + jy * ny) * f) / dp


_accel_jit = njit(inline="always")(_accel_py)


def _make_loop(terms, _accel):
    def loop(fx, fy, nx, ny, k_e, mj, bj, th_e, m_times, m_values, alpha, b, g, m_lo, m_hi,
             v_th, tau_f, dt, n, rec, theta0, m0, out):  # fmt: skip
        theta, dtheta, vel, dist = theta0, 0.0, 0.0, 0.0
        a_hat, v_prev, u_f, f_f, primed = -1.0 / m0, 0.0, 0.0, 0.0, False
        dp, slope, tx, ty, jx, jy = terms(theta)
        pen = (tx - fx) * nx + (ty - fy) * ny
        force = k_e * pen if pen > 0.0 else 0.0
        col = 0
        for k in range(n):
            t = k * dt
            m_true = m_values[0]
            for i in range(m_times.shape[0]):
                if t >= m_times[i]:
                    m_true = m_values[i]
            # Reflex (Eqs. 17-23), exact discretisation of the gradient law.
            if primed:
                beta = dt / (tau_f + dt)
                u_f += beta * ((vel - v_prev) / dt - g - u_f)
                f_f += beta * (force - f_f)
            else:
                u_f, f_f, primed = -g, force, True
            if vel > v_th and f_f > 1e-12:
                target = u_f / f_f
                a_hat = target + (a_hat - target) * math.exp(-alpha * f_f * f_f * dt)
            a_hat = min(max(a_hat, -1.0 / m_lo), -1.0 / m_hi)
            v_prev = vel
            f_d = (-1.0 / a_hat) * (g + b * max(vel, 0.0))
            # Impedance law in the contact phase (Eqs. 10-14): K = 0, tau_d = H f_d.
            # The terms at theta are those computed at the end of the previous step.
            h = jx * nx + jy * ny
            u = (-bj * dtheta + h * f_d - h * force) / mj
            tau = dp * u + 0.5 * slope * dtheta * dtheta + h * force
            if k % rec == 0:
                out[0, col] = t
                out[1, col] = force
                out[2, col] = vel
                out[3, col] = dist
                out[4, col] = -1.0 / a_hat
                col += 1
            # RK4 with tau held; the contact force of each stage from the same closed form.
            f_start = force
            a1 = _accel(tau, dtheta, dp, slope, tx, ty, jx, jy, fx, fy, nx, ny, k_e)
            th2, dth2 = theta + 0.5 * dt * dtheta, dtheta + 0.5 * dt * a1
            dp2, sl2, tx2, ty2, jx2, jy2 = terms(th2)
            a2 = _accel(tau, dth2, dp2, sl2, tx2, ty2, jx2, jy2, fx, fy, nx, ny, k_e)
            th3, dth3 = theta + 0.5 * dt * dth2, dtheta + 0.5 * dt * a2
            dp3, sl3, tx3, ty3, jx3, jy3 = terms(th3)
            a3 = _accel(tau, dth3, dp3, sl3, tx3, ty3, jx3, jy3, fx, fy, nx, ny, k_e)
            th4, dth4 = theta + dt * dth3, dtheta + dt * a3
            dp4, sl4, tx4, ty4, jx4, jy4 = terms(th4)
            a4 = _accel(tau, dth4, dp4, sl4, tx4, ty4, jx4, jy4, fx, fy, nx, ny, k_e)
            theta = theta + dt * dtheta + dt * dt / 6.0 * (a1 + a2 + a3)
            dtheta = dtheta + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            dp, slope, tx, ty, jx, jy = terms(theta)
            pen = (tx - fx) * nx + (ty - fy) * ny
            force = k_e * pen if pen > 0.0 else 0.0
            # Stick-slip of the object over the step.
            a_obj = g - 0.5 * (f_start + force) / m_true
            if not (vel <= 0.0 and a_obj <= 0.0):
                v_new = vel + a_obj * dt
                if v_new <= 0.0:
                    dist += 0.5 * vel * vel / (-a_obj)
                    vel = 0.0
                else:
                    dist += 0.5 * (vel + v_new) * dt
                    vel = v_new
        return col

    return loop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--python", action="store_true", help="also time the plain-Python loop")
    parser.add_argument("--scenarios", action="store_true", help="steps/s of the paper scenarios")
    parser.add_argument("--json", action="store_true", help="(--scenarios) print JSON only")
    parser.add_argument("--against", metavar="OLD_SRC", help="compare with another tree's src")
    parser.add_argument("--rounds", type=int, default=4, help="(--against) processes per tree")
    args = parser.parse_args()
    if args.against:
        _compare_trees(args.against, args.repeat, args.rounds)
        return
    if args.scenarios:
        _scenario_throughput(args.repeat, args.json)
        return

    built = build(resolve("slip-reflex"))
    plant, ctrl, opts = built.plant, built.controller, built.options
    simulate(plant, ctrl, opts)  # warm up (compile or load the cache)
    best_sim = min(_timed(lambda: simulate(plant, ctrl, opts)) for _ in range(args.repeat))
    res = simulate(plant, ctrl, opts)

    cfg = built.config
    dt = ctrl.control_period_s
    n = round(opts.duration_s / dt) + 1
    rec = round(opts.record_period_s / dt)
    m_j, b_j, _ = ctrl.impedance.joint_space_gains
    face = plant.face
    out = np.zeros((5, (n - 1) // rec + 1))
    ref_args = (
        face.point_m[0], face.point_m[1], face.normal[0], face.normal[1],
        plant.contact.stiffness_n_per_m, m_j, b_j, cfg.contact.object_angle_rad,
        np.array(cfg.object.mass_over_mu_times_s), np.array(cfg.object.mass_over_mu_kg),
        cfg.reflex.adaptive_gain_per_n2_s, cfg.reflex.slip_gain_per_s, cfg.object.gravity_m_s2,
        cfg.reflex.estimate_min_kg, cfg.reflex.estimate_max_kg, cfg.reflex.slip_threshold_m_s,
        cfg.reflex.derivative_filter_time_s, dt, n, rec, opts.initial_angle_rad,
        cfg.reflex.initial_estimate_kg, out,
    )  # fmt: skip
    compiled = njit(_make_loop(_terms_jit, _accel_jit))
    compiled(*ref_args)
    best_ref = min(_timed(lambda: compiled(*ref_args)) for _ in range(args.repeat))
    dz = np.max(np.abs(out[3] - res.slip_distance_m))
    dm = np.max(np.abs(out[4] - res.m_over_mu_estimate_kg))
    print(f"steps: {n - 1} at {1 / dt:.0f} Hz (control = integration)")
    print(f"simulate (slip-reflex), warm      : {best_sim * 1e3:8.2f} ms")
    print(f"hand-written compiled scalar loop : {best_ref * 1e3:8.2f} ms")
    print(f"ratio simulate / hand-written     : {best_sim / best_ref:8.2f}")
    print(f"same equations: max |slip distance diff| = {dz:.2e} m, max |m_hat diff| = {dm:.2e} kg")
    if args.python:
        plain = _make_loop(_terms, _accel_py)
        t_py = _timed(lambda: plain(*ref_args))
        print(f"plain Python scalar loop          : {t_py * 1e3:8.1f} ms")
    for rate in (1_000.0, 10_000.0):
        _conditions_cost(rate, 3 * args.repeat)


def _conditions_cost(rate: float, rounds: int) -> None:
    """Time ideal and real-hand slip-reflex at ``rate``, interleaved, best of ``rounds`` each.

    Stuck joints skip the integration, so the real-hand run is also timed with frictionless
    joints: that is the cost of the sensors and the motor per step (with the reflex's own extra
    work: noise keeps its estimator updating).
    """
    frictionless = {
        "actuation.joint_coulomb_friction_n_m": (0.0,) * 3,
        "actuation.joint_static_friction_n_m": (0.0,) * 3,
        "actuation.joint_viscous_friction_n_m_s_per_rad": (0.0,) * 3,
    }
    runs = []
    for name, extra in (
        ("slip-reflex", {}),
        ("slip-reflex-real-hand", {}),
        ("slip-reflex-real-hand", frictionless),
    ):
        b = build(resolve(name, **{"simulation.control_rate_hz": rate}, **extra))
        runs.append(lambda b=b: simulate(b.plant, b.controller, b.options, sensors=b.sensors))
        runs[-1]()
    best = [math.inf] * len(runs)
    for _ in range(rounds):
        for i, run in enumerate(runs):
            best[i] = min(best[i], _timed(run))
    print(
        f"at {rate / 1e3:g} kHz: ideal {best[0] * 1e3:7.2f} ms, real-hand {best[1] * 1e3:7.2f} ms "
        f"(x {best[1] / best[0]:.2f}), real-hand with frictionless joints "
        f"{best[2] * 1e3:7.2f} ms (x {best[2] / best[0]:.2f})"
    )


# The paper's scenarios (Figs. 3-7), ideal sensors.
PAPER_SCENARIOS = ("step-response", "force-tracking", "slip-reflex", "grasp-and-lift")


def _scenario_throughput(repeat: int, as_json: bool) -> dict[str, float]:
    """Median warm time (s) of ``simulate`` per paper scenario; the repeats interleaved."""
    runs, steps = {}, {}
    for name in PAPER_SCENARIOS:
        b = build(resolve(name))
        runs[name] = lambda b=b: simulate(b.plant, b.controller, b.options)
        runs[name]()  # compile or load the cache
        n_periods = round(b.options.duration_s / b.controller.control_period_s)
        steps[name] = n_periods * b.options.integration_substeps
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeat):
        for name, run in runs.items():
            times[name].append(_timed(run))
    medians = {name: statistics.median(t) for name, t in times.items()}
    if as_json:
        print(json.dumps({"medians_s": medians, "steps": steps}))
    else:
        for name, t in medians.items():
            rate = steps[name] / t / 1e6
            print(f"{name:16s} {steps[name]:8d} steps {t * 1e3:8.2f} ms {rate:6.2f} M steps/s")
    return medians


def _compare_trees(old_src: str, repeat: int, rounds: int) -> None:
    """``--scenarios`` in fresh processes, alternately on this tree and on ``old_src``."""
    import bionic_reflex

    trees = {"new": str(Path(bionic_reflex.__file__).resolve().parents[1]), "old": old_src}
    results: dict[str, dict[str, list[float]]] = {tree: {} for tree in trees}
    steps: dict[str, int] = {}
    for _ in range(rounds):
        for tree, src in trees.items():
            env = dict(os.environ, PYTHONPATH=src)
            done = subprocess.run(
                [sys.executable, __file__, "--scenarios", "--json", "--repeat", str(repeat)],
                env=env, capture_output=True, text=True, check=True,
            )  # fmt: skip
            report = json.loads(done.stdout.strip().splitlines()[-1])
            steps = report["steps"]
            for name, t in report["medians_s"].items():
                results[tree].setdefault(name, []).append(t)
    print(f"median over {rounds} processes x {repeat} warm runs each; new = {trees['new']}")
    print(f"{'scenario':16s} {'steps':>8s} {'old ms':>8s} {'new ms':>8s} {'new/old':>8s}")
    for name in PAPER_SCENARIOS:
        old = statistics.median(results["old"][name])
        new = statistics.median(results["new"][name])
        print(f"{name:16s} {steps[name]:8d} {old * 1e3:8.2f} {new * 1e3:8.2f} {new / old:8.3f}")


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


if __name__ == "__main__":
    main()

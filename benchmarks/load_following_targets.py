"""The load-following reflex's targets under ``real-hand``, on held-out sensor seeds.

Runs ``slip-reflex-real-hand-load`` (+40 % at 5 s, +14 % at 10 s), ``-double`` (+100 % at 2 s)
and ``-halve`` (-50 % at 2 s) on the built-in model over sensor seeds 1000-1019 (the law was
designed on seeds 0-2; no seed from 1000 on was looked at before these runs) and prints the
worst value of each target with the seeds that were worst::

    .venv/bin/python benchmarks/load_following_targets.py [first_seed] [n_seeds] [--backend mujoco]

``--backend mujoco`` runs the same configs on MuJoCo's full finger, whose tangential channel is
the contact's own friction force (a 15 s run takes about a minute there).

Targets: slip per +40 % / +14 % step at most 0.3 mm, +40 % arrested within 30 ms; +100 % at
most 1.0 mm within 40 ms; after -50 % the grip (its median over 1-1.5 s after the step) within
15 % of what the lighter object needs, ``(1 + margin) m g``; after any increase the peak grip at
most 30 % above ``(1 + margin) m g`` of the new load (analysis/real_hand_claims.py).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import numpy as np

from bionic_reflex.analysis import real_hand_claims as claims
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.derive import number
from bionic_reflex.scenario.registry import resolve

FIRST_SEED, N_SEEDS = 1000, 20


def release_error(config, result) -> float:
    """|median grip over 1-1.5 s after the step / ((1 + margin) m_after g) - 1|."""
    t0 = config.object.mass_over_mu_times_s[1]
    need = (1.0 + number(config, "reflex.safety_margin")) * config.object.mass_over_mu_kg[1]
    need *= config.object.gravity_m_s2
    w = (result.time_s >= t0 + 1.0) & (result.time_s < t0 + 1.5)
    return float(abs(np.median(result.contact_force_n[w]) / need - 1.0))


def _simulator(backend: str) -> Callable:
    """``run(config) -> result`` on ``backend``."""
    if backend == "builtin":
        return lambda c: build(c).simulate()
    from bionic_reflex.backends.mujoco import simulate_mujoco

    def run(c):
        b = build(c)
        return simulate_mujoco(b.plant, b.controller, b.options, sensors=b.sensors)

    return run


def measure(seeds: range, backend: str = "builtin") -> dict[str, list[tuple[float, int]]]:
    """Target -> [(value, seed)] over ``seeds``."""
    out: dict[str, list[tuple[float, int]]] = {}
    simulate = _simulator(backend)

    def add(key: str, value: float, seed: int) -> None:
        out.setdefault(key, []).append((value, seed))

    for seed in seeds:
        c = resolve("slip-reflex-real-hand-load", **{"sensors.seed": seed})
        r = simulate(c)
        d = claims.slip_distance_claim(c, r).measured
        a = claims.slip_arrest_claim(c, r).measured
        o = claims.grip_overshoot_claim(c, r).measured
        add("+40 % slip (mm)", d[0] * 1e3, seed)
        add("+40 % arrest (ms)", a[0] * 1e3, seed)
        add("+14 % slip (mm)", d[1] * 1e3, seed)
        add("+40 % / +14 % overshoot (%)", max(o) * 100.0, seed)
        c = resolve("slip-reflex-real-hand-load-double", **{"sensors.seed": seed})
        r = simulate(c)
        add("+100 % slip (mm)", claims.slip_distance_claim(c, r).measured[0] * 1e3, seed)
        add("+100 % arrest (ms)", claims.slip_arrest_claim(c, r).measured[0] * 1e3, seed)
        add("+100 % overshoot (%)", claims.grip_overshoot_claim(c, r).measured[0] * 100.0, seed)
        c = resolve("slip-reflex-real-hand-load-halve", **{"sensors.seed": seed})
        r = simulate(c)
        add("-50 % grip error after 1 s (%)", release_error(c, r) * 100.0, seed)
        add("-50 % slip (mm)", claims.slip_distance_claim(c, r).measured[0] * 1e3, seed)
        print(f"seed {seed} done", file=sys.stderr, flush=True)
    return out


LIMITS = {
    "+40 % slip (mm)": 0.3,
    "+40 % arrest (ms)": 30.0,
    "+14 % slip (mm)": 0.3,
    "+40 % / +14 % overshoot (%)": 30.0,
    "+100 % slip (mm)": 1.0,
    "+100 % arrest (ms)": 40.0,
    "+100 % overshoot (%)": 30.0,
    "-50 % grip error after 1 s (%)": 15.0,
    "-50 % slip (mm)": 0.3,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first_seed", nargs="?", type=int, default=FIRST_SEED)
    parser.add_argument("n_seeds", nargs="?", type=int, default=N_SEEDS)
    parser.add_argument("--backend", choices=("builtin", "mujoco"), default="builtin")
    args = parser.parse_args()
    first, n = args.first_seed, args.n_seeds
    results = measure(range(first, first + n), args.backend)
    print(f"{args.backend}, seeds {first}-{first + n - 1}")
    print("| target | limit | median | worst (seed) | met |")
    print("| --- | --- | --- | --- | --- |")
    for key, values in results.items():
        worst, seed = max(values)
        median = float(np.median([v for v, _ in values]))
        met = sum(v <= LIMITS[key] for v, _ in values)
        print(f"| {key} | {LIMITS[key]:g} | {median:.3g} | {worst:.3g} ({seed}) | {met}/{n} |")


if __name__ == "__main__":
    main()

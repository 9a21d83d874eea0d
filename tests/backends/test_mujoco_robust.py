"""The robust laws on MuJoCo agree with the built-in model under real-hand conditions.

MuJoCo is the independent plant: the full 3-joint finger with soft coupling constraints, its
own contact and friction solver, joint friction loss (one level: its breakaway equals its
Coulomb friction, unlike the built-in model's stiction) and a filterexact motor. The same
controller objects run on both, fed the same sensor noise.
"""

from __future__ import annotations

import pytest

from bionic_reflex.analysis import real_hand_claims as claims
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.registry import resolve

SLIP = {
    "simulation.duration_s": 2.5,
    "object.mass_over_mu_times_s": [0.0, 1.0],
    "object.mass_over_mu_kg": [0.05, 0.07],
}
# The first step after the speed-limited approach has touched (about 0.5 s from the open finger).
FORCE = {
    "simulation.duration_s": 1.7,
    "command.force_times_s": [0.0, 0.6, 1.15],
    "command.force_n": [0.0, 2.0, 5.0],
}


def test_robust_reflex_agrees_on_both_backends():
    """+40 % load step: slip distance within 30 %, arrest within 15 ms, grip overshoot within
    0.08, estimate within 2 % of each other; both arrest within 80 ms and estimate within 10 %.

    MuJoCo's soft contact and its joint friction loss (one level, no breakaway above Coulomb)
    change the slide by up to a quarter (measured over seeds 0-2: 2.3-2.8 mm on MuJoCo against
    2.0-2.3 mm built-in; arrest 63-72 against 56-59 ms; overshoot 0.13-0.16 against 0.19-0.22).
    """
    config = resolve("slip-reflex-real-hand-robust").with_overrides(SLIP)
    out = {}
    for backend in ("builtin", "mujoco"):
        result = run_scenario(config, backend=backend).result
        out[backend] = [
            check(config, result).measured[0]
            for check in (
                claims.slip_distance_claim,
                claims.slip_arrest_claim,
                claims.grip_overshoot_claim,
                claims.estimate_after_event_claim,
            )
        ]
    (z_b, t_b, o_b, e_b), (z_m, t_m, o_m, e_m) = out["builtin"], out["mujoco"]
    assert z_m == pytest.approx(z_b, rel=0.3)
    assert abs(t_m - t_b) <= 0.015
    assert abs(o_m - o_b) <= 0.08
    assert abs(e_m - e_b) <= 0.02
    for t, e in ((t_b, e_b), (t_m, e_m)):
        assert 0.023 <= t <= 0.08
        assert e <= 0.1


def test_robust_force_law_agrees_on_both_backends():
    """2 N and 5 N steps: 2 % settling within 10 ms of each other, both within 100 ms; RMS
    error at rest within 2 % on both."""
    config = resolve("force-tracking-real-hand-robust").with_overrides(FORCE)
    settle, rest = {}, {}
    for backend in ("builtin", "mujoco"):
        result = run_scenario(config, backend=backend).result
        settle[backend] = claims.force_settling_claim(config, result).measured
        rest[backend] = claims.force_rest_error_claim(config, result)
        assert rest[backend].met, (backend, rest[backend])
        assert max(settle[backend]) <= 0.1, (backend, settle[backend])
    for a, b in zip(settle["builtin"], settle["mujoco"], strict=True):
        assert abs(a - b) <= 0.01

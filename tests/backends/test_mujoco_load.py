"""The load-following reflex on MuJoCo (--backend mujoco): the +40 % step is held there too.

Under real-hand the MuJoCo tangential channel is the contact's own friction force; the law,
derived from the same [sensors], holds the step with a slip as small as on the built-in model.
"""

from __future__ import annotations

import numpy as np

from bionic_reflex import cli
from bionic_reflex.analysis import real_hand_claims as claims
from bionic_reflex.backends.mujoco import simulate_mujoco
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import resolve


def test_the_load_law_holds_the_40_percent_step_on_mujoco():
    config = resolve(
        "slip-reflex-real-hand-load",
        **{
            "simulation.duration_s": 1.5,
            "object.mass_over_mu_times_s": (0.0, 0.5),
            "object.mass_over_mu_kg": (0.05, 0.07),
            "sensors.seed": 1000,
        },
    )
    b = build(config)
    r = simulate_mujoco(b.plant, b.controller, b.options, sensors=b.sensors)
    assert claims.slip_distance_claim(config, r).measured[0] <= 0.3e-3
    need = (1.0 + config.reflex.safety_margin) * 0.07 * 9.81
    late = r.time_s > 1.2
    assert abs(np.median(r.contact_force_n[late]) / need - 1.0) <= 0.15
    assert abs(np.median(r.m_over_mu_estimate_kg[late]) / 0.07 - 1.0) <= 0.15


def test_cli_runs_the_load_law_on_mujoco(tmp_path):
    out = tmp_path / "out"
    argv = [
        "run", "slip-reflex-real-hand-load", "--backend", "mujoco", "--out", str(out),
        "--set", "simulation.duration_s=0.3",
    ]  # fmt: skip
    assert cli.main(argv) == 0
    assert any(out.iterdir())


def test_a_doubled_load_on_mujoco_meets_the_targets_as_on_the_builtin_model():
    """+100 % under real-hand on a held-out seed: on MuJoCo the slip is at most 1.0 mm, arrested
    within 40 ms, the grip overshoots at most 30 %, and the slip and arrest are within 0.3 mm and
    10 ms of the built-in model's (``benchmarks/load_following_targets.py --backend mujoco``,
    seeds 1000-1004: slip 0.69 mm median against 0.52 mm, arrest 31 ms against 27 ms; MuJoCo's
    full finger and soft friction slide a little further).

    The step comes at 0.5 s rather than 2 s: the grasp starts settled and at rest. Measured
    here (seed 1001): 0.42 mm on MuJoCo against 0.41 mm, both arrested in 25 ms, 17 % overshoot.
    """
    config = resolve(
        "slip-reflex-real-hand-load-double",
        **{
            "simulation.duration_s": 1.2,
            "object.mass_over_mu_times_s": (0.0, 0.5),
            "sensors.seed": 1001,
        },
    )
    b = build(config)
    mj = simulate_mujoco(b.plant, b.controller, b.options, sensors=b.sensors)
    bi = b.simulate()
    slip = [claims.slip_distance_claim(config, r).measured[0] for r in (mj, bi)]
    arrest = [claims.slip_arrest_claim(config, r).measured[0] for r in (mj, bi)]
    overshoot = claims.grip_overshoot_claim(config, mj).measured[0]
    assert 0.2e-3 <= slip[0] <= 1.0e-3
    assert 0.0 < arrest[0] <= 0.040
    assert overshoot <= 0.30
    assert abs(slip[0] - slip[1]) <= 0.3e-3
    assert abs(arrest[0] - arrest[1]) <= 0.010

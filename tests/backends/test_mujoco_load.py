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
from bionic_reflex.scenario.derive import number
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
    need = (1.0 + number(config, "reflex.safety_margin")) * 0.07 * 9.81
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


def test_grasp_and_lift_on_mujoco_matches_the_builtin_model():
    """The paper's laws closing from the open finger, the object on its support until the lift
    at 1 s, then the 70 g step at 5 s (shortened to 5.5 s), on both backends.

    Measured (15 s, the full run): grip settling 118 ms on both; no slip at the lift; at the
    5 s step 7.346 mm against 7.35 mm, arrested in 157 against 156 ms. Fails if the support or
    the lift differ (a fall before 1 s, a slip at the lift) or the grasp differs.
    """
    from bionic_reflex.analysis.metrics import scenario_metrics
    from bionic_reflex.sim.simulate import simulate

    config = resolve("grasp-and-lift", **{"simulation.duration_s": 5.5})
    b = build(config)
    mj = simulate_mujoco(b.plant, b.controller, b.options)
    ref = simulate(b.plant, b.controller, b.options)
    on_support = mj.time_s < config.object.lift_time_s
    assert float(np.max(np.abs(mj.slip_distance_m[on_support]))) < 1e-6
    m_mj, m_ref = scenario_metrics(config, mj), scenario_metrics(config, ref)
    acq_mj, acq_ref = m_mj["acquisition"], m_ref["acquisition"]
    assert abs(acq_mj["grip_settling_time_2pct_s"] - acq_ref["grip_settling_time_2pct_s"]) < 0.005
    assert abs(acq_mj["touch_time_s"] - acq_ref["touch_time_s"]) < 0.005
    lift_mj, lift_ref = m_mj["reflex"]["lift"], m_ref["reflex"]["lift"]
    assert lift_mj["slip_distance_m"] < 1e-4 and lift_ref["slip_distance_m"] < 1e-4
    step_mj, step_ref = m_mj["reflex"]["load_steps"][0], m_ref["reflex"]["load_steps"][0]
    assert abs(step_mj["slip_distance_to_arrest_m"] - step_ref["slip_distance_to_arrest_m"]) < 2e-4
    assert abs(step_mj["slip_arrest_time_s"] - step_ref["slip_arrest_time_s"]) < 0.01

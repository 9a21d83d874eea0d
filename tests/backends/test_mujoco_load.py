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

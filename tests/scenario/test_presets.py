"""The ``real-hand`` preset meets issue 11's floor, and integrates the plant as the paper does."""

from __future__ import annotations

from bionic_reflex.model.constraints import CouplingConstraints
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import REGISTRY


def test_real_hand_meets_issue_11s_floor():
    """1 kHz control; force and slip channels 2 ms late or more; force noise >= 10 mN RMS and
    quantised; slip noise >= 0.5 mm/s RMS; Coulomb friction reflected to theta1 >= 5 mN m
    (about 5 % of the 0.12 N m that holds 80 g at H = 0.156 m/rad); motor bandwidth <= 100 Hz.
    The upper bounds keep the preset a hand, not a broken one: reflected friction below 20 % of
    that holding torque, delays within the 20 +/- 6 ms slip detection reported for robot hands.
    """
    config = REGISTRY["slip-reflex-real-hand"]
    s, a = config.sensors, config.actuation
    assert config.simulation.control_rate_hz == 1000.0
    assert 0.002 <= s.contact_force_delay_s <= 0.026
    assert 0.002 <= s.slip_velocity_delay_s <= 0.026
    assert 0.01 <= s.contact_force_noise_rms_n <= 0.06
    assert s.contact_force_quantisation_step_n > 0.0
    assert 5e-4 <= s.slip_velocity_noise_rms_m_s <= 5e-3
    basis = CouplingConstraints.paper().basis[:, 0]
    coulomb = build(config).plant.joint_friction.reduced(basis)[0]
    assert 5e-3 <= coulomb <= 0.2 * 0.08 * 9.81 * 0.156
    assert 0.0 < a.motor_bandwidth_hz <= 100.0


def test_every_real_hand_scenario_integrates_the_plant_at_0_1_ms():
    """Paper's and robust laws alike: 10 RK4 steps a 1 ms period, so the conditions change the
    controller's world and not the numerics (one step a period is RK4's stability limit
    against 30 kN/m)."""
    for name, config in REGISTRY.items():
        if "real-hand" in name:
            sim = config.simulation
            assert sim.control_rate_hz * sim.integration_substeps == 10_000.0, name

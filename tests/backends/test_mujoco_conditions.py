"""Both backends under real-hand conditions: joint friction and motor lag, and sensor noise.

MuJoCo is the independent oracle of the built-in friction and motor models: its joints carry the
plant's ``frictionloss`` and ``damping`` on each of the three coupled joints (the built-in model
reflects them onto theta1 through L), and its motor is a ``filterexact`` actuator. Sensor noise is
drawn on the controller's side, so both backends must feed the controller the same sequence.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from bionic_reflex.backends.mujoco import mjcf_xml
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import resolve

FRICTION = {
    "simulation.duration_s": 0.8,
    "simulation.initial_angle_rad": 0.45,
    "command.force_times_s": (0.0, 0.3),
    "command.force_n": (0.0, 2.0),
    # MuJoCo's friction loss has one level, so breakaway = Coulomb here.
    "actuation.joint_coulomb_friction_n_m": (2e-5, 2e-5, 2e-5),
    "actuation.joint_static_friction_n_m": (2e-5, 2e-5, 2e-5),
    "actuation.joint_viscous_friction_n_m_s_per_rad": (1e-3, 1e-3, 1e-3),
    "actuation.motor_bandwidth_hz": 200.0,
}
NOISE = {
    "simulation.duration_s": 1.0,
    "sensors.contact_force_noise_rms_n": 0.01,
    "sensors.slip_velocity_noise_rms_m_s": 2e-4,
    "sensors.seed": 5,
}


def test_mjcf_carries_the_joint_friction_and_the_motor_filter():
    """The generated model has each joint's frictionloss and damping and a filterexact motor
    with time constant 1 / (2 pi f_c)."""
    built = build(resolve("force-tracking", **FRICTION))
    model = mujoco.MjModel.from_xml_string(mjcf_xml(built.plant, 0.5, 1e-4))
    np.testing.assert_allclose(model.dof_frictionloss[:3], 2e-5)
    np.testing.assert_allclose(model.dof_damping[:3], 1e-3)
    assert model.actuator_dyntype[0] == mujoco.mjtDyn.mjDYN_FILTEREXACT
    assert model.actuator_dynprm[0, 0] == pytest.approx(1.0 / (2.0 * np.pi * 200.0))


def test_backends_agree_under_joint_friction_and_motor_lag():
    """Force tracking of 2 N with joint friction: the law leaves a large force error (the
    friction is amplified by M_j / (D' H)), and both backends leave the same one: final force
    1.4-1.8 N on both, within 0.06 N of each other (MuJoCo's friction loss and coupling are soft
    constraints that creep slightly), theta1 within 2e-4 rad throughout.

    Fails if the reflection through L, the stick-slip or the motor lag differs between them.
    """
    a = run_scenario("force-tracking", **FRICTION).result
    b = run_scenario("force-tracking", backend="mujoco", **FRICTION).result
    for res in (a, b):
        assert 1.4 < res.contact_force_n[-1] < 1.8
    assert abs(a.contact_force_n[-1] - b.contact_force_n[-1]) < 0.06
    assert np.max(np.abs(a.theta1_rad - b.theta1_rad)) < 2e-4


def test_backends_see_the_same_noise_and_agree_under_it():
    """Slip reflex with noisy force and slip-velocity sensors, same seed: the noise each
    controller received (measured - true) is the same sequence on both backends (to rounding),
    and the runs agree: force within 5 mN, m_hat within 1 g although the noise drives it away
    from the truth (50 g) by more than 10 g.

    Fails if either backend draws its own noise or applies the sensor model differently.
    """
    a = run_scenario("slip-reflex", **NOISE).result
    b = run_scenario("slip-reflex", backend="mujoco", **NOISE).result
    for column in ("contact_force_n", "slip_velocity_m_s"):
        na = getattr(a, f"{column}_measured") - getattr(a, column)
        nb = getattr(b, f"{column}_measured") - getattr(b, column)
        np.testing.assert_allclose(na, nb, rtol=0, atol=1e-12)
        assert np.std(na) > 0.0
    assert np.max(np.abs(a.contact_force_n - b.contact_force_n)) < 5e-3
    assert np.max(np.abs(a.m_over_mu_estimate_kg - b.m_over_mu_estimate_kg)) < 1e-3
    assert a.m_over_mu_estimate_kg[-1] > 0.06


def test_backends_agree_on_the_motor_lag():
    """A 50 Hz motor changes the 2 N force response by more than 1 N (it lags the law's
    cancellation of the contact torque); MuJoCo's filterexact actuator gives the same response
    within 50 mN and theta1 within 2e-4 rad.

    Fails if the built-in lag has another time constant, starts elsewhere or is integrated
    differently (for example held over the control period instead of continuous).
    """
    step = {k: v for k, v in FRICTION.items() if not k.startswith("actuation.")}
    lag = {**step, "actuation.motor_bandwidth_hz": 50.0}
    a = run_scenario("force-tracking", **lag).result
    b = run_scenario("force-tracking", backend="mujoco", **lag).result
    instant = run_scenario("force-tracking", **step).result
    assert np.max(np.abs(a.contact_force_n - instant.contact_force_n)) > 1.0
    assert np.max(np.abs(a.contact_force_n - b.contact_force_n)) < 0.05
    assert np.max(np.abs(a.theta1_rad - b.theta1_rad)) < 2e-4

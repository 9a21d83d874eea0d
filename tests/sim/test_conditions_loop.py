"""Real-hand conditions inside the compiled loop: the ideal run unchanged, joint friction's
stick-slip and dissipation, the sensors' noise reaching the controller, seeded determinism.

Oracles: exact numbers that main produced before the conditions existed; the breakaway torque
computed from the controller's own command; the work-energy balance of Coulomb friction,
``1/2 D' w0^2 = c' |delta theta|``; the noise sequence of :meth:`SensorModel.noise`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bionic_reflex.control import Measurement
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import REGISTRY, resolve
from bionic_reflex.sim.simulate import simulate

# Output of main before sensors, joint friction and motor lag were added (commit 0a52671, and
# unchanged at c3387f8, the main this branch was last rebased on):
# float.hex() of the sample at index `index` of a short force-tracking run (1.3 s, 10 kHz) and a
# short slip-reflex run (5.2 s, 2 kHz). The ideal conditions must reproduce them bit for bit.
MAIN_OUTPUT = {
    ("force-tracking", 1.3, 10_000.0): {
        -1: {
            "theta1_rad": "0x1.00a7b5073cfddp-1",
            "theta1_rate_rad_s": "0x1.bce03e5abd78ep-20",
            "contact_force_n": "0x1.fffb0c6f590d8p+0",
            "actuator_torque_n_m": "0x1.40088ba981fb2p-2",
        },
        650: {
            "theta1_rad": "0x1.fffffffffffd7p-2",
            "theta1_rate_rad_s": "0x1.e6e000000001ap-44",
            "actuator_torque_n_m": "-0x1.d9c3217fe983fp-98",
        },
    },
    ("slip-reflex", 5.2, 2_000.0): {
        -1: {
            "theta1_rad": "0x1.00406adb15925p-1",
            "theta1_rate_rad_s": "-0x1.520836d9852a7p-12",
            "contact_force_n": "0x1.895c3cf3372fep-1",
            "slip_velocity_m_s": "0x1.91e17f087e6ebp-6",
            "slip_distance_m": "0x1.2890a80d79f4bp-6",
            "m_over_mu_estimate_kg": "0x1.1eadd0cebb15dp-4",
            "actuator_torque_n_m": "0x1.ebce9f6fa8ea3p-4",
        },
        2600: {
            "theta1_rad": "0x1.00292014d8f25p-1",
            "contact_force_n": "0x1.f645a1cac0903p-2",
            "m_over_mu_estimate_kg": "0x1.999999999999ap-5",
            "actuator_torque_n_m": "0x1.3a101ffcd0cd7p-4",
        },
    },
}


@pytest.mark.parametrize("key", list(MAIN_OUTPUT), ids=[k[0] for k in MAIN_OUTPUT])
def test_ideal_run_is_bit_identical_to_main_before_the_conditions(key):
    """With the ideal defaults (and with the 'ideal' preset applied) the run reproduces main's
    recorded output, and the measured columns equal the true ones.

    The recorded values were made on another CPU: its sines and cosines may differ from this
    machine's in the last bit, which the slip run's stick-slip amplifies to about 1e-12
    relative (measured: at most 3e-10 on a rate of 3e-4 rad/s), so the check is to 1e-9
    relative, 1e-12 absolute, orders of magnitude below what a changed gain or rate does.
    On one machine the ideal preset is checked bit for bit against the default run.

    Fails if the ideal path of the sensors, the friction or the motor changes any arithmetic.
    """
    name, duration, rate = key
    config = resolve(
        name, simulation={"duration_s": duration, "control_rate_hz": rate}
    ).with_conditions("ideal")
    built = build(config)
    res = simulate(built.plant, built.controller, built.options, sensors=built.sensors)
    for index, values in MAIN_OUTPUT[key].items():
        for column, expected in values.items():
            value = float(getattr(res, column)[index])
            assert value == pytest.approx(float.fromhex(expected), rel=1e-9, abs=1e-12), (
                index,
                column,
            )
    # Bit for bit on this machine: the ideal preset adds no arithmetic to the default run.
    plain = build(resolve(name, simulation={"duration_s": duration, "control_rate_hz": rate}))
    ref = simulate(plain.plant, plain.controller, plain.options, sensors=plain.sensors)
    for column in ("theta1_rad", "theta1_rate_rad_s", "contact_force_n", "actuator_torque_n_m"):
        assert np.array_equal(getattr(res, column), getattr(ref, column)), column
    for true, measured in (
        (res.theta1_rad, res.theta1_rad_measured),
        (res.contact_force_n, res.contact_force_n_measured),
        (res.slip_velocity_m_s, res.slip_velocity_m_s_measured),
    ):
        assert np.array_equal(true, measured)


def _held_step(static_over_command: float):
    """Step-response from 0.49 rad with friction at joint 1 only, breakaway = ratio x command."""
    base = resolve("step-response", simulation={"duration_s": 0.2, "initial_angle_rad": 0.49})
    built = build(base)
    ctrl = built.controller
    command, _ = ctrl.step(ctrl.init(), Measurement(0.0, 0.49, 0.0, 0.0, 0.0))
    static = static_over_command * abs(command.actuator_torque_n_m)
    config = base.with_overrides(
        {
            "actuation.joint_static_friction_n_m": (static, 0.0, 0.0),
            "actuation.joint_coulomb_friction_n_m": (0.8 * static, 0.0, 0.0),
        }
    )
    built = build(config)
    return built, simulate(built.plant, built.controller, built.options), static


def test_joint_friction_holds_the_finger_below_breakaway_and_lets_it_slide_above():
    """Below the breakaway torque (1.1 x the command) the finger stays exactly where it is.
    Above it (breakaway 0.9 x the command, Coulomb 0.8 x breakaway) it slides towards the
    set-point and comes to rest at the Coulomb equilibrium ``e = c' / (K/M D')`` (0.0072 rad
    here), inside the stiction's dead zone ``s' / (K/M D')``; the law being critically damped,
    it approaches it from one side.

    Fails if stiction is smoothed (creep below breakaway), or if sliding uses the breakaway
    torque instead of the Coulomb one.
    """
    _, held, _ = _held_step(1.1)
    assert np.all(held.theta1_rad == 0.49)
    assert np.all(held.theta1_rate_rad_s == 0.0)
    built, slid, static = _held_step(0.9)
    error = 0.5 - slid.theta1_rad[-1]
    k_over_d = 9025.0 * float(built.plant.reduced.inertia([slid.theta1_rad[-1]])[0, 0])
    assert 0.8 * static / k_over_d * (1.0 - 2e-3) < error <= static / k_over_d
    assert slid.theta1_rad[-1] - 0.49 > 0.002
    assert abs(slid.theta1_rate_rad_s[-1]) < 1e-6  # at rest


@pytest.mark.parametrize("viscous", [0.0, 2e-5])
def test_joint_friction_only_dissipates_energy(viscous):
    """Unactuated finger (torque limit 1e-300 N m) launched at 2 rad/s: the kinetic energy
    ``1/2 D' w^2`` never rises and reaches exactly 0; with Coulomb friction alone, all of it
    went into ``c' |delta theta|`` (within 0.5 %; the stop is located to one step).

    Fails if friction ever does positive work, or if the reflected torque is not sum |L_j| c_j.
    """
    coulomb = (4e-4, 2e-4, 1e-4)
    config = resolve(
        "step-response",
        actuation={
            "torque_limit_n_m": 1e-300,
            "joint_coulomb_friction_n_m": coulomb,
            "joint_static_friction_n_m": coulomb,
            "joint_viscous_friction_n_m_s_per_rad": (viscous,) * 3,
        },
        simulation={"duration_s": 0.4, "record_rate_hz": 10_000.0},
    )
    built = build(config)
    res = simulate(built.plant, built.controller, replace(built.options, initial_rate_rad_s=2.0))
    reduced = built.plant.reduced
    d_red = np.array([reduced.inertia([th])[0, 0] for th in res.theta1_rad])
    energy = 0.5 * d_red * res.theta1_rate_rad_s**2
    assert np.all(np.diff(energy) <= 1e-15 * energy[0])
    assert energy[-1] == 0.0
    if viscous == 0.0:
        ell = reduced.basis[:, 0]
        c_reduced = float(np.dot(np.abs(ell), coulomb))
        travel = res.theta1_rad[-1] - res.theta1_rad[0]
        assert c_reduced * travel == pytest.approx(energy[0], rel=5e-3)


@pytest.mark.parametrize("viscous", [(4e-5, 0.0, 0.0), (0.0, 4e-5, 0.0), (1e-5, 2e-5, 3e-5)])
def test_viscous_joint_friction_dissipates_the_power_of_each_joint(viscous):
    """Unactuated finger launched at 2 rad/s with viscous friction only: the energy it loses
    equals the work of the joints' own viscous torques, ``int sum_j b_j dq_j^2 dt`` with
    ``dq = L dtheta`` (the full model's joint rates), to 0.3 %; the reflected coefficient is
    therefore ``sum_j L_j^2 b_j``, whatever the joints' share of it.

    The oracle is the full model's power, computed from the recorded rate and ``L`` outside the
    code under test. Fails if the reflection uses ``|L_j|`` (20 % off when joint 2, with
    ``L_2 = 1.25``, carries the friction) or drops a joint.
    """
    config = resolve(
        "step-response",
        actuation={
            "torque_limit_n_m": 1e-300,
            "joint_viscous_friction_n_m_s_per_rad": viscous,
        },
        simulation={"duration_s": 0.3, "record_rate_hz": 10_000.0},
    )
    built = build(config)
    res = simulate(built.plant, built.controller, replace(built.options, initial_rate_rad_s=2.0))
    reduced = built.plant.reduced
    ell = reduced.basis[:, 0]
    d_red = np.array([reduced.inertia([th])[0, 0] for th in res.theta1_rad])
    energy = 0.5 * d_red * res.theta1_rate_rad_s**2
    joint_rates = res.theta1_rate_rad_s[:, None] * ell[None, :]
    power = (joint_rates**2 * np.asarray(viscous)[None, :]).sum(axis=1)
    dissipated = np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(res.time_s))
    lost = energy[0] - energy[-1]
    assert lost > 0.05 * energy[0]  # the friction did take a measurable share
    assert dissipated == pytest.approx(lost, rel=3e-3)


def test_sensor_noise_reaches_the_controller_as_the_seeded_sequence():
    """With force noise only, measured - true force at each record is exactly the seeded noise
    of that control period; the true force is recorded beside it.

    Fails if the noise is drawn inside the loop (backends would differ) or misaligned in time.
    """
    config = resolve(
        "slip-reflex",
        simulation={"duration_s": 0.3, "control_rate_hz": 2_000.0},
        sensors={"contact_force_noise_rms_n": 0.01, "seed": 3},
    )
    built = build(config)
    res = simulate(built.plant, built.controller, built.options, sensors=built.sensors)
    n_periods, every, _ = built.options.grid(built.controller.control_period_s)
    noise = built.sensors.noise(n_periods)[2, ::every]
    np.testing.assert_allclose(
        res.contact_force_n_measured - res.contact_force_n, noise, rtol=0, atol=1e-15
    )
    assert np.std(noise) > 0.005


def test_same_seed_same_csv_bytes_and_another_seed_differs(tmp_path):
    """slip-reflex-real-hand (shortened): same config and seed -> byte-identical CSV; another
    seed -> a different CSV.
    """
    over = {"simulation.duration_s": 0.5}
    paths = []
    for i, seed in enumerate((0, 0, 1)):
        run = run_scenario("slip-reflex-real-hand", **over, **{"sensors.seed": seed})
        paths.append(tmp_path / f"{i}.csv")
        run.result.write_csv(paths[-1])
    a, b, c = (p.read_bytes() for p in paths)
    assert a == b
    assert a != c


def test_real_hand_scenarios_are_the_paper_scenarios_under_the_preset():
    """The registered real-hand scenarios differ from the paper's only by the preset's keys."""
    for name in ("force-tracking", "slip-reflex"):
        real = REGISTRY[f"{name}-real-hand"]
        expected = REGISTRY[name].with_conditions("real-hand")
        assert replace(real, name=expected.name, description=expected.description) == expected
        assert real.simulation.control_rate_hz == 1000.0
        assert real.sensors.slip_velocity_delay_s == 0.020

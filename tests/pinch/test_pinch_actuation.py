"""Each pinch finger's joint friction and motor lag against physics.

The oracles: the energy a viscous joint friction dissipates, ``sum_j b_j dq_j^2 = (sum_j L_j^2
b_j) theta_d^2`` under the coupling; a sticking joint stays exactly still while the torque on
it is within the breakaway torque ``sum_j |L_j| s_j``; a first-order motor's step response
reaches ``1 - 1/e`` (63 %) of the step at ``1 / (2 pi f)``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bionic_reflex import cli
from bionic_reflex.model.joint_friction import JointFriction
from bionic_reflex.model.pinch_geometry import plant_energy
from bionic_reflex.model.pinch_kernels import N_CONTACT_OUT, pinch_rates
from bionic_reflex.model.pinch_plant import PinchContact, PinchPlant
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch
from bionic_reflex.scenario.pinch_config import PinchConfig
from bionic_reflex.scenario.presets import preset_overrides
from bionic_reflex.sim.pinch_simulate import motor_lag, simulate_pinch

from .test_pinch_plant import MASS, _plant

# The paper's coupling q = L theta1: q2 = theta1 / 0.8, q3 = theta1 / 1.2 (paper Eq. (3)).
L_PAPER = (1.0, 1.25, 1.0 / 1.2)
VISCOUS = (1e-4, 3e-4, 2e-4)  # N m s/rad per joint: unequal, so the reflection shows


def _with_friction(plant: PinchPlant, friction: JointFriction) -> PinchPlant:
    return replace(
        plant,
        finger=replace(plant.finger, joint_friction=friction),
        thumb=replace(plant.thumb, joint_friction=friction),
    )


def test_viscous_joint_friction_dissipates_sum_of_l_squared_b_times_the_rate_squared() -> None:
    plant = _with_friction(_plant(PinchContact()), JointFriction(viscous_n_m_s_per_rad=VISCOUS))
    reflected = sum(ell * ell * b for ell, b in zip(L_PAPER, VISCOUS, strict=True))
    records = (plant.finger.record(), plant.thumb.record())
    sup, _ = plant.support_record()
    y = np.zeros(12)
    y[:4] = (0.3, 2.0, 0.3, -1.5)  # open fingers swinging under gravity, clear of the object

    def rates(state: np.ndarray) -> tuple[np.ndarray, float]:
        dy = np.zeros_like(state)
        pinch_rates(*records, plant.object_record(), plant.contact.packed(), sup, False,
                    plant.gravity_m_s2, MASS, 0.0, 0.0, state, dy,
                    np.zeros((2, N_CONTACT_OUT)))  # fmt: skip
        return dy, reflected * (state[1] ** 2 + state[3] ** 2)

    # RK4 on the state and the dissipated energy together (an augmented state).
    e0 = plant_energy(plant, y, MASS, False)
    lost = 0.0
    h = 1e-4
    for _ in range(200):
        k1, p1 = rates(y)
        k2, p2 = rates(y + 0.5 * h * k1)
        k3, p3 = rates(y + 0.5 * h * k2)
        k4, p4 = rates(y + h * k3)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        lost += h / 6.0 * (p1 + 2 * p2 + 2 * p3 + p4)
    drop = e0 - plant_energy(plant, y, MASS, False)
    assert lost > 1e-5  # the friction did work
    assert drop == pytest.approx(lost, rel=1e-6)
    # Not the Coulomb reflection sum |L_j| b_j (5 % off), nor the unreflected sum b_j.
    for wrong in (sum(abs(ell) * b for ell, b in zip(L_PAPER, VISCOUS, strict=True)), sum(VISCOUS)):
        assert abs(drop - lost * wrong / reflected) > 1e-2 * drop


def _held_run(
    static_per_joint: float, bandwidth_hz: float = math.inf, initial_angle_rad: float = 0.2
):
    """pinch-lift (0.4 s) with the fingers' breakaway torque and motor set, at (nearly) no gravity.

    Gravity 1e-9 m/s^2: with the pads clear of the object the torque on a still finger is then
    its actuator's alone.
    """
    config = PINCH_REGISTRY["pinch-lift"].with_overrides(
        {
            "simulation.duration_s": 0.4,
            "finger.initial_angle_rad": initial_angle_rad,
            "thumb.initial_angle_rad": initial_angle_rad,
            **{
                f"{name}.{key}": value
                for name in ("finger", "thumb")
                for key, value in (
                    ("joint_static_friction_n_m", (static_per_joint,) * 3),
                    ("motor_bandwidth_hz", bandwidth_hz),
                )
            },
        }
    )
    built = build_pinch(config)
    plant = replace(built.plant, gravity_m_s2=1e-9)
    assert built.plant.finger.record().joint[1] == pytest.approx(sum(L_PAPER) * static_per_joint)
    return simulate_pinch(plant, built.controller, built.options, built.sensors)


# The command on a finger held still at its initial angle (N m): before the grasp command at
# 0.2 s and after it (read off a held run, below: the controller sees a still finger).
def _held_commands(initial_angle_rad: float = 0.2) -> tuple[float, float]:
    r = _held_run(1.0, initial_angle_rad=initial_angle_rad)
    tau, t = r["finger_torque_n_m"], r["time_s"]
    before, after = np.unique(tau[t < 0.2]), np.unique(tau[t >= 0.2])
    assert len(before) == 1 and len(after) == 1  # a clean step at the grasp command
    return float(before[0]), float(after[0])


def test_a_static_breakaway_holds_the_finger_against_a_torque_below_it() -> None:
    before, after = _held_commands()
    assert before > 10 * abs(after) > 0.0
    # Breakaway 5 % above the largest torque: both fingers stay exactly at their initial angle.
    r = _held_run(1.05 * before / sum(L_PAPER))
    assert np.all(r["finger_theta1_rad"] == r["finger_theta1_rad"][0])
    assert np.all(r["thumb_theta1_rad"] == r["thumb_theta1_rad"][0])
    assert np.max(np.abs(r["finger_torque_n_m"])) == pytest.approx(before, rel=1e-12)
    # 5 % below it: the fingers break away at once and close.
    r = _held_run(0.95 * before / sum(L_PAPER))
    assert r["finger_theta1_rad"][5] > r["finger_theta1_rad"][0] + 1e-4
    assert r["thumb_theta1_rad"][5] > r["thumb_theta1_rad"][0] + 1e-4


@pytest.mark.parametrize("substeps", [1, 10, 37])
def test_the_motor_step_response_reaches_63_percent_at_one_over_two_pi_f(substeps: int) -> None:
    """The loop's exact lag over each step: a unit step from 0, sampled at every step."""
    f_hz, period = 20.0, 1e-3
    plant = build_pinch(
        PINCH_REGISTRY["pinch-lift"].with_overrides(
            {"finger.motor_bandwidth_hz": f_hz, "thumb.motor_bandwidth_hz": 2 * f_hz}
        )
    ).plant
    lag = motor_lag(plant, period, substeps, substeps)
    h = period / substeps
    for finger, f in ((0, f_hz), (1, 2 * f_hz)):
        tau_c = 1.0 / (2.0 * math.pi * f)
        applied, t, samples = 0.0, 0.0, [(0.0, 0.0)]
        while t < 3 * tau_c:
            half = 1.0 + (applied - 1.0) * lag[finger, 0]  # mid-step, as the loop's stages 2-3
            applied = 1.0 + (applied - 1.0) * lag[finger, 1]
            assert 0.0 < half < applied
            t += h
            samples.append((t, applied))
        times, values = np.array(samples).T
        assert np.interp(tau_c, times, values) == pytest.approx(1.0 - math.exp(-1.0), abs=2e-3)
        assert np.interp(0.5 * tau_c, times, values) == pytest.approx(0.3935, abs=2e-3)
        assert np.interp(2.0 * tau_c, times, values) == pytest.approx(0.8647, abs=2e-3)
    assert np.all(motor_lag(build_pinch(PINCH_REGISTRY["pinch-lift"]).plant, period, 10, 40) == 0)


@pytest.mark.parametrize("periods", [0.9, 1.0, 1.1])
def test_a_held_finger_breaks_away_when_the_lagging_torque_crosses_it(periods: float) -> None:
    """The motor's step response in the loop: 63 % of the step at 1 / (2 pi f).

    Opened 1 mrad short of the object, a held finger's command steps up at the grasp command
    (0.2 s) from ``m0`` to ``m1``; the applied torque follows ``m1 - (m1 - m0) exp(-t / tau)``,
    so a breakaway torque at ``1 - exp(-periods)`` of the step lets go at ``0.2 + periods tau``.
    """
    m0, m1 = _held_commands(0.499)
    assert m1 > 10 * m0 > 0.0
    f_hz = 2.0
    tau_c = 1.0 / (2.0 * math.pi * f_hz)
    breakaway = m0 + (1.0 - math.exp(-periods)) * (m1 - m0)
    r = _held_run(breakaway / sum(L_PAPER), f_hz, 0.499)
    theta, t = r["finger_theta1_rad"], r["time_s"]
    moved = t[np.argmax(theta != theta[0])]
    # Recorded every 1 ms: the first sample after the breakaway (tau = 80 ms).
    assert 0.2 + periods * tau_c <= moved <= 0.2 + periods * tau_c + 2e-3


def test_a_lagging_motor_delays_the_grasp_and_a_fast_one_converges_to_the_instant_one() -> None:
    def run(f_hz: float) -> np.ndarray:
        config = PINCH_REGISTRY["pinch-lift"].with_overrides(
            {"simulation.duration_s": 0.3, "finger.motor_bandwidth_hz": f_hz,
             "thumb.motor_bandwidth_hz": f_hz}
        )  # fmt: skip
        return build_pinch(config).simulate()["finger_normal_force_n"]

    instant = run(math.inf)
    slow, fast = run(5.0), run(1e5)
    assert np.max(np.abs(fast - instant)) < 1e-2 * np.max(instant)
    assert np.max(np.abs(slow - instant)) > 0.2 * np.max(instant)


def test_each_fingers_torque_limit_saturates_its_motor() -> None:
    """``finger.torque_limit_n_m`` caps that finger's torque, and only its own.

    The grasp's closing torque exceeds 2 mN m within the first 0.3 s of ``pinch-lift``; with the
    finger limited to 2 mN m its recorded torque reaches the limit and never passes it, while
    the thumb's still goes beyond. Fails if the plant's limit is not handed to the controller
    (it was taken from the force law, which has none: the limit had no effect).
    """
    limit = 2e-3
    base = PINCH_REGISTRY["pinch-lift"].with_overrides({"simulation.duration_s": 0.3})
    free = build_pinch(base).simulate()
    assert np.max(np.abs(free["finger_torque_n_m"])) > 2 * limit
    r = build_pinch(base.with_overrides({"finger.torque_limit_n_m": limit})).simulate()
    finger = np.abs(r["finger_torque_n_m"])
    assert np.max(finger) <= limit and np.max(finger) == pytest.approx(limit)
    assert np.max(np.abs(r["thumb_torque_n_m"])) > 2 * limit


def test_real_hand_sets_each_fingers_friction_and_motor_as_for_the_single_finger() -> None:
    preset = preset_overrides("real-hand")
    config = PinchConfig().with_conditions("real-hand")
    for name in ("finger", "thumb"):
        section = getattr(config, name)
        assert section.joint_coulomb_friction_n_m == preset["actuation.joint_coulomb_friction_n_m"]
        assert section.joint_static_friction_n_m == preset["actuation.joint_static_friction_n_m"]
        assert (
            section.joint_viscous_friction_n_m_s_per_rad
            == preset["actuation.joint_viscous_friction_n_m_s_per_rad"]
        )
        assert section.motor_bandwidth_hz == preset["actuation.motor_bandwidth_hz"]
    registered = PINCH_REGISTRY["pinch-lift-real-hand-robust"]
    assert registered.finger.motor_bandwidth_hz == preset["actuation.motor_bandwidth_hz"]
    assert PINCH_REGISTRY["pinch-lift"].finger.motor_bandwidth_hz == math.inf
    assert not any(PINCH_REGISTRY["pinch-lift"].thumb.joint_static_friction_n_m)


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("finger.joint_viscous_friction_n_m_s_per_rad=[-1.0, 0.0, 0.0]",
         "finger.joint_viscous_friction_n_m_s_per_rad"),
        ("thumb.joint_static_friction_n_m=[0.001, 0.001]", "thumb.joint_static_friction_n_m"),
        ("finger.joint_coulomb_friction_n_m=[0.01, 0.01, 0.01]",
         "finger.joint_static_friction_n_m"),
        ("thumb.motor_bandwidth_hz=0", "thumb.motor_bandwidth_hz"),
        ("finger.motor_bandwidth_hz=fast", "finger.motor_bandwidth_hz"),
    ],
)  # fmt: skip
def test_a_bad_friction_or_motor_key_exits_2_with_one_line(
    tmp_path, capsys, override: str, key: str
) -> None:
    out = tmp_path / "out"
    assert cli.main(["run", "pinch-lift", "--set", override, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and "Traceback" not in err[0], err
    assert not out.exists()

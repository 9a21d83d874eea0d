"""The load law's least grip (the force loop's touch threshold) and its arrest boost.

A settled grasp started from an estimate far below the load: the law's holding force is below
the robust force loop's touch threshold when the sensors are noisy, and the loop's release rule
(measured force at or below ``contact_off_force_n`` and a demand below ``contact_on_force_n``)
lets go of the face. The least grip keeps the demand at the threshold. Against stiff joint
friction the grip then rises only as the friction lets it, the object slides fast, and the
arrest boost ``m_hat (v - v_th)^2 / (2 d)`` (the slide's kinetic energy over the distance)
stops it. The step's oracles are computed here from the keys, not read from the law.
"""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.analysis.metrics import HELD_SLIDE_M
from bionic_reflex.conditions.sensors import SensorChannel
from bionic_reflex.control import load_reflex as law
from bionic_reflex.control.load_design import LoadReflexParams, load_sensing
from bionic_reflex.control.reflex import ReflexParams
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.derive import number
from bionic_reflex.scenario.registry import resolve

DT = 1e-3
G = 9.81
MARGIN = 0.4
ESTIMATE_KG = 0.05
FORCE = SensorChannel(noise_rms=0.02, delay_s=2e-3, bandwidth_hz=100.0)
SLIP = SensorChannel(noise_rms=5e-4, delay_s=0.02, bandwidth_hz=50.0)
# The real-hand preset's joint friction per joint: Coulomb, breakaway (N m), viscous (N m s/rad).
FRICTION = (2.5e-3, 3.0e-3, 1e-4)
HELD_OUT_SEEDS = range(1000, 1006)


def _first_demand(least_grip_n: float, velocity: float, arrest_m: float = 3e-3) -> float:
    """The demand (N) of the law's first period: no load measured, ``velocity`` (m/s)."""
    reflex = law.LoadReflex(
        ReflexParams(initial_estimate_kg=ESTIMATE_KG, safety_margin=MARGIN, gravity_m_s2=G),
        LoadReflexParams(load_arrest_distance_m=arrest_m),
        load_sensing(FORCE, FORCE, SLIP, DT),
        DT,
        least_grip_n,
    )
    state = np.zeros(law.LOAD_REFLEX_STATE.size)
    demand, _ = law.load_reflex_step(reflex.packed(), state, 0, velocity, 1.0, 0.0)
    return float(demand)


def test_the_demand_is_never_below_the_least_grip_and_is_unchanged_above_it() -> None:
    holding = (1.0 + MARGIN) * ESTIMATE_KG * G  # the preload's, the initial estimate's force
    assert _first_demand(0.0, 0.0) == pytest.approx(holding, rel=1e-12)
    assert _first_demand(0.5 * holding, 0.0) == pytest.approx(holding, rel=1e-12)
    assert _first_demand(2.0 * holding, 0.0) == pytest.approx(2.0 * holding, rel=1e-12)


@pytest.mark.parametrize("speed_m_s", [0.01, 0.3, 1.0])
def test_the_boost_is_the_arrest_surplus_of_a_fast_slide_and_the_slip_boost_of_a_slow_one(
    speed_m_s: float,
) -> None:
    p = LoadReflexParams()
    distance = 3e-3
    v_th = max(ReflexParams().slip_threshold_m_s, p.load_detection_sigmas * SLIP.noise_rms)
    holding = (1.0 + MARGIN) * ESTIMATE_KG * G
    excess = speed_m_s - v_th
    slip_boost = min(p.load_slip_gain_n_s_per_m * excess, p.load_slip_boost_limit * holding)
    # The surplus whose friction decelerates m/mu at v^2 / (2 d): (m/mu) v^2 / (2 d).
    arrest = ESTIMATE_KG * excess**2 / (2.0 * distance)
    expected = holding + max(slip_boost, arrest)
    assert _first_demand(0.0, speed_m_s, distance) == pytest.approx(expected, rel=1e-12)
    # Which one it is: the arrest above 0.2 m/s here, the bounded slip boost below.
    assert (arrest > slip_boost) == (speed_m_s > 0.2)


def _settled_grasp(seed: int, noise: float, delay: float, friction: float, **keys: float):
    """``slip-reflex-real-hand-load`` from a 10 g estimate (a fifth of the 50 g load)."""
    overrides = {
        "simulation.duration_s": 0.6,
        "reflex.initial_estimate_kg": 0.01,
        "sensors.seed": seed,
        "contact.stiffness_n_per_m": 76.8e3,
        "sensors.contact_force_noise_rms_n": 0.02 * noise,
        "sensors.tangential_force_noise_rms_n": 0.02 * noise,
        "sensors.slip_velocity_noise_rms_m_s": 5e-4 * noise,
        "sensors.theta1_rate_noise_rms_rad_s": 0.01 * noise,
        "sensors.theta1_delay_s": 1e-3 * delay,
        "sensors.theta1_rate_delay_s": 1e-3 * delay,
        "sensors.contact_force_delay_s": 2e-3 * delay,
        "sensors.tangential_force_delay_s": 2e-3 * delay,
        "sensors.slip_velocity_delay_s": 0.02 * delay,
        "actuation.joint_coulomb_friction_n_m": [FRICTION[0] * friction] * 3,
        "actuation.joint_static_friction_n_m": [FRICTION[1] * friction] * 3,
        "actuation.joint_viscous_friction_n_m_s_per_rad": [FRICTION[2] * friction] * 3,
        **keys,
    }
    config = resolve("slip-reflex-real-hand-load", **overrides)
    return config, build(config).simulate()


@pytest.mark.parametrize("seed", HELD_OUT_SEEDS[:3])
def test_a_grip_below_the_touch_threshold_keeps_the_finger_on_the_object(seed: int) -> None:
    # Noise x3: the touch threshold (about 0.3 N) is above the 10 g estimate's 0.14 N.
    config, result = _settled_grasp(seed, noise=3.0, delay=1.0, friction=1.0)
    touch = number(config, "impedance.contact_on_force_n")
    holding_0 = (1.0 + number(config, "reflex.safety_margin")) * 0.01 * G
    assert holding_0 < 0.6 * touch
    assert result.in_contact.all()
    assert result.desired_force_n.min() == pytest.approx(touch, rel=1e-9)
    assert result.slip_distance_m[-1] < 0.25 * HELD_SLIDE_M


def test_the_arrest_boost_stops_a_fast_slide_against_stiff_joint_friction() -> None:
    # Joint friction x1.95 and delays x1.5: the grip rises only in the friction's steps, the
    # object slides at about 0.3 m/s before the slip channel sees it 33 ms late.
    slides, without = [], []
    for seed in HELD_OUT_SEEDS:
        _, result = _settled_grasp(seed, noise=1.0, delay=1.5, friction=1.95)
        slides.append(result.slip_distance_m[-1])
        _, result = _settled_grasp(
            seed, noise=1.0, delay=1.5, friction=1.95, **{"reflex.load_arrest_distance_m": 1.0}
        )
        without.append(result.slip_distance_m[-1])
    slides_m, without_m = np.array(slides), np.array(without)
    assert np.all(slides_m < 0.95 * HELD_SLIDE_M), slides_m
    # The boost is what holds it: without it (1 m) the same runs slide past the held limit
    # or close to it, at least 25 % further on each seed.
    assert np.all(without_m > 1.25 * slides_m), (slides_m, without_m)
    assert without_m.max() > HELD_SLIDE_M

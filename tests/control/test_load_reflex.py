"""The load-following reflex (control/load_reflex.py): its filter, its derivation, its targets.

The filter's gain is checked against scipy's discrete Riccati solver (an independent oracle),
the derived figures against the sensor model's definitions, and the closed loop against the
targets on held-out seeds 1000 and 1001 (the law was designed on seeds 0-2; the full set of 20
held-out seeds is benchmarks/load_following_targets.py). Each check is two-sided.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from bionic_reflex import cli
from bionic_reflex.analysis import real_hand_claims as claims
from bionic_reflex.analysis.metrics import HELD_SLIDE_M
from bionic_reflex.conditions.sensors import SensorChannel
from bionic_reflex.control.load_design import ChannelLag, kalman_design, load_sensing
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.derive import number
from bionic_reflex.scenario.presets import preset_overrides
from bionic_reflex.scenario.registry import resolve

HELD_OUT = (1000, 1001)
G = 9.81


@pytest.mark.parametrize("alpha", [1.0, 0.47])
def test_the_filter_gain_is_the_steady_state_kalman_gain(alpha):
    """K = P C' / (C P C' + R) with P the stabilising solution of the filter's DARE."""
    t, r, hz = 1e-3, 4e-4, 30.0
    design = kalman_design(ChannelLag(r, alpha, 2, 0.0), hz, t)
    a, k = design[:9].reshape(3, 3), design[9:]
    q = r * t * (2 * math.pi * hz) ** 4
    q2 = q * np.array([[t**3 / 3, t**2 / 2], [t**2 / 2, t]])
    m = np.array([[1.0, 0.0], [0.0, 1.0], [alpha, 0.0]])
    c = np.array([[0.0, 0.0, 1.0]])
    p = scipy.linalg.solve_discrete_are(a.T, c.T, m @ q2 @ m.T + 1e-30 * np.eye(3), [[r]])
    oracle = (p @ c.T / (c @ p @ c.T + r)).ravel()
    np.testing.assert_allclose(k, oracle, rtol=1e-6)
    # The filter's own lag is modelled: the estimate follows a ramp without bias.
    assert abs(a[2, 0] - alpha) < 1e-15 and abs(a[2, 2] - (1.0 - alpha)) < 1e-15


def test_the_sensing_is_derived_from_the_channels():
    force = SensorChannel(noise_rms=0.02, quantisation_step=1e-3, delay_s=2e-3, bandwidth_hz=100.0)
    slip = SensorChannel(noise_rms=5e-4, delay_s=0.02, bandwidth_hz=50.0)
    s = load_sensing(force, force, slip, 1e-3)
    assert s.tangential.delay_periods == 2
    assert s.tangential.variance == pytest.approx(0.02**2 + 1e-6 / 12, rel=1e-12)
    assert s.tangential.alpha == pytest.approx(1 - math.exp(-2 * math.pi * 100 * 1e-3))
    lag = (0.02 + 1 / (2 * math.pi * 50)) - (2e-3 + 1 / (2 * math.pi * 100))
    assert s.slip_lag_s == pytest.approx(lag, rel=1e-12)
    assert s.slip_noise_rms_m_s == 5e-4


def _run(name: str, seed: int, **extra: object):
    config = resolve(name, **{"sensors.seed": seed, **extra})
    return config, build(config).simulate()


def _settled(config, result, t0: float, m_after: float) -> float:
    """Median grip 1-1.5 s after ``t0`` over (1 + margin) m g, minus 1."""
    need = (1.0 + number(config, "reflex.safety_margin")) * m_after * G
    w = (result.time_s >= t0 + 1.0) & (result.time_s < t0 + 1.5)
    return float(np.median(result.contact_force_n[w]) / need - 1.0)


@pytest.mark.parametrize("seed", HELD_OUT)
def test_plus_40_percent_barely_slips_and_the_grip_follows_the_load(seed):
    config, r = _run("slip-reflex-real-hand-load", seed, **{"simulation.duration_s": 6.5})
    slip = claims.slip_distance_claim(config, r).measured[0]
    assert 0.0 <= slip <= 0.3e-3
    assert claims.slip_arrest_claim(config, r).measured[0] <= 0.03
    assert abs(_settled(config, r, 5.0, 0.07)) <= 0.15
    w = (r.time_s > 5.5) & (r.time_s < 6.5)
    assert np.median(r.m_over_mu_estimate_kg[w]) == pytest.approx(0.07, rel=0.1)


@pytest.mark.parametrize("seed", HELD_OUT)
def test_plus_100_percent_slips_under_a_millimetre_and_barely_overshoots(seed):
    config, r = _run("slip-reflex-real-hand-load-double", seed)
    assert 0.0 < claims.slip_distance_claim(config, r).measured[0] <= 1.0e-3
    assert 0.0 < claims.slip_arrest_claim(config, r).measured[0] <= 0.04
    assert abs(_settled(config, r, 2.0, 0.10)) <= 0.15
    # The peak grip is at most 30 % over the new holding force and not below the settled band:
    # the friction read while the object slides is not taken for load (the motion measures it).
    assert -0.15 <= claims.grip_overshoot_claim(config, r).measured[0] <= 0.3


@pytest.mark.parametrize("seed", HELD_OUT)
def test_minus_50_percent_the_grip_comes_back_down(seed):
    config, r = _run("slip-reflex-real-hand-load-halve", seed)
    assert abs(_settled(config, r, 2.0, 0.025)) <= 0.15
    assert claims.slip_distance_claim(config, r).measured[0] <= 0.3e-3


def test_friction_is_learnt_at_a_slip():
    """mu = 0.6 against an initial estimate of 1: the grip is too weak, the object slips, the
    law learns mu from the slip and then holds the load with its margin (two-sided)."""
    config, r = _run(
        "slip-reflex-real-hand-load-double", 1000,
        **{"object.friction_coefficient": 0.6, "reflex.load_friction_estimate": 1.0},
    )  # fmt: skip
    assert r.slip_distance_m[-1] < HELD_SLIDE_M
    assert r.slip_distance_m[-1] > 0.0
    assert abs(_settled(config, r, 2.0, 0.10)) <= 0.15


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("reflex.load_tracking_hz", "-1"),
        ("reflex.load_friction_estimate", "0"),
        ("reflex.load_release_time_s", "0"),
        ("sensors.tangential_force_noise_rms_n", "-0.1"),
        ("object.friction_coefficient", "0"),
        ("reflex.load_preload_n", "-0.5"),
        ("reflex.load_preload_n", "nan"),
    ],
)
def test_bad_input_exits_2_naming_the_key_and_writes_nothing(tmp_path, capsys, key, value):
    out = tmp_path / "out"
    argv = ["run", "slip-reflex-real-hand-load", "--set", f"{key}={value}", "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert key.split(".")[1] in err
    assert not out.exists()


# --- after the lift, whatever the initial estimate --------------------------------------------

LIFT_S = 1.0


def _lift(seed: int, estimate_kg: float, **extra: object):
    """grasp-and-lift under real-hand with the load law on the robust loop, 50 g throughout."""
    overrides = {
        **preset_overrides("real-hand"),
        "impedance.law": "robust", "reflex.law": "load", "reflex.safety_margin": 0.4,
        "object.mass_over_mu_times_s": [0.0], "object.mass_over_mu_kg": [0.05],
        "simulation.duration_s": 2.5, "sensors.seed": seed,
        "reflex.initial_estimate_kg": estimate_kg, **extra,
    }  # fmt: skip
    config = resolve("grasp-and-lift", **overrides)
    return config, run_scenario(config)


def _grip_over_need(config, result, t0: float, t1: float) -> float:
    """Median grip in [t0, t1) over (1 + margin) L / mu, minus 1 (mu = 1 is the true one)."""
    margin = number(config, "reflex.safety_margin")
    need = (1.0 + margin) * 0.05 * G / config.object.friction_coefficient
    w = (result.time_s >= t0) & (result.time_s < t1)
    return float(np.median(result.contact_force_n[w]) / need - 1.0)


@pytest.mark.parametrize("seed", HELD_OUT)
@pytest.mark.parametrize("estimate_kg", [0.01, 0.5])
def test_with_a_loading_phase_the_grip_follows_the_load_whatever_the_estimate(seed, estimate_kg):
    """A light preload (0.5 N) and a 0.1 s loading phase: the grip rises with the measured load,
    the object is held (no slip, no crush) and the grip settles within 15 % of (1 + margin) L
    / mu, from an estimate of a fifth or ten times the 50 g."""
    config, run = _lift(
        seed, estimate_kg, **{"reflex.load_preload_n": 0.5, "object.lift_duration_s": 0.1}
    )
    r = run.result
    assert run.metrics["grasp"]["outcome"] == "held"
    assert r.slip_distance_m[-1] <= 0.3e-3
    assert abs(_grip_over_need(config, r, LIFT_S + 0.5, 2.5)) <= 0.15
    # Before the lift the grip is the preload's, not the estimate's.
    before = (r.time_s > 0.8) & (r.time_s < LIFT_S)
    assert np.median(r.contact_force_n[before]) == pytest.approx(0.5, rel=0.15)


@pytest.mark.parametrize("seed", HELD_OUT)
def test_a_heavy_estimate_is_released_to_the_measured_load_after_a_step_lift(seed):
    """The estimate's preload (500 g: 6.9 N) ends once the measured load clears its noise, so
    the grip comes down to the 50 g load's within about a second of the lift (it stayed at the
    estimate's before: the load never reached half of it)."""
    config, run = _lift(seed, 0.5)
    r = run.result
    before = (r.time_s > 0.8) & (r.time_s < LIFT_S)
    assert np.median(r.contact_force_n[before]) == pytest.approx(1.4 * 0.5 * G, rel=0.1)
    assert abs(_grip_over_need(config, r, LIFT_S + 1.0, 2.5)) <= 0.15
    assert r.slip_distance_m[-1] <= 0.3e-3

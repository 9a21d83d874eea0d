"""The robust force loop's margins (analysis/stability.py), against physics and simulation."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest

from bionic_reflex.analysis.stability import force_loop, loop_matrices, margin_table, margins
from bionic_reflex.control.robust_force_gains import loop_lag_s
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.scenario.registry import REGISTRY

_NO_DRY_FRICTION = {
    "actuation.joint_coulomb_friction_n_m": (0.0, 0.0, 0.0),
    "actuation.joint_static_friction_n_m": (0.0, 0.0, 0.0),
}
_FRICTIONLESS = {**_NO_DRY_FRICTION, "actuation.joint_viscous_friction_n_m_s_per_rad": (0.0,) * 3}
# The robust force law at its own gains under the preset (the touch thresholds 5 and 2.5
# times the force noise).
_ROBUST = {"impedance.law": "robust", "impedance.contact_on_force_n": 0.1,
           "impedance.contact_off_force_n": 0.05}  # fmt: skip


def _config(**overrides: Any) -> ScenarioConfig:
    base = REGISTRY["force-tracking"].with_conditions("real-hand")
    return base.with_overrides({**_ROBUST, **overrides})


def test_the_open_loop_plant_rings_at_the_contact_resonance() -> None:
    # Oracle: the reduced finger on the spring, sqrt(H^2 k / D'), damped by b' / (2 D').
    for k in (1e3, 1e5):
        loop = force_loop(_config(**{"contact.stiffness_n_per_m": k}))
        a, _, _ = loop_matrices(loop)
        s = np.log(np.linalg.eigvals(a[:3, :3]).astype(complex)) / loop.control_period_s
        ring = max(s, key=lambda p: abs(p.imag) if abs(p.imag) < math.pi / 1e-3 else 0.0)
        w_c = loop.lever_arm_m_per_rad * math.sqrt(k / loop.inertia_kg_m2)
        if w_c < math.pi / loop.control_period_s:
            assert abs(ring.imag) == pytest.approx(w_c, rel=1e-3)
        decay = loop.viscous_n_m_s_per_rad / (2.0 * loop.inertia_kg_m2)
        assert -ring.real == pytest.approx(decay, rel=2e-2)


def test_the_phase_margin_is_the_integrator_behind_the_loop_lag() -> None:
    # Oracle: lambda exp(-s T_L) / s crosses at w = lambda with PM = 90 deg - lambda T_L; the
    # loop's first-order lags give back a little of it (their phase is below their dead time).
    cfg = _config()
    loop = force_loop(cfg)
    lag = loop_lag_s(1e-3, 50.0, 2e-3, 100.0, cfg.impedance.force_filter_hz)
    m = margins(loop)
    oracle = 90.0 - math.degrees(loop.integral_rate_per_s * lag)
    assert oracle <= m.phase_margin_deg <= oracle + 6.0
    assert m.crossover_hz * 2.0 * math.pi == pytest.approx(loop.integral_rate_per_s, rel=0.1)


def test_the_design_margins_hold_from_1_to_100_kn_per_m() -> None:
    rows = margin_table(_config())
    assert [r.stiffness_n_per_m for r in rows] == [1e3, 3e3, 1e4, 3e4, 1e5]
    for r in rows:
        assert 6.0 <= r.gain_margin_db < 30.0
        assert 30.0 <= r.phase_margin_deg < 90.0
        assert r.slowest_growth_per_s < 0.0  # the preset's viscous joint friction damps all


def test_without_friction_the_resonance_is_left_alone_not_pumped() -> None:
    # The law's only path into the contact resonance is the filtered integrator: it moves the
    # undamped resonance by less than 0.05/s at any stiffness. The rate damping the law had
    # (0.01 N m s/rad behind the 50 Hz motor) pumped it at more than 1/s.
    ks = (1e3, 3e3, 1e4, 3e4, 1e5)
    ours = [r.slowest_growth_per_s for r in margin_table(_config(**_FRICTIONLESS), ks)]
    assert max(ours) < 0.05
    old = _config(
        **_FRICTIONLESS,
        **{"impedance.rate_damping_n_m_s_per_rad": 0.01, "impedance.integral_rate_per_s": 60.0,
           "impedance.force_filter_hz": 50.0},
    )  # fmt: skip
    assert max(r.slowest_growth_per_s for r in margin_table(old, ks)) > 1.0


_QUIET = {
    **_NO_DRY_FRICTION,
    "sensors.contact_force_noise_rms_n": 0.0,
    "sensors.contact_force_quantisation_step_n": 0.0,
    "sensors.contact_force_bias_n": 0.0,
    "sensors.theta1_rate_noise_rms_rad_s": 0.0,
    "sensors.theta1_quantisation_step_rad": 0.0,
    "sensors.slip_velocity_noise_rms_m_s": 0.0,
    "command.force_times_s": (0.0, 0.3),
    "command.force_n": (1.0, 1.2),
    "simulation.duration_s": 1.0,
    "simulation.settled_grasp": True,
}


@pytest.mark.parametrize("stiffness", [3e3, 3e4])
def test_a_gain_past_the_margin_is_unstable_in_simulation_and_below_it_stable(
    stiffness: float,
) -> None:
    cfg = _config(**_QUIET, **{"contact.stiffness_n_per_m": stiffness})
    gain = 10.0 ** (margins(force_loop(cfg)).gain_margin_db / 20.0)
    swings = {}
    for factor in (0.8, 1.25):
        c = cfg.with_overrides(
            {"impedance.integral_rate_per_s": cfg.impedance.integral_rate_per_s * gain * factor}
        )
        r = build(c).simulate()
        tail = r.time_s > 0.8
        swings[factor] = float(np.ptp(r.contact_force_n[tail]))
    assert swings[0.8] < 0.03  # N, decaying after a 0.2 N step
    assert swings[1.25] > 1.0


def test_the_dominant_mode_rings_in_simulation_as_predicted() -> None:
    # Near its margin the loop's dominant pair is lightly damped: its frequency (zero crossings)
    # and damping (log decrement of the peaks) in the simulated force match the prediction.
    cfg = _config(**_QUIET, **{"contact.stiffness_n_per_m": 1e4})
    gain = 10.0 ** (margins(force_loop(cfg)).gain_margin_db / 20.0)
    c = cfg.with_overrides(
        {"impedance.integral_rate_per_s": cfg.impedance.integral_rate_per_s * gain * 0.7}
    )
    predicted = margins(force_loop(c))
    r = build(c).simulate()
    w = (r.time_s > 0.34) & (r.time_s < 0.9)
    t, e = r.time_s[w], r.contact_force_n[w] - 1.2
    crossings = t[1:][np.sign(e[1:]) != np.sign(e[:-1])]
    frequency = 1.0 / (2.0 * float(np.mean(np.diff(crossings[:8]))))
    assert frequency == pytest.approx(predicted.dominant_hz, rel=0.05)
    halves = itertools.pairwise(crossings[:7])
    peaks = [float(np.max(np.abs(e[(t >= a) & (t < b)]))) for a, b in halves]
    decrement = math.log(peaks[0] / peaks[4]) / 2.0  # two periods
    zeta = decrement / math.sqrt(4.0 * math.pi**2 + decrement**2)
    assert zeta == pytest.approx(predicted.dominant_damping, abs=0.03)
    assert 0.02 < predicted.dominant_damping < 0.3


def test_margins_need_the_robust_law() -> None:
    with pytest.raises(ValueError, match="robust"):
        force_loop(REGISTRY["force-tracking"])

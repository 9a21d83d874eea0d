"""The robust force law (control/robust_force.py).

Oracles: the reduced model's lever arm ``H(theta)`` (``ReducedFinger.contact_gain``), the
closed-form step response of a critically damped second-order filter, the integrator's
definition, and the paper's compiled impedance law for the free-space phase.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bionic_reflex.control import GripController, Measurement
from bionic_reflex.control.impedance import ImpedanceState, impedance_step
from bionic_reflex.control.robust_force import (
    RobustForceControl,
    RobustForceGains,
    RobustForceState,
)
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import REGISTRY

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("robust_force")

PERIOD = 1e-3


@pytest.fixture(scope="module")
def robust():
    built = build(REGISTRY["force-tracking-real-hand-robust"])
    assert isinstance(built.controller.impedance, RobustForceControl)
    return built


def _law(built, **gains) -> RobustForceControl:
    law: RobustForceControl = built.controller.impedance
    return RobustForceControl(law.paper, replace(law.gains, **gains), law.control_period_s)


def test_init_and_step_are_pure_and_round_trip_through_the_packed_state(robust):
    """Same state and measurement give the same command; the input state is unchanged; the
    grip controller's packed state carries the robust state exactly.

    Fails if the law keeps hidden memory or if the packed layout drops a field.
    """
    law: RobustForceControl = robust.controller.impedance
    assert law.init() == RobustForceState(False)
    state = RobustForceState(True, 1.2, 3.0, 0.05, 1.1, 1.15, True)
    meas = Measurement(1.5, 0.5008, 0.01, 1.1, 0.0)
    out1 = law.step(state, meas, 0.5, 2.0)
    out2 = law.step(state, meas, 0.5, 2.0)
    assert out1 == out2
    assert state == RobustForceState(True, 1.2, 3.0, 0.05, 1.1, 1.15, True)
    grip: GripController = robust.controller
    full = grip.init(True)._replace(impedance=state)
    assert grip.unpack_state(GripController.packed_state(full)) == full


def test_contact_feed_forward_is_the_lever_arm_times_the_reference(robust):
    """At rest in contact with no error to integrate, ``tau_a = H(theta1e) f_d / (L^T r)``.

    Oracle: ``ReducedFinger.contact_gain`` at the object angle, whatever the measured angle on
    either side of ``theta1e`` (a lever arm at the late, quantised measured angle is a late
    position feedback that pumps the contact resonance). Fails if the feed-forward uses the
    wrong lever arm, or feeds back the measured force at high gain like the paper's law.
    """
    law = _law(robust, rate_damping_n_m_s_per_rad=0.0)
    reduced = robust.plant.reduced
    face = robust.plant.face
    act = float(reduced.actuation_gain(robust.plant.actuation_vector)[0])
    for theta in (0.49, 0.5, 0.512):
        h = float(reduced.contact_gain([0.5], face.normal)[0])
        state = RobustForceState(True, 2.0, 0.0, 0.0, 2.0, 2.0, True)
        tau, nxt = law.step(state, Measurement(0.0, theta, 0.0, 2.0, 0.0), 0.5, 2.0)
        assert tau == pytest.approx(h * 2.0 / act, rel=1e-12)
        assert nxt.integral_n == 0.0
        # The measured force moves the torque only through the integrator: +1 N of error
        # changes the next torque by H lambda T, not by H (the paper's cancellation).
        tau2, _ = law.step(state, Measurement(0.0, theta, 0.0, 1.0, 0.0), 0.5, 2.0)
        gain = (tau2 - tau) / 1.0
        beta = -math.expm1(-2.0 * math.pi * law.gains.force_filter_hz * PERIOD)
        assert gain == pytest.approx(h * law.gains.integral_rate_per_s * PERIOD * beta / act)


def test_reference_filter_is_the_exact_critically_damped_step_response(robust):
    """The reference after a step of f_d at period k is ``F (1 - (1 + w t) exp(-w t))``.

    Oracle: the closed-form response of ``r'' = w^2 (f_d - r) - 2 w r'`` to a held step,
    sampled at ``t = k T``. Fails if the discretisation is Euler or the coefficients are
    wrong.
    """
    law = _law(robust)
    w = 2.0 * math.pi * law.gains.reference_filter_hz
    state = RobustForceState(True, 0.0, 0.0, 0.0, 0.0, 0.0, True)
    for k in range(1, 60):
        _, state = law.step(state, Measurement(0.0, 0.5, 0.0, 0.0, 0.0), 0.5, 3.0)
        t = k * PERIOD
        assert state.reference_force_n == pytest.approx(
            3.0 * (1.0 - (1.0 + w * t) * math.exp(-w * t)), rel=1e-9, abs=1e-12
        )


def test_integrator_rate_dead_zone_and_bound(robust):
    """``z`` grows by ``lambda T (e - dead)`` for an error above the dead zone, not at all
    inside it, and stops at ``integral_limit_n``.

    Fails if the dead zone is applied as a threshold (a jump) or the anti-windup is missing.
    """
    law = _law(
        robust,
        reference_filter_hz=math.inf,
        force_filter_hz=math.inf,
        reference_lag_s=0.0,
        integral_dead_zone_n=0.05,
        integral_limit_n=0.3,
    )
    lam = law.gains.integral_rate_per_s
    start = RobustForceState(True, 2.0, 0.0, 0.0, 2.0, 2.0, True)
    _, s1 = law.step(start, Measurement(0.0, 0.5, 0.0, 1.5, 0.0), 0.5, 2.0)
    assert s1.integral_n == pytest.approx(lam * PERIOD * (0.5 - 0.05))
    _, s2 = law.step(start, Measurement(0.0, 0.5, 0.0, 1.96, 0.0), 0.5, 2.0)
    assert s2.integral_n == 0.0
    state = start
    for _ in range(200):
        _, state = law.step(state, Measurement(0.0, 0.5, 0.0, 0.0, 0.0), 0.5, 2.0)
    assert state.integral_n == pytest.approx(0.3)


def test_free_space_is_the_papers_law_without_position_integral(robust):
    """With no position filter and no position integral, the free-space torque is exactly the
    paper's compiled impedance law's.

    Fails if the robust law changes the paper's free-space phase or its phase switch.
    """
    law = _law(robust, position_filter_hz=math.inf, position_integral_gain_n_m_per_rad_s=0.0)
    paper = law.paper
    for theta, rate in ((0.1, 0.0), (0.3, 2.0), (0.48, -1.0)):
        state = RobustForceState(False, theta, 0.0, 0.0, 0.0, 0.0, True)
        tau, nxt = law.step(state, Measurement(0.0, theta, rate, 0.0, 0.0), 0.5, 0.0)
        ref, _ = paper.step(
            ImpedanceState(False), Measurement(0.0, theta, rate, 0.0, 0.0), 0.5, 0.0
        )
        assert tau == ref
        assert not nxt.in_contact
    # The phase switch is the paper's: a demanded force enters contact.
    direct = impedance_step(paper.packed(), *paper.model_arrays(), 0.49, 0.0, 0.0, 0.5, 1.0, False)
    _, nxt = law.step(
        RobustForceState(False, 0.49, 0.0, 0.0, 0.0, 0.0, True),
        Measurement(0.0, 0.49, 0.0, 0.0, 0.0),
        0.5,
        1.0,
    )
    assert nxt.in_contact == direct[1] is True


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("integral_rate_per_s", 0.0),
        ("rate_damping_n_m_s_per_rad", -1.0),
        ("reference_filter_hz", 0.0),
        ("force_filter_hz", float("nan")),
        ("integral_dead_zone_n", -0.1),
        ("integral_limit_n", 0.0),
        ("position_integral_gain_n_m_per_rad_s", -1.0),
        ("reference_lag_s", -1e-3),
    ],
)
def test_bad_gains_name_the_key(key, value):
    """Each non-physical gain raises one ValueError naming it."""
    with pytest.raises(ValueError, match=key):
        RobustForceGains(**{key: value})


def test_force_settles_within_50_ms_at_1_khz_with_ideal_sensors_at_every_stiffness():
    """Ideal sensors, 1 kHz: the 2 N and 5 N steps settle (2 %) in 25-50 ms at 3, 10 and
    30 kN/m with the same gains, against 637 ms for the paper's law. Measured: 32-38 ms, with
    the reference lag derived for these sensors (half a period of hold and the law's 10 Hz
    force filter: 16.4 ms) and the derived rate damping (no lag: 0.01 N m s/rad) damping the
    frictionless contact. With the real-hand preset's 23 ms lag instead, the reference runs
    ahead of the filtered force and the integrator winds against it: 120-160 ms (measured
    123-149 ms). Outside either band means a gain or a rule changed.
    """
    from bionic_reflex.analysis.real_hand_claims import force_settling_claim
    from bionic_reflex.runner import run_scenario
    from bionic_reflex.scenario.derive import resolved
    from bionic_reflex.scenario.registry import resolve

    # The law key alone: the law derives the rest (control/tuning.py).
    config = resolve(
        "force-tracking", simulation={"control_rate_hz": 1000.0}, impedance={"law": "robust"}
    )
    assert resolved(config).impedance.reference_lag_s == pytest.approx(0.5e-3 + 0.5 / (np.pi * 10))
    for stiffness in (3e3, 1e4, 3e4):
        c = config.with_overrides({"contact.stiffness_n_per_m": stiffness})
        check = force_settling_claim(c, run_scenario(c).result)
        assert all(0.025 <= t <= 0.05 for t in check.measured), (stiffness, check)
    mismatched = config.with_overrides({"impedance.reference_lag_s": 0.023})
    check = force_settling_claim(mismatched, run_scenario(mismatched).result)
    assert all(0.12 <= t <= 0.16 for t in check.measured), check
    assert np.isfinite(resolved(config).impedance.reference_filter_hz)

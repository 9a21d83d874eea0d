"""Sensor faults: a NaN, infinite or out-of-range measurement holds the last safe command.

The grip controller must never turn a bad reading into a NaN or infinite command (a hand would
throw the object or crush it); it holds the command of the last accepted measurement, raises the
fault flag of its state and resumes when the readings are good again.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bionic_reflex.control import GripController, Measurement, MeasurementLimits
from bionic_reflex.control.grip import GripCommand
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.scenario.registry import REGISTRY, resolve

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("faults")

BAD = (math.nan, math.inf, -math.inf)


def _reading(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Readings in [lo, hi], or NaN or an infinity."""
    return st.one_of(st.floats(lo, hi), st.sampled_from(BAD))


@pytest.fixture(scope="module")
def slip_controller() -> GripController:
    return build(REGISTRY["slip-reflex"]).controller


def _good(t: float = 5.0) -> Measurement:
    return Measurement(t, 0.5002, 0.001, 0.49, 0.002)


@pytest.mark.parametrize("field", range(5))
@pytest.mark.parametrize("bad", BAD)
def test_non_finite_measurement_holds_last_safe_command(slip_controller, field, bad):
    """Any one non-finite field: the command is the previous one, the flag is up, state kept.

    Fails if NaN/inf reaches the command, or the estimate or the phase change on a bad sample.
    """
    c = slip_controller
    cmd_ok, state_ok = c.step(c.init(True), _good())
    assert not state_ok.fault
    assert state_ok.safe_command == cmd_ok
    values = list(_good(5.0001))
    values[field] = bad
    cmd_bad, state_bad = c.step(state_ok, Measurement(*values))
    assert cmd_bad == cmd_ok
    assert state_bad.fault
    assert state_bad.a_hat_per_kg == state_ok.a_hat_per_kg
    assert state_bad.in_contact == state_ok.in_contact
    assert not state_bad.reflex.primed  # the velocity derivative restarts after the gap
    # A good sample clears the flag and gives a fresh, finite command.
    cmd_next, state_next = c.step(state_bad, _good(5.0002))
    assert not state_next.fault
    assert all(math.isfinite(v) for v in cmd_next)


@pytest.mark.parametrize(
    ("field", "value"),
    [(1, 3.2), (1, -3.2), (2, 1.5e3), (3, -1.5), (3, 2e3), (4, 11.0), (4, -11.0)],
)
def test_out_of_range_measurement_is_a_fault(slip_controller, field, value):
    """Readings beyond MeasurementLimits (angle pi, rate 1e3, force [-1, 1e3], slip 10) fault.

    Fails if an implausible but finite reading is acted upon.
    """
    c = slip_controller
    cmd_ok, state_ok = c.step(c.init(True), _good())
    values = list(_good(5.0001))
    values[field] = value
    cmd, state = c.step(state_ok, Measurement(*values))
    assert state.fault
    assert cmd == cmd_ok


def test_fault_before_any_good_sample_gives_zero_command(slip_controller):
    """Before any accepted sample the safe command is zero torque and zero force."""
    cmd, state = slip_controller.step(slip_controller.init(), Measurement(0.0, math.nan, 0, 0, 0))
    assert cmd == GripCommand(0.0, 0.0, 0.0)
    assert state.fault


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from([0.0, 0.3, 0.5, 3.5, math.nan, math.inf, -math.inf]),
            _reading(-2e3, 2e3),
            _reading(-5.0, 2e3),
            _reading(-20.0, 20.0),
        ),
        min_size=1,
        max_size=40,
    )
)
def test_no_measurement_sequence_gives_a_non_finite_command(slip_controller, rows):
    """Property: over random sequences with NaN/inf, every command is finite.

    The flag is up exactly on the samples that are non-finite or outside the limits.
    """
    c = slip_controller
    lim = c.limits
    state = c.init(True)
    for k, (theta, rate, force, velocity) in enumerate(rows):
        m = Measurement(5.0 + 1e-4 * k, theta, rate, force, velocity)
        cmd, state = c.step(state, m)
        assert all(math.isfinite(v) for v in cmd)
        ok = (
            abs(theta) <= lim.angle_limit_rad
            and abs(rate) <= lim.rate_limit_rad_s
            and lim.force_min_n <= force <= lim.force_max_n
            and abs(velocity) <= lim.slip_velocity_limit_m_s
        )
        assert state.fault == (not ok)


def test_limits_validation_and_config_section():
    """MeasurementLimits rejects non-positive or non-finite ranges; the config section reaches it.

    Fails if a NaN limit (which would reject every reading) or an empty force range passes.
    """
    for kwargs in (
        {"angle_limit_rad": 0.0},
        {"rate_limit_rad_s": math.nan},
        {"slip_velocity_limit_m_s": math.inf},
        {"force_min_n": 5.0, "force_max_n": 1.0},
    ):
        with pytest.raises(ValueError):
            MeasurementLimits(**kwargs)
    with pytest.raises(ConfigError, match=r"sensor_limits\.angle_limit_rad"):
        build(resolve("slip-reflex", **{"sensor_limits.angle_limit_rad": -1.0}))
    c = build(resolve("slip-reflex", **{"sensor_limits.force_max_n": 0.3})).controller
    _, state = c.step(c.init(True), _good())
    assert state.fault  # 0.49 N exceeds the configured 0.3 N


def test_default_limits_never_trip_in_the_registered_scenarios():
    """The limits are wide: no registered scenario's controller sees an out-of-range sample in
    its first 0.5 s, noise and bias included.

    Checked on what the controller measured (the ``*_measured`` columns, every recorded
    sample), against each scenario's own ``[sensor_limits]``.
    """
    from bionic_reflex.runner import run_scenario

    for name in REGISTRY:
        run = run_scenario(resolve(name, **{"simulation.duration_s": 0.5}))
        res, lim = run.result, run.config.sensor_limits
        assert np.all(np.abs(res.theta1_rad_measured) <= lim.angle_limit_rad), name
        assert np.all(np.abs(res.theta1_rate_rad_s_measured) <= lim.rate_limit_rad_s), name
        force = res.contact_force_n_measured
        assert np.all((force >= lim.force_min_n) & (force <= lim.force_max_n)), name
        assert np.all(np.abs(res.slip_velocity_m_s_measured) <= lim.slip_velocity_limit_m_s), name


def test_a_sample_lost_mid_slip_keeps_the_robust_reflex_estimate():
    """A slip of an 80 g object under a constant 0.5 N grip, seen at 1 kHz by the robust reflex
    (initial estimate 50 g). After 40 ms its window estimate, in use, is m/mu (the impulse
    identity is exact for a constant force). One NaN slip reading must not drop it back to the
    committed 50 g: the next accepted sample opens a new window, too short to give an estimate,
    so without the commit on the fault the estimate in use would fall by 38 %.
    """
    controller = build(REGISTRY["slip-reflex-real-hand-robust"]).controller
    period = controller.control_period_s
    m_true, force = 0.08, 0.5
    accel = 9.81 - force / m_true
    state = controller.init(True)
    estimates = []
    for k in range(45):
        t = 5.0 + k * period
        velocity = 0.02 + accel * k * period
        reading = math.nan if k == 40 else velocity
        _, state = controller.step(state, Measurement(t, 0.5, 0.0, force, reading))
        estimates.append(state.mass_over_mu_estimate_kg)
    before = estimates[39]
    assert before == pytest.approx(m_true, rel=0.02)
    assert state.reflex.confirmed
    # The fault holds the estimate; the samples after it start a new window from that floor.
    np.testing.assert_allclose(estimates[40:], before, rtol=1e-9)

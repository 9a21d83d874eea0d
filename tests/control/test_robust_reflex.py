"""The robust reflex (control/robust_reflex.py).

Oracle: a synthetic object that obeys the slip equation ``m v_dot = m g - f_e`` exactly
(integrated in closed form for a force held over each period), fed to ``RobustReflex.step``
with the measurement noise, delay and lag stated in each test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bionic_reflex.control import GripController, Measurement, ReflexParams
from bionic_reflex.control.robust_reflex import RobustReflex, RobustReflexParams
from bionic_reflex.control.robust_reflex_state import MAX_ALIGNMENT_PERIODS, RobustReflexState
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import REGISTRY

G = 9.81
T = 1e-3


def _reflex(margin=0.1, m0=0.05, **robust) -> RobustReflex:
    shared = ReflexParams(initial_estimate_kg=m0, safety_margin=margin, gravity_m_s2=G)
    return RobustReflex(shared, RobustReflexParams(**robust), T)


def _slip(reflex, mass_kg, n, lag_periods=0, noise=0.0, seed=0, first_force=None):
    """Close the loop on an object of ``mass_kg`` through a force actuator with a 2 ms lag
    (integrated in 100 substeps a period); the reflex reads the force and the slip velocity at
    each period, the slip ``lag_periods`` late. Returns the reflex states and the true v."""
    rng = np.random.default_rng(seed)
    state = reflex.init()
    f = first_force if first_force is not None else (1.1 * 0.05 * G)
    f_d = f
    v = 0.0
    v_hist = [0.0] * (lag_periods + 1)
    states, vs = [], []
    sub = 100
    h = T / sub
    decay = math.exp(-h / 2e-3)
    for _ in range(n):
        measured = v_hist[-1 - lag_periods] + noise * rng.standard_normal()
        f_d, state = reflex.step(state, Measurement(0.0, 0.5, 0.0, f, measured))
        for _ in range(sub):
            f_next = f_d + (f - f_d) * decay
            v = max(0.0, v + (G - 0.5 * (f + f_next) / mass_kg) * h)
            f = f_next
        v_hist.append(v)
        states.append(state)
        vs.append(v)
    return states, np.array(vs)


def test_init_and_step_are_pure_and_round_trip_through_the_packed_state():
    """Same inputs give the same output; the input state is unchanged; the grip controller's
    packed state carries every field (the force history too)."""
    reflex = _reflex(slip_lag_s=0.005)
    state = reflex.init()
    assert state.mass_over_mu_estimate_kg == pytest.approx(0.05)
    assert not state.confirmed
    meas = Measurement(0.0, 0.5, 0.0, 0.6, 0.004)
    _, s1 = reflex.step(state, meas)
    assert reflex.step(state, meas) == reflex.step(state, meas)
    assert state == reflex.init()
    grip: GripController = build(REGISTRY["slip-reflex-real-hand-robust"]).controller
    full = grip.init(True)._replace(reflex=s1)
    assert grip.unpack_state(GripController.packed_state(full)) == full


def test_impulse_estimate_is_exact_on_the_slip_equation():
    """A 50 -> 70 g load step on an ideal plant: the committed estimate equals m/mu.

    The impulse-momentum identity is exact; the only error is the trapezoid rule on the sampled
    force, below 0.5 %. Fails if the window misses a sample, the trapezoid is misaligned, or
    the commit uses the running estimate's guard.
    """
    reflex = _reflex(relaxation_rate_per_s=0.0)
    states, v = _slip(reflex, 0.07, 300)
    last = states[-1]
    assert last.confirmed
    assert last.committed_estimate_kg == pytest.approx(0.07, rel=5e-3)
    assert v[-1] == 0.0
    assert 0.0 < v.max() < 0.02


def test_alignment_removes_the_bias_of_a_late_slip_channel():
    """The slip channel 20 periods late: aligned, the estimate is within 2 %; without the
    alignment it is biased by more than 10 % (the force rises during the window).

    Fails if the force is not delayed to the slip channel, or delayed by the wrong amount.
    """
    aligned = _reflex(relaxation_rate_per_s=0.0, slip_lag_s=0.020)
    naive = _reflex(relaxation_rate_per_s=0.0, slip_lag_s=0.0)
    m_aligned = _slip(aligned, 0.07, 400, lag_periods=20)[0][-1].committed_estimate_kg
    m_naive = _slip(naive, 0.07, 400, lag_periods=20)[0][-1].committed_estimate_kg
    assert abs(m_aligned - 0.07) / 0.07 < 0.02
    assert abs(m_naive - 0.07) / 0.07 > 0.1


def test_estimate_does_not_move_while_sticking_under_noise():
    """60 s of a sticking object with 0.5 mm/s RMS slip noise and a confirmed estimate: the
    estimate and the demanded force never change (dead zone at 5 sigma).

    The paper's law drifts under the same noise (issue 9). Fails if noise opens windows that
    commit, or the slip feed-forward acts on noise.
    """
    reflex = _reflex(slip_noise_rms_m_s=5e-4, relaxation_rate_per_s=0.0)
    rng = np.random.default_rng(3)
    state = reflex.init()._replace(confirmed=True)
    demanded = []
    for v in 5e-4 * rng.standard_normal(60_000):
        f_d, state = reflex.step(state, Measurement(0.0, 0.5, 0.0, 0.54, float(v)))
        demanded.append(f_d)
    assert state.committed_estimate_kg == 0.05
    assert min(demanded) == max(demanded) == pytest.approx(1.1 * 0.05 * G)


def test_unconfirmed_estimate_relaxes_exponentially_and_then_measures_the_slip():
    """From 100 g on a 50 g object the estimate decays as exp(-rho t) while the object
    sticks; once the grip falls below m g the object slips and the window sets m/mu.

    Fails if the relaxation is not exponential, does not stop at the slip, or the slip is not
    measured.
    """
    rho = 0.5
    reflex = _reflex(m0=0.1, relaxation_rate_per_s=rho)
    states, v = _slip(reflex, 0.05, 3000, first_force=1.1 * 0.1 * G)
    k = 500
    assert states[k].committed_estimate_kg == pytest.approx(
        0.1 * math.exp(-rho * (k + 1) * T), rel=1e-9
    )
    last = states[-1]
    assert last.confirmed
    assert last.committed_estimate_kg == pytest.approx(0.05, rel=0.01)
    assert v[-1] == 0.0
    # The object started to slip when (1 + margin) m_hat = m: t = ln(1.1 * 2) / rho.
    first = int(np.argmax(v > 0.0))
    assert first * T == pytest.approx(math.log(2.2) / rho, abs=0.01)


def test_feed_forward_is_capped_by_the_limit():
    """With a huge slip the demanded force stays at most (1 + limit) times the holding force."""
    reflex = _reflex(slip_feedforward_n_s_per_m=1e6, feedforward_limit=0.25)
    state = reflex.init()
    for v in (0.01, 0.05, 0.2):
        f_d, state = reflex.step(state, Measurement(0.0, 0.5, 0.0, 0.54, v))
        holding = 1.1 * state.mass_over_mu_estimate_kg * G
        assert holding < f_d <= 1.25 * holding * (1.0 + 1e-12)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("slip_noise_rms_m_s", -1e-4),
        ("detection_sigmas", 0.0),
        ("slip_feedforward_n_s_per_m", -1.0),
        ("relaxation_rate_per_s", -0.1),
        ("min_window_s", 0.0),
        ("slip_lag_s", -0.01),
        ("feedforward_limit", 0.0),
    ],
)
def test_bad_parameters_name_the_key(key, value):
    """Each non-physical parameter raises one ValueError naming it."""
    with pytest.raises(ValueError, match=key):
        RobustReflexParams(**{key: value})


def test_alignment_longer_than_the_buffer_is_rejected():
    """A lag of more than 64 control periods names the key and the limit."""
    with pytest.raises(ValueError, match=r"slip_lag_s.*64"):
        _reflex(slip_lag_s=(MAX_ALIGNMENT_PERIODS + 1) * T)
    assert isinstance(_reflex(slip_lag_s=MAX_ALIGNMENT_PERIODS * T).init(), RobustReflexState)

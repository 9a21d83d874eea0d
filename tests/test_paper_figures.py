"""The paper's figure claims (Sec. IV, Figs. 3-7), checked on the built-in closed-loop simulation.

The checks are the plain functions of :mod:`bionic_reflex.analysis.claims` (one per figure claim,
two-sided bounds whose margins come from the convergence study of
``benchmarks/claim_margins.py``); ``tests/test_mutations.py`` shows that the same functions
reject runs with a bug injected into what is built. Besides them, this file checks the claims
against independent oracles, never against the config:

* Fig. 3: the free-space law makes ``theta1`` obey ``e_dd + (B/M) e_d + (K/M) e = 0``; with the
  paper's B = 190, K = 9025, M = 1 this is critically damped with omega_n = 95 rad/s, whose 2 %
  settling time (root of ``(1 + w t) e^{-w t} = 0.02``) is computed here;
* Figs. 4-5: force "almost follows the input", the error "quickly settles down to zero" for an
  unknown contact stiffness (here 3, 10 and 30 kN/m with unchanged gains);
* Figs. 6-7: slip velocity "becomes zero in near real time", the m/mu estimates are "almost equal
  to the original", and the abstract's "reflex response time of the order of milliseconds".

Each run is shared by a module-scoped fixture (a 15 s run costs about 0.15 s once compiled).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from bionic_reflex.analysis import claims
from bionic_reflex.runner import ScenarioRun, run_scenario

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("paper_figures")

BAND = 0.02  # 2 % settling band
SLIP_ARRESTED_M_S = 1e-3  # "arrested": slip velocity below 1 mm/s
FORCE_SETTLE_S = 0.3  # the 1 % band is entered within 300 ms of a step (10 and 30 kN/m)
PAPER_OMEGA_RAD_S = 95.0  # sqrt(K/M), K = 9025, M = 1 (Sec. IV-A)


def _window(t: np.ndarray, start: float, stop: float) -> np.ndarray:
    """Boolean mask of samples with ``start <= t < stop``."""
    return (t >= start) & (t < stop)


def _critically_damped_settling(omega: float, band: float) -> float:
    """Settling time of ``1 - (1 + w t) e^{-w t}``: the root of ``(1 + w t) e^{-w t} = band``."""
    return brentq(lambda t: (1.0 + omega * t) * math.exp(-omega * t) - band, 1e-9, 100.0 / omega)


# --------------------------------------------------------------------------------------------
# Fig. 3: step response of joint 1
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def step_run() -> ScenarioRun:
    return run_scenario("step-response")


def test_fig3_claim_holds(step_run):
    """Fig. 3 "position tracking in near real time": settling 62 +/- 1 ms, rise 35 +/- 1 ms, no
    overshoot, 0.18 % from the analytic response (``claims.fig3_step_response``)."""
    check = claims.fig3_step_response(step_run.result)
    assert check.passed, str(check)


def test_fig3_settling_time_matches_critically_damped_analytic(step_run):
    """Fig. 3: the 2 % settling time lies within one record period (1 ms) of the analytic value.

    The analytic value solves ``(1 + w t) e^{-w t} = 0.02`` for the paper's w = 95 rad/s
    (61.4 ms); the recorded settling time is quantised to the 1 ms record. Fails if the closed
    loop is not the paper's target impedance.
    """
    expected = _critically_damped_settling(PAPER_OMEGA_RAD_S, BAND)
    assert expected == pytest.approx(0.0614, abs=5e-4)
    measured = step_run.metrics["step"]["settling_time_2pct_s"]
    assert expected - 1e-3 <= measured <= expected + 1e-3
    assert np.all(step_run.result.contact_force_n == 0.0)  # free space: no object


# --------------------------------------------------------------------------------------------
# Figs. 4-5: desired force tracking, for unknown contact stiffness
# --------------------------------------------------------------------------------------------

FORCE_STEPS = ((1.0, 6.0, 2.0), (6.0, 10.0, 5.0))  # (start s, next step s, target N), Sec. IV-B


@pytest.fixture(scope="module", params=[3_000.0, 10_000.0, 30_000.0], ids=lambda k: f"k={k:g}")
def force_run(request) -> ScenarioRun:
    return run_scenario("force-tracking", contact={"stiffness_n_per_m": request.param})


@pytest.fixture(scope="module")
def force_nominal() -> ScenarioRun:
    return run_scenario("force-tracking")


def test_fig4_5_claim_holds(force_nominal):
    """Figs. 4-5 at the paper's 10 kN/m: settling 118/103 ms (+/- 1 ms), no overshoot,
    steady-state error RMS and max abs near zero, no dip once gripping
    (``claims.fig4_5_force_tracking``)."""
    check = claims.fig4_5_force_tracking(force_nominal.result)
    assert check.passed, str(check)


def test_fig4_5_force_within_band_from_300_ms_after_each_step(force_run):
    """Figs. 4-5 for a stiffness the controller does not know: from 300 ms after each force step
    to the next, ``|f_e - f_d| <= 1 %`` of f_d at 10 and 30 kN/m, and 2 % at 3 kN/m.

    At 3 kN/m the paper's gains, unchanged, are overdamped on the soft contact (zeta = 1.7 in
    continuous time; the zero-order hold adds damping): the force enters the 1 % band about
    340 ms after the step (the continuous law: 269 ms), so there the bound is the 2 % band, as
    the README states. The bound is two-sided. Fails if the force is still moving, or
    oscillates, 300 ms after a step.
    """
    res = force_run.result
    t = res.time_s
    soft = force_run.config.contact.stiffness_n_per_m < 5_000.0
    band = 0.02 if soft else 0.01
    for start, stop, target in FORCE_STEPS:
        w = _window(t, start + FORCE_SETTLE_S, stop)
        assert np.max(np.abs(res.contact_force_n[w] - target)) <= band * target


def test_fig4_5_no_push_before_the_force_step_and_contact_never_lost(force_run):
    """Fig. 4: before 1 s (f_d = 0) the finger does not press on the object, and once it
    presses it never lets go (no bounce off the object), whatever the stiffness.

    The finger approaches the known object angle in free space with a critically damped law, so
    it reaches the face without penetrating it: the force is exactly 0 before 1 s. Fails if the
    approach overshoots into the object or the force step makes the fingertip bounce.
    """
    res = force_run.result
    assert np.all(res.contact_force_n[res.time_s < 1.0] == 0.0)
    assert np.all(res.contact_force_n[res.time_s >= 1.0 + 0.01] > 0.0)
    assert force_run.metrics["force"]["min_contact_force_n"] >= (1.0 - BAND) * 2.0


# --------------------------------------------------------------------------------------------
# Figs. 6-7: slip velocity and m/mu estimate under the bionic reflex
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def slip_run() -> ScenarioRun:
    return run_scenario("slip-reflex")


@pytest.mark.parametrize(
    "claim",
    [claims.fig6_slip_arrest, claims.fig7_estimate, claims.abstract_reflex_latency],
    ids=["fig6", "fig7", "abstract"],
)
def test_fig6_7_claims_hold(slip_run, claim):
    """Figs. 6-7 and the abstract: arrest 156/149 ms, 7.35/2.71 mm slid until the arrest, held
    (creep below 1 um/s) before and after each event, m_hat within 0.2 %/0.07 % of m/mu, grip
    force rising 8/10 ms after each load step (``claims``)."""
    check = claim(slip_run.result)
    assert check.passed, str(check)


def test_fig6_object_sticks_between_events_and_never_rises(slip_run):
    """Fig. 6: after each arrest the object sticks (v exactly 0 on the built-in model, whose
    stick-slip is an event) until the next load step, and friction never drives it upward.

    With the adaptation threshold at 0 (an ideal sensor) the estimate converges to m/mu and
    the paper's zero-margin grip holds exactly. Fails if the object creeps (an estimate frozen
    low, a dead band) or the velocity turns negative.
    """
    res = slip_run.result
    t = res.time_s
    for start, stop in ((0.0, 5.0), (6.0, 10.0), (11.0, 15.0)):
        assert np.all(res.slip_velocity_m_s[_window(t, start, stop)] == 0.0)
    assert np.all(res.slip_velocity_m_s >= 0.0)


def test_fig7_estimate_does_not_drift_while_object_sticks(slip_run):
    """Fig. 7 / PAPER-NOTES: while the object sticks the regressor carries no information.

    Over the stretches where the object sticks (v exactly 0, checked above) m_hat must not
    change at all. Fails if the update runs while sticking.
    """
    res = slip_run.result
    t = res.time_s
    for start, stop in ((0.0, 5.0), (6.0, 10.0), (11.0, 15.0)):
        seg = res.m_over_mu_estimate_kg[_window(t, start, stop)]
        assert np.all(seg == seg[0])


# --------------------------------------------------------------------------------------------
# The other gain readings of PAPER-NOTES.md ("Units of M, B, K")
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def force_joint_n_mm() -> ScenarioRun:
    return run_scenario("force-tracking", impedance={"gain_units": "joint-n-mm"})


@pytest.fixture(scope="module")
def force_joint_si() -> ScenarioRun:
    return run_scenario("force-tracking", impedance={"gain_units": "joint-si"})


def test_joint_n_mm_reading_tracks_force_once_settled(force_joint_n_mm):
    """PAPER-NOTES reading (a), joint space in N mm: force tracking still works (within 1 %).

    At rest ``tau_c = tau_d`` holds in every reading. Fails if the reading's gain scaling
    breaks the force loop.
    """
    res = force_joint_n_mm.result
    t = res.time_s
    for _, stop, target in FORCE_STEPS:
        tail = _window(t, stop - 0.5, stop)
        assert np.mean(res.contact_force_n[tail]) == pytest.approx(target, rel=0.01)


def test_joint_n_mm_reading_is_less_damped_than_contact_normal(force_joint_n_mm, force_nominal):
    """PAPER-NOTES: in contact the joint-n-mm reading has zeta about 0.2 (contact-normal 0.95).

    Against the contact spring the closed loop is ``M_j e_dd + B_j e_d + h^2 k_e e = ...``;
    with M_j = 1e-3, B_j = 0.19, h about 0.156 m/rad and k_e = 10 kN/m, zeta is about 0.19, an
    overshoot of tens of percent, while contact-normal (zeta = 0.95) barely overshoots. Checked:
    joint-n-mm overshoots by more than 10 % of each force step, contact-normal by less than 2 %.
    Fails if the two readings are not distinguished or scale the gains wrongly.
    """
    t = force_nominal.result.time_s
    for start, stop, target in FORCE_STEPS:
        w = _window(t, start, stop)
        before = 0.0 if start == 1.0 else 2.0
        over = []
        for run in (force_joint_n_mm, force_nominal):
            peak = np.max(run.result.contact_force_n[w])
            over.append((peak - target) / (target - before))
        assert over[0] > 0.10
        assert over[1] < 0.02
        assert over[0] > over[1]


def test_joint_si_reading_is_slow(force_joint_si):
    """PAPER-NOTES: read literally (joint space, SI) force tracking "would take seconds".

    The slow pole is near ``h^2 k_e / B_j``, about 1.3 /s, so 300 ms after the 2 N step the
    force must still be far from 2 N (below 1 N, i.e. more than 50 % off), while still rising
    toward it without overshoot. Fails if the literal reading is silently the fast one.
    """
    res = force_joint_si.result
    row = res.at(1.3)
    assert row["contact_force_n"] < 1.0
    w = _window(res.time_s, 1.0, 6.0)
    f = res.contact_force_n[w]
    assert np.max(f) <= 2.0 * 1.001
    assert res.at(5.99)["contact_force_n"] > row["contact_force_n"]


# --------------------------------------------------------------------------------------------
# Beyond the paper: a safety margin on the reflex's grip force
# --------------------------------------------------------------------------------------------


def test_safety_margin_makes_the_object_slide_less_per_event(slip_run):
    """With f_d = 1.05 m_hat (g + b v) the object slides less per load event than under the
    paper's law (margin 0), and is held after each event either way.

    Measured: 4.55 and 0.72 mm until the arrest, against 7.35 and 2.71 mm. The margin raises the
    grip before the estimate has caught up, so less slip; it is applied to f_d, not to the
    estimate, so Fig. 7 stays unbiased (within 0.01 %). Fails if the margin is not applied to
    f_d, or is applied to the estimate.
    """
    margin = run_scenario("slip-reflex", reflex={"safety_margin": 0.05})
    with_margin = margin.metrics["reflex"]["load_steps"]
    paper = slip_run.metrics["reflex"]["load_steps"]
    for a, b, (low, high) in zip(
        with_margin, paper, ((4.5e-3, 4.6e-3), (0.70e-3, 0.74e-3)), strict=True
    ):
        assert low <= a["slip_distance_to_arrest_m"] <= high
        assert a["slip_distance_to_arrest_m"] < 0.7 * b["slip_distance_to_arrest_m"]
        assert a["held"] and b["held"]
        assert abs(a["estimate_error_pct"]) < 0.01

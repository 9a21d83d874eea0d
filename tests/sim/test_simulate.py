"""The closed-loop simulation: numerical convergence, physics oracles, failure and bookkeeping.

Oracles, none taken from the program's output:

* convergence: halving the integration step (RK4, fourth order) must leave the metrics unchanged
  to well within the record resolution;
* the control rate is not a numerical parameter but a property of the sampled-data controller;
  its effect in contact is predicted here in closed form (a zero-order-held cancellation of
  ``tau_c = h f_e`` against the contact spring adds the damping ``h^2 k_e T / 2``);
* the object's stick-slip law against constant-acceleration kinematics, the contact spring's
  properties, energy conservation of the unactuated finger, and the zero-gain computed-torque
  law (``theta_dd = 0``);
* divergence must raise :class:`SimulationError` naming the time and the quantity.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from bionic_reflex import cli
from bionic_reflex.analysis.claims import check_claims
from bionic_reflex.model.contact import SpringContact, spring_normal_force
from bionic_reflex.model.friction import object_step
from bionic_reflex.runner import ScenarioRun, run_scenario
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import PAPER_SCENARIOS, REGISTRY, resolve
from bionic_reflex.sim.result import COLUMNS
from bionic_reflex.sim.simulate import SimulationError, SimulationOptions, simulate

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("simulate")

RECORD_PERIOD_S = 1e-3  # registered scenarios record at 1 kHz

# --------------------------------------------------------------------------------------------
# Convergence in the integration step
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def substep_runs() -> dict[str, tuple[ScenarioRun, ScenarioRun]]:
    return {
        name: tuple(run_scenario(name, simulation={"integration_substeps": n}) for n in (1, 2))
        for name in PAPER_SCENARIOS
    }


def test_halving_integration_step_leaves_step_metrics_unchanged(substep_runs):
    """Integration convergence (Fig. 3): dt = T -> T/2 changes settling/rise by < 1 record period.

    RK4 at 1e-4 s against omega_n = 95 rad/s has a relative local error near (omega h)^5, so
    the metrics must agree to within the 1 ms record resolution and the trajectory to 1e-6
    rad. Fails if the integrator is inconsistent (e.g. a wrong RK stage or substep bookkeeping).
    """
    a, b = (r.metrics["step"] for r in substep_runs["step-response"])
    assert a["settling_time_2pct_s"] == pytest.approx(b["settling_time_2pct_s"], abs=1e-3)
    assert a["rise_time_10_90_s"] == pytest.approx(b["rise_time_10_90_s"], abs=1e-3)
    assert a["overshoot_pct"] == pytest.approx(b["overshoot_pct"], abs=0.01)
    ra, rb = (r.result for r in substep_runs["step-response"])
    assert np.max(np.abs(ra.theta1_rad - rb.theta1_rad)) < 1e-6


def test_halving_integration_step_leaves_force_metrics_unchanged(substep_runs):
    """Integration convergence (Figs. 4-5): settling within 1 ms, steady-state error within 0.01 %.

    The stiffest mode (fingertip on the 10 kN/m spring, about 1650 rad/s) gives omega h = 0.16
    at h = 1e-4 s, well inside RK4's accuracy; a converged run changes the force by < 1e-4 N.
    Fails if the integration step is too coarse for the contact mode.
    """
    a, b = (r.metrics["force"]["force_steps"] for r in substep_runs["force-tracking"])
    assert len(a) == len(b) == 2
    for sa, sb in zip(a, b, strict=True):
        assert sa["settling_time_2pct_s"] == pytest.approx(sb["settling_time_2pct_s"], abs=1e-3)
        assert sa["steady_state_error_pct"] == pytest.approx(sb["steady_state_error_pct"], abs=0.01)
        assert sa["overshoot_pct"] == pytest.approx(sb["overshoot_pct"], abs=0.01)
    ra, rb = (r.result for r in substep_runs["force-tracking"])
    assert np.max(np.abs(ra.contact_force_n - rb.contact_force_n)) < 1e-4


def test_halving_integration_step_leaves_reflex_metrics_unchanged(substep_runs):
    """Integration convergence (Figs. 6-7): slip distance within 0.1 %, m_hat within 0.01 %.

    The object is advanced with the force linear over each integration step; a converged run
    must not depend on that step. Fails if the stick-slip event handling depends on the step.
    """
    a, b = (r.metrics["reflex"]["load_steps"] for r in substep_runs["slip-reflex"])
    assert len(a) == len(b) == 2
    for ea, eb in zip(a, b, strict=True):
        assert ea["slip_distance_m"] == pytest.approx(eb["slip_distance_m"], rel=1e-3)
        assert ea["slip_arrest_time_s"] == pytest.approx(eb["slip_arrest_time_s"], abs=1e-3)
        assert ea["latency_s"] == pytest.approx(eb["latency_s"], abs=1e-3)
        assert ea["estimate_error_pct"] == pytest.approx(eb["estimate_error_pct"], abs=0.01)
    ra, rb = (r.result for r in substep_runs["slip-reflex"])
    for t_check in (9.99, 14.99):
        assert ra.at(t_check)["m_over_mu_estimate_kg"] == pytest.approx(
            rb.at(t_check)["m_over_mu_estimate_kg"], rel=1e-4
        )


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_paper_claims_accept_the_halved_integration_step(substep_runs, name):
    """The paper-claim checks (``study/claims.py``) accept the run at half the integration step.

    Their margins come from this convergence study (and MuJoCo's agreement); fails if a margin
    is narrower than the numerics justify.
    """
    for run in substep_runs[name]:
        for check in check_claims(name, run.result):
            assert check.passed, str(check)


# --------------------------------------------------------------------------------------------
# The control rate (sampled-data effect)
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def slip_by_rate() -> dict[float, ScenarioRun]:
    return {
        rate: run_scenario("slip-reflex", simulation={"control_rate_hz": rate})
        for rate in (10_000.0, 20_000.0, 40_000.0)
    }


def _slip_distances(run: ScenarioRun) -> list[float]:
    return [e["slip_distance_m"] for e in run.metrics["reflex"]["load_steps"]]


def test_control_rate_effect_on_slip_distance_is_first_order_in_period(slip_by_rate):
    """The rate dependence of the slip distance is O(T): differences halve with T; reflex holds.

    A sampled-data (zero-order-hold) effect is first order in the control period T, so
    ``d(T) - d(T/2)`` is about twice ``d(T/2) - d(T/4)`` (ratio within [1.6, 2.5]); an
    integration or bookkeeping error would not scale like that. The paper's claims (slip
    arrested, estimate within 3 %) must hold at every rate. Fails if the rate enters in some
    other way (e.g. a filter or gain defined per sample instead of per second).
    """
    d = [_slip_distances(slip_by_rate[r]) for r in (10_000.0, 20_000.0, 40_000.0)]
    for step in range(2):
        d10, d20, d40 = (x[step] for x in d)
        assert d10 > d20 > d40 > 0.0
        assert 1.6 < (d10 - d20) / (d20 - d40) < 2.5
    for run in slip_by_rate.values():
        for event in run.metrics["reflex"]["load_steps"]:
            assert event["held"]
            assert abs(event["estimate_error_pct"]) < 3.0


def _force_step_prediction(rate_hz: float, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Simulated force after the 2 N step at 1 s and the predicted response, at ``rate_hz``."""
    config = resolve(
        "force-tracking", simulation={"control_rate_hz": rate_hz, "duration_s": duration_s}
    )
    built = build(config)
    res = simulate(built.plant, built.controller, built.options)
    imp = config.impedance
    assert imp.gain_units == "contact-normal"
    theta_e = config.contact.object_angle_rad
    reduced = built.plant.reduced
    h = float(reduced.contact_gain([theta_e], built.plant.face.normal)[0])
    d_red = float(reduced.inertia([theta_e])[0, 0])
    k_e = config.contact.stiffness_n_per_m
    omega2 = k_e / imp.desired_inertia  # (h^2 k_e) / (h^2 M): contact-normal reading
    extra = h * h * k_e / (rate_hz * 2.0 * d_red)  # ZOH-cancellation damping (1/s)
    after = res.time_s >= 1.0
    t = res.time_s[after] - 1.0
    _, unit = signal.step(
        signal.lti([omega2], [1.0, imp.desired_damping / imp.desired_inertia + extra, omega2]),
        T=t,
    )
    return res.contact_force_n[after], 2.0 * unit


@pytest.mark.parametrize("rate_hz", [10_000.0, 20_000.0])
def test_force_step_matches_sampled_data_prediction(rate_hz):
    """Fig. 4 closed loop = target impedance + the ZOH damping ``h^2 k_e T / (2 D')``.

    In contact the law adds ``tau_c = h f_e(t_k)``, held over the period, while the plant feels
    ``h f_e(t) = h f_e(t_k) + h^2 k_e theta_d (t - t_k)``: on average a damping torque
    ``h^2 k_e T / 2 theta_d``. The force step (0 -> 2 N at 1 s, from rest at theta1e) must then
    follow ``w^2 / (s^2 + (B/M + h^2 k_e T / (2 D')) s + w^2)``, w^2 = k_e/M, within 1 % of the
    step. Fails if the contact law, lever arm, D' cancellation or force measurement timing of
    the simulation loop changes.
    """
    f, predicted = _force_step_prediction(rate_hz, 1.5)
    assert np.max(np.abs(f - predicted)) < 0.01 * 2.0


def test_force_step_approaches_target_impedance_at_high_rate():
    """Figs. 4-5 target impedance (zeta = 0.95, w = 100 rad/s) is reached as T -> 0.

    At 100 kHz the ZOH damping is 14 /s against 190 /s, so the force step must follow the
    pure target impedance ``w^2 / (s^2 + (B/M) s + w^2)`` within 5 % of the step. Fails if the
    contact law does not realise the paper's impedance in the continuous-time limit.
    """
    config = resolve("force-tracking", simulation={"control_rate_hz": 100_000.0, "duration_s": 1.5})
    built = build(config)
    res = simulate(built.plant, built.controller, built.options)
    imp = config.impedance
    w2 = config.contact.stiffness_n_per_m / imp.desired_inertia  # (h^2 k_e) / (h^2 M)
    after = res.time_s >= 1.0
    _, unit = signal.step(
        signal.lti([w2], [1.0, imp.desired_damping / imp.desired_inertia, w2]),
        T=res.time_s[after] - 1.0,
    )
    assert np.max(np.abs(res.contact_force_n[after] - 2.0 * unit)) < 0.05 * 2.0


# --------------------------------------------------------------------------------------------
# Physics oracles: the object, the contact spring, the unactuated finger
# --------------------------------------------------------------------------------------------

G = 9.81


def test_object_slides_with_constant_acceleration_under_constant_force():
    """Eq. (16): with f < m g constant, v_dot = g - f/m exactly: v and z follow kinematics.

    From v0 > 0, after n steps v = v0 + a t and z = v0 t + a t^2 / 2 (the trapezoid is exact
    for constant acceleration). Fails on a sign or factor error in the friction law.
    """
    m, f, dt, v0 = 0.07, 0.4, 1e-4, 0.01
    a = G - f / m
    v, z = v0, 0.0
    n = 5000
    for _ in range(n):
        v, z = object_step(v, z, f, f, m, G, dt)
    t = n * dt
    assert v == pytest.approx(v0 + a * t, rel=1e-12)
    assert z == pytest.approx(v0 * t + 0.5 * a * t * t, rel=1e-10)


def test_object_stops_at_kinematic_stopping_distance_then_sticks():
    """Eq. (16): with f > m g a sliding object stops after v0^2 / (2 |a|) and then sticks.

    The stop falls inside a step (event handling); after it the object stays put (static
    friction holds, v = 0) however long the force is kept. Fails if the object reverses
    (v < 0), overshoots the stopping distance, or creeps while sticking.
    """
    m, f, dt, v0 = 0.05, 0.8, 1e-4, 0.05
    decel = f / m - G
    v, z = v0, 0.0
    for _ in range(int(2.0 * v0 / decel / dt)):
        v, z = object_step(v, z, f, f, m, G, dt)
        assert v >= 0.0
    assert v == 0.0
    assert z == pytest.approx(v0 * v0 / (2.0 * decel), rel=1e-12)


def test_object_sticks_at_or_above_holding_force_and_breaks_away_below():
    """Coulomb stiction: at rest the object holds iff f >= m g; below it accelerates at g - f/m.

    Fails if a held object creeps, or a too-weak grip does not let it slip.
    """
    m, dt = 0.05, 1e-4
    assert object_step(0.0, 0.3, m * G, m * G, m, G, dt) == (0.0, 0.3)
    assert object_step(0.0, 0.3, 2.0, 2.0, m, G, dt) == (0.0, 0.3)
    v, z = object_step(0.0, 0.0, 0.2, 0.2, m, G, dt)
    assert v == pytest.approx((G - 0.2 / m) * dt, rel=1e-12)
    assert z == pytest.approx(0.5 * (G - 0.2 / m) * dt * dt, rel=1e-12)


def test_object_under_linear_force_ramp_matches_integral():
    """Eq. (16) with f(t) = f0 + c t: v(t) = v0 + g t - (f0 t + c t^2 / 2) / m.

    Each step takes the force linear over the step, so the result is exact up to rounding.
    Fails if the step uses only the start or end force.
    """
    m, dt, v0, f0, c = 0.08, 1e-4, 0.02, 0.1, 0.5
    v, z = v0, 0.0
    n = 2000
    for k in range(n):
        v, z = object_step(v, z, f0 + c * k * dt, f0 + c * (k + 1) * dt, m, G, dt)
    t = n * dt
    assert v == pytest.approx(v0 + G * t - (f0 * t + 0.5 * c * t * t) / m, rel=1e-10)


def test_spring_contact_is_one_sided_and_linear():
    """Sec. IV-B linear spring: zero without penetration, k delta inside, never pulls.

    Fails if the contact pulls (negative force), acts before touching, or is not linear.
    """
    k, c = 10_000.0, 5.0
    for pen, rate in ((0.0, 1.0), (-1e-3, 0.0), (-1e-3, -10.0), (-1e-6, 10.0)):
        assert spring_normal_force(pen, rate, k, c) == 0.0
    for pen in (1e-6, 2e-4, 1e-3):
        assert spring_normal_force(pen, 0.0, k, 0.0) == pytest.approx(k * pen, rel=1e-15)
        assert spring_normal_force(2 * pen, 0.0, k, 0.0) == pytest.approx(
            2.0 * spring_normal_force(pen, 0.0, k, 0.0), rel=1e-15
        )
    # Damping while withdrawing fast would pull; the force is clipped at zero instead.
    assert spring_normal_force(1e-4, -1.0, k, c) == 0.0
    assert spring_normal_force(1e-4, 0.1, k, c) == pytest.approx(k * 1e-4 + c * 0.1)
    contact = SpringContact(k, 0.0)
    assert contact.normal_force_n(3e-4) == pytest.approx(3.0)
    assert contact.normal_force_n(-3e-4) == 0.0
    with pytest.raises(ValueError, match="stiffness_n_per_m"):
        SpringContact(-1.0)
    with pytest.raises(ValueError, match="damping_n_s_per_m"):
        SpringContact(1.0, -1.0)


def test_unactuated_finger_conserves_kinetic_energy():
    """Plant energy oracle: with tau_a ~ 0 (torque limit 1e-300 N m) the free finger keeps
    ``1/2 D'(theta) theta_d^2`` constant.

    No contact, gravity out of plane: the reduced equation ``D' th_dd + 1/2 D'' th_d^2 = 0``
    conserves kinetic energy; D' varies with theta, so theta_d does not stay constant. The
    energy is evaluated with the full model's ``L^T D L``, independent of the compiled
    kernel. Fails on an error in the plant's velocity term or the RK4 integration.
    """
    config = resolve(
        "step-response",
        actuation={"torque_limit_n_m": 1e-300},
        simulation={"duration_s": 1.0},
    )
    built = build(config)
    res = simulate(built.plant, built.controller, replace(built.options, initial_rate_rad_s=2.0))
    reduced = built.plant.reduced
    d_red = np.array([reduced.inertia([th])[0, 0] for th in res.theta1_rad])
    energy = 0.5 * d_red * res.theta1_rate_rad_s**2
    assert np.all(np.abs(res.actuator_torque_n_m) <= 1e-300)
    assert np.ptp(d_red) / np.mean(d_red) > 0.05  # D' really varies over the motion
    assert np.ptp(res.theta1_rate_rad_s) > 0.01  # ... so the rate is not trivially constant
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-9


def _zero_gain_drift(rate_hz: float) -> tuple[float, object]:
    config = resolve(
        "step-response",
        impedance={"desired_damping": 0.0, "desired_stiffness": 0.0},
        simulation={"duration_s": 1.0, "control_rate_hz": rate_hz},
    )
    built = build(config)
    res = simulate(built.plant, built.controller, replace(built.options, initial_rate_rad_s=2.0))
    return float(np.max(np.abs(res.theta1_rate_rad_s - 2.0))), (built, res)


def test_zero_gain_law_gives_constant_velocity():
    """Computed torque with B = K = 0: U = 0, so theta_dd = 0 and theta = theta0 + w0 t.

    The law cancels ``C' theta_d = 1/2 dD'/dtheta theta_d^2``; the torque it needs is
    checked against a finite difference of the full model's D'. The cancellation is held over
    each period (ZOH), so the rate drifts by O(T): the drift must be small (< 1e-3 rad/s over
    1 s) and halve with T. A model mismatch between controller and plant would give an O(1)
    drift. Fails on a wrong C' in the law or in the plant.
    """
    drift_10, (built, res) = _zero_gain_drift(10_000.0)
    drift_20, _ = _zero_gain_drift(20_000.0)
    assert drift_10 < 1e-3
    assert 1.6 < drift_10 / drift_20 < 2.5
    assert np.max(np.abs(res.theta1_rad - 2.0 * res.time_s)) < 1e-3
    reduced = built.plant.reduced
    gain = float(reduced.actuation_gain(built.plant.actuation_vector)[0])
    eps = 1e-6
    for k in (0, len(res) // 3, 2 * len(res) // 3):
        th, w = res.theta1_rad[k], res.theta1_rate_rad_s[k]
        slope = (reduced.inertia([th + eps])[0, 0] - reduced.inertia([th - eps])[0, 0]) / (2 * eps)
        assert res.actuator_torque_n_m[k] == pytest.approx(0.5 * slope * w * w / gain, rel=1e-5)


# --------------------------------------------------------------------------------------------
# Divergence
# --------------------------------------------------------------------------------------------

_QUANTITIES = "|".join(COLUMNS)


@pytest.mark.parametrize(
    ("name", "overrides", "earliest_s"),
    [
        # omega_n = sqrt(K/M) = 9.5e4 rad/s: omega T = 9.5 > 2, the discrete loop is unstable.
        ("step-response", {"impedance": {"desired_inertia": 1e-6}}, 0.0),
        # 200 Hz against a 1 MN/m contact: the fingertip-contact mode (about 1.6e4 rad/s) is
        # far beyond the sampling rate; free space is fine, so it can only fail after 1 s.
        (
            "force-tracking",
            {
                "simulation": {"control_rate_hz": 200.0, "record_rate_hz": 200.0},
                "contact": {"stiffness_n_per_m": 1e6},
            },
            1.0,
        ),
    ],
    ids=["tiny-inertia", "200Hz-stiff-contact"],
)
def test_divergence_raises_simulation_error_naming_time_and_quantity(name, overrides, earliest_s):
    """A diverging run raises SimulationError whose message names "t = ... s" and a quantity.

    Fails if a blown-up run returns NaN/inf arrays silently, or if the message does not say
    when and what diverged.
    """
    config = resolve(name, **overrides)
    with pytest.raises(SimulationError) as info:
        run_scenario(config)
    message = str(info.value)
    match = re.search(r"t = ([-+0-9.eE]+) s", message)
    assert match, message
    t_fail = float(match.group(1))
    assert earliest_s <= t_fail <= config.simulation.duration_s
    assert re.search(rf"\b({_QUANTITIES})\b", message), message


def test_diverging_run_writes_no_files(tmp_path, capsys):
    """CLI: a diverging scenario exits with status 1 and writes no NAME.csv/.png/.json.

    Fails if partial results of a failed run are left behind, or the status is not 1.
    """
    out = tmp_path / "out"
    status = cli.main(
        ["run", "step-response", "--set", "impedance.desired_inertia=1e-6", "--out", str(out)]
    )
    err = capsys.readouterr().err
    assert status == 1
    assert "t = " in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    for suffix in (".csv", ".png", ".json"):
        assert not (out / f"step-response{suffix}").exists()


# --------------------------------------------------------------------------------------------
# Determinism, registry sweep, result bookkeeping
# --------------------------------------------------------------------------------------------


def test_two_runs_are_bitwise_identical():
    """Determinism: the same config gives exactly equal arrays (no hidden state between runs).

    Fails if the controller state leaks between runs (e.g. a mutated packed array) or if the
    loop depends on anything but the config.
    """
    a = run_scenario("slip-reflex").result
    b = run_scenario("slip-reflex").result
    for name in COLUMNS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.info == b.info


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_every_registered_scenario_runs_cleanly(name):
    """Registry sweep: each scenario builds and runs; columns finite, equal length, 0..duration.

    The m/mu estimate is NaN exactly when the reflex is off, and m/mu itself exactly when the
    object cannot slip (both documented). ``to_pandas`` has the CSV columns. Fails if a
    registered scenario is broken or the result is ragged.
    """
    config = REGISTRY[name]
    built = build(config)
    res = simulate(built.plant, built.controller, built.options)
    n = len(res)
    cols = res.columns()
    assert list(cols) == list(COLUMNS)
    for key, arr in cols.items():
        assert arr.shape == (n,), key
        if key == "m_over_mu_estimate_kg" and not config.reflex.enabled:
            assert np.all(np.isnan(arr))
        elif key == "m_over_mu_kg" and not config.object.can_slip:
            assert np.all(np.isnan(arr))
        else:
            assert np.all(np.isfinite(arr)), key
    assert res.time_s[0] == 0.0
    assert res.time_s[-1] == pytest.approx(config.simulation.duration_s, abs=1e-12)
    assert np.allclose(np.diff(res.time_s), 1.0 / config.simulation.record_rate_hz)
    assert set(np.unique(res.in_contact)) <= {0.0, 1.0}
    frame = res.to_pandas()
    assert list(frame.columns) == list(COLUMNS)
    assert len(frame) == n


REQUIRED_COLUMNS = (
    "time_s",
    "theta1_rad",
    "theta1_desired_rad",
    "contact_force_n",
    "desired_force_n",
    "slip_velocity_m_s",
    "slip_distance_m",
    "m_over_mu_kg",
    "m_over_mu_estimate_kg",
    "actuator_torque_n_m",
)


@pytest.fixture(scope="module")
def short_slip_result():
    built = build(resolve("slip-reflex", simulation={"duration_s": 5.5}))
    return simulate(built.plant, built.controller, built.options)


def test_csv_header_is_the_column_list(short_slip_result, tmp_path):
    """Result CSV: header is exactly ``result.COLUMNS`` (with the required quantities); the
    data read back equal the arrays to the 9 significant digits written.

    Fails if a column is dropped, renamed or reordered, or the values are garbled.
    """
    assert set(REQUIRED_COLUMNS) <= set(COLUMNS)
    path = tmp_path / "run.csv"
    short_slip_result.write_csv(path)
    header = path.read_text().splitlines()[0]
    assert header.split(",") == list(COLUMNS)
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (len(short_slip_result), len(COLUMNS))
    for j, name in enumerate(COLUMNS):
        assert np.allclose(data[:, j], getattr(short_slip_result, name), rtol=1e-8, atol=1e-15)
    assert not list(tmp_path.glob(".*.tmp"))  # the atomic writer left no temporary file


def test_csv_file_permissions_follow_umask(short_slip_result, tmp_path):
    """Result files are created like ``open(path, "w")``: mode 0o666 masked by the umask.

    The atomic writer starts from ``tempfile.mkstemp``, which creates a private file (0o600);
    fails if that mode survives the move into place.
    """
    import os

    umask = os.umask(0)
    os.umask(umask)
    path = tmp_path / "run.csv"
    short_slip_result.write_csv(path)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_simulation_options_reject_bad_values():
    """SimulationOptions validation: each bad value raises ValueError naming the field.

    Fails if a zero duration, zero substeps or non-finite initial state slips through.
    """
    cases = [
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": math.inf}, "duration_s"),
        ({"duration_s": 1.0, "integration_substeps": 0}, "integration_substeps"),
        ({"duration_s": 1.0, "integration_substeps": 1.5}, "integration_substeps"),
        ({"duration_s": 1.0, "record_period_s": -1e-3}, "record_period_s"),
        ({"duration_s": 1.0, "initial_angle_rad": math.nan}, "initial_angle_rad"),
        ({"duration_s": 1.0, "initial_rate_rad_s": math.inf}, "initial_rate_rad_s"),
    ]
    for kwargs, field in cases:
        with pytest.raises(ValueError, match=field):
            SimulationOptions(**kwargs)


def test_reflex_metrics_of_a_run_shorter_than_the_load_schedule():
    """run_scenario on slip-reflex cut at 7 s (before the 10 s load step) must give metrics.

    The config is valid (build accepts it), so measuring it must not crash; the load step at
    5 s lies inside the run and must be reported, the one at 10 s lies beyond it and cannot
    be. Fails if ``reflex_metrics`` indexes the empty window of a step after the end.
    """
    run = run_scenario("slip-reflex", simulation={"duration_s": 7.0})
    steps = run.metrics["reflex"]["load_steps"]
    assert [e["time_s"] for e in steps] == [5.0]
    assert steps[0]["held"]


def test_force_metrics_of_a_run_ending_before_the_next_force_step():
    """force_metrics: the steady-state error uses the last 0.5 s "before the next step (or the
    end)" (its docstring); a force-tracking run cut at 3 s has one 2 N step, settled by 3 s.

    The error must then be finite and small (< 1 %), and no "mean of empty slice" warning may
    be raised. Fails if the tail window is taken before the next *scheduled* step (6 s),
    which lies beyond the run, giving NaN.
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        run = run_scenario("force-tracking", simulation={"duration_s": 3.0})
    steps = run.metrics["force"]["force_steps"]
    assert [s["time_s"] for s in steps] == [1.0]
    assert abs(steps[0]["steady_state_error_pct"]) < 1.0


def test_support_holds_the_object_until_the_lift_then_it_falls_freely():
    """With no grip at all (the finger never presses), the support holds the object still until
    ``object.lift_time_s`` and it then falls freely: v = g (t - t_lift), z = g (t - t_lift)^2 / 2,
    to within one control period of the lift time.

    Fails if the support leaks, or if the object does not start to fall at the lift.
    """
    run = run_scenario(
        "force-tracking",
        object={"can_slip": True, "lift_time_s": 0.1005},
        command={"force_times_s": [0.0], "force_n": [0.0]},
        simulation={"duration_s": 0.3},
    )
    res = run.result
    assert np.all(res.contact_force_n == 0.0)
    before = res.time_s < 0.1005
    assert np.all(res.slip_velocity_m_s[before] == 0.0)
    g, period = 9.81, 1e-4
    fall = 0.3 - 0.1005
    end = res.at(0.3)
    assert g * (fall - period) <= end["slip_velocity_m_s"] <= g * fall
    assert 0.5 * g * (fall - period) ** 2 <= end["slip_distance_m"] <= 0.5 * g * fall**2


@pytest.mark.parametrize(
    ("quantity", "value", "expected"),
    [
        ("contact_force_n", float("nan"), "contact_force_n became nan"),
        ("actuator_torque_n_m", float("-inf"), "actuator_torque_n_m became -inf"),
        ("theta1_rad", float("inf"), "theta1_rad became inf"),
        (
            "theta1_rad",
            7.25,
            "theta1_rad = 7.25 ran away beyond a full turn (|theta1| > 2 pi rad)",
        ),
    ],
)
def test_divergence_message_names_only_the_quantity_and_its_value(quantity, value, expected):
    """Issue 8: every message said "(|theta1| > 2 pi rad)" whatever diverged. Only a finite
    theta1 runs away beyond a turn; any other quantity is named with its non-finite value.
    """
    from bionic_reflex.sim.simulate import divergence

    assert divergence(quantity, value) == expected


def test_a_diverging_run_names_one_quantity_with_its_value():
    """The tiny-inertia run: exactly one checked quantity in the message, followed by its value.

    Fails if the message lists several quantities or omits the value.
    """
    with pytest.raises(SimulationError) as info:
        run_scenario(resolve("step-response", impedance={"desired_inertia": 1e-6}))
    message = str(info.value)
    named = re.findall(rf"\b({_QUANTITIES})\b", message)
    assert len(set(named)) == 1, message
    assert re.search(rf"({_QUANTITIES}) (= [-+0-9.e]+ ran away|became (nan|inf|-inf))", message)

"""The controllers: force-tracking impedance (Eqs. (10)-(14)), bionic reflex (Eqs. (15)-(23))
and their composition, the grip controller (Fig. 2).

Oracles: the documented state conventions, the paper's equations fed with synthetic
measurements (an object obeying ``m v_dot = m g - f_e`` exactly), the hysteresis rule stated in
``controllers/impedance.py``, and an independent Python-level plant (RK4 of the full model's
``ReducedFinger.forward_dynamics``) driven by ``GripController.step``, compared with the
compiled ``simulate`` loop.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bionic_reflex.control import (
    BionicReflex,
    ForceTrackingImpedance,
    GripController,
    GripState,
    ImpedanceGains,
    ImpedanceState,
    Measurement,
    ReflexParams,
    ReflexState,
)
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import REGISTRY, resolve
from bionic_reflex.sim.simulate import simulate

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("controllers")

G = 9.81
PERIOD = 1e-4


@pytest.fixture(scope="module")
def force_built():
    return build(REGISTRY["force-tracking"])


@pytest.fixture(scope="module")
def slip_built():
    return build(REGISTRY["slip-reflex"])


# --------------------------------------------------------------------------------------------
# Purity and initial states
# --------------------------------------------------------------------------------------------


def test_impedance_init_and_step_are_pure(force_built):
    """ForceTrackingImpedance: init gives free space (or the phase asked); step is a function.

    Same state and measurement give the same torque and next state, and the input state is
    unchanged. Fails if the controller keeps hidden state between calls.
    """
    imp: ForceTrackingImpedance = force_built.controller.impedance
    assert imp.init() == ImpedanceState(False)
    assert imp.init(True) == ImpedanceState(True)
    meas = Measurement(0.3, 0.49, 0.2, 0.0, 0.0)
    for state in (ImpedanceState(False), ImpedanceState(True)):
        copy = ImpedanceState(*state)
        out1 = imp.step(state, meas, 0.5, 1.0)
        out2 = imp.step(state, meas, 0.5, 1.0)
        assert out1 == out2
        assert state == copy
        assert math.isfinite(out1[0])


def test_reflex_init_and_step_are_pure():
    """BionicReflex: init is a_hat = -1/m0, unprimed, zero memory; step is a pure function.

    Fails if the reflex mutates its state or keeps memory outside the returned state.
    """
    params = ReflexParams(initial_estimate_kg=0.05)
    reflex = BionicReflex(params, PERIOD)
    state = reflex.init()
    assert state == ReflexState(a_hat_per_kg=-1.0 / 0.05)
    assert state.mass_over_mu_estimate_kg == pytest.approx(0.05)
    assert state.primed is False
    primed = reflex.step(state, Measurement(0.0, 0.5, 0.0, 0.49, 0.01))[1]
    meas = Measurement(1e-4, 0.5, 0.0, 0.40, 0.0112)
    copy = ReflexState(*primed)
    assert reflex.step(primed, meas) == reflex.step(primed, meas)
    assert primed == copy


def test_grip_init_and_step_are_pure(slip_built, force_built):
    """GripController: init gives the phase asked and the reflex's initial estimate; step is pure.

    The state round-trips through the packed vector compiled code uses. Fails if step mutates
    the given state or depends on earlier calls.
    """
    grip: GripController = slip_built.controller
    m0 = REGISTRY["slip-reflex"].reflex.initial_estimate_kg
    assert grip.init() == GripState(ImpedanceState(False), ReflexState(-1.0 / m0))
    assert grip.init(True) == GripState(ImpedanceState(True), ReflexState(-1.0 / m0))
    assert grip.init(True).mass_over_mu_estimate_kg == pytest.approx(m0)
    state = GripState(ImpedanceState(True), ReflexState(-1.0 / 0.06, 0.01, -2.0, 0.45, True))
    assert GripController.unpack_state(GripController.packed_state(state)) == state
    meas = Measurement(5.2, 0.5004, -0.01, 0.5, 0.012)
    copy = GripState(*state)
    out1 = grip.step(state, meas)
    out2 = grip.step(state, meas)
    assert out1 == out2
    assert state == copy
    # Without a reflex the desired force is the schedule's.
    no_reflex: GripController = force_built.controller
    for t, f_d in ((0.5, 0.0), (1.0, 2.0), (7.0, 5.0)):
        cmd, _ = no_reflex.step(no_reflex.init(), Measurement(t, 0.5, 0.0, 0.0, 0.0))
        assert cmd.desired_force_n == f_d
        assert cmd.setpoint_rad == 0.5


# --------------------------------------------------------------------------------------------
# GripController.step in a Python loop = simulate
# --------------------------------------------------------------------------------------------


def _python_loop(built, n_periods: int):
    """Drive an independent plant (full-model forward dynamics, RK4) with GripController.step."""
    plant = built.plant
    grip = built.controller
    opts = built.options
    reduced = plant.reduced
    r = np.array(plant.actuation_vector)
    normal = np.array(plant.face.normal)
    g = plant.grasped.gravity_m_s2
    schedule = plant.grasped.mass_over_mu_kg
    h = grip.control_period_s / opts.integration_substeps

    def accel(th, w, tau_a):
        f = plant.contact_force_n(th, w)
        return float(reduced.forward_dynamics([th], [w], r * tau_a, f * normal)[0])

    th, w, v, z = opts.initial_angle_rad, opts.initial_rate_rad_s, 0.0, 0.0
    f = plant.contact_force_n(th, w)
    state = grip.init(opts.initial_in_contact)
    rows = []
    for k in range(n_periods):
        t = k * grip.control_period_s
        cmd, state = grip.step(state, Measurement(t, th, w, f, v))
        m_true = float(schedule(t))
        rows.append((t, th, w, f, v, z, cmd.actuator_torque_n_m, cmd.desired_force_n,
                     state.mass_over_mu_estimate_kg, float(state.in_contact)))  # fmt: skip
        tau = cmd.actuator_torque_n_m
        for _ in range(opts.integration_substeps):
            k1 = (w, accel(th, w, tau))
            k2 = (w + 0.5 * h * k1[1], accel(th + 0.5 * h * k1[0], w + 0.5 * h * k1[1], tau))
            k3 = (w + 0.5 * h * k2[1], accel(th + 0.5 * h * k2[0], w + 0.5 * h * k2[1], tau))
            k4 = (w + h * k3[1], accel(th + h * k3[0], w + h * k3[1], tau))
            th_new = th + h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            w_new = w + h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            f_new = plant.contact_force_n(th_new, w_new)
            # Object: m v_dot = m g - f_e with f_e linear over the step (Eq. (16)), stiction.
            a = g - 0.5 * (f + f_new) / m_true
            if not (v <= 0.0 and a <= 0.0):
                v_new = v + a * h
                if v_new <= 0.0:
                    z += 0.5 * v * v / (-a)
                    v = 0.0
                else:
                    z += 0.5 * (v + v_new) * h
                    v = v_new
            th, w, f = th_new, w_new, f_new
    return np.array(rows).T


def test_python_loop_of_grip_step_reproduces_simulate():
    """GripController.step driving a Python plant gives simulate's trajectory within 1e-9.

    Scenario: the settled slip-reflex grasp, with the load step moved to 10 ms so that the
    object slips and the reflex adapts within the 50 ms compared. The plant here is the full
    model's forward dynamics (not the compiled reduced kernel) integrated by RK4 written in this
    file. Fails if the compiled loop and the Python-level controller differ (state layout,
    measurement timing, torque hold, object update) or if the compiled reduced terms disagree
    with the full model.
    """
    config = resolve(
        "slip-reflex",
        object={"mass_over_mu_times_s": [0.0, 0.01], "mass_over_mu_kg": [0.05, 0.07]},
        simulation={"duration_s": 0.05, "record_rate_hz": 10_000.0},
    )
    built = build(config)
    res = simulate(built.plant, built.controller, built.options)
    loop = _python_loop(built, len(res))
    t, th, w, f, v, z, tau, f_d, m_hat, contact = loop
    assert np.max(res.slip_velocity_m_s) > 1e-3  # the object did slip: the reflex was exercised
    assert np.ptp(res.m_over_mu_estimate_kg) > 1e-3  # ... and adapted
    assert np.array_equal(res.time_s, t)
    assert np.max(np.abs(res.theta1_rad - th)) < 1e-9
    assert np.max(np.abs(res.theta1_rate_rad_s - w)) < 1e-9
    assert np.max(np.abs(res.contact_force_n - f)) < 1e-9
    assert np.max(np.abs(res.slip_velocity_m_s - v)) < 1e-9
    assert np.max(np.abs(res.slip_distance_m - z)) < 1e-9
    assert np.max(np.abs(res.actuator_torque_n_m - tau)) < 1e-9
    assert np.max(np.abs(res.desired_force_n - f_d)) < 1e-9
    assert np.max(np.abs(res.m_over_mu_estimate_kg - m_hat)) < 1e-9
    assert np.array_equal(res.in_contact, contact)


# --------------------------------------------------------------------------------------------
# Phase switch
# --------------------------------------------------------------------------------------------


def test_phase_switch_hysteresis(force_built):
    """Contact detection: enter at f_e >= on (or f_d >= on), leave at f_e <= off with f_d = 0.

    Between the thresholds the phase is kept, in either direction (hysteresis). Fails if the
    switch has no hysteresis (chatter) or uses the wrong comparison.
    """
    imp: ForceTrackingImpedance = force_built.controller.impedance
    on = imp.gains.contact_on_force_n
    off = imp.gains.contact_off_force_n
    assert off < on
    mid = 0.5 * (on + off)

    def phase(in_contact: bool, f_e: float, f_d: float) -> bool:
        _, nxt = imp.step(ImpedanceState(in_contact), Measurement(0.0, 0.5, 0.0, f_e), 0.5, f_d)
        return nxt.in_contact

    assert phase(True, mid, 0.0) is True
    assert phase(False, mid, 0.0) is False
    assert phase(True, off, 0.0) is False
    assert phase(True, 0.0, 0.0) is False
    assert phase(False, on, 0.0) is True
    assert phase(False, 0.0, on) is True  # a demanded force means "press on the known object"
    assert phase(True, 0.0, 2.0) is True


def test_contact_phase_ignores_setpoint_and_free_phase_uses_it(force_built):
    """Eq. (14): in contact K = 0 and the reference is theta1e, so the set-point has no effect;
    in free space (Eq. (13)) the torque depends on the set-point through K.

    Fails if K is not switched off in contact.
    """
    imp: ForceTrackingImpedance = force_built.controller.impedance
    meas = Measurement(0.0, 0.5001, 0.0, 1.5)
    tau_a, _ = imp.step(ImpedanceState(True), meas, 0.2, 2.0)
    tau_b, _ = imp.step(ImpedanceState(True), meas, 0.8, 2.0)
    assert tau_a == tau_b
    free = Measurement(0.0, 0.3, 0.0, 0.0)
    tau_c, _ = imp.step(ImpedanceState(False), free, 0.2, 0.0)
    tau_d, _ = imp.step(ImpedanceState(False), free, 0.4, 0.0)
    assert tau_c < 0.0 < tau_d  # K pulls theta1 toward the set-point


@pytest.mark.parametrize(("name", "max_transitions"), [("force-tracking", 1), ("slip-reflex", 0)])
def test_no_phase_chatter(name, max_transitions):
    """No chatter at the switch: force-tracking enters contact once; the settled grasp never
    leaves it.

    Fails if the phase toggles (e.g. no hysteresis, or leaving contact at zero demanded
    force re-triggers a touch).
    """
    res = run_scenario(name).result
    transitions = int(np.count_nonzero(np.diff(res.in_contact)))
    assert transitions <= max_transitions
    if name == "force-tracking":
        assert transitions == 1 and res.in_contact[-1] == 1.0
    else:
        assert np.all(res.in_contact == 1.0)


# --------------------------------------------------------------------------------------------
# Reflex
# --------------------------------------------------------------------------------------------


def _reflex(**kw) -> BionicReflex:
    return BionicReflex(ReflexParams(**kw), PERIOD)


def test_estimate_frozen_while_sticking():
    """No drift while the object sticks (PAPER-NOTES): v = 0 leaves m_hat unchanged whatever f_e.

    Static friction balances gravity, u carries no information; fails if the update runs.
    The desired force is then f_d = m_hat g (Eq. (22) at v = 0).
    """
    reflex = _reflex(initial_estimate_kg=0.05)
    state = reflex.init()
    rng = np.random.default_rng(0)
    for f in np.concatenate([[0.0, 1e-3, 100.0], rng.uniform(0.0, 20.0, 500)]):
        f_d, state = reflex.step(state, Measurement(0.0, 0.5, 0.0, float(f), 0.0))
        assert state.mass_over_mu_estimate_kg == 0.05
        assert f_d == pytest.approx(0.05 * G, rel=1e-15)


@pytest.mark.parametrize(("m_true", "m0", "force"), [(0.07, 0.05, 0.5), (0.08, 0.2, 0.6)])
def test_estimate_converges_on_exact_slip_measurements(m_true, m0, force):
    """Eqs. (17)-(19): fed v following v_dot = g - f/m exactly, m_hat converges to m within 1 %.

    The gradient law converges at the rate alpha f^2 (80-115 /s here), so 0.5 s is several
    time constants. Fails if the regressor, the sign of a = -1/m, or the filtering of u and
    f_e is wrong.
    """
    reflex = _reflex(initial_estimate_kg=m0)
    state = reflex.init()
    v = 0.01
    for k in range(5000):
        v_measured = v
        f_d, state = reflex.step(state, Measurement(k * PERIOD, 0.5, 0.0, force, v_measured))
        v += (G - force / m_true) * PERIOD
    assert state.mass_over_mu_estimate_kg == pytest.approx(m_true, rel=0.01)
    expected = state.mass_over_mu_estimate_kg * (G + 20.0 * v_measured)
    assert f_d == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(("m_true", "m0", "force"), [(0.07, 0.05, 0.5), (0.08, 0.2, 0.6)])
def test_estimate_error_decays_at_the_rate_alpha_f_squared(m_true, m0, force):
    """Eq. (19) with u and f_e held: ``a_hat - a`` decays as ``exp(-alpha f^2 t)``. After 20 ms
    the remaining fraction of the initial error lies within 10 % of the analytic
    ``exp(-alpha f^2 t)`` (0.202 and 0.100 here; the 1 ms filter on u and f_e shifts it by a few
    percent: measured 0.220 and 0.094).

    A two-sided bound on the rate: fails if alpha is scaled (alpha / 10 leaves 0.86 and 0.79),
    or the regressor is not f_e.
    """
    reflex = _reflex(initial_estimate_kg=m0)
    state = reflex.init()
    a_true = -1.0 / m_true
    initial_error = state.a_hat_per_kg - a_true
    v = 0.01
    steps = 200
    for k in range(steps):
        _, state = reflex.step(state, Measurement(k * PERIOD, 0.5, 0.0, force, v))
        v += (G - force / m_true) * PERIOD
    fraction = (state.a_hat_per_kg - a_true) / initial_error
    expected = math.exp(-320.0 * force**2 * steps * PERIOD)
    assert 0.9 * expected <= fraction <= 1.1 * expected


@pytest.mark.parametrize("accel", [3.0 * G, -1e4])
def test_estimate_stays_within_bounds_for_absurd_inputs(accel):
    """m_hat stays in [estimate_min_kg, estimate_max_kg] even when v_dot > g or v_dot << 0.

    v_dot > g implies a negative m (u > 0): the projection must hold m_hat at the upper bound;
    a huge deceleration drives it to the lower bound. Fails if the projection is missing and
    m_hat turns negative, infinite or out of range (and f_d with it).
    """
    lo, hi = 1e-3, 10.0
    reflex = _reflex(estimate_min_kg=lo, estimate_max_kg=hi)
    state = reflex.init()
    v = 100.0
    seen = []
    for k in range(2000):
        f_d, state = reflex.step(state, Measurement(k * PERIOD, 0.5, 0.0, 0.5, v))
        seen.append(state.mass_over_mu_estimate_kg)
        assert math.isfinite(f_d) and f_d >= 0.0
        v += accel * PERIOD
    seen = np.array(seen)
    assert np.all((seen >= lo * (1 - 1e-12)) & (seen <= hi * (1 + 1e-12)))
    assert seen[-1] == pytest.approx(hi if accel > 0 else lo, rel=1e-9)


def test_desired_force_law():
    """Eq. (22): f_d = m_hat (g + b v); a negative (noisy) v does not lower f_d below m_hat g.

    Fails on a wrong b, g or sign in the grip force law.
    """
    # A threshold above the velocities used keeps m_hat fixed, isolating the force law.
    reflex = _reflex(initial_estimate_kg=0.06, slip_gain_per_s=20.0, slip_threshold_m_s=1.0)
    state = reflex.init()
    f_d, nxt = reflex.step(state, Measurement(0.0, 0.5, 0.0, 0.5, 0.03))
    assert nxt.mass_over_mu_estimate_kg == 0.06
    assert f_d == pytest.approx(0.06 * (G + 20.0 * 0.03), rel=1e-15)
    f_d, _ = reflex.step(state, Measurement(0.0, 0.5, 0.0, 0.5, -0.03))
    assert f_d == pytest.approx(0.06 * G, rel=1e-15)


# --------------------------------------------------------------------------------------------
# Gains
# --------------------------------------------------------------------------------------------


def test_gain_readings_scale_to_joint_space():
    """ImpedanceGains.joint_space: contact-normal scales by h^2, joint-n-mm by 1e-3, joint-si by 1.

    Fails if a reading converts units wrongly (PAPER-NOTES "Units of M, B, K").
    """
    h = 0.1563
    expected = {"contact-normal": h * h, "joint-n-mm": 1e-3, "joint-si": 1.0}
    for units, scale in expected.items():
        gains = ImpedanceGains(gain_units=units)
        m, b, k = gains.joint_space(h)
        assert m == pytest.approx(1.0 * scale, rel=1e-15)
        assert b == pytest.approx(190.0 * scale, rel=1e-15)
        assert k == pytest.approx(9025.0 * scale, rel=1e-15)
        assert gains.damping_ratio() == pytest.approx(1.0, rel=1e-15)
        assert gains.natural_frequency_rad_s() == pytest.approx(95.0, rel=1e-15)
    with pytest.raises(ValueError, match="lever_arm_m_per_rad"):
        ImpedanceGains().joint_space(0.0)


def test_lever_arm_is_fingertip_path_per_radian(force_built):
    """Eq. (9) with p along the fingertip path: H = |J L| at theta1e, computed here from scratch.

    L = [1, 5/4, 5/6] spans the null space of the coupling A = [[1, -4/5, 0], [1, 0, -6/5]];
    the fingertip path derivative of the planar chain (40, 30, 20 mm) gives |J L|. Fails if
    the controller's lever arm (and so its contact-normal gains) is computed at the wrong
    angle or with the wrong basis.
    """
    A = np.array([[1.0, -0.8, 0.0], [1.0, 0.0, -1.2]])
    basis = np.array([1.0, 1.25, 5.0 / 6.0])
    assert np.allclose(A @ basis, 0.0)
    lengths = np.array([0.040, 0.030, 0.020])
    theta_e = REGISTRY["force-tracking"].contact.object_angle_rad
    w = np.cumsum(basis)  # absolute angular rate of each link per unit theta1 rate
    phi = np.cumsum(basis * theta_e)
    path = np.array([-np.sum(lengths * w * np.sin(phi)), np.sum(lengths * w * np.cos(phi))])
    h = float(np.linalg.norm(path))
    imp = force_built.controller.impedance
    assert abs(imp.lever_arm_m_per_rad) == pytest.approx(h, rel=1e-12)
    assert imp.joint_space_gains == pytest.approx(imp.gains.joint_space(h), rel=1e-12)


# --------------------------------------------------------------------------------------------
# Bad parameters
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"desired_inertia": 0.0}, "desired_inertia"),
        ({"desired_inertia": -1.0}, "desired_inertia"),
        ({"desired_inertia": math.nan}, "desired_inertia"),
        ({"desired_damping": -1.0}, "desired_damping"),
        ({"desired_damping": math.inf}, "desired_damping"),
        ({"desired_stiffness": -1.0}, "desired_stiffness"),
        ({"gain_units": "newton-mm"}, "gain_units"),
        ({"contact_on_force_n": 0.0}, "contact_on_force_n"),
        ({"contact_off_force_n": -0.01}, "contact_off_force_n"),
        ({"contact_on_force_n": 0.01, "contact_off_force_n": 0.02}, "contact_off_force_n"),
    ],
)
def test_impedance_gains_reject_bad_values(kwargs, field):
    """ImpedanceGains: each invalid value raises ValueError naming the field.

    Fails if a non-physical gain (M <= 0, negative B or K, unknown units, inverted
    hysteresis) is accepted.
    """
    with pytest.raises(ValueError, match=field):
        ImpedanceGains(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"adaptive_gain_per_n2_s": 0.0}, "adaptive_gain_per_n2_s"),
        ({"adaptive_gain_per_n2_s": -320.0}, "adaptive_gain_per_n2_s"),
        ({"slip_gain_per_s": 0.0}, "slip_gain_per_s"),
        ({"initial_estimate_kg": 0.0}, "initial_estimate_kg"),
        ({"initial_estimate_kg": 20.0}, "initial_estimate_kg"),
        ({"estimate_min_kg": 0.0}, "estimate_min_kg"),
        ({"estimate_max_kg": -1.0}, "estimate_max_kg"),
        ({"estimate_min_kg": 1.0, "estimate_max_kg": 0.5}, "estimate_max_kg"),
        ({"slip_threshold_m_s": -1e-4}, "slip_threshold_m_s"),
        ({"derivative_filter_time_s": -1e-3}, "derivative_filter_time_s"),
        ({"gravity_m_s2": 0.0}, "gravity_m_s2"),
        ({"gravity_m_s2": math.nan}, "gravity_m_s2"),
        ({"safety_margin": -0.1}, "safety_margin"),
    ],
)
def test_reflex_params_reject_bad_values(kwargs, field):
    """ReflexParams: each invalid value raises ValueError naming the field.

    Fails if a gain, bound, threshold or gravity that breaks the reflex is accepted.
    """
    with pytest.raises(ValueError, match=field):
        ReflexParams(**kwargs)


def test_controller_periods_must_agree(slip_built):
    """GripController: the reflex differentiates v over its own period, which must be the
    controller's; a mismatch or a non-positive period raises ValueError naming it.

    Fails if a reflex built for another rate is accepted (its u would be off by the ratio).
    """
    grip: GripController = slip_built.controller
    with pytest.raises(ValueError, match="control_period_s"):
        replace(grip, control_period_s=2 * grip.control_period_s)
    with pytest.raises(ValueError, match="control_period_s"):
        BionicReflex(ReflexParams(), 0.0)

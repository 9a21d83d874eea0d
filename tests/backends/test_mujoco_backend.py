"""The MuJoCo validation backend: the generated model, its calibration, and the paper's claims.

Oracles, none taken from the backend's own output:

* the model against the project's closed-form finger (:class:`bionic_reflex.PlanarFinger`): mass
  matrix, fingertip kinematics, actuation ``tau = r tau_a``, the coupling ``q = L theta + q0``;
* the contact stiffness measured at rest in MuJoCo (force over the site's penetration) against
  the plant's spring constant;
* the paper's claims (Figs. 3-7) on the MuJoCo plant, with tolerances justified per test from
  MuJoCo's soft constraints, and agreement with the built-in reduced model.

The three paper runs are made once per module (about 12 s in all on MuJoCo).
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from bionic_reflex import CouplingConstraints, FingerParams, PlanarFinger
from bionic_reflex.analysis.claims import check_claims
from bionic_reflex.analysis.metrics import grasp_outcome
from bionic_reflex.backends.mujoco import (
    MujocoSettings,
    build_model,
    export_mjcf,
    measured_contact_stiffness,
    mjcf_xml,
    simulate_mujoco,
)
from bionic_reflex.control import (
    BionicReflex,
    ForceTrackingImpedance,
    GripController,
    ImpedanceGains,
    ReflexParams,
)
from bionic_reflex.model.contact import ContactFace, SpringContact
from bionic_reflex.model.friction import SlippingObject
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.model.schedule import Schedule
from bionic_reflex.sim.result import COLUMNS, SimulationResult
from bionic_reflex.sim.simulate import SimulationError, SimulationOptions, simulate

# One worker runs this module (pyproject: --dist loadgroup), whose module fixtures are made
# once; among the slowest, so it is queued first (tests/conftest.py).
pytestmark = [pytest.mark.xdist_group("mujoco_backend"), pytest.mark.slow]

T = 1e-4  # control period of the paper scenarios (s)
R1 = (1.0, 0.0, 0.0)
SLIP_ARRESTED_M_S = 1e-3
FP = FingerParams.paper()
CC = CouplingConstraints.paper()
RED = CC.reduce(PlanarFinger(FP))


# --------------------------------------------------------------------------------------------
# Scenario builders (the paper's, built here rather than taken from the scenario registry)
# --------------------------------------------------------------------------------------------


def _plant(
    th_e: float | None,
    can_slip: bool,
    schedule: Schedule | None = None,
    stiffness: float = 1e4,
    finger: FingerParams = FP,
    constraints: CouplingConstraints = CC,
    r: tuple[float, ...] = R1,
) -> GraspPlant:
    red = constraints.reduce(PlanarFinger(finger))
    face = None if th_e is None else ContactFace.at_angle(red, th_e)
    return GraspPlant(
        finger,
        constraints,
        r,
        math.inf,
        face,
        SpringContact(stiffness),
        SlippingObject(schedule or Schedule.constant(0.05), can_slip=can_slip),
    )


def _controller(th_e: float, setpoint: float, force: Schedule, reflex: bool) -> GripController:
    face = ContactFace.at_angle(RED, th_e)
    imp = ForceTrackingImpedance(RED, face, th_e, ImpedanceGains(), R1)
    params = ReflexParams(initial_estimate_kg=0.05, slip_threshold_m_s=MUJOCO_SLIP_FLOOR_M_S)
    rfx = BionicReflex(params, T) if reflex else None
    return GripController(imp, Schedule.constant(setpoint), force, rfx, T)


# Below about 1e-7 m/s MuJoCo's soft friction no longer slides like Coulomb friction: as the object
# stops, its velocity decays through 1e-3 .. 1e-9 m/s over about 25 ms while the constraint, not
# f_e, sets the friction force. Adapting there biases the estimate (+3.0 % and +0.9 % with the
# threshold at 0, +1.8 % at 1e-9 m/s, +0.09 % at 1e-7 m/s), so the reflex's noise floor is 1e-7.
MUJOCO_SLIP_FLOOR_M_S = 1e-7


def step_scenario():
    """Fig. 3: free-space step 0 -> 0.5 rad; the object lies beyond reach at 1.2 rad."""
    plant = _plant(1.2, can_slip=False)
    ctrl = _controller(1.2, 0.5, Schedule.constant(0.0), reflex=False)
    return plant, ctrl, SimulationOptions(duration_s=0.5, initial_angle_rad=0.0)


def force_scenario():
    """Figs. 4-5: close on a fixed object at 0.5 rad; f_d = 0, 2 N from 1 s, 5 N from 6 s."""
    plant = _plant(0.5, can_slip=False)
    ctrl = _controller(0.5, 0.5, Schedule((0.0, 1.0, 6.0), (0.0, 2.0, 5.0)), reflex=False)
    return plant, ctrl, SimulationOptions(duration_s=10.0, initial_angle_rad=0.0)


def slip_scenario():
    """Figs. 6-7: settled grasp at 50 g; m/mu steps to 70 g at 5 s and 80 g at 10 s."""
    schedule = Schedule((0.0, 5.0, 10.0), (0.05, 0.07, 0.08))
    plant = _plant(0.5, can_slip=True, schedule=schedule)
    ctrl = _controller(0.5, 0.5, Schedule.constant(0.0), reflex=True)
    theta0 = plant.angle_for_force(0.05 * 9.81, 0.5)
    opts = SimulationOptions(duration_s=15.0, initial_angle_rad=theta0, initial_in_contact=True)
    return plant, ctrl, opts


SCENARIOS = {"step": step_scenario, "force": force_scenario, "slip": slip_scenario}


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[SimulationResult, SimulationResult]]:
    """(MuJoCo, built-in) result of each paper scenario."""
    out = {}
    for name, make in SCENARIOS.items():
        plant, ctrl, opts = make()
        out[name] = (simulate_mujoco(plant, ctrl, opts), simulate(plant, ctrl, opts))
    return out


def _window(r: SimulationResult, t0: float, t1: float) -> np.ndarray:
    return (r.time_s >= t0 - 1e-9) & (r.time_s < t1 - 1e-9)


def _settling_time(r: SimulationResult, y: np.ndarray, t0: float, t1: float, target, band):
    """Time after ``t0`` from which ``|y - target| <= band`` holds until ``t1`` (s)."""
    m = _window(r, t0, t1)
    t, v = r.time_s[m], y[m]
    outside = np.nonzero(np.abs(v - target) > band)[0]
    if outside.size == 0:
        return 0.0
    assert outside[-1] + 1 < v.size, "never settles in the window"
    return float(t[outside[-1] + 1] - t0)


# --------------------------------------------------------------------------------------------
# The generated model against the closed-form finger
# --------------------------------------------------------------------------------------------


def _random_finger(rng: np.random.Generator, n: int) -> tuple[FingerParams, CouplingConstraints]:
    lengths = tuple(rng.uniform(0.01, 0.06, n))
    params = FingerParams(
        link_lengths_m=lengths,
        link_masses_kg=tuple(rng.uniform(1e-3, 2e-2, n)),
        com_distances_m=tuple(rng.uniform(0.1, 0.9) * v for v in lengths),
        link_inertias_kg_m2=tuple(rng.uniform(1e-8, 1e-6, n)),
    )
    a = np.zeros((n - 1, n))
    a[:, 0] = 1.0
    a[np.arange(n - 1), np.arange(1, n)] = -rng.uniform(0.5, 1.5, n - 1)
    return params, CouplingConstraints(matrix=a, offset_rad=rng.uniform(-0.3, 0.3, n - 1))


@pytest.mark.parametrize("n_links", [3, 4])
def test_mass_matrix_and_fingertip_match_planar_finger(n_links):
    """mj_fullM equals PlanarFinger.mass_matrix, the fingertip site equals fingertip_position.

    Random joint states (the coupling does not enter M), for the paper's finger and a random
    4-link finger with off-centre centres of mass. The base joint is at the world origin, so the
    site is compared directly (z = 0). Fails if an <inertial> is misplaced (com, Izz about the
    centre of mass), MuJoCo adds armature or inertia from geoms, or the chain is mis-assembled.
    """
    rng = np.random.default_rng(7 + n_links)
    if n_links == 3:
        params, constraints = FP, CC
    else:
        params, constraints = _random_finger(rng, n_links)
    plant = _plant(
        None, False, finger=params, constraints=constraints, r=(1.0,) + (0.0,) * (n_links - 1)
    )
    model = build_model(plant).model
    data = mujoco.MjData(model)
    finger = PlanarFinger(params)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "fingertip")
    full = np.zeros((model.nv, model.nv))
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, n_links)
        data.qpos[:n_links] = q
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)
        expected = finger.mass_matrix(q)
        scale = np.abs(expected).max()
        np.testing.assert_allclose(full[:n_links, :n_links], expected, rtol=0, atol=1e-12 * scale)
        tip = finger.fingertip_position(q)
        np.testing.assert_allclose(data.site_xpos[site][:2], tip, rtol=0, atol=1e-15)
        assert data.site_xpos[site][2] == 0.0


@pytest.mark.parametrize("r", [(1.0, 0.0, 0.0), (0.0, 2.0, 0.0), (1.0, 0.5, -0.25)])
def test_actuator_applies_r_times_tau(r):
    """The single control tau_a produces joint torques r tau_a (motor or fixed tendon).

    Fails if the gear, the tendon coefficients or the joint the motor acts on are wrong.
    """
    model = build_model(_plant(None, False, r=r)).model
    data = mujoco.MjData(model)
    data.qpos[:3] = (0.3, -0.2, 0.5)
    data.ctrl[0] = 0.37
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qfrc_actuator[:3], 0.37 * np.array(r), rtol=0, atol=1e-15)


def test_coupling_with_offset_holds_in_free_motion():
    """A 4-link finger with an affine coupling (q0 != 0) moves with q = L theta + q0.

    The equalities come from ``basis`` and ``particular``; a free-space step of theta1 must keep
    every dependent joint on its line. Tolerance 2e-5 rad: the soft equality (time constant 2 dt,
    impedance 0.9999) lags by about (1 - d) of the unconstrained acceleration, ~1e-6 rad here.
    The trajectory of theta1 must also match the built-in reduced model of the same finger
    (measured 2e-6 rad). Fails if polycoef's constant or slope is wrong (the error would be
    O(0.1) rad) or the full chain's inertia differs from the reduced model's.
    """
    rng = np.random.default_rng(3)
    params, constraints = _random_finger(rng, 4)
    red = constraints.reduce(PlanarFinger(params))
    r = (1.0, 0.0, 0.0, 0.0)
    plant = _plant(None, False, finger=params, constraints=constraints, r=r)
    face = ContactFace.at_angle(red, 1.0)
    imp = ForceTrackingImpedance(red, face, 1.0, ImpedanceGains(), r)
    ctrl = GripController(imp, Schedule.constant(0.4), Schedule.constant(0.0), None, T)
    opts = SimulationOptions(duration_s=0.1)
    res = simulate_mujoco(plant, ctrl, opts)
    assert res.info["max_coupling_error_rad"] < 2e-5
    assert res.theta1_rad[-1] == pytest.approx(0.4, abs=0.01)
    np.testing.assert_allclose(res.theta1_rad, simulate(plant, ctrl, opts).theta1_rad, atol=1e-4)


# --------------------------------------------------------------------------------------------
# Contact calibration
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("stiffness", [3e3, 1e4, 3e4])
@pytest.mark.parametrize("can_slip", [False, True])
def test_contact_stiffness_measured_at_rest_is_the_plants(stiffness, can_slip):
    """Normal force over penetration at a static press equals k_e within 2 % (3, 10, 30 kN/m).

    The press holds the plant's spring at 0.1 and 0.5 mm; the penetration is that of the
    fingertip site in MuJoCo, the force is mj_contactForce's normal component. With the sliding
    object the calibration depends on the object's mass (efc_diagA holds its inverse weight), so
    it is also measured after the run-time switch to 80 g. Fails if solref is not scaled by
    (1 - d) A (a raw solref = (-k, -c) gives k / ((1 - d) A), 1/87 of the target here) or
    if the mass change does not re-calibrate (A changes by 3 % from 50 g to 80 g: measured
    10 295 N/m without it).
    """
    plant = _plant(0.5, can_slip, Schedule.constant(0.05), stiffness=stiffness)
    for penetration in (1e-4, 5e-4):
        k, force, delta = measured_contact_stiffness(plant, 0.5, penetration)
        assert k == pytest.approx(stiffness, rel=0.02)
        assert delta == pytest.approx(penetration, rel=0.02)
        assert force == pytest.approx(stiffness * penetration, rel=0.02)
    if can_slip:
        k, _, _ = measured_contact_stiffness(plant, 0.5, 1e-4, mass_over_mu_kg=0.08)
        assert k == pytest.approx(stiffness, rel=0.02)


def test_contact_force_in_the_run_is_the_spring_force(runs):
    """In the settled force-tracking run the measured force equals k_e times the penetration.

    The penetration is computed from theta1 with the plant's geometry (the coupling error, about
    1e-6 rad, shifts the tip by < 0.1 um, 1e-3 of the 0.2 mm penetration at 2 N). Fails if the
    pad or the object face is misplaced (the pad radius offset) or the force is read from the
    wrong contact frame component.
    """
    res, _ = runs["force"]
    plant, _, _ = force_scenario()
    for t in (5.9, 9.9):
        row = res.at(t)
        assert row["contact_force_n"] == pytest.approx(
            plant.contact_force_n(row["theta1_rad"]), rel=2e-3
        )


# --------------------------------------------------------------------------------------------
# The paper's claims on the MuJoCo plant
# --------------------------------------------------------------------------------------------


def test_result_has_the_builtin_columns_and_backend_info(runs):
    """Same columns and times as the built-in run; backend in info; NaN estimate without reflex.

    Fails if a column is missing, misaligned in time, or the reflex estimate is recorded when
    there is no reflex.
    """
    for name, (mj, bi) in runs.items():
        assert mj.info["backend"] == "mujoco"
        assert len(mj) == len(bi)
        assert set(mj.columns()) == set(COLUMNS)
        np.testing.assert_allclose(mj.time_s, bi.time_s, rtol=0, atol=1e-12)
        assert np.all(np.isnan(mj.m_over_mu_estimate_kg)) == (name != "slip")
    np.testing.assert_array_equal(runs["slip"][0].m_over_mu_kg, runs["slip"][1].m_over_mu_kg)


def test_coupling_holds_during_paper_scenarios(runs):
    """|q_j - L_j theta1| < 1e-5 rad at every control period of the three paper runs.

    (For the paper, |q2 - 1.25 q1| and |q3 - 0.8333 q1|.) The equalities are soft: at rest they
    carry the joint torques with an error R f / k, and in motion they leak (1 - d) of the
    unconstrained acceleration; measured up to 3e-6 rad (force steps), below 1e-6 rad otherwise.
    Fails with the default solref (measured drift 8e-3 rad) or a wrong polycoef.
    """
    for name, (mj, _) in runs.items():
        assert mj.info["max_coupling_error_rad"] < 1e-5, name


def test_fig3_step_no_overshoot_and_settles_near_61_ms(runs):
    """Fig. 3 on MuJoCo: overshoot <= 2 %, 2 % settling time within 15 % of 61 ms, no touch.

    Critically damped (B = 190, K = 9025, M = 1 along the normal): the 2 % settling time is 5.83
    / omega_n = 61 ms. The MuJoCo finger is the full 3-joint chain held by the coupling, so a
    wrong inertia or a soft coupling would change omega_n and the settling time.
    """
    res, _ = runs["step"]
    overshoot = (res.theta1_rad.max() - 0.5) / 0.5
    assert overshoot <= 0.02
    settle = _settling_time(res, res.theta1_rad, 0.0, 0.5 + 1e-9, 0.5, 0.02 * 0.5)
    assert settle == pytest.approx(0.061, rel=0.15)
    assert np.all(res.contact_force_n == 0.0)


def test_fig4_5_force_tracks_2_and_5_n(runs):
    """Figs. 4-5 on MuJoCo: force within 1 % of 2 N and 5 N once settled, settled within 300 ms.

    Mean over the last 0.5 s before the next step; settled = inside the 2 % band from then on
    until the next step. Measured: -0.008 % and -0.02 % (the soft coupling's error at rest,
    amplified by the impedance's M_j / D' = 270, since the contact law cancels tau_c in the
    model of the finger), settling 118 ms and 103 ms. The force is never negative.
    """
    res, _ = runs["force"]
    f = res.contact_force_n
    for t0, t1, target in ((1.0, 6.0, 2.0), (6.0, 10.0 + 1e-3, 5.0)):
        tail = _window(res, t1 - 0.5, t1)
        assert f[tail].mean() == pytest.approx(target, rel=0.01)
        assert _settling_time(res, f, t0, t1, target, 0.02 * target) <= 0.3
    assert f.min() >= 0.0
    assert np.all(f[_window(res, 0.0, 1.0)] == 0.0)  # no push before the force is demanded


def test_fig6_7_slip_arrested_and_estimate_converges(runs):
    """Figs. 6-7 on MuJoCo: held before 5 s, slip < 1 mm/s within 300 ms of each load step,
    m_hat within 3 % of m/mu at 9.99 s and 14.99 s.

    Friction is along Z only, made hard by MuJoCo's noslip solver. At the edge of slipping
    (before 5 s, grip exactly m g) it still creeps at 1e-5 m/s, far below 1 mm/s; after each
    event the estimate ends slightly high and the object sticks. Measured: peak before 5 s
    0.04 mm/s (the start's coupling transient), arrest 157 ms and 149 ms, estimate errors
    +0.09 % and +0.03 %. Fails if the object's mass is not mu m at the schedule's times, if
    friction creeps, or if the sliding normal force is inflated (friction damping 10 N s/m:
    arrest took 636 ms).
    """
    res, _ = runs["slip"]
    v = res.slip_velocity_m_s
    assert np.all(v[_window(res, 0.0, 5.0)] < SLIP_ARRESTED_M_S)
    for t0, t1 in ((5.0, 10.0), (10.0, 15.0 + 1e-3)):
        assert v[_window(res, t0, t0 + 0.05)].max() > 10 * SLIP_ARRESTED_M_S  # it did slip
        after = _window(res, t0 + 0.3, t1)
        assert np.all(v[after] < SLIP_ARRESTED_M_S)
    for t, m in ((9.99, 0.07), (14.99, 0.08)):
        assert res.at(t)["m_over_mu_estimate_kg"] == pytest.approx(m, rel=0.002)


@pytest.mark.parametrize("name", ["step", "force", "slip"])
def test_paper_claim_checks_accept_the_mujoco_runs(runs, name):
    """The paper-claim checks, whose margins come from the MuJoCo agreement, accept the MuJoCo
    runs: every bound but one, MuJoCo's creep at the edge of slipping before the first load step
    (1e-5 m/s, above the 1 um/s "held" threshold: MuJoCo's friction is soft at zero margin).

    Fails if MuJoCo and the built-in model drift apart by more than the margins.
    """
    mj, _ = runs[name]
    scenario = {"step": "step-response", "force": "force-tracking", "slip": "slip-reflex"}[name]
    for check in check_claims(scenario, mj):
        failed = [b.quantity for b in check.failures()]
        assert failed in ([], ["initial.creep_rate_m_s"]), str(check)


def _open_finger_under_a_lift(
    lift_time_s: float, lift_duration_s: float, duration_s: float = 0.12
) -> SimulationResult:
    """The finger held open (set-point 0, no force), the object on its support until the lift."""
    plant = _plant(0.5, can_slip=True)
    grasped = replace(plant.grasped, lift_time_s=lift_time_s, lift_duration_s=lift_duration_s)
    plant = replace(plant, grasped=grasped)
    ctrl = _controller(0.5, 0.0, Schedule.constant(0.0), reflex=False)
    options = SimulationOptions(duration_s=duration_s, initial_angle_rad=0.0)
    return simulate_mujoco(plant, ctrl, options)


def test_an_object_that_slides_off_the_fingertip_ends_the_run_dropped():
    """Nothing grips the object: it falls freely and leaves the fingertip where the model's
    object ends (its half-height less the pad's radius, 95 mm), at t = sqrt(2 d / g) = 0.139 s.
    The run ends there, short of its 0.3 s, with the time in its info, and the grasp outcome is
    dropped (the built-in model's object has no end; its runs last their duration).

    Fails if the slide off the object raises SimulationError (as it did: the registered
    slip-reflex-real-hand failed on MuJoCo), or the run goes on past the object's end.
    """
    settings = MujocoSettings()
    reach = settings.object_half_height_m - settings.pad_radius_m
    r = _open_finger_under_a_lift(0.0, 0.0, duration_s=0.3)
    expected = math.sqrt(2.0 * reach / 9.81)
    assert r.info["object_slid_off_s"] == pytest.approx(expected, rel=0.01)
    # The last record is the last recorded period before the object left (records every
    # record_period_s).
    assert 0.0 <= r.info["object_slid_off_s"] - r.time_s[-1] < r.info["record_period_s"]
    assert r.slip_distance_m[-1] == pytest.approx(reach, rel=0.01)
    assert np.all(np.isfinite(r.theta1_rad)) and len(r) < 0.3 / T
    outcome = grasp_outcome(r, Schedule.constant(0.05), 9.81)
    assert outcome["outcome"] == "dropped"
    # A run that lasts its duration says so.
    assert _open_finger_under_a_lift(0.05, 0.0).info["object_slid_off_s"] is None


def test_the_support_holds_the_object_until_the_lift_then_it_falls_freely():
    """Nothing grips the object: the support (an upward force of its whole weight on the slide
    joint) holds it still until ``lift_time_s``; then it falls as ``g (t - t_l)^2 / 2``.

    Fails if the support is ignored (the object falls from the start) or leaves a force after
    the lift.
    """
    lift = 0.05
    r = _open_finger_under_a_lift(lift, 0.0)
    before = r.time_s < lift
    assert float(np.max(np.abs(r.slip_distance_m[before]))) < 1e-9
    after = r.time_s > lift + 0.02
    fall = 0.5 * 9.81 * (r.time_s[after] - lift) ** 2
    assert np.allclose(r.slip_distance_m[after], fall, rtol=0.02, atol=1e-7)


def test_a_loading_phase_lets_the_weight_on_as_a_ramp():
    """With a loading phase of ``D`` the support's force falls linearly to 0 over ``D``: the
    free object then falls as ``g (t - t_l)^3 / (6 D)`` during the ramp (the built-in model's
    ``carried_share``).

    Fails if the phase is ignored (a fall of ``g t^2 / 2``, 3 D / t times as far) or lags.
    """
    lift, duration = 0.02, 0.1
    r = _open_finger_under_a_lift(lift, duration)
    during = (r.time_s > lift + 0.04) & (r.time_s <= lift + duration)
    fall = 9.81 * (r.time_s[during] - lift) ** 3 / (6.0 * duration)
    assert np.allclose(r.slip_distance_m[during], fall, rtol=0.03, atol=1e-7)


def test_slip_reflex_when_z_is_the_first_contact_tangent():
    """Figs. 6-7's first load step with the object at 1.2 rad, where MuJoCo's contact frame puts
    Z first: the object is held before the step and slip is arrested within 300 ms.

    The grasp starts settled (the force that holds 50 g), so the step comes at 1 s rather than
    Fig. 6's 5 s: a soft Z friction shows within 0.14 s. The friction coefficients are ordered
    by the probed frame, and noslip makes friction hard in either order. Fails if the Z
    friction is soft in this frame order (without noslip the object fell 0.1 m in 0.14 s) or
    the coefficients are swapped (Z nearly frictionless).
    """
    schedule = Schedule((0.0, 1.0), (0.05, 0.07))
    plant = _plant(1.2, can_slip=True, schedule=schedule)
    ctrl = _controller(1.2, 1.2, Schedule.constant(0.0), reflex=True)
    theta0 = plant.angle_for_force(0.05 * 9.81, 1.2)
    opts = SimulationOptions(duration_s=1.6, initial_angle_rad=theta0, initial_in_contact=True)
    built = build_model(plant)
    assert built.calibration is not None and built.calibration.friction == (1.0, 1e-5)
    res = simulate_mujoco(plant, ctrl, opts)
    v = res.slip_velocity_m_s
    assert np.all(v[_window(res, 0.0, 1.0)] < SLIP_ARRESTED_M_S)
    assert v[_window(res, 1.0, 1.05)].max() > 10 * SLIP_ARRESTED_M_S
    assert np.all(v[_window(res, 1.3, 1.6 + 1e-3)] < SLIP_ARRESTED_M_S)
    assert res.at(1.59)["m_over_mu_estimate_kg"] == pytest.approx(0.07, rel=0.03)


def test_mujoco_agrees_with_the_builtin_model(runs):
    """The MuJoCo plant and the built-in reduced model agree on all three figures.

    Measured differences: theta1 within 3e-7 rad (step and force runs), the contact force within
    1.0 mN (0.02 % of 5 N: the soft coupling's error at rest, see the force-tracking test),
    identical 2 % settling times, slip peaks within 1 % and the final slip distance within 1 %
    (10.09 mm against 10.06 mm; MuJoCo creeps at 1e-5 m/s before the first step). Tolerances:
    1e-5 rad, 5 mN, 5 ms, 3 % and 5 %. Fails if either model changes its physics, or if
    MuJoCo's integrator is switched to Euler at dt = T (settling 53 ms instead of 118 ms: the
    contact force is then held over the step like the torque).
    """
    mj, bi = runs["step"]
    np.testing.assert_allclose(mj.theta1_rad, bi.theta1_rad, rtol=0, atol=1e-5)
    mj, bi = runs["force"]
    np.testing.assert_allclose(mj.theta1_rad, bi.theta1_rad, rtol=0, atol=1e-5)
    np.testing.assert_allclose(mj.contact_force_n, bi.contact_force_n, rtol=0, atol=5e-3)
    for t0, t1, target in ((1.0, 6.0, 2.0), (6.0, 10.0 + 1e-3, 5.0)):
        a = _settling_time(mj, mj.contact_force_n, t0, t1, target, 0.02 * target)
        b = _settling_time(bi, bi.contact_force_n, t0, t1, target, 0.02 * target)
        assert a == pytest.approx(b, abs=0.005)
    mj, bi = runs["slip"]
    for t0 in (5.0, 10.0):
        w = _window(mj, t0, t0 + 1.0)
        peak_mj, peak_bi = mj.slip_velocity_m_s[w].max(), bi.slip_velocity_m_s[w].max()
        assert peak_mj == pytest.approx(peak_bi, rel=0.03)
    assert mj.slip_distance_m[-1] == pytest.approx(bi.slip_distance_m[-1], rel=0.05)


# --------------------------------------------------------------------------------------------
# Failure modes, options and files
# --------------------------------------------------------------------------------------------


def test_runaway_raises_simulation_error_naming_time_and_quantity():
    """A set-point beyond a full turn makes theta1 run away: SimulationError names t and theta1.

    Fails if the loop runs on silently (MuJoCo would keep integrating a spinning finger).
    """
    plant = _plant(None, False)
    ctrl = _controller(1.2, 10.0, Schedule.constant(0.0), reflex=False)
    with pytest.raises(SimulationError, match=r"t = [0-9.e-]+ s: theta1_rad"):
        simulate_mujoco(plant, ctrl, SimulationOptions(duration_s=1.0))


def test_time_step_above_half_a_millisecond_is_refused():
    """dt = T / substeps must be <= 5e-4 s (at 1e-3 s the fingertip passed through the object).

    A 1 kHz controller needs 2 substeps; fails if the limit is not enforced or wrongly computed.
    """
    plant = _plant(1.2, False)
    face = ContactFace.at_angle(RED, 1.2)
    imp = ForceTrackingImpedance(RED, face, 1.2, ImpedanceGains(), R1)
    ctrl = GripController(imp, Schedule.constant(0.5), Schedule.constant(0.0), None, 1e-3)
    with pytest.raises(ValueError, match="integration_substeps >= 2"):
        simulate_mujoco(plant, ctrl, SimulationOptions(duration_s=0.01))
    res = simulate_mujoco(plant, ctrl, SimulationOptions(duration_s=0.01, integration_substeps=2))
    assert res.info["integration_step_s"] == pytest.approx(5e-4)


def test_export_writes_the_calibrated_mjcf(tmp_path):
    """export_mjcf writes exactly mjcf_xml's text, which MuJoCo loads; angles are in radians.

    Fails if the file is not written, differs from the generated model, or omits the radian
    compiler setting (MJCF's default is degrees).
    """
    plant = _plant(0.5, True)
    path = tmp_path / "grasp.xml"
    export_mjcf(plant, 0.5, path)
    text = path.read_text()
    assert text == mjcf_xml(plant, 0.5)
    assert 'angle="radian"' in text
    model = mujoco.MjModel.from_xml_path(str(path))
    assert (model.nq, model.neq, model.npair, model.nu) == (4, 2, 1, 1)
    assert not list(tmp_path.glob(".*.tmp"))


def test_object_angle_off_the_face_is_rejected():
    """An object angle at which the fingertip is not on the plant's face raises ValueError.

    Fails if an inconsistent angle silently builds a model whose calibration probe is wrong.
    """
    with pytest.raises(ValueError, match="object_angle_rad"):
        mjcf_xml(_plant(0.5, False), object_angle_rad=0.6)


def test_settings_are_validated():
    """Out-of-range model settings raise ValueError naming the field."""
    with pytest.raises(ValueError, match="contact_impedance"):
        MujocoSettings(contact_impedance=1.0)
    with pytest.raises(ValueError, match="coupling_time_constant_steps"):
        MujocoSettings(coupling_time_constant_steps=1.0)
    with pytest.raises(ValueError, match="friction_coefficient"):
        MujocoSettings(friction_coefficient=0.0)
    with pytest.raises(ValueError, match="integrator"):
        MujocoSettings(integrator="RK45")  # type: ignore[arg-type]
    assert replace(MujocoSettings(), integrator="Euler").integrator == "Euler"

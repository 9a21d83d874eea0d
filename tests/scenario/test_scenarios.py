"""Scenarios beyond the paper's settled start: wrong initial estimates, the grasp from the open
finger, and the controller's own model of the finger.

The paper's reflex run starts from a settled grasp at an estimate equal to the true 50 g, so
"held before 5 s" is true by construction. These runs state openly what the paper's law does
otherwise. Expected values come from the law itself (an estimate above m/mu never sees slip, so
it never adapts: its error is exactly ``(m_hat(0) - m)/m``) or from the measured values the
README quotes, with two-sided bounds.
"""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.analysis import claims
from bionic_reflex.model.contact import ContactFace
from bionic_reflex.runner import ScenarioRun, run_scenario
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import ControllerModelSection
from bionic_reflex.scenario.registry import REGISTRY, resolve
from bionic_reflex.sim.simulate import simulate

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("scenarios")

# --------------------------------------------------------------------------------------------
# Wrong initial estimates, paper's law (slip-reflex from a grasp settled at the estimate)
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def from_below() -> ScenarioRun:
    return run_scenario("slip-reflex", reflex={"initial_estimate_kg": 0.03})


@pytest.fixture(scope="module")
def from_above() -> ScenarioRun:
    return run_scenario("slip-reflex", reflex={"initial_estimate_kg": 0.1})


def test_estimate_from_below_slips_first_then_converges(from_below):
    """30 g for a 50 g object: the grip 0.294 N cannot hold 0.49 N, so the object slips at once
    (15.27 mm, arrested after 174 ms) while the estimate learns 50 g (within 1e-6 %); from then
    on the run is the paper's, so the Fig. 6 and Fig. 7 checks accept it.

    Fails if the reflex does not catch a grasp that starts too weak, or learns a wrong value.
    """
    first = from_below.metrics["reflex"]["initial_interval"]
    assert first["slipped"] and first["arrested"] and first["held"]
    assert 15.2e-3 <= first["slip_distance_to_arrest_m"] <= 15.35e-3
    assert 0.172 <= first["slip_arrest_time_s"] <= 0.176
    assert abs(first["estimate_error_pct"]) < 1e-6
    for claim in (claims.fig6_slip_arrest, claims.fig7_estimate):
        check = claim(from_below.result)
        assert check.passed, str(check)


def test_estimate_from_above_never_slips_and_never_learns(from_above):
    """100 g for 50 g, then 70 g and 80 g: the grip m_hat g = 0.98 N holds them all, nothing
    slips, so the estimate never adapts: 100 %, 42.9 % and 25 % too high, exactly the initial
    error. No arrest time (nothing slipped), no latency (the grip never needs to rise).

    Fails if the estimate drifts without slip, or if the metrics report an arrest of 0.
    """
    m = from_above.metrics["reflex"]
    assert np.all(from_above.result.slip_velocity_m_s == 0.0)
    assert np.all(from_above.result.m_over_mu_estimate_kg == 0.1)
    for entry, true_kg in zip(
        [m["initial_interval"], *m["load_steps"]], (0.05, 0.07, 0.08), strict=True
    ):
        assert not entry["slipped"] and entry["held"]
        assert entry["slip_arrest_time_s"] is None
        assert entry["estimate_error_pct"] == pytest.approx((0.1 - true_kg) / true_kg * 100.0)
    assert all(e["latency_s"] is None for e in m["load_steps"])
    assert not claims.fig7_estimate(from_above.result).passed


def test_an_estimate_capped_low_creeps_and_is_not_called_held():
    """``reflex.estimate_max_kg = 0.0699`` (0.14 % below the 70 g step): after the 5 s step the
    slip is arrested (below 1 mm/s after 158 ms) but the object creeps at 0.70 mm/s for ever,
    so it is not held; after the 80 g step it is never arrested (353 mm slid, no arrest time).

    Fails if the metrics call a creeping object held, or report an arrest that never happened.
    """
    run = run_scenario("slip-reflex", reflex={"estimate_max_kg": 0.0699})
    first, second = run.metrics["reflex"]["load_steps"]
    assert first["arrested"] and not first["held"]
    assert 0.69e-3 <= first["creep_rate_m_s"] <= 0.71e-3
    assert 3.2e-3 <= first["creep_distance_m"] <= 3.4e-3
    assert not second["arrested"] and second["slip_arrest_time_s"] is None
    assert 0.35 <= second["slip_distance_m"] <= 0.36
    assert not claims.fig6_slip_arrest(run.result).passed
    assert run.metrics["grasp"]["outcome"] == "dropped"  # 0.36 m > the 0.1 m drop distance


def test_the_old_adaptation_dead_band_is_noticed():
    """``reflex.slip_threshold_m_s = 1e-4`` (the old default) freezes the estimate 0.0065 % low
    while the object still slides below the threshold, so it creeps at 3.2e-5 m/s after the 5 s
    step and 1.2e-5 m/s after the 10 s step: arrested, not held, and Fig. 6's check rejects it.
    At the default 0 (the slip-reflex run) the object sticks.

    Fails if the creep the dead band causes is called holding.
    """
    run = run_scenario("slip-reflex", reflex={"slip_threshold_m_s": 1e-4})
    for event, (low, high) in zip(
        run.metrics["reflex"]["load_steps"], ((3.1e-5, 3.3e-5), (1.1e-5, 1.3e-5)), strict=True
    ):
        assert event["arrested"] and not event["held"]
        assert low <= event["creep_rate_m_s"] <= high
    failed = {b.quantity for b in claims.fig6_slip_arrest(run.result).failures()}
    assert failed == {"5s.creep_rate_m_s", "10s.creep_rate_m_s"}
    # Not dropped (it creeps a fraction of a millimetre), not held either: one word for it.
    assert run.metrics["grasp"]["outcome"] == "creeping"
    assert run_scenario("slip-reflex").metrics["grasp"]["outcome"] == "held"


# --------------------------------------------------------------------------------------------
# grasp-and-lift: from the open finger, support until the lift, then the paper's load steps
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def grasp() -> ScenarioRun:
    return run_scenario("grasp-and-lift")


def test_grasp_acquisition_closes_touches_and_builds_the_holding_force(grasp):
    """The finger closes from 0 rad under position control (2 % settling 62 ms, as Fig. 3), does
    not touch before the grasp command at 0.2 s, touches within a millisecond of it, and builds
    the initial estimate's holding force 0.05 kg x 9.81 = 0.4905 N (2 % settling 118 ms, as
    Figs. 4-5, no overshoot).

    Fails if the reflex demands force before the grasp command (the finger would crawl to the
    object in the contact law) or the grip overshoots.
    """
    a = grasp.metrics["acquisition"]
    assert 0.061 <= a["approach_settling_time_2pct_s"] <= 0.063
    assert 0.2 <= a["touch_time_s"] <= 0.202
    assert a["grip_force_target_n"] == pytest.approx(0.05 * 9.81, rel=1e-12)
    assert 0.117 <= a["grip_settling_time_2pct_s"] <= 0.119
    assert 0.0 <= a["grip_overshoot_pct"] <= 0.001
    t = grasp.result.time_s
    assert np.all(grasp.result.contact_force_n[t < 0.2] == 0.0)
    assert np.all(grasp.result.desired_force_n[t < 0.2] == 0.0)


def test_grasp_support_holds_until_the_lift_and_the_grasp_after(grasp):
    """On the support (before 1 s) the object does not move at all; lifted, it hangs on the
    grasp and slides less than 1 nm (the grip equals the holding force to 1e-8 %); the paper's
    load steps then meet the Fig. 6 and Fig. 7 checks as from the settled grasp.

    Fails if the object falls at the lift (no 18 m fall: issue 7) or the support leaks.
    """
    res = grasp.result
    before = res.time_s < 1.0
    assert np.all(res.slip_velocity_m_s[before] == 0.0)
    assert np.all(res.slip_distance_m[before] == 0.0)
    lift = grasp.metrics["reflex"]["lift"]
    assert lift["time_s"] == 1.0
    assert not lift["slipped"] and lift["held"]
    assert 0.0 <= lift["slip_distance_m"] < 1e-9
    for claim in (claims.fig6_slip_arrest, claims.fig7_estimate):
        check = claim(res)
        assert check.passed, str(check)


def test_grasp_from_below_slips_at_the_lift_and_is_caught():
    """grasp-and-lift with a 30 g estimate: at the lift the object slides 15.27 mm (the same as
    from a settled 30 g grasp), arrested within 176 ms, then held and learnt.

    Fails if the lift phase's metrics do not start at the lift.
    """
    run = run_scenario("grasp-and-lift", reflex={"initial_estimate_kg": 0.03})
    lift = run.metrics["reflex"]["lift"]
    assert lift["slipped"] and lift["held"]
    assert 15.2e-3 <= lift["slip_distance_to_arrest_m"] <= 15.35e-3
    assert 0.172 <= lift["slip_arrest_time_s"] <= 0.176


# --------------------------------------------------------------------------------------------
# The controller's model of the finger
# --------------------------------------------------------------------------------------------


def test_controller_model_defaults_to_the_plant_and_runs_bit_identically():
    """By default the controller's model is the plant's; stating the plant's values explicitly
    builds a separate model and the run is bit-identical (every column).

    Fails if the controller model is built from other values than the plant's.
    """
    assert ControllerModelSection().is_plant
    base = REGISTRY["slip-reflex"]
    explicit = resolve(
        "slip-reflex",
        controller_model={
            "link_lengths_m": list(base.finger.link_lengths_m),
            "link_masses_kg": list(base.finger.link_masses_kg),
            "com_distances_m": list(base.finger.com_distances_m),
            "link_inertias_kg_m2": list(base.finger.link_inertias_kg_m2),
            "coupling_matrix": [list(r) for r in base.coupling.matrix],
            "coupling_offset_rad": list(base.coupling.offset_rad),
        },
    )
    assert not explicit.controller_model.is_plant
    runs = []
    for config in (base, explicit):
        built = build(config)
        runs.append(simulate(built.plant, built.controller, built.options))
    for name, column in runs[0].columns().items():
        np.testing.assert_array_equal(column, runs[1].columns()[name], err_msg=name)


def test_controller_model_object_angle_offset_moves_the_believed_face():
    """With ``object_angle_offset_rad = 0.05`` the controller's contact gain H is the fingertip's
    path length per radian at 0.55 rad (computed here from the plant's own reduced model), while
    the plant's face stays at 0.5 rad.

    Fails if the offset is ignored or moves the plant's face too.
    """
    built = build(resolve("force-tracking", controller_model={"object_angle_offset_rad": 0.05}))
    imp = built.controller.impedance
    assert imp.object_angle_rad == pytest.approx(0.55, abs=1e-15)
    face = ContactFace.at_angle(built.plant.reduced, 0.55)
    assert imp.face == face
    assert built.plant.face == ContactFace.at_angle(built.plant.reduced, 0.5)
    path = built.plant.reduced.fingertip_jacobian([0.55])[:, 0]
    assert imp.lever_arm_m_per_rad == pytest.approx(float(np.linalg.norm(path)), rel=1e-12)

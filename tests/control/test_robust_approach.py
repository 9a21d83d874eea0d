"""The robust laws from the open finger and on frictionless joints, under the real-hand preset.

Seeds 2000 and up: no design choice looked at them (the gains were chosen on seeds 0-2 and
checked on 1000-1002).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from bionic_reflex.analysis.real_hand_claims import force_rest_error_claim, force_settling_claim
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.scenario.derive import resolved
from bionic_reflex.scenario.registry import REGISTRY

_FRICTIONLESS = {
    "actuation.joint_coulomb_friction_n_m": (0.0, 0.0, 0.0),
    "actuation.joint_static_friction_n_m": (0.0, 0.0, 0.0),
    "actuation.joint_viscous_friction_n_m_s_per_rad": (0.0, 0.0, 0.0),
}
_GRAVITY = 9.81


def _robust(name: str, **overrides: Any) -> ScenarioConfig:
    """``name`` under the preset with the robust force law, its derived keys resolved."""
    base = REGISTRY[name].with_conditions("real-hand")
    return resolved(base.with_overrides({"impedance.law": "robust", **overrides}))


def _grasp(seed: int, **overrides: Any) -> tuple[ScenarioConfig, Any]:
    c = _robust(
        "grasp-and-lift",
        **{"reflex.law": "robust", "sensors.seed": seed, "simulation.duration_s": 4.0},
        **overrides,
    )
    return c, build(c).simulate()


@pytest.mark.parametrize("seed", [2000, 2001])
def test_from_the_open_finger_the_touch_stays_below_1_5_times_the_holding_force(seed: int) -> None:
    c, r = _grasp(seed)
    holding = (1.0 + c.reflex.safety_margin) * c.reflex.initial_estimate_kg * _GRAVITY
    before_lift = r.time_s < c.object.lift_time_s
    peak = float(np.max(r.contact_force_n[before_lift]))
    assert 0.9 * holding <= peak <= 1.5 * holding  # it grips, without an impact
    # Without the approach's speed limit (a contact so soft that any speed is allowed) the
    # finger reaches the face at the free-space law's speed and the impact is several times
    # the holding force.
    _, fast = _grasp(seed, **{"impedance.approach_stiffness_n_per_m": 1.0})
    assert float(np.max(fast.contact_force_n[before_lift])) > 2.0 * holding


def test_the_estimate_does_not_drift_while_the_object_rests_on_its_support() -> None:
    c, r = _grasp(2002)
    lift = c.object.lift_time_s
    m0 = c.reflex.initial_estimate_kg
    on_support = r.time_s < lift
    assert np.all(r.m_over_mu_estimate_kg[on_support] == m0)
    held = r.time_s < 4.0
    assert float(r.slip_distance_m[held][-1]) < 1e-4  # the lift slides less than 0.1 mm
    # An estimate that relaxes for lack of a load (0.5/s) loses 40 % before the lift and the
    # lift slides by millimetres.
    _, relaxed = _grasp(2002, **{"reflex.relaxation_rate_per_s": 0.5})
    assert float(relaxed.m_over_mu_estimate_kg[on_support][-1]) < 0.65 * m0
    assert float(relaxed.slip_distance_m[held][-1]) > 1e-3


@pytest.mark.parametrize("stiffness", [3e3, 1e4, 3e4])
def test_force_tracking_settles_within_60_ms_and_rests_within_1_percent(stiffness: float) -> None:
    for seed in (2000, 2001):
        c = _robust(
            "force-tracking", **{"contact.stiffness_n_per_m": stiffness, "sensors.seed": seed}
        )
        r = build(c).simulate()
        settling = force_settling_claim(c, r, limit_s=0.06)
        # The reference filter alone (25 Hz, critically damped) takes 25 ms to enter 2 % of a
        # 3 N step to 5 N: no loop settles faster.
        assert settling.met and min(settling.measured) > 0.02
        rest = force_rest_error_claim(c, r, limit=0.01)
        assert rest.met and max(rest.measured) > 1e-5  # the noise is there


@pytest.mark.parametrize("stiffness", [1e3, 1e4, 3e4])
def test_on_frictionless_joints_and_an_undamped_contact_the_force_stays_bounded(
    stiffness: float,
) -> None:
    # Nothing dissipates: the touch's ringing stays, but the loop does not pump it (the law
    # before drove the force to 36-133 N here). Bound: the demand plus the impact's half.
    c = _robust("force-tracking", **_FRICTIONLESS, **{"contact.stiffness_n_per_m": stiffness})
    r = build(c).simulate()
    late = r.time_s > 6.5
    assert float(np.max(r.contact_force_n)) < 1.5 * 5.0
    assert abs(float(np.mean(r.contact_force_n[late])) - 5.0) < 0.05


def _stiff_hard_case(seed: int, ramp_s: float) -> Any:
    """A grasp onto a 90 kN/m face under noise x3, delays x0.85 and 0.11 x the joint friction."""
    base = REGISTRY["grasp-and-lift"].with_conditions("real-hand")
    s, a = base.sensors, base.actuation
    overrides: dict[str, Any] = {
        "impedance.law": "robust",
        "reflex.law": "load",
        "reflex.load_preload_n": 0.5,
        "simulation.duration_s": 1.0,
        "sensors.seed": seed,
        "contact.stiffness_n_per_m": 9e4,
        "impedance.touch_press_ramp_s": ramp_s,
    }
    for key in (
        "theta1_rate_noise_rms_rad_s",
        "contact_force_noise_rms_n",
        "slip_velocity_noise_rms_m_s",
        "tangential_force_noise_rms_n",
    ):
        overrides[f"sensors.{key}"] = 2.97 * getattr(s, key)
    for name in ("theta1", "theta1_rate", "contact_force", "slip_velocity", "tangential_force"):
        overrides[f"sensors.{name}_delay_s"] = 0.85 * getattr(s, f"{name}_delay_s")
    for key in (
        "joint_coulomb_friction_n_m",
        "joint_static_friction_n_m",
        "joint_viscous_friction_n_m_s_per_rad",
    ):
        overrides[f"actuation.{key}"] = tuple(0.114 * v for v in getattr(a, key))
    return build(resolved(base.with_overrides(overrides))).simulate()


@pytest.mark.parametrize("seed", [2000, 2002, 2005])
def test_the_settled_touch_presses_without_the_impact_of_the_immediate_one(seed: int) -> None:
    # Stiff, nearly frictionless and noisy: the immediate touch starts the force law 1-3 ms
    # after a rebound, across a gap, and the finger hammers the face (1.7-3.2 N against a
    # 0.5 N preload on these seeds). The settled touch holds the rebound, then ramps the press
    # on the resting finger: the peak stays within 10 % of the preload.
    settled = _stiff_hard_case(seed, 0.05)
    immediate = _stiff_hard_case(seed, 0.0)
    preload = 0.5
    assert 0.95 * preload <= float(np.max(settled.contact_force_n)) <= 1.15 * preload
    assert float(np.max(immediate.contact_force_n)) > 3.0 * preload
    # Both settle on the preload.
    late = settled.time_s > 0.8
    for run in (settled, immediate):
        assert abs(float(np.mean(run.contact_force_n[late])) - preload) < 0.02

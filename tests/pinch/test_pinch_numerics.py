"""The pinch's integration steps: the support's friction sets its own, and the symmetric pinch
stays symmetric at the default step, unlike RK4 beyond the support's stability limit."""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch
from bionic_reflex.sim import pinch_simulate
from bionic_reflex.sim.pinch_simulate import simulate_pinch, support_friction_rate, support_substeps


def test_support_friction_rate_is_the_rolling_modes_for_a_cylinder() -> None:
    plant = build_pinch(PINCH_REGISTRY["pinch-lift"]).plant
    sup = plant.support
    assert sup is not None
    # A disc on its lowest point: 1/m + r^2/I = 3/m, times the damper mu m g / v_eps.
    expected = 3.0 * sup.friction_coefficient * plant.gravity_m_s2 / sup.slip_scale_m_s
    assert support_friction_rate(plant) == pytest.approx(expected, rel=1e-12)
    # RK4's real-axis limit h lambda < 2.785 needs at least 6 steps of 1 ms; the margin gives 10.
    assert support_substeps(plant, 1e-3, 2) == 10
    assert support_substeps(plant, 1e-3, 20) == 20


def _rotation(substeps: int, duration_s: float = 1.5) -> tuple[float, float]:
    config = PINCH_REGISTRY["pinch-lift"].with_overrides(
        {"simulation.integration_substeps": substeps, "simulation.duration_s": duration_s}
    )
    built = build_pinch(config)
    r = simulate_pinch(built.plant, built.controller, built.options)
    gap = np.nanmax(np.abs(r["finger_estimate_kg"] - r["thumb_estimate_kg"]))
    return float(np.nanmax(np.abs(r["object_angle_rad"]))), float(gap)


def test_the_symmetric_pinch_stays_symmetric_at_the_default_step() -> None:
    assert PINCH_REGISTRY["pinch-lift"].simulation.integration_substeps == 2
    rotation, gap = _rotation(2)
    assert rotation < 1e-12
    assert gap < 1e-12


def test_beyond_the_supports_stability_limit_the_object_turns(monkeypatch) -> None:
    # With the support at the loop's own 5 steps (h lambda = 2.9 > 2.785), the antisymmetric
    # rolling mode grows from round-off: the mechanism the support's own step removes.
    monkeypatch.setattr(pinch_simulate, "SUPPORT_STEP_RATE", 1e9)
    rotation, gap = _rotation(5)
    assert rotation > 1e-7
    assert gap > 0.0  # the two fingers no longer see the same contact

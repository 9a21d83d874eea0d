"""The reflex's force ceiling for fragile objects: off by default (the paper's law unchanged),
and with it a fast reflex holds the fragile object without crushing it."""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.analysis.metrics import scenario_metrics
from bionic_reflex.control.reflex import ReflexParams, reflex_step
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import get_scenario


def _run(name: str, **overrides):
    config = get_scenario(name).with_overrides(overrides) if overrides else get_scenario(name)
    return scenario_metrics(config, build(config).simulate())


def test_the_ceiling_bounds_the_demand_less_the_lead_times_the_force_rate() -> None:
    p = ReflexParams(force_ceiling_n=0.8, ceiling_lead_s=0.001).packed(1e-3)
    # Sliding fast (1 m/s): f_d = m_hat (g + b v) is far above the ceiling.
    a0, v, f_prev = -10.0, 1.0, 0.5
    f_d, *_ = reflex_step(p, a0, 0.0, -9.81, f_prev, True, v, f_prev)  # force not rising
    assert f_d == pytest.approx(0.8, rel=1e-12)
    f_d, _, _, _, f_filt, _ = reflex_step(p, a0, 0.0, -9.81, f_prev, True, v, 0.7)  # rising
    rate = (f_filt - f_prev) / 1e-3
    assert rate > 0.0
    assert f_d == pytest.approx(0.8 - 0.001 * rate, rel=1e-12)  # 0.8 - 0.1 N
    off = ReflexParams().packed(1e-3)
    f_d, a_hat, *_ = reflex_step(off, a0, 0.0, -9.81, f_prev, True, v, 0.7)
    assert f_d == pytest.approx(-1.0 / a_hat * (9.81 + 20.0 * v), rel=1e-12)
    assert f_d > 0.8


def test_a_zero_ceiling_leaves_the_paper_run_bit_identical() -> None:
    config = get_scenario("slip-reflex").with_overrides({"simulation.duration_s": 6.0})
    a = build(config).simulate()
    b = build(config.with_overrides({"reflex.ceiling_lead_s": 0.5})).simulate()  # ceiling off
    np.testing.assert_array_equal(a.desired_force_n, b.desired_force_n)
    np.testing.assert_array_equal(a.slip_distance_m, b.slip_distance_m)


def test_the_paper_gains_crush_the_fragile_object_and_the_ceiling_does_not() -> None:
    """Both slide past the held threshold (23 and 26 mm in all, against 20 mm): the ceiling
    trades the crush for a slower arrest, and the outcome says so."""
    paper = _run("fragile-object")
    assert paper["grasp"]["outcome"] == "slid, crushed"
    assert 0.82 < paper["grasp"]["peak_contact_force_n"] < 0.84
    capped = _run("fragile-object-ceiling")
    assert capped["grasp"]["outcome"] == "slid"
    assert 0.80 < capped["grasp"]["peak_contact_force_n"] <= 0.82
    slips = [e["slip_distance_m"] for e in capped["reflex"]["load_steps"]]
    paper_slips = [e["slip_distance_m"] for e in paper["reflex"]["load_steps"]]
    # b = 150 under the ceiling slides less than the paper's b = 20 (16.7 and 6.7 mm).
    assert slips[0] < paper_slips[0] and 0.005 < slips[0] < 0.016

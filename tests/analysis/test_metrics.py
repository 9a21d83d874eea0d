"""Metrics on synthetic runs whose answers are known by construction.

Each test builds a :class:`~bionic_reflex.sim.result.SimulationResult` by hand (slip velocity,
distance, force) so the expected arrest, creep, held flag and error statistics follow from the
construction, not from the simulation.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bionic_reflex.analysis.metrics import (
    HELD_CREEP_RATE_M_S,
    SLIP_ARRESTED_M_S,
    force_metrics,
    metric_rows,
    reflex_metrics,
)
from bionic_reflex.model.schedule import Schedule
from bionic_reflex.sim.result import COLUMNS, SimulationResult, write_json

DT = 1e-3
G = 9.81


def _result(t: np.ndarray, **columns: np.ndarray) -> SimulationResult:
    data = {name: np.zeros_like(t) for name in COLUMNS}
    data["time_s"] = t
    data.update(columns)
    return SimulationResult(**data)


def _slip_run(v_after_step) -> SimulationResult:
    """2 s; m/mu steps at 1 s; v(t) after the step given; distance the exact integral."""
    t = np.arange(0.0, 2.0 + DT / 2, DT)
    v = np.where(t >= 1.0, v_after_step(t - 1.0), 0.0)
    z = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * DT)])
    f = np.full_like(t, 0.5)
    return _result(
        t, slip_velocity_m_s=v, slip_distance_m=z, contact_force_n=f,
        m_over_mu_estimate_kg=np.full_like(t, 0.05), m_over_mu_kg=np.full_like(t, 0.05),
    )  # fmt: skip


MASS = Schedule((0.0, 1.0), (0.05, 0.07))


def test_nothing_slipped_gives_no_arrest_time_and_is_held():
    """No slip at all: arrest time None (null in JSON, blank in tables, never 0), held, nothing
    slid; the latency is None since the force never rises."""
    m = reflex_metrics(_slip_run(lambda s: 0.0 * s), MASS, G)
    event = m["load_steps"][0]
    assert event["slipped"] is False
    assert event["slip_arrest_time_s"] is None
    assert event["latency_s"] is None
    assert event["held"] is True
    assert event["slip_distance_m"] == 0.0 and event["creep_rate_m_s"] == 0.0
    rows = dict(metric_rows(m))
    assert rows["load_steps[0].slip_arrest_time_s"] == ""


def test_none_is_written_as_json_null(tmp_path):
    """None metrics are null in the JSON record."""
    m = reflex_metrics(_slip_run(lambda s: 0.0 * s), MASS, G)
    write_json(tmp_path / "m.json", {"metrics": m})
    record = json.loads((tmp_path / "m.json").read_text())
    assert record["metrics"]["load_steps"][0]["slip_arrest_time_s"] is None


def test_arrest_then_creep_is_arrested_but_not_held():
    """v = 50 mm/s decaying at 40/s to a creep of 5e-6 m/s: arrested when v falls below 1 mm/s
    (at ln(49 / 0.995) / 40 = 97 ms), the creep after it is measured apart, and a creep of five
    times the held threshold is not held."""
    creep = 5.0 * HELD_CREEP_RATE_M_S

    def v(s):
        return creep + (0.05 - creep) * np.exp(-40.0 * s)

    event = reflex_metrics(_slip_run(v), MASS, G)["load_steps"][0]
    expected_arrest = np.log((0.05 - creep) / (SLIP_ARRESTED_M_S - creep)) / 40.0
    assert event["slipped"] and event["arrested"]
    assert abs(event["slip_arrest_time_s"] - expected_arrest) <= DT
    assert event["creep_rate_m_s"] == pytest.approx(creep, rel=1e-3)
    assert event["held"] is False
    total = event["slip_distance_to_arrest_m"] + event["creep_distance_m"]
    assert total == pytest.approx(event["slip_distance_m"], rel=1e-12)
    # to the arrest: integral of v from 0 to t_a, within one sample's worth
    decay = (0.05 - creep) / 40.0 * (1.0 - np.exp(-40.0 * expected_arrest))
    to_arrest = creep * expected_arrest + decay
    assert event["slip_distance_to_arrest_m"] == pytest.approx(to_arrest, abs=0.05 * DT)


def test_close_load_steps_measure_the_creep_after_the_arrest():
    """Load steps 0.3 s apart (less than the 0.5 s creep window): a slip at 10 mm/s for 0.1 s,
    then the object sticks. The creep is 0 and the event is held; a window reaching back into
    the slip would read 0.3 mm / 0.3 s = 1 mm/s and call it not held (found tuning a fragile
    object with close steps).
    """
    t = np.arange(0.0, 1.6 + DT / 2, DT)
    v = np.where((t >= 1.0) & (t < 1.1), 0.01, 0.0)
    z = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * DT)])
    res = _result(t, slip_velocity_m_s=v, slip_distance_m=z, m_over_mu_kg=np.full_like(t, 0.05))
    steps = reflex_metrics(res, Schedule((0.0, 1.0, 1.3), (0.05, 0.07, 0.08)), G)["load_steps"]
    first = steps[0]
    assert first["slipped"] and first["arrested"]
    assert first["slip_arrest_time_s"] == pytest.approx(0.1, abs=1.5 * DT)
    assert first["creep_rate_m_s"] == 0.0 and first["held"] is True


def test_slip_that_never_stops_is_not_arrested():
    """A constant 10 mm/s slip: slipped, never arrested (arrest None, creep None), not held."""
    event = reflex_metrics(_slip_run(lambda s: 0.01 + 0.0 * s), MASS, G)["load_steps"][0]
    assert event["slipped"] and not event["arrested"]
    assert event["slip_arrest_time_s"] is None and event["creep_distance_m"] is None
    assert event["held"] is False
    assert event["creep_rate_m_s"] == pytest.approx(0.01, rel=1e-9)


def test_force_error_statistics_see_an_oscillation_the_mean_hides():
    """f_e = 2 + 0.1 sin(2 pi 10 t) about a 2 N target: the signed mean error is about 0 but the
    RMS is 0.1/sqrt(2)/2 = 3.54 % and the max abs 5 %; settling relative to the target (2 %
    band: 40 mN) and to the step (2 % of 2 N, the same here) never happens."""
    t = np.arange(0.0, 2.0 + DT / 2, DT)
    f = np.where(t >= 1.0, 2.0 + 0.1 * np.sin(2 * np.pi * 10.0 * (t - 1.0)), 0.0)
    res = _result(t, contact_force_n=f, in_contact=(t >= 1.0).astype(float))
    step = force_metrics(res, Schedule((0.0, 1.0), (0.0, 2.0)))["force_steps"][0]
    assert abs(step["steady_state_error_pct"]) < 0.1
    assert step["steady_state_error_rms_pct"] == pytest.approx(100 * 0.1 / np.sqrt(2) / 2, rel=1e-2)
    assert step["steady_state_error_max_abs_pct"] == pytest.approx(5.0, rel=1e-3)
    assert step["settling_time_2pct_s"] > 0.9  # outside the band until the last cycle


def test_min_contact_force_ignores_the_approach_and_sees_a_lost_contact():
    """The approach in free space (f = 0 before the grip) is not the minimum; a later loss of
    contact (f = 0 for 10 ms) is. Settling relative to the step differs from relative to the
    target for a 2 N -> 5 N step (band 60 mN vs 100 mN)."""
    t = np.arange(0.0, 3.0 + DT / 2, DT)
    target = np.where(t >= 2.0, 5.0, np.where(t >= 1.0, 2.0, 0.0))
    f = target.copy()
    f[(t >= 2.0) & (t < 2.05)] = 5.0 - 0.08  # inside 100 mN, outside 60 mN for 50 ms
    res = _result(t, contact_force_n=f, in_contact=(t >= 1.0).astype(float))
    force = Schedule((0.0, 1.0, 2.0), (0.0, 2.0, 5.0))
    m = force_metrics(res, force)
    assert m["min_contact_force_n"] == 2.0
    five = m["force_steps"][1]
    assert five["settling_time_2pct_s"] == 0.0
    assert five["settling_time_2pct_of_step_s"] == pytest.approx(0.05, abs=DT / 2)
    f[(t >= 2.5) & (t < 2.51)] = 0.0
    # The controller leaves its contact phase when it senses the loss, as it would: the loss
    # must still show (review finding: the phase mask hid every sample below the off-threshold).
    phase = (t >= 1.0).astype(float)
    phase[(t >= 2.5) & (t < 2.51)] = 0.0
    lost = force_metrics(_result(t, contact_force_n=f, in_contact=phase), force)
    assert lost["min_contact_force_n"] == 0.0

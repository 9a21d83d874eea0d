"""The degradation table's conditions and the grasp outcome it reports."""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.analysis.degradation import (
    KINDS,
    RATE_KEY,
    SEED_KEY,
    SUBSTEPS_KEY,
    degradation_conditions,
)
from bionic_reflex.analysis.metrics import (
    CRUSH_FACTOR,
    DROP_DISTANCE_M,
    HELD_SLIDE_M,
    grasp_outcome,
)
from bionic_reflex.model.schedule import Schedule
from bionic_reflex.scenario.presets import preset_overrides
from bionic_reflex.sim.result import COLUMNS, SimulationResult


def test_each_key_of_the_preset_is_in_exactly_one_row_of_its_own():
    """Every key of real-hand (but the rate, its integration step and the seed, shared) belongs
    to exactly one kind, so the rows "each alone" add up to the last row, which is the whole preset.

    Fails if a key added to the preset would be missing from the table's single-kind rows.
    """
    full = preset_overrides("real-hand")
    for key in full:
        if key in (RATE_KEY, SUBSTEPS_KEY, SEED_KEY):
            continue
        assert sum(belongs(key) for belongs in KINDS.values()) == 1, key
    rows = degradation_conditions()
    assert rows[0] == ("ideal (paper, 10 kHz)", {})
    assert rows[1][1] == {RATE_KEY: 1000.0, SUBSTEPS_KEY: 10}
    assert rows[-1][1] == full
    singles = rows[2:-1]
    assert len(singles) == len(KINDS)
    covered = set().union(*(set(o) for _, o in singles))
    assert covered == set(full)


def _result(force: float, m_hat: float, slid: float, v_end: float) -> SimulationResult:
    n = 5
    cols = {name: np.zeros(n) for name in COLUMNS}
    cols["contact_force_n"][:] = force
    cols["m_over_mu_estimate_kg"][:] = m_hat
    cols["slip_distance_m"] = np.linspace(0.0, slid, n)
    cols["slip_velocity_m_s"][-1] = v_end
    return SimulationResult(**cols)


@pytest.mark.parametrize(
    ("force", "m_hat", "slid", "v_end", "outcome"),
    [
        (0.8, 0.08, 0.01, 0.0, "held"),
        (0.8, 0.08, HELD_SLIDE_M * 0.99, 0.0, "held"),
        (0.8, 0.08, HELD_SLIDE_M * 1.01, 0.0, "slid"),
        (0.8, 0.08, DROP_DISTANCE_M * 0.99, 0.0, "slid"),
        (0.8, 0.08, DROP_DISTANCE_M * 1.01, 0.0, "dropped"),
        (CRUSH_FACTOR * 0.08 * 9.81 * 1.01, 0.08, 0.03, 0.0, "slid, crushed"),
        (0.8, 0.08, 0.01, 2e-3, "dropped"),
        (CRUSH_FACTOR * 0.08 * 9.81 * 1.01, 0.08, 0.01, 0.0, "crushed"),
        (0.8, CRUSH_FACTOR * 0.08 * 1.01, 0.01, 0.0, "crushed"),
        (0.8, 10.0, 1.0, 0.0, "dropped, crushed"),
    ],
)
def test_grasp_outcome_uses_the_stated_limits(force, m_hat, slid, v_end, outcome):
    """Held, slid (more than 20 mm in all), dropped (slid > 0.1 m or still slipping), crushed
    (force or m_hat g above 3 x the largest m g), each just beyond its limit."""
    mass = Schedule((0.0, 5.0), (0.05, 0.08))
    got = grasp_outcome(_result(force, m_hat, slid, v_end), mass, 9.81)
    assert got["outcome"] == outcome
    assert got["crush_limit_n"] == pytest.approx(CRUSH_FACTOR * 0.08 * 9.81)

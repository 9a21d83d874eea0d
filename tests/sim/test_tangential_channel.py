"""The tangential (shear) channel of the built-in loop against the friction law it models.

Oracle: Coulomb friction on a hanging object. While it sticks the fingertip carries
``mu m g`` (``m = m'/mu``); while it slips, the kinetic friction ``mu f_e``; on its support
(before the lift) the fingertip carries nothing. Written from the physics, not the program.
"""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import resolve

G = 9.81


@pytest.mark.parametrize("mu", [0.5, 1.3])
def test_shear_is_the_load_while_sticking_and_mu_f_while_slipping(mu):
    config = resolve(
        "slip-reflex",
        **{"simulation.duration_s": 5.3, "object.friction_coefficient": mu},
    )
    r = build(config).simulate()
    stick = (r.slip_velocity_m_s == 0.0) & (r.time_s < 4.99)
    slip = r.slip_velocity_m_s > 1e-4
    assert stick.sum() > 100 and slip.sum() > 10
    np.testing.assert_allclose(
        r.tangential_force_n[stick], mu * r.m_over_mu_kg[stick] * G, rtol=1e-12
    )
    np.testing.assert_allclose(
        r.tangential_force_n[slip], mu * r.contact_force_n[slip], rtol=1e-12
    )
    # Friction never exceeds its capacity, and the ideal sensor reads the true value.
    assert np.all(r.tangential_force_n <= mu * r.contact_force_n + 1e-12)
    assert np.array_equal(r.tangential_force_n_measured, r.tangential_force_n)


def test_shear_is_zero_on_the_support_and_the_load_after_the_lift():
    # A 10 % margin holds the object once it hangs.
    config = resolve(
        "grasp-and-lift", **{"simulation.duration_s": 1.5, "reflex.safety_margin": 0.1}
    )
    r = build(config).simulate()
    before = r.time_s < 1.0
    assert np.all(r.tangential_force_n[before] == 0.0)
    after = (r.time_s > 1.3) & (r.slip_velocity_m_s == 0.0)
    assert after.sum() > 50
    np.testing.assert_allclose(r.tangential_force_n[after], 0.05 * G, rtol=1e-12)


def test_a_fixed_object_pulls_on_nothing():
    r = build(resolve("force-tracking", **{"simulation.duration_s": 1.2})).simulate()
    assert np.all(r.tangential_force_n == 0.0)
    assert r.contact_force_n.max() > 1.0

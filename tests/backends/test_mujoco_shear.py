"""The tangential (shear) channel on MuJoCo: from the contact's own force (mj_contactForce).

Oracle: Coulomb friction on the hanging object, as for the built-in model
(tests/sim/test_tangential_channel.py): ``mu m g`` while it sticks, ``mu f_e`` while it slips.
"""

from __future__ import annotations

import numpy as np

from bionic_reflex.backends.mujoco import simulate_mujoco
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import resolve

G = 9.81


def test_mujoco_shear_follows_coulomb_friction_and_the_builtin_channel():
    mu = 0.8
    # Fig. 6's +40 % step at 0.5 s rather than 5 s: the grasp starts settled, at rest.
    overrides = {
        "simulation.duration_s": 0.8,
        "object.friction_coefficient": mu,
        "object.mass_over_mu_times_s": [0.0, 0.5, 10.0],
    }
    b = build(resolve("slip-reflex", **overrides))
    r = simulate_mujoco(b.plant, b.controller, b.options, sensors=b.sensors)
    stick = r.time_s < 0.49
    np.testing.assert_allclose(
        r.tangential_force_n[stick], mu * r.m_over_mu_kg[stick] * G, rtol=1e-3
    )
    slip = r.slip_velocity_m_s > 1e-3
    assert slip.sum() > 10
    np.testing.assert_allclose(
        r.tangential_force_n[slip], mu * r.contact_force_n[slip], rtol=1e-3
    )
    builtin = b.simulate()
    late = r.time_s > 0.7  # re-held after the +40 % step: both carry the new load
    np.testing.assert_allclose(
        r.tangential_force_n[late], builtin.tangential_force_n[late], rtol=1e-3
    )

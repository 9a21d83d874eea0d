"""The allocation-free reduced terms the simulation loop and the controllers use.

``reduced_terms_1dof`` is checked against the matrix model (``L^T D L``, its exact derivative, the
tip and ``J L``) for chains of 2 to 6 links, and its unrolled three-link path against the loop it
replaces, bit for bit.
"""

from __future__ import annotations

import hypothesis.strategies as st
import numpy as np
from hypothesis import given, settings

from bionic_reflex import CouplingConstraints, FingerParams, PlanarFinger
from bionic_reflex.model.finger_kernels import (
    _reduced_terms_3,
    _reduced_terms_chain,
    reduced_terms_1dof,
)

SETTINGS = settings(max_examples=60, deadline=None)


def _chain(seed: int, n: int):
    """A random n-link finger with a random one-dof linear coupling, and a random theta."""
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(0.005, 0.1, n)
    params = FingerParams(
        link_lengths_m=tuple(lengths),
        link_masses_kg=tuple(rng.uniform(5e-4, 0.05, n)),
        com_distances_m=tuple(rng.uniform(0.0, 1.0, n) * lengths),
        link_inertias_kg_m2=tuple(rng.uniform(1e-9, 5e-5, n)),
    )
    # Joints 1..n-1 follow joint 0: q_k = a_k q_0 + c_k.
    matrix = np.zeros((n - 1, n))
    matrix[:, 0] = rng.uniform(-1.5, 1.5, n - 1)
    matrix[np.arange(n - 1), np.arange(1, n)] = -1.0
    coupling = CouplingConstraints(
        matrix=matrix, offset_rad=rng.uniform(-0.5, 0.5, n - 1), independent=(0,)
    )
    reduced = coupling.reduce(PlanarFinger(params))
    arrays = (
        *params.arrays(),
        np.ascontiguousarray(coupling.basis[:, 0]),
        np.ascontiguousarray(coupling.particular),
    )
    return reduced, arrays, float(rng.uniform(-1.5, 1.5))


@SETTINGS
@given(st.integers(0, 2**32 - 1), st.integers(2, 6))
def test_reduced_terms_match_the_matrix_model(seed: int, n: int) -> None:
    """D' = L^T D L, dD'/dtheta = L^T (dD/dq L) L, the tip and J L, for 2 to 6 links.

    The oracle is the full model's mass matrix and its closed-form derivative, contracted with
    the coupling basis; the kernel never forms D. Fails if a link's share, the absolute rates
    w_i or the offsets enter wrongly, or if the three-link path differs from the rest.
    """
    reduced, arrays, theta = _chain(seed, n)
    dp, slope, tx, ty, jx, jy = reduced_terms_1dof(*arrays, theta)
    scale = float(reduced.inertia([theta])[0, 0])
    np.testing.assert_allclose(dp, reduced.inertia([theta])[0, 0], rtol=1e-12)
    np.testing.assert_allclose(
        slope, reduced.inertia_derivative([theta])[0, 0, 0], rtol=1e-10, atol=1e-12 * scale
    )
    np.testing.assert_allclose((tx, ty), reduced.fingertip_position([theta]), atol=1e-15)
    np.testing.assert_allclose((jx, jy), reduced.fingertip_jacobian([theta])[:, 0], atol=1e-14)


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_three_link_path_is_the_loop_bit_for_bit(seed: int) -> None:
    """The unrolled three-link path does the loop's arithmetic in the loop's order.

    Exact equality: the simulation's ideal runs must not change by a bit when a finger takes one
    path or the other. Fails on any reordered or regrouped operation.
    """
    _, arrays, theta = _chain(seed, 3)
    assert _reduced_terms_3(*arrays, theta) == _reduced_terms_chain(*arrays, theta)

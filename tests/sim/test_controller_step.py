"""simulate(..., controller_step=...): the same compiled loop with another controller step.

That the swapped loop reproduces the original run is shown in tests/export/test_export_c.py,
where the exported C step (double) gives the Python run exactly, and below with grip_step itself.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from bionic_reflex.control.grip import grip_step
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import resolve
from bionic_reflex.sim.result import COLUMNS
from bionic_reflex.sim.simulate import simulate

# One worker runs this module (pyproject: --dist loadgroup): both runs below use the loop compiled
# with grip_step swapped in (compiled once per process, uncached); queued first, among the
# slowest (tests/conftest.py).
pytestmark = [pytest.mark.xdist_group("controller_step"), pytest.mark.slow]


@njit
def _wrong(state, t):
    return 0.0, 0.0, 0.0


def test_controller_step_with_other_arguments_is_refused():
    """A replacement that does not take grip_step's arguments is refused, naming them."""
    built = build(resolve("step-response", **{"simulation.duration_s": 0.01}))
    with pytest.raises(ValueError, match="grip_step's arguments"):
        simulate(built.plant, built.controller, built.options, _wrong)


def _same(a, b) -> bool:
    return bool(np.array_equal(a, b, equal_nan=True))


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("slip-reflex", {"simulation.duration_s": 6.5}),
        (
            "slip-reflex",
            {"simulation.duration_s": 6.5, "impedance.law": "robust", "reflex.law": "robust"},
        ),
    ],
    ids=["paper-laws", "robust-laws"],
)
def test_loop_sharing_the_plant_terms_gives_the_run_bit_for_bit(name, overrides):
    """With the controller's model equal to the plant's and an exact angle reading, the loop hands
    the controller the terms its integrator computed at the same angle (grip_law) instead of
    letting it compute them (grip_step). That must not change a bit of any column, through the
    first load step (slip, arrest, adaptation). The reference is the loop compiled with
    grip_step itself passed as the controller step, which never shares.
    """
    built = build(resolve(name, **overrides))
    shared = simulate(built.plant, built.controller, built.options)
    own = simulate(built.plant, built.controller, built.options, controller_step=grip_step)
    assert np.nanmax(shared.slip_distance_m) > 1e-5  # the load step made it slip (40 um robust)
    for column in COLUMNS:
        assert _same(getattr(shared, column), getattr(own, column)), column


def _closure_step():
    @njit
    def step(*args):
        return 0.0, 0.0, 0.0

    return step


def test_the_swapped_loop_is_cached_on_disk_for_a_module_level_step():
    """A module-level step (a law's, the exported C one) gets a cache of its own, named after
    the step and keyed on the step's module (bionic_reflex/_numba_locator.py); a step made at
    run time (a closure) is compiled anew in each process."""
    from numba.core.caching import FunctionCache, NullCache

    from bionic_reflex._numba_locator import SourceTreeLocator
    from bionic_reflex.sim.simulate import _kernel_with, _step_source

    loop = _kernel_with(grip_step)
    assert isinstance(loop._cache, FunctionCache)
    assert loop.py_func.__qualname__ == (
        "simulate_kernel__with__bionic_reflex_control_grip_grip_step"
    )
    locator = loop._cache._impl.locator
    assert isinstance(locator, SourceTreeLocator)
    assert [p.name for p in locator._sources] == ["kernel.py", "grip.py"]
    assert _step_source(_closure_step()) is None
    assert isinstance(_kernel_with(_closure_step())._cache, NullCache)

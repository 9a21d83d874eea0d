"""The paper-figure checks notice bugs: each change, injected into what is built, is rejected.

A bug lives in code, not in the config: each change below is made to the plant or controller that
:func:`~bionic_reflex.scenario.build.build` returns, while the scenario's config still reads the
paper's values. The checks of :mod:`bionic_reflex.analysis.claims` are plain functions of the
result; the same function accepts the real run (``test_paper_figures.py``) and must reject every
mutant:

* slip-reflex at 1 kHz instead of 10 kHz (arrest 295 ms instead of 156 ms);
* the adaptive gain alpha divided by 10;
* the slip gain b divided by 2;
* the desired damping B times 0.7;
* the plant's finger 30 % heavier (link masses and inertias x 1.3) while the controller keeps the
  nominal model.

Each mutant is run on the shortest scenario whose figure the change affects (the 0.4 s step
response where it can; the 15 s slip run, 0.15 s of computing, for the reflex).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from bionic_reflex.analysis import claims
from bionic_reflex.control import BionicReflex, GripController
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.scenario.build import BuiltScenario, build
from bionic_reflex.scenario.registry import REGISTRY, resolve
from bionic_reflex.sim.result import SimulationResult
from bionic_reflex.sim.simulate import simulate


def _controller(
    built: BuiltScenario, period_s: float | None = None, **changes: float
) -> GripController:
    """The built controller with its period, reflex parameters or impedance gains changed."""
    c = built.controller
    period = c.control_period_s if period_s is None else period_s
    reflex_keys = {
        k: v for k, v in changes.items() if k in ("adaptive_gain_per_n2_s", "slip_gain_per_s")
    }
    gain_keys = {k: v for k, v in changes.items() if k not in reflex_keys}
    reflex = None
    if c.reflex is not None:
        reflex = BionicReflex(replace(c.reflex.params, **reflex_keys), period)
    impedance = c.impedance
    if gain_keys:
        impedance = replace(impedance, gains=replace(impedance.gains, **gain_keys))
    return GripController(impedance, c.setpoint_rad, c.desired_force_n, reflex, period)


def _heavier_plant(built: BuiltScenario, factor: float) -> GraspPlant:
    """The built plant with every link ``factor`` times heavier (masses and inertias)."""
    finger = built.plant.finger
    heavier = replace(
        finger,
        link_masses_kg=tuple(factor * m for m in finger.link_masses_kg),
        link_inertias_kg_m2=tuple(factor * i for i in finger.link_inertias_kg_m2),
    )
    return replace(built.plant, finger=heavier)


def _run(scenario: str, plant=None, controller=None) -> SimulationResult:
    built = build(REGISTRY[scenario])
    return simulate(plant or built.plant, controller or built.controller, built.options)


def _b(scenario: str) -> BuiltScenario:
    return build(REGISTRY[scenario])


# name -> (scenario, the claim that must reject it, the mutant run)
MUTANTS: dict[str, tuple[str, Callable, Callable[[], SimulationResult]]] = {
    "slip-reflex at 1 kHz": (
        "slip-reflex",
        claims.fig6_slip_arrest,
        lambda: _run("slip-reflex", controller=_controller(_b("slip-reflex"), period_s=1e-3)),
    ),
    "adaptive gain / 10": (
        "slip-reflex",
        claims.fig6_slip_arrest,
        lambda: _run(
            "slip-reflex",
            controller=_controller(_b("slip-reflex"), adaptive_gain_per_n2_s=320.0 / 10.0),
        ),
    ),
    "slip gain b / 2": (
        "slip-reflex",
        claims.fig6_slip_arrest,
        lambda: _run(
            "slip-reflex", controller=_controller(_b("slip-reflex"), slip_gain_per_s=20.0 / 2.0)
        ),
    ),
    "desired damping B x 0.7": (
        "step-response",
        claims.fig3_step_response,
        lambda: _run(
            "step-response",
            controller=_controller(_b("step-response"), desired_damping=190.0 * 0.7),
        ),
    ),
    "plant masses x 1.3, nominal controller": (
        "step-response",
        claims.fig3_step_response,
        lambda: _run("step-response", plant=_heavier_plant(_b("step-response"), 1.3)),
    ),
}


@functools.cache
def _mutant(name: str) -> SimulationResult:
    """The mutant's run, computed once per session."""
    return MUTANTS[name][2]()


@pytest.mark.parametrize("name", list(MUTANTS), ids=list(MUTANTS))
def test_paper_checks_reject_each_injected_change(name):
    """Each mutant, its config unchanged, fails the claim of the figure it affects.

    Fails if a check's bounds are so loose that the bug passes (the reason for this file: the
    earlier checks accepted all five).
    """
    scenario, claim, _ = MUTANTS[name]
    assert REGISTRY[scenario] == resolve(scenario)  # the config still reads the paper's values
    check = claim(_mutant(name))
    assert not check.passed, str(check)
    assert check.failures()


def test_reflex_mutants_are_also_rejected_by_the_slip_distance_bound():
    """Slip distance per event has a bound of its own: the 1 kHz, alpha/10 and b/2 mutants each
    slide more than the bound allows after the 5 s load step (35.5, 20.7 and 13.5 mm against
    7.35 mm).

    Fails if the slip distance bound is missing or too loose to notice a doubled slip.
    """
    for name in ("slip-reflex at 1 kHz", "adaptive gain / 10", "slip gain b / 2"):
        check = claims.fig6_slip_arrest(_mutant(name))
        failed = {b.quantity for b in check.failures()}
        assert "5s.slip_distance_to_arrest_m" in failed, str(check)


def test_the_plant_only_mutant_is_what_the_controller_model_section_describes():
    """The heavier plant with the nominal controller is also reachable from the config: the
    finger 30 % heavier and ``[controller_model]`` keeping the nominal masses and inertias. Both
    routes give bit-identical runs, and Figs. 4-5 reject it too.

    Fails if the config's controller model is not the one the controller uses, or if the plant
    and the controller still share their finger terms.
    """
    base = REGISTRY["force-tracking"]
    finger = base.finger
    config = resolve(
        "force-tracking",
        finger={
            "link_masses_kg": [1.3 * m for m in finger.link_masses_kg],
            "link_inertias_kg_m2": [1.3 * i for i in finger.link_inertias_kg_m2],
        },
        controller_model={
            "link_masses_kg": list(finger.link_masses_kg),
            "link_inertias_kg_m2": list(finger.link_inertias_kg_m2),
        },
    )
    built = build(config)
    from_config = simulate(built.plant, built.controller, built.options)
    injected = _run("force-tracking", plant=_heavier_plant(_b("force-tracking"), 1.3))
    np.testing.assert_array_equal(from_config.contact_force_n, injected.contact_force_n)
    assert not claims.fig4_5_force_tracking(from_config).passed

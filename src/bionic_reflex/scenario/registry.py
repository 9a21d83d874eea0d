"""The registry of named, complete scenarios.

Each registered scenario is data: a :class:`~bionic_reflex.scenario.config.ScenarioConfig`. The
paper's are exactly as Sec. IV states them; where the paper is silent the choice is documented in
the scenario's description and in the docs. ``grasp-and-lift`` is ours: the paper's reflex from the
open finger. :mod:`bionic_reflex.scenario.build` turns a config into plant and controller.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from bionic_reflex.scenario.config import (
    CommandSection,
    ConfigError,
    ContactSection,
    ObjectSection,
    ReflexSection,
    ScenarioConfig,
    SimulationSection,
)

_BASE = ScenarioConfig()

REGISTRY: dict[str, ScenarioConfig] = {
    "step-response": replace(
        _BASE,
        name="step-response",
        description=(
            "Fig. 3: free-space step of theta1 from 0 to 0.5 rad; B = 190, K = 9025, M = 1 "
            "(critically damped, omega_n = 95 rad/s), desired acceleration dropped; no object."
        ),
        contact=replace(ContactSection(), enabled=False),
        command=CommandSection(setpoint_times_s=(0.0,), setpoint_rad=(0.5,)),
        simulation=replace(SimulationSection(), duration_s=0.4),
    ),
    "force-tracking": replace(
        _BASE,
        name="force-tracking",
        description=(
            "Figs. 4-5: the finger closes from 0 rad onto a fixed object at theta1e = 0.5 rad "
            "(10 kN/m spring, unknown to the controller); desired force 0 N until 1 s, 2 N "
            "until 6 s, then 5 N."
        ),
        command=CommandSection(
            setpoint_times_s=(0.0,),
            setpoint_rad=(0.5,),
            force_times_s=(0.0, 1.0, 6.0),
            force_n=(0.0, 2.0, 5.0),
        ),
        simulation=replace(SimulationSection(), duration_s=10.0),
    ),
    "slip-reflex": replace(
        _BASE,
        name="slip-reflex",
        description=(
            "Figs. 6-7: from a settled grasp at the initial estimate (50 g, enough to hold), "
            "m/mu steps from 50 g to 70 g at 5 s and to 80 g at 10 s; reflex b = 20, alpha = 320, "
            "measured slip velocity."
        ),
        object=replace(ObjectSection(), can_slip=True),
        reflex=replace(ReflexSection(), enabled=True),
        command=CommandSection(setpoint_times_s=(0.0,), setpoint_rad=(0.5,)),
        simulation=replace(SimulationSection(), duration_s=15.0, settled_grasp=True),
    ),
    "grasp-and-lift": replace(
        _BASE,
        name="grasp-and-lift",
        description=(
            "Our scenario, the paper's reflex from the open finger: theta1 closes from 0 rad onto "
            "the object at theta1e = 0.5 rad under position control; the grasp command at 0.2 s "
            "makes the reflex demand the initial estimate's holding force (50 g); the object "
            "rests on a support until the lift at 1 s, then hangs on the grasp; m/mu steps from "
            "50 g to 70 g at 5 s and to 80 g at 10 s (b = 20, alpha = 320)."
        ),
        object=replace(ObjectSection(), can_slip=True, lift_time_s=1.0),
        reflex=replace(ReflexSection(), enabled=True, grasp_time_s=0.2),
        command=CommandSection(setpoint_times_s=(0.0,), setpoint_rad=(0.5,)),
        simulation=replace(SimulationSection(), duration_s=15.0),
    ),
}

PAPER_SCENARIOS: tuple[str, ...] = ("step-response", "force-tracking", "slip-reflex")

# The paper's law under the real-hand conditions preset (conditions/presets.py).
for _name in ("force-tracking", "slip-reflex"):
    _paper = REGISTRY[_name]
    REGISTRY[f"{_name}-real-hand"] = replace(
        _paper.with_conditions("real-hand"),
        name=f"{_name}-real-hand",
        description=(
            f"{_name} under the 'real-hand' conditions preset (1 kHz, noisy, delayed, quantised "
            "sensors, joint friction, a 50 Hz motor), with the paper's law unchanged."
        ),
    )

# A fragile object: a soft object (3 kN/m, unknown to the controller) that a
# contact force above 0.82 N crushes; the load steps need 0.69 and 0.78 N to hold.
REGISTRY["fragile-object"] = replace(
    REGISTRY["slip-reflex"],
    name="fragile-object",
    description=(
        "A fragile object: the slip-reflex load steps (50 -> 70 g at 3 s, -> 80 g at 6 s) on a "
        "soft object (3 kN/m, unknown to the controller) that a contact force above 0.82 N "
        "crushes (object.crush_limit_n); holding 80 g needs 0.78 N."
    ),
    contact=replace(REGISTRY["slip-reflex"].contact, stiffness_n_per_m=3_000.0),
    object=replace(
        REGISTRY["slip-reflex"].object, mass_over_mu_times_s=(0.0, 3.0, 6.0), crush_limit_n=0.82
    ),
    simulation=replace(REGISTRY["slip-reflex"].simulation, duration_s=9.0),
)
# The same with a ceiling on the demanded force below the crush limit (reflex.force_ceiling_n),
# which lets a fast reflex (b = 150) arrest the slip without crushing; values from a 30-trial
# `tune` (docs/guide/tuning.md).
REGISTRY["fragile-object-ceiling"] = replace(
    REGISTRY["fragile-object"].with_overrides(
        {
            "reflex.slip_gain_per_s": 150.0,
            "reflex.force_ceiling_n": 0.815,
            "reflex.ceiling_lead_s": 0.0005,
        }
    ),
    name="fragile-object-ceiling",
    description=(
        "fragile-object with b = 150 and the demanded force capped at 0.815 N, below the "
        "0.82 N crush limit, less 0.5 ms of the measured force rate (reflex.force_ceiling_n, "
        "reflex.ceiling_lead_s)."
    ),
)


# The robust laws under the same conditions, next to the paper's.
ROBUST_LAW = "robust"
for _name in ("force-tracking", "slip-reflex"):
    _real = REGISTRY[f"{_name}-real-hand"]
    # The law keys alone: the laws derive what they take from the sensors (control/tuning.py).
    _laws = {"impedance.law": ROBUST_LAW}
    if _real.reflex.enabled:
        _laws["reflex.law"] = ROBUST_LAW
    REGISTRY[f"{_name}-real-hand-{ROBUST_LAW}"] = replace(
        _real.with_overrides(_laws),
        name=f"{_name}-real-hand-{ROBUST_LAW}",
        description=(
            f"{_name} under the 'real-hand' conditions preset with the robust force loop"
            + (
                " and reflex (impedance.law = reflex.law = 'robust'"
                if _real.reflex.enabled
                else " (impedance.law = 'robust'"
            )
            + "; docs/robust-laws.md)."
        ),
    )


def get_scenario(name_or_config: str | ScenarioConfig) -> ScenarioConfig:
    """The registered scenario ``name`` (or ``config`` itself); ConfigError if unknown."""
    if isinstance(name_or_config, ScenarioConfig):
        return name_or_config
    if name_or_config not in REGISTRY:
        raise ConfigError(f"unknown scenario {name_or_config!r} (known: {', '.join(REGISTRY)})")
    return REGISTRY[name_or_config]


def resolve(name_or_config: str | ScenarioConfig, **overrides: Any) -> ScenarioConfig:
    """The scenario with overrides applied, e.g. ``contact={"stiffness_n_per_m": 3e3}``.

    Keys may also be dotted strings passed through a dict: ``**{"contact.stiffness_n_per_m": 3e3}``.
    """
    config = get_scenario(name_or_config)
    return config.with_overrides(overrides) if overrides else config


# The load-following reflex (reflex.law = "load", control/load_reflex.py) under real-hand, on the
# robust force loop: the slip-reflex steps (+40 %, +14 %), a doubling and a halving of the load.
# Its 40 % margin is derived from the law (control/tuning.py: LOAD_SAFETY_MARGIN).
_LOAD = {"reflex.law": "load"}
for _suffix, _steps in (("", None), ("-double", (0.05, 0.10)), ("-halve", (0.05, 0.025))):
    _load = REGISTRY["slip-reflex-real-hand-robust"].with_overrides(_LOAD)
    if _steps is not None:
        _load = _load.with_overrides(
            {
                "object.mass_over_mu_times_s": (0.0, 2.0),
                "object.mass_over_mu_kg": _steps,
                "simulation.duration_s": 4.0,
            }
        )
    REGISTRY[f"slip-reflex-real-hand-load{_suffix}"] = replace(
        _load,
        name=f"slip-reflex-real-hand-load{_suffix}",
        description=(
            "slip-reflex-real-hand-robust with the grip following the measured tangential load "
            "(reflex.law = 'load', 40 % margin)"
            + ("" if _steps is None else f"; m/mu steps from 50 g to {_steps[1] * 1e3:g} g at 2 s")
            + "."
        ),
    )

"""The registry of named, complete scenarios, and how a config becomes plant + controller.

Each registered scenario is data: a :class:`~bionic_reflex.config.ScenarioConfig`. The paper's
are exactly as Sec. IV states them; where the paper is silent the choice is documented in the
scenario's description and in the README.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from bionic_reflex.config import (
    CommandSection,
    ConfigError,
    ContactSection,
    ObjectSection,
    ReflexSection,
    ScenarioConfig,
    SimulationSection,
)
from bionic_reflex.constraints import CouplingConstraints
from bionic_reflex.contact import ContactFace, SpringContact
from bionic_reflex.controllers import (
    BionicReflex,
    ForceTrackingImpedance,
    GripController,
    ImpedanceGains,
    ReflexParams,
)
from bionic_reflex.finger import PlanarFinger
from bionic_reflex.friction import SlippingObject
from bionic_reflex.params import FingerParams
from bionic_reflex.plant import GraspPlant
from bionic_reflex.schedule import Schedule
from bionic_reflex.simulate import SimulationOptions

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
}

PAPER_SCENARIOS: tuple[str, ...] = ("step-response", "force-tracking", "slip-reflex")


def get_scenario(name_or_config: str | ScenarioConfig) -> ScenarioConfig:
    """The registered scenario ``name`` (or ``config`` itself); ConfigError if unknown."""
    if isinstance(name_or_config, ScenarioConfig):
        return name_or_config
    if name_or_config not in REGISTRY:
        raise ConfigError(f"unknown scenario {name_or_config!r} (known: {', '.join(REGISTRY)})")
    return REGISTRY[name_or_config]


@dataclass(frozen=True)
class BuiltScenario:
    """The objects a config describes, ready for :func:`bionic_reflex.simulate.simulate`."""

    config: ScenarioConfig
    plant: GraspPlant
    controller: GripController
    options: SimulationOptions


def _section_error(section: str, exc: Exception) -> ConfigError:
    return ConfigError(f"{section}.{exc}")


def build(config: ScenarioConfig) -> BuiltScenario:
    """Turn a config into plant, controller and options; ConfigError names the bad key."""
    c = config
    try:
        finger = FingerParams(
            link_lengths_m=c.finger.link_lengths_m,
            link_masses_kg=c.finger.link_masses_kg,
            com_distances_m=c.finger.com_distances_m,
            link_inertias_kg_m2=c.finger.link_inertias_kg_m2,
        )
    except ValueError as exc:
        raise _section_error("finger", exc) from None
    try:
        constraints = CouplingConstraints(
            matrix=[list(row) for row in c.coupling.matrix],
            offset_rad=list(c.coupling.offset_rad),
            independent=(c.coupling.independent_joint,),
        )
    except ValueError as exc:
        raise _section_error("coupling", exc) from None
    if constraints.n_joints != finger.n_links:
        raise ConfigError(
            f"coupling.matrix has {constraints.n_joints} columns but finger has "
            f"{finger.n_links} links"
        )
    reduced = PlanarFinger(finger).reduce(constraints)
    try:
        face = ContactFace.at_angle(reduced, c.contact.object_angle_rad)
        spring = SpringContact(c.contact.stiffness_n_per_m, c.contact.damping_n_s_per_m)
    except ValueError as exc:
        raise _section_error("contact", exc) from None
    try:
        schedule = Schedule(
            c.object.mass_over_mu_times_s, c.object.mass_over_mu_kg, "mass_over_mu_kg"
        )
        grasped = SlippingObject(schedule, c.object.gravity_m_s2, c.object.can_slip)
    except ValueError as exc:
        raise _section_error("object", exc) from None
    try:
        plant = GraspPlant(
            finger=finger,
            constraints=constraints,
            actuation_vector=c.actuation.actuation_vector,
            torque_limit_n_m=c.actuation.torque_limit_n_m,
            face=face if c.contact.enabled else None,
            contact=spring,
            grasped=grasped,
        )
    except ValueError as exc:
        raise _section_error("actuation", exc) from None
    try:
        gains = ImpedanceGains(
            desired_inertia=c.impedance.desired_inertia,
            desired_damping=c.impedance.desired_damping,
            desired_stiffness=c.impedance.desired_stiffness,
            gain_units=c.impedance.gain_units,  # type: ignore[arg-type]
            contact_on_force_n=c.impedance.contact_on_force_n,
            contact_off_force_n=c.impedance.contact_off_force_n,
        )
    except ValueError as exc:
        raise _section_error("impedance", exc) from None
    sim = c.simulation
    for key in ("control_rate_hz", "record_rate_hz", "duration_s"):
        value = getattr(sim, key)
        if not value > 0.0 or value == float("inf"):
            raise ConfigError(f"simulation.{key} must be a finite number > 0, got {value!r}")
    if sim.integration_substeps < 1:
        raise ConfigError(
            f"simulation.integration_substeps must be >= 1, got {sim.integration_substeps!r}"
        )
    if sim.record_rate_hz > sim.control_rate_hz:
        raise ConfigError(
            f"simulation.record_rate_hz ({sim.record_rate_hz!r}) must not exceed "
            f"control_rate_hz ({sim.control_rate_hz!r})"
        )
    period = 1.0 / sim.control_rate_hz
    reflex = None
    if c.reflex.enabled:
        try:
            reflex = BionicReflex(
                ReflexParams(
                    adaptive_gain=c.reflex.adaptive_gain_per_n2_s,
                    slip_gain_per_s=c.reflex.slip_gain_per_s,
                    initial_estimate_kg=c.reflex.initial_estimate_kg,
                    estimate_min_kg=c.reflex.estimate_min_kg,
                    estimate_max_kg=c.reflex.estimate_max_kg,
                    slip_threshold_m_s=c.reflex.slip_threshold_m_s,
                    derivative_filter_time_s=c.reflex.derivative_filter_time_s,
                    safety_margin=c.reflex.safety_margin,
                    gravity_m_s2=c.object.gravity_m_s2,
                ),
                period,
            )
        except ValueError as exc:
            raise _section_error("reflex", exc) from None
    try:
        setpoint = Schedule(c.command.setpoint_times_s, c.command.setpoint_rad, "setpoint_rad")
        force = Schedule(c.command.force_times_s, c.command.force_n, "force_n")
    except ValueError as exc:
        raise _section_error("command", exc) from None
    for t, v in zip(force.times_s, force.values, strict=True):
        if v < 0.0:
            raise ConfigError(
                f"command.force_n must be >= 0 (a finger cannot pull), got {v!r} at {t} s"
            )
    try:
        impedance = ForceTrackingImpedance(
            reduced=reduced,
            face=face,
            object_angle_rad=c.contact.object_angle_rad,
            gains=gains,
            actuation_vector=plant.actuation_vector,
            torque_limit_n_m=c.actuation.torque_limit_n_m,
        )
    except ValueError as exc:
        raise _section_error("actuation", exc) from None
    controller = GripController(impedance, setpoint, force, reflex, period)
    initial_angle = sim.initial_angle_rad
    initial_in_contact = False
    if sim.settled_grasp:
        if plant.face is None:
            raise ConfigError("simulation.settled_grasp = true needs contact.enabled = true")
        f0 = (
            c.reflex.initial_estimate_kg * c.object.gravity_m_s2
            if reflex is not None
            else float(force(0.0))
        )
        initial_angle = plant.angle_for_force(f0, c.contact.object_angle_rad)
        initial_in_contact = True
    try:
        options = SimulationOptions(
            duration_s=sim.duration_s,
            integration_substeps=sim.integration_substeps,
            record_period_s=1.0 / sim.record_rate_hz,
            initial_angle_rad=initial_angle,
            initial_in_contact=initial_in_contact,
        )
    except ValueError as exc:
        raise _section_error("simulation", exc) from None
    return BuiltScenario(config=c, plant=plant, controller=controller, options=options)


def resolve(name_or_config: str | ScenarioConfig, **overrides: Any) -> ScenarioConfig:
    """The scenario with overrides applied, e.g. ``contact={"stiffness_n_per_m": 3e3}``.

    Keys may also be dotted strings passed through a dict: ``**{"contact.stiffness_n_per_m": 3e3}``.
    """
    config = get_scenario(name_or_config)
    return config.with_overrides(overrides) if overrides else config

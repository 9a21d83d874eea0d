"""How a config becomes plant, controller, sensors and options.

The controller is built on its own model of the finger (``[controller_model]``), by default the
plant's. Every check that needs more than one key (rates, reach, the settled grasp) is made here,
before anything runs, with a :class:`~bionic_reflex.scenario.config.ConfigError` naming the key.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, TypeVar, cast

import numpy as np
import numpy.typing as npt

from bionic_reflex.conditions.sensors import CHANNELS, SensorChannel, SensorModel
from bionic_reflex.control import (
    BionicReflex,
    ForceTrackingImpedance,
    GripController,
    ImpedanceGains,
    MeasurementLimits,
    ReflexParams,
)
from bionic_reflex.control.load_reflex import (
    ALL_REFLEX_LAWS,
    LoadReflex,
    LoadReflexParams,
    load_sensing,
)
from bionic_reflex.control.robust_force import (
    IMPEDANCE_LAWS,
    RobustForceControl,
    RobustForceGains,
)
from bionic_reflex.control.robust_reflex import RobustReflex, RobustReflexParams
from bionic_reflex.model.constraints import CouplingConstraints, ReducedFinger
from bionic_reflex.model.contact import ContactFace, SpringContact
from bionic_reflex.model.finger import PlanarFinger
from bionic_reflex.model.friction import SlippingObject
from bionic_reflex.model.joint_friction import JointFriction
from bionic_reflex.model.params import FingerParams
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.model.schedule import Schedule
from bionic_reflex.scenario.checks import check_name, check_rates, check_reach
from bionic_reflex.scenario.config import (
    SECTIONS,
    ConfigError,
    CouplingSection,
    ScenarioConfig,
    check_ranges,
)
from bionic_reflex.scenario.derive import derived_values, resolved
from bionic_reflex.scenario.sections import JOINT_FRICTION_KEYS
from bionic_reflex.sim.result import SimulationResult
from bionic_reflex.sim.simulate import SimulationOptions, simulate

if TYPE_CHECKING:
    from _typeshed import DataclassInstance


@dataclass(frozen=True)
class BuiltScenario:
    """The objects a config describes, ready for :func:`bionic_reflex.sim.simulate.simulate`.

    ``sensors`` is what the controller measures: pass it on
    (``simulate(b.plant, b.controller, b.options, sensors=b.sensors)``, or :meth:`simulate`), or
    the run has ideal sensors whatever the config says.
    """

    config: ScenarioConfig
    plant: GraspPlant
    controller: GripController
    options: SimulationOptions
    sensors: SensorModel = field(default_factory=SensorModel)

    def simulate(self) -> SimulationResult:
        """Run the scenario on the built-in model, with its sensors."""
        return simulate(self.plant, self.controller, self.options, sensors=self.sensors)


@contextmanager
def _section(name: str) -> Iterator[None]:
    """Report a ValueError raised while building section ``name`` as a ConfigError on its key."""
    try:
        yield
    except ConfigError:
        raise
    except ValueError as exc:
        message = str(exc)
        # Messages that already name their section (e.g. "coupling matrix has ...") keep it.
        if message.split(" ", 1)[0].split(".", 1)[0] in SECTIONS:
            raise ConfigError(message) from None
        raise ConfigError(f"{name}.{message}") from None


T = TypeVar("T", bound="DataclassInstance")


def _params(cls: type[T], section: DataclassInstance, **extra: Any) -> T:
    """``cls`` (a parameter dataclass) from the config section's fields of the same names.

    The config sections name their keys as the parameter classes name their fields, so one
    mapping serves every section; ``extra`` gives what the section does not hold.
    """
    names = {f.name for f in fields(section)}
    kwargs = {f.name: getattr(section, f.name) for f in fields(cls) if f.name in names}
    return cls(**kwargs, **extra)


@functools.lru_cache(maxsize=64)
def _coupling(section: CouplingSection) -> CouplingConstraints:
    """The coupling a section describes (cached: a sweep builds the same one for every run).

    It is immutable, so the plants of many runs can share it.
    """
    return CouplingConstraints(
        matrix=_unconverted([list(row) for row in section.matrix]),
        offset_rad=_unconverted(list(section.offset_rad)),
        independent=(section.independent_joint,),
    )


def _unconverted(value: object) -> npt.NDArray[np.float64]:
    """``value`` as given to an array field of :class:`CouplingConstraints`.

    The class converts and checks its array_like input itself (its fields are typed as what
    they hold); converting here would replace its message on a ragged matrix by numpy's.
    """
    return cast("npt.NDArray[np.float64]", value)


def build(config: ScenarioConfig) -> BuiltScenario:
    """Turn a config into plant, controller and options; ConfigError names the bad key.

    The built scenario's ``config`` is the resolved one: each ``"derive"`` key holds the number
    its rule gave (:mod:`bionic_reflex.scenario.derive`), what the run used.
    """
    check_name(config.name)
    check_ranges(config)
    # The "derive" keys take their rules' numbers for this run; those are checked in turn, and
    # an error on one says what it was derived from.
    derived = derived_values(config)
    try:
        return _build(resolved(config))
    except ConfigError as exc:
        message = str(exc)
        for key, d in derived.items():
            if message.startswith(key):
                raise ConfigError(f"{message} (derived from {', '.join(d.inputs)})") from None
        raise


def _build(c: ScenarioConfig) -> BuiltScenario:
    """:func:`build` of a config whose ``"derive"`` keys are resolved."""
    check_ranges(c)
    sim = c.simulation
    period = check_rates(sim)
    with _section("finger"):
        finger = _params(FingerParams, c.finger)
    with _section("coupling"):
        try:
            constraints = _coupling(c.coupling)
        except ValueError as exc:
            raise ValueError(str(exc).replace("independent ", "independent_joint ", 1)) from None
    if constraints.n_joints != finger.n_links:
        raise ConfigError(
            f"coupling.matrix has {constraints.n_joints} columns but finger has "
            f"{finger.n_links} links"
        )
    reduced = constraints.reduce(PlanarFinger(finger))
    check_reach(c, constraints)
    with _section("contact"):
        face = ContactFace.at_angle(reduced, c.contact.object_angle_rad)
        spring = _params(SpringContact, c.contact)
    with _section("object"):
        schedule = Schedule(
            c.object.mass_over_mu_times_s, c.object.mass_over_mu_kg, "mass_over_mu_kg"
        )
        grasped = SlippingObject(
            schedule, c.object.gravity_m_s2, c.object.can_slip, c.object.lift_time_s,
            c.object.friction_coefficient, c.object.lift_duration_s,
        )  # fmt: skip
    act = c.actuation
    with _section("actuation"):
        try:
            joint_friction = JointFriction(
                coulomb_n_m=act.joint_coulomb_friction_n_m,
                static_n_m=act.joint_static_friction_n_m,
                viscous_n_m_s_per_rad=act.joint_viscous_friction_n_m_s_per_rad,
            )
            joint_friction.per_joint(finger.n_links)  # one entry per joint
        except ValueError as exc:
            raise ValueError(rename_keys(str(exc), JOINT_FRICTION_KEYS)) from None
        plant = GraspPlant(
            finger=finger,
            constraints=constraints,
            actuation_vector=c.actuation.actuation_vector,
            torque_limit_n_m=c.actuation.torque_limit_n_m,
            face=face if c.contact.enabled else None,
            contact=spring,
            grasped=grasped,
            joint_friction=joint_friction,
            motor_bandwidth_hz=act.motor_bandwidth_hz,
        )
    with _section("impedance"):
        gains = _params(ImpedanceGains, c.impedance)
    # The reflex's keys are checked even when it is off, so a bad value never passes silently.
    with _section("reflex"):
        params = _params(ReflexParams, c.reflex, gravity_m_s2=c.object.gravity_m_s2)
    if c.reflex.law not in ALL_REFLEX_LAWS:
        raise ConfigError(
            f"reflex.law must be one of {', '.join(ALL_REFLEX_LAWS)}, got {c.reflex.law!r}"
        )
    with _section("reflex"):
        robust = _params(RobustReflexParams, c.reflex)
        robust.alignment_periods(period)
        load = _params(LoadReflexParams, c.reflex)
    reflex: BionicReflex | RobustReflex | LoadReflex | None = None
    if c.reflex.enabled:
        with _section("reflex"):
            if c.reflex.law == "load":
                s = sensor_model(c)
                sensing = load_sensing(s.tangential_force, s.contact_force, s.slip_velocity, period)
                reflex = LoadReflex(params, load, sensing, period, gains.contact_on_force_n)
            elif c.reflex.law == "robust":
                reflex = RobustReflex(params, robust, period)
            else:
                reflex = BionicReflex(params, period)
    with _section("command"):
        setpoint = Schedule(c.command.setpoint_times_s, c.command.setpoint_rad, "setpoint_rad")
        force = Schedule(c.command.force_times_s, c.command.force_n, "force_n")
    for t, v in zip(force.times_s, force.values, strict=True):
        if v < 0.0:
            raise ConfigError(
                f"command.force_n must be >= 0 (a finger cannot pull), got {v!r} at {t} s"
            )
    model_reduced, model_face, model_angle = _controller_model(
        c, finger, constraints, reduced, face
    )
    with _section("actuation"):
        impedance = ForceTrackingImpedance(
            reduced=model_reduced,
            face=model_face,
            object_angle_rad=model_angle,
            gains=gains,
            actuation_vector=plant.actuation_vector,
            torque_limit_n_m=c.actuation.torque_limit_n_m,
        )
    with _section("sensor_limits"):
        limits = _params(MeasurementLimits, c.sensor_limits)
    if c.impedance.law not in IMPEDANCE_LAWS:
        raise ConfigError(
            f"impedance.law must be one of {', '.join(IMPEDANCE_LAWS)}, got {c.impedance.law!r}"
        )
    with _section("impedance"):
        robust_gains = _params(RobustForceGains, c.impedance)
    force_law: ForceTrackingImpedance | RobustForceControl = impedance
    if c.impedance.law == "robust":
        force_law = RobustForceControl(impedance, robust_gains, period)
    controller = GripController(force_law, setpoint, force, reflex, period, limits)
    initial_angle, initial_in_contact = _initial_grasp(c, plant, controller)
    with _section("simulation"):
        options = SimulationOptions(
            duration_s=sim.duration_s,
            integration_substeps=int(sim.integration_substeps),
            record_period_s=1.0 / sim.record_rate_hz,
            initial_angle_rad=initial_angle,
            initial_in_contact=initial_in_contact,
        )
    with _section("sensors"):
        sensors = sensor_model(c)
        sensors.check(period, sim.duration_s)
    return BuiltScenario(
        config=c, plant=plant, controller=controller, options=options, sensors=sensors
    )


def sensor_model(config: ScenarioConfig) -> SensorModel:
    """The :class:`SensorModel` of a config's ``[sensors]`` section (keys named per channel)."""
    section = config.sensors
    channels = []
    for name, unit in CHANNELS:
        keys = SensorChannel().config_keys(name, unit)
        channels.append(SensorChannel(**{f: getattr(section, k) for f, k in keys.items()}))
    return SensorModel.from_channels(channels, seed=section.seed)


def rename_keys(message: str, names: dict[str, str]) -> str:
    """``message`` with the parameter names replaced by their config keys."""
    for old, new in names.items():
        message = re.sub(rf"\b{old}\b", new, message)
    return message


def _controller_model(
    c: ScenarioConfig,
    finger: FingerParams,
    constraints: CouplingConstraints,
    reduced: ReducedFinger,
    face: ContactFace,
) -> tuple[ReducedFinger, ContactFace, float]:
    """The controller's reduced finger, object face and object angle (``[controller_model]``).

    By default (every list empty, no angle offset) they are the plant's objects themselves, so a
    default run is bit-identical to one where plant and controller share one model.
    """
    m = c.controller_model
    if m.is_plant:
        return reduced, face, c.contact.object_angle_rad
    with _section("controller_model"):
        model_finger = FingerParams(
            link_lengths_m=m.link_lengths_m or finger.link_lengths_m,
            link_masses_kg=m.link_masses_kg or finger.link_masses_kg,
            com_distances_m=m.com_distances_m or finger.com_distances_m,
            link_inertias_kg_m2=m.link_inertias_kg_m2 or finger.link_inertias_kg_m2,
        )
    if model_finger.n_links != finger.n_links:
        raise ConfigError(
            f"controller_model.link_lengths_m has {model_finger.n_links} entries but finger has "
            f"{finger.n_links} links"
        )
    with _section("controller_model"):
        try:
            model_constraints = CouplingConstraints(
                matrix=_unconverted([list(r) for r in (m.coupling_matrix or c.coupling.matrix)]),
                offset_rad=_unconverted(list(m.coupling_offset_rad or c.coupling.offset_rad)),
                independent=(c.coupling.independent_joint,),
            )
        except ValueError as exc:
            message = str(exc)
            for name in ("matrix", "offset_rad"):
                if message.startswith(name):
                    message = "coupling_" + message
            raise ValueError(message) from None
    if model_constraints.n_joints != finger.n_links:
        raise ConfigError(
            f"controller_model.coupling_matrix has {model_constraints.n_joints} columns but "
            f"finger has {finger.n_links} links"
        )
    if model_constraints.n_independent != 1:
        raise ConfigError(
            "controller_model.coupling_matrix must leave exactly one independent joint, got "
            f"{model_constraints.n_independent}"
        )
    model_reduced = model_constraints.reduce(PlanarFinger(model_finger))
    angle = c.contact.object_angle_rad + m.object_angle_offset_rad
    with _section("controller_model"):
        if not math.isfinite(m.object_angle_offset_rad):
            raise ValueError(
                f"object_angle_offset_rad must be finite, got {m.object_angle_offset_rad!r}"
            )
        model_face = ContactFace.at_angle(model_reduced, angle)
    return model_reduced, model_face, angle


def _initial_grasp(
    c: ScenarioConfig, plant: GraspPlant, controller: GripController
) -> tuple[float, bool]:
    """Initial theta1 (rad) and phase: a settled grasp presses with the initial desired force."""
    if not c.simulation.settled_grasp:
        return c.simulation.initial_angle_rad, False
    if plant.face is None:
        raise ConfigError("simulation.settled_grasp = true needs contact.enabled = true")
    if controller.reflex is not None:
        p = controller.reflex.params
        f0 = (1.0 + p.safety_margin) * p.initial_estimate_kg * p.gravity_m_s2
    else:
        f0 = float(controller.desired_force_n(0.0))
    try:
        return plant.angle_for_force(f0, c.contact.object_angle_rad), True
    except ValueError:
        raise ConfigError(
            f"simulation.settled_grasp: no finger angle presses with the initial force "
            f"{f0:.4g} N against contact.stiffness_n_per_m = {c.contact.stiffness_n_per_m!r}"
        ) from None



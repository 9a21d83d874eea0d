"""How a pinch config becomes plant, controller and options; the registered pinch scenarios.

Every check that needs more than one key is made here, before anything runs, with a
:class:`~bionic_reflex.scenario.fields.ConfigError` naming the key: a coupling of the wrong
shape, an object that does not fit between the open fingers, a finger that cannot close on it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from bionic_reflex.conditions.sensors import SensorModel
from bionic_reflex.control.grasp import GraspBalance, PinchController
from bionic_reflex.control.grip import GripController
from bionic_reflex.control.impedance import ForceTrackingImpedance
from bionic_reflex.model.constraints import CouplingConstraints
from bionic_reflex.model.contact import ContactFace
from bionic_reflex.model.finger import PlanarFinger
from bionic_reflex.model.joint_friction import JointFriction
from bionic_reflex.model.params import FingerParams
from bionic_reflex.model.pinch_geometry import contact_angle, mount, pad_clearance_m
from bionic_reflex.model.pinch_plant import (
    PinchContact,
    PinchFinger,
    PinchObject,
    PinchPlant,
    PinchSupport,
)
from bionic_reflex.model.pinch_shapes import SHAPES, Shape, make_shape
from bionic_reflex.model.schedule import Schedule
from bionic_reflex.scenario.build import rename_keys, sensor_model
from bionic_reflex.scenario.fields import ConfigError
from bionic_reflex.scenario.pinch_config import PINCH_CONDITIONS, PinchConfig
from bionic_reflex.scenario.pinch_laws import (
    finger_force_law,
    finger_gains,
    finger_reflex,
    real_hand_variants,
    robust_variants,
    section_params,
)
from bionic_reflex.scenario.pinch_sections import (
    PinchFingerSection,
    PinchImpedanceSection,
    PinchObjectSection,
    PinchReflexSection,
    PinchSimulationSection,
)
from bionic_reflex.scenario.registry import REGISTRY
from bionic_reflex.scenario.sections import JOINT_FRICTION_KEYS
from bionic_reflex.sim.pinch_simulate import PinchOptions, PinchResult, simulate_pinch


@dataclass(frozen=True)
class BuiltPinch:
    """A built pinch scenario: plant, controller, options and the contact angles (rad)."""

    config: PinchConfig
    plant: PinchPlant
    controller: PinchController
    options: PinchOptions
    contact_angles_rad: tuple[float, float]
    sensors: tuple[SensorModel, SensorModel] | None = None

    def simulate(self) -> PinchResult:
        """Run it on the built-in backend."""
        return simulate_pinch(self.plant, self.controller, self.options, self.sensors)


def _sensors(conditions: str, seed: int = 0) -> tuple[SensorModel, SensorModel] | None:
    """Each finger's sensors under ``conditions``: the preset's.

    The finger's noise from ``seed``, the thumb's from ``seed + 1``.
    """
    if conditions not in PINCH_CONDITIONS:
        raise ConfigError(
            f"--conditions {conditions}: the pinch runs under {' or '.join(PINCH_CONDITIONS)}"
        )
    if conditions == "ideal":
        return None
    finger = replace(sensor_model(REGISTRY["slip-reflex"].with_conditions(conditions)), seed=seed)
    return finger, replace(finger, seed=seed + 1)


def _shape(section: PinchObjectSection) -> Shape:
    """The registered shape ``section.shape`` with its size keys (the registry fixes some)."""
    sizes = {key: getattr(section, key) for key in SHAPES[section.shape].size_keys()}
    try:
        return make_shape(section.shape, sizes)
    except ValueError as exc:
        raise ConfigError(f"object.{exc}") from None


def _chain(name: str, s: PinchFingerSection) -> tuple[FingerParams, CouplingConstraints]:
    try:
        params = FingerParams(s.link_lengths_m, s.link_masses_kg)
    except ValueError as exc:
        raise ConfigError(f"{name}.{exc}") from None
    rows = {len(row) for row in s.coupling_matrix}
    if rows != {params.n_links}:
        raise ConfigError(
            f"{name}.coupling_matrix must have {params.n_links} columns (one per joint) in "
            f"every row, got rows of {sorted(rows)}"
        )
    try:
        coupling = CouplingConstraints(np.array(s.coupling_matrix, dtype=float))
    except ValueError as exc:
        raise ConfigError(f"{name}.coupling_{exc}") from None
    return params, coupling


def _controller_coupling(coupling: CouplingConstraints) -> CouplingConstraints:
    """The coupling with the passive coordinates held at 0: the controller's 1-dof model."""
    independent = tuple(coupling.independent or ())
    extra = [np.eye(coupling.n_joints)[i] for i in independent[1:]]
    if not extra:
        return coupling
    return CouplingConstraints(np.vstack([coupling.matrix, *extra]), independent=(independent[0],))


def _joint_friction(name: str, s: PinchFingerSection, n_joints: int) -> JointFriction:
    """The finger's joint friction; :class:`ConfigError` names the key."""
    try:
        friction = JointFriction(
            coulomb_n_m=s.joint_coulomb_friction_n_m,
            static_n_m=s.joint_static_friction_n_m,
            viscous_n_m_s_per_rad=s.joint_viscous_friction_n_m_s_per_rad,
        )
        friction.per_joint(n_joints)  # one entry per joint
    except ValueError as exc:
        raise ConfigError(f"{name}.{rename_keys(str(exc), JOINT_FRICTION_KEYS)}") from None
    return friction


def build_pinch(config: PinchConfig) -> BuiltPinch:
    """Build a pinch config; :class:`ConfigError` names the offending key."""
    config.check()
    shape = _shape(config.object)
    half_width, half_height = shape.half_extents_m()
    aperture = config.simulation.aperture_m or 2.0 * half_width
    fingers = []
    for which, name in enumerate(("finger", "thumb")):
        s: PinchFingerSection = getattr(config, name)
        params, coupling = _chain(name, s)
        if len(s.actuation_vector) != params.n_links:
            raise ConfigError(
                f"{name}.actuation_vector must have {params.n_links} entries, got "
                f"{len(s.actuation_vector)}"
            )
        friction = _joint_friction(name, s, params.n_links)
        if not friction.is_frictionless and coupling.n_independent != 1:
            raise ConfigError(
                f"{name}.joint_coulomb_friction_n_m: joint friction needs a coupling with one "
                f"independent joint, got {coupling.n_independent}"
            )
        side = -1.0 if which == 0 else 1.0
        try:
            target = (side * (0.5 * aperture + s.pad_radius_m), s.grasp_height_m)
            bx, by, beta = mount(
                params, coupling, s.design_angle_rad, target, (-side, 0.0), which == 1
            )
            fingers.append(
                PinchFinger(
                    params,
                    coupling,
                    s.actuation_vector,
                    base_x_m=bx,
                    base_y_m=by,
                    base_angle_rad=beta,
                    mirrored=which == 1,
                    pad_radius_m=s.pad_radius_m,
                    passive_stiffness_n_m_per_rad=s.passive_stiffness_n_m_per_rad,
                    passive_damping_n_m_s_per_rad=s.passive_damping_n_m_s_per_rad,
                    torque_limit_n_m=s.torque_limit_n_m,
                    joint_friction=friction,
                    motor_bandwidth_hz=s.motor_bandwidth_hz,
                )
            )
        except ValueError as exc:
            raise ConfigError(f"{name}.{exc}") from None
    try:
        mass = Schedule(config.object.mass_times_s, config.object.mass_kg, "object.mass_kg")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    support = section_params(PinchSupport, config.support, "support", height_m=-half_height)
    contact = section_params(PinchContact, config.contact, "contact")
    sag = mass.values[0] * 9.81 / support.stiffness_n_per_m
    grasped = PinchObject(shape, mass, y_m=-sag)
    plant = PinchPlant(fingers[0], fingers[1], grasped, contact, support)
    angles = []
    size_key = "object." + SHAPES[config.object.shape].size_keys()[0]
    for which, name in enumerate(("finger", "thumb")):
        start = getattr(config, name).initial_angle_rad
        if pad_clearance_m(plant, which, start) <= 0.0:
            raise ConfigError(
                f"{size_key}: the object does not fit between the open fingers ({name} "
                f"overlaps it at {name}.initial_angle_rad = {start!r} rad)"
            )
        angle = contact_angle(plant, which, start)
        limit = getattr(config, name).max_angle_rad
        if angle is None or angle > limit:
            where = "nowhere" if angle is None else f"only at {angle:.4g} rad"
            raise ConfigError(
                f"{name}.max_angle_rad: the {name} cannot close on the object (it would touch "
                f"it {where}, beyond its joint limit {limit!r} rad)"
            )
        angles.append(angle)
    period = config.simulation.control_period_s
    sensors = _sensors(config.conditions, config.simulation.sensor_seed)
    grips = []
    reflexes = []
    for which, name in enumerate(("finger", "thumb")):
        pf = fingers[which]
        own = sensors[which] if sensors is not None else SensorModel()
        reduced = _controller_coupling(pf.coupling).reduce(PlanarFinger(pf.finger))
        face = ContactFace.at_angle(reduced, angles[which])
        gains = finger_gains(config, name, own)
        impedance = ForceTrackingImpedance(reduced, face, angles[which], gains, pf.actuation_vector)
        grips.append(
            GripController(
                finger_force_law(config, name, impedance, period),
                Schedule((0.0,), (angles[which],)),
                Schedule((0.0,), (0.0,)),
                None,
                period,
            )
        )
        reflexes.append(finger_reflex(config, name, own, period, gains.contact_on_force_n))
    balance = section_params(GraspBalance, config.grasp, "grasp")
    controller = PinchController(grips[0], grips[1], reflexes[0], reflexes[1], balance)
    sim: PinchSimulationSection = config.simulation
    options = PinchOptions(
        sim.duration_s, sim.integration_substeps, sim.record_period_s,
        config.finger.initial_angle_rad, config.thumb.initial_angle_rad,
    )  # fmt: skip
    return BuiltPinch(config, plant, controller, options, (angles[0], angles[1]), sensors)


_LOADS = PinchObjectSection(mass_times_s=(0.0, 5.0, 10.0), mass_kg=(0.05, 0.07, 0.08))
# The hand is built for a 40 mm object: its pads meet at the design angle 40 mm apart.
_HAND = PinchSimulationSection(aperture_m=0.04)
# The paper's target impedance scaled down 50 times (the same omega_n = 95 rad/s, critically
# damped): the law amplifies any force its model lacks by M_j / D', which with the paper's
# M = 1 kg along the normal is about 500 for this finger, and a free object between two such
# loops then loses its grip at the lift (docs/guide/pinch.md).
_GAINS = PinchImpedanceSection(desired_inertia=0.02, desired_damping=3.8, desired_stiffness=180.5)
# A 20 % margin: the paper's law holds at the edge of slipping, which a free object turns into
# a fall as its contacts unload.
_REFLEX = PinchReflexSection(safety_margin=0.2)

PINCH_REGISTRY: dict[str, PinchConfig] = {
    "pinch-lift": PinchConfig(
        name="pinch-lift",
        description=(
            "A 20 mm cylinder (50 g, mu = 0.5) picked up between the paper's finger and a "
            "mirrored thumb: the fingers close from 0.2 rad, the grasp command at 0.2 s, the "
            "support drops at 1 s; load steps to 70 g at 5 s and 80 g at 10 s; paper reflex per "
            "finger, balanced grip."
        ),
        object=_LOADS,
        impedance=_GAINS,
        reflex=_REFLEX,
        simulation=_HAND,
    ),
    "pinch-box-load-steps": PinchConfig(
        name="pinch-box-load-steps",
        description=(
            "A 40 x 60 mm box (50 g, mu = 0.5) pinched on its flat sides: lifted at 1 s, load "
            "steps to 70 g at 5 s and 80 g at 10 s."
        ),
        object=replace(_LOADS, shape="box"),
        impedance=_GAINS,
        reflex=_REFLEX,
        simulation=_HAND,
    ),
}
# The same with the robust force loop, and under real-hand sensing with the robust laws
# (scenario/pinch_laws.py).
PINCH_REGISTRY.update({**robust_variants(PINCH_REGISTRY), **real_hand_variants(PINCH_REGISTRY)})

"""Scenario configuration: complete, typed, TOML-serialisable descriptions of a run.

A :class:`ScenarioConfig` has one frozen section per concept (finger, coupling, actuation,
contact, object, impedance, reflex, sensor_limits, command, simulation, and the controller's own
model of the finger, controller_model). Every key carries its unit in its name; defaults are the
paper's values. :func:`to_toml` writes a config that :func:`from_toml` reads back to an equal
config. Reading rejects unknown keys, wrong types and non-physical values with a
:class:`ConfigError` whose one-line message names the key and the value.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import os
import stat
import tomllib
import typing
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from bionic_reflex._validation import toml_loads
from bionic_reflex.control.grip import MeasurementLimits
from bionic_reflex.control.impedance import ImpedanceGains
from bionic_reflex.control.reflex import ReflexParams
from bionic_reflex.control.robust_force import RobustForceGains
from bionic_reflex.control.robust_reflex import RobustReflexParams
from bionic_reflex.model.contact import SpringContact
from bionic_reflex.model.friction import SlippingObject
from bionic_reflex.model.params import PAPER_LINK_LENGTHS_M, PAPER_LINK_MASSES_KG
from bionic_reflex.scenario.presets import preset_overrides


class ConfigError(ValueError):
    """A scenario configuration is invalid; the message names the key and the value."""


@dataclass(frozen=True)
class FingerSection:
    """The finger's links (see :class:`bionic_reflex.FingerParams`); paper Sec. IV-A."""

    link_lengths_m: tuple[float, ...] = PAPER_LINK_LENGTHS_M
    link_masses_kg: tuple[float, ...] = PAPER_LINK_MASSES_KG
    com_distances_m: tuple[float, ...] = tuple(0.5 * v for v in PAPER_LINK_LENGTHS_M)
    link_inertias_kg_m2: tuple[float, ...] = tuple(
        m * v * v / 12.0 for m, v in zip(PAPER_LINK_MASSES_KG, PAPER_LINK_LENGTHS_M, strict=True)
    )


@dataclass(frozen=True)
class CouplingSection:
    """Joint coupling ``A q = c``; paper Eqs. (2)-(3)."""

    matrix: tuple[tuple[float, ...], ...] = ((1.0, -0.8, 0.0), (1.0, 0.0, -1.2))
    offset_rad: tuple[float, ...] = (0.0, 0.0)
    independent_joint: int = 0


@dataclass(frozen=True)
class ActuationSection:
    """``tau = r tau_a`` (Eq. (8)); the paper gives no r: one motor on the proximal joint."""

    actuation_vector: tuple[float, ...] = (1.0, 0.0, 0.0)
    torque_limit_n_m: float = math.inf
    # Joint friction (model/joint_friction.py), one entry per joint; and the motor's lag.
    joint_coulomb_friction_n_m: tuple[float, ...] = (0.0, 0.0, 0.0)
    joint_static_friction_n_m: tuple[float, ...] = (0.0, 0.0, 0.0)
    joint_viscous_friction_n_m_s_per_rad: tuple[float, ...] = (0.0, 0.0, 0.0)
    motor_bandwidth_hz: float = math.inf


@dataclass(frozen=True)
class ContactSection:
    """The object face at ``theta1e`` and its spring (Sec. IV-B: 10 kN/m)."""

    enabled: bool = True
    object_angle_rad: float = 0.5
    stiffness_n_per_m: float = SpringContact.stiffness_n_per_m
    damping_n_s_per_m: float = SpringContact.damping_n_s_per_m


@dataclass(frozen=True)
class ObjectSection:
    """The object that slips under gravity (Eqs. (15)-(16)); m/mu schedule of Sec. IV-C."""

    can_slip: bool = False
    gravity_m_s2: float = SlippingObject.gravity_m_s2
    mass_over_mu_times_s: tuple[float, ...] = (0.0, 5.0, 10.0)
    mass_over_mu_kg: tuple[float, ...] = (0.05, 0.07, 0.08)
    # A support holds the object until the lift; 0: it hangs on the grasp from the start.
    lift_time_s: float = SlippingObject.lift_time_s
    # A fragile object: a contact force above it crushes the object (0: no stated limit, the
    # grasp outcome then uses CRUSH_FACTOR times the largest holding force, study/metrics.py).
    crush_limit_n: float = 0.0


@dataclass(frozen=True)
class ImpedanceSection:
    """Target impedance M, B, K (Sec. IV-A) and the phase switch; units by ``gain_units``."""

    # Defaults are those of the parameter classes, so each value is stated once.
    desired_inertia: float = ImpedanceGains.desired_inertia
    desired_damping: float = ImpedanceGains.desired_damping
    desired_stiffness: float = ImpedanceGains.desired_stiffness
    gain_units: str = ImpedanceGains.gain_units
    contact_on_force_n: float = ImpedanceGains.contact_on_force_n
    contact_off_force_n: float = ImpedanceGains.contact_off_force_n
    # The contact-phase law: "paper" (Eqs. (10)-(14)) or "robust" (control/robust_force.py);
    # the keys below are the robust law's.
    law: str = "paper"
    integral_rate_per_s: float = RobustForceGains.integral_rate_per_s
    rate_damping_n_m_s_per_rad: float = RobustForceGains.rate_damping_n_m_s_per_rad
    reference_filter_hz: float = RobustForceGains.reference_filter_hz
    force_filter_hz: float = RobustForceGains.force_filter_hz
    integral_dead_zone_n: float = RobustForceGains.integral_dead_zone_n
    integral_limit_n: float = RobustForceGains.integral_limit_n
    position_integral_gain_n_m_per_rad_s: float = (
        RobustForceGains.position_integral_gain_n_m_per_rad_s
    )
    position_dead_zone_rad: float = RobustForceGains.position_dead_zone_rad
    friction_compensation_n_m: float = RobustForceGains.friction_compensation_n_m
    friction_compensation_rate_n_s: float = RobustForceGains.friction_compensation_rate_n_s
    reference_lag_s: float = RobustForceGains.reference_lag_s
    position_filter_hz: float = RobustForceGains.position_filter_hz


@dataclass(frozen=True)
class ReflexSection:
    """The bionic reflex (Sec. IV-C: alpha = 320, b = 20)."""

    enabled: bool = False
    adaptive_gain_per_n2_s: float = ReflexParams.adaptive_gain_per_n2_s
    slip_gain_per_s: float = ReflexParams.slip_gain_per_s
    initial_estimate_kg: float = ReflexParams.initial_estimate_kg
    estimate_min_kg: float = ReflexParams.estimate_min_kg
    estimate_max_kg: float = ReflexParams.estimate_max_kg
    slip_threshold_m_s: float = ReflexParams.slip_threshold_m_s
    derivative_filter_time_s: float = ReflexParams.derivative_filter_time_s
    safety_margin: float = ReflexParams.safety_margin
    grasp_time_s: float = ReflexParams.grasp_time_s
    # A ceiling on the demanded force for fragile objects (0: none; the paper's law only).
    force_ceiling_n: float = ReflexParams.force_ceiling_n
    ceiling_lead_s: float = ReflexParams.ceiling_lead_s
    # The reflex law: "paper" (Eqs. (15)-(23)) or "robust" (control/robust_reflex.py); the keys
    # below are the robust law's (it shares the estimate's bounds, the threshold floor, the
    # safety margin and the grasp time above, and does not use alpha, b or the filter).
    law: str = "paper"
    slip_noise_rms_m_s: float = RobustReflexParams.slip_noise_rms_m_s
    detection_sigmas: float = RobustReflexParams.detection_sigmas
    slip_feedforward_n_s_per_m: float = RobustReflexParams.slip_feedforward_n_s_per_m
    relaxation_rate_per_s: float = RobustReflexParams.relaxation_rate_per_s
    min_window_s: float = RobustReflexParams.min_window_s
    slip_lag_s: float = RobustReflexParams.slip_lag_s
    feedforward_limit: float = RobustReflexParams.feedforward_limit


@dataclass(frozen=True)
class SensorLimitsSection:
    """Plausible measurement ranges; a reading outside them (or NaN, inf) is a sensor fault."""

    angle_limit_rad: float = MeasurementLimits.angle_limit_rad
    rate_limit_rad_s: float = MeasurementLimits.rate_limit_rad_s
    force_min_n: float = MeasurementLimits.force_min_n
    force_max_n: float = MeasurementLimits.force_max_n
    slip_velocity_limit_m_s: float = MeasurementLimits.slip_velocity_limit_m_s


@dataclass(frozen=True)
class CommandSection:
    """References: the free-space set-point of theta1 and the desired force (without reflex)."""

    setpoint_times_s: tuple[float, ...] = (0.0,)
    setpoint_rad: tuple[float, ...] = (0.5,)
    force_times_s: tuple[float, ...] = (0.0,)
    force_n: tuple[float, ...] = (0.0,)


@dataclass(frozen=True)
class SimulationSection:
    """Duration, rates and initial state."""

    duration_s: float = 1.0
    control_rate_hz: float = 10_000.0
    integration_substeps: int = 1
    record_rate_hz: float = 1_000.0
    initial_angle_rad: float = 0.0
    settled_grasp: bool = False


@dataclass(frozen=True)
class ControllerModelSection:
    """The finger, coupling and object angle the controller believes in (its model of the plant).

    A controller never knows the true finger. An empty list takes the plant's value (from
    ``[finger]`` and ``[coupling]``), so by default the controller's model is the plant's. The
    controller believes the object face at ``contact.object_angle_rad + object_angle_offset_rad``.
    The coupling's independent joint is the plant's.
    """

    link_lengths_m: tuple[float, ...] = ()
    link_masses_kg: tuple[float, ...] = ()
    com_distances_m: tuple[float, ...] = ()
    link_inertias_kg_m2: tuple[float, ...] = ()
    coupling_matrix: tuple[tuple[float, ...], ...] = ()
    coupling_offset_rad: tuple[float, ...] = ()
    object_angle_offset_rad: float = 0.0

    @property
    def is_plant(self) -> bool:
        """True if every value is the plant's (the default)."""
        return self == ControllerModelSection()


@dataclass(frozen=True)
class SensorsSection:
    """What the controller measures (conditions/sensors.py); defaults are ideal sensors.

    Per channel: noise RMS, bias, quantisation step, delay (rounded to whole control periods)
    and bandwidth; one seed for all the noise.
    """

    theta1_noise_rms_rad: float = 0.0
    theta1_bias_rad: float = 0.0
    theta1_quantisation_step_rad: float = 0.0
    theta1_delay_s: float = 0.0
    theta1_bandwidth_hz: float = math.inf
    theta1_rate_noise_rms_rad_s: float = 0.0
    theta1_rate_bias_rad_s: float = 0.0
    theta1_rate_quantisation_step_rad_s: float = 0.0
    theta1_rate_delay_s: float = 0.0
    theta1_rate_bandwidth_hz: float = math.inf
    contact_force_noise_rms_n: float = 0.0
    contact_force_bias_n: float = 0.0
    contact_force_quantisation_step_n: float = 0.0
    contact_force_delay_s: float = 0.0
    contact_force_bandwidth_hz: float = math.inf
    slip_velocity_noise_rms_m_s: float = 0.0
    slip_velocity_bias_m_s: float = 0.0
    slip_velocity_quantisation_step_m_s: float = 0.0
    slip_velocity_delay_s: float = 0.0
    slip_velocity_bandwidth_hz: float = math.inf
    seed: int = 0


SECTIONS: dict[str, type] = {
    "finger": FingerSection,
    "coupling": CouplingSection,
    "actuation": ActuationSection,
    "contact": ContactSection,
    "object": ObjectSection,
    "impedance": ImpedanceSection,
    "reflex": ReflexSection,
    "sensor_limits": SensorLimitsSection,
    "command": CommandSection,
    "simulation": SimulationSection,
    "controller_model": ControllerModelSection,
    "sensors": SensorsSection,
}


@dataclass(frozen=True)
class ScenarioConfig:
    """A complete scenario: every parameter of a run."""

    name: str = "custom"
    description: str = ""
    finger: FingerSection = field(default_factory=FingerSection)
    coupling: CouplingSection = field(default_factory=CouplingSection)
    actuation: ActuationSection = field(default_factory=ActuationSection)
    contact: ContactSection = field(default_factory=ContactSection)
    object: ObjectSection = field(default_factory=ObjectSection)
    impedance: ImpedanceSection = field(default_factory=ImpedanceSection)
    reflex: ReflexSection = field(default_factory=ReflexSection)
    sensor_limits: SensorLimitsSection = field(default_factory=SensorLimitsSection)
    command: CommandSection = field(default_factory=CommandSection)
    simulation: SimulationSection = field(default_factory=SimulationSection)
    controller_model: ControllerModelSection = field(default_factory=ControllerModelSection)
    sensors: SensorsSection = field(default_factory=SensorsSection)

    def with_overrides(self, overrides: dict[str, Any]) -> ScenarioConfig:
        """A copy with ``{"section.key": value}`` or ``{"section": {key: value}}`` applied."""
        nested: dict[str, dict[str, Any]] = {}
        top: dict[str, Any] = {}
        for key, value in overrides.items():
            if key in SECTIONS and isinstance(value, dict):
                nested.setdefault(key, {}).update(value)
            elif "." in key:
                section, sub = key.split(".", 1)
                nested.setdefault(section, {})[sub] = value
            else:
                top[key] = value
        return _apply(self, {**top, **nested}, "")

    def with_conditions(self, preset: str) -> ScenarioConfig:
        """A copy with the conditions preset ``preset`` applied (:mod:`.scenario.presets`).

        Raises
        ------
        ConfigError
            If ``preset`` is not registered; the message lists the known ones.
        """
        try:
            overrides = preset_overrides(preset)
        except KeyError as exc:
            raise ConfigError(exc.args[0]) from None
        return self.with_overrides(overrides)


# --- physical ranges -----------------------------------------------------------------------


@dataclass(frozen=True)
class Range:
    """The physical range of a numeric key (each entry, for a list): ``low <= value <= high``.

    ``low_open`` excludes ``low`` itself (a rate or a length must be > 0). Ranges are wide, to
    admit any plausible finger, object or controller, and finite where a huge value would only
    make the run diverge or exhaust the machine.
    """

    low: float
    high: float
    low_open: bool = False

    def describe(self) -> str:
        """The interval in mathematical notation, e.g. ``(0, 1]``."""
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the range (NaN never does)."""
        above = value > self.low if self.low_open else value >= self.low
        return bool(above and value <= self.high)


_REACH = Range(-math.pi, math.pi)  # theta1 (rad); build() also keeps every joint within a half turn
_TIME = Range(0.0, 1e6)  # schedule times (s); the work bound of build() is the real limit

# One range per numeric key. A new numeric key needs an entry here (a test checks it).
RANGES: dict[str, Range] = {
    "finger.link_lengths_m": Range(1e-4, 1.0),
    "finger.link_masses_kg": Range(0.0, 10.0),
    "finger.com_distances_m": Range(0.0, 1.0),  # and within its link (FingerParams)
    "finger.link_inertias_kg_m2": Range(0.0, 1.0),
    "coupling.matrix": Range(-1e3, 1e3),
    "coupling.offset_rad": Range(-math.pi, math.pi),
    "coupling.independent_joint": Range(0, 99),
    "actuation.actuation_vector": Range(-1e3, 1e3),
    "actuation.torque_limit_n_m": Range(0.0, math.inf, low_open=True),  # inf: no limit
    "actuation.joint_coulomb_friction_n_m": Range(0.0, 10.0),
    "actuation.joint_static_friction_n_m": Range(0.0, 10.0),  # and >= Coulomb (JointFriction)
    "actuation.joint_viscous_friction_n_m_s_per_rad": Range(0.0, 100.0),
    "actuation.motor_bandwidth_hz": Range(0.0, math.inf, low_open=True),  # inf: instant
    "contact.object_angle_rad": _REACH,
    "contact.stiffness_n_per_m": Range(1.0, 1e8),
    "contact.damping_n_s_per_m": Range(0.0, 1e5),
    "object.gravity_m_s2": Range(0.0, 100.0, low_open=True),
    "object.mass_over_mu_times_s": _TIME,
    "object.mass_over_mu_kg": Range(1e-4, 1e3),
    "object.lift_time_s": _TIME,
    "object.crush_limit_n": Range(0.0, 1e4),
    "impedance.desired_inertia": Range(0.0, 1e6, low_open=True),
    "impedance.desired_damping": Range(0.0, 1e8),
    "impedance.desired_stiffness": Range(0.0, 1e10),
    "impedance.contact_on_force_n": Range(0.0, 1e3, low_open=True),
    "impedance.contact_off_force_n": Range(0.0, 1e3),
    "reflex.adaptive_gain_per_n2_s": Range(0.0, 1e8, low_open=True),
    "reflex.slip_gain_per_s": Range(0.0, 1e4, low_open=True),
    "reflex.initial_estimate_kg": Range(1e-4, 1e3),
    "reflex.estimate_min_kg": Range(1e-4, 1e3),
    "reflex.estimate_max_kg": Range(1e-4, 1e3),
    "reflex.slip_threshold_m_s": Range(0.0, 10.0),
    "reflex.derivative_filter_time_s": Range(0.0, 10.0),
    "reflex.safety_margin": Range(0.0, 10.0),
    "reflex.grasp_time_s": _TIME,
    "reflex.force_ceiling_n": Range(0.0, 1e4),
    "reflex.ceiling_lead_s": Range(0.0, 1.0),
    # The robust laws' keys (control/robust_force.py, control/robust_reflex.py).
    "impedance.integral_rate_per_s": Range(0.0, 1e4, low_open=True),
    "impedance.rate_damping_n_m_s_per_rad": Range(0.0, 1e3),
    "impedance.reference_filter_hz": Range(0.0, math.inf, low_open=True),  # inf: none
    "impedance.force_filter_hz": Range(0.0, math.inf, low_open=True),  # inf: none
    "impedance.integral_dead_zone_n": Range(0.0, 1e3),
    "impedance.integral_limit_n": Range(0.0, 1e3, low_open=True),
    "impedance.position_integral_gain_n_m_per_rad_s": Range(0.0, 1e4),
    "impedance.position_dead_zone_rad": Range(0.0, math.pi),
    "impedance.friction_compensation_n_m": Range(0.0, 10.0),
    "impedance.friction_compensation_rate_n_s": Range(0.0, 1e6, low_open=True),
    "impedance.reference_lag_s": Range(0.0, 1.0),
    "impedance.position_filter_hz": Range(0.0, math.inf, low_open=True),  # inf: none
    "reflex.slip_noise_rms_m_s": Range(0.0, 10.0),
    "reflex.detection_sigmas": Range(0.0, 100.0, low_open=True),
    "reflex.slip_feedforward_n_s_per_m": Range(0.0, 1e6),
    "reflex.relaxation_rate_per_s": Range(0.0, 1e3),
    "reflex.min_window_s": Range(0.0, 10.0, low_open=True),
    "reflex.slip_lag_s": Range(0.0, 1.0),  # and at most 64 control periods (RobustReflexParams)
    "reflex.feedforward_limit": Range(0.0, 100.0, low_open=True),
    "sensor_limits.angle_limit_rad": Range(0.0, 2.0 * math.pi, low_open=True),
    "sensor_limits.rate_limit_rad_s": Range(0.0, 1e5, low_open=True),
    "sensor_limits.force_min_n": Range(-1e4, 1e4),  # and below force_max_n (MeasurementLimits)
    "sensor_limits.force_max_n": Range(0.0, 1e4, low_open=True),
    "sensor_limits.slip_velocity_limit_m_s": Range(0.0, 100.0, low_open=True),
    "controller_model.link_lengths_m": Range(1e-4, 1.0),  # the controller's finger: as [finger]
    "controller_model.link_masses_kg": Range(0.0, 10.0),
    "controller_model.com_distances_m": Range(0.0, 1.0),
    "controller_model.link_inertias_kg_m2": Range(0.0, 1.0),
    "controller_model.coupling_matrix": Range(-1e3, 1e3),
    "controller_model.coupling_offset_rad": Range(-math.pi, math.pi),
    "controller_model.object_angle_offset_rad": Range(-math.pi, math.pi),
    "command.setpoint_times_s": _TIME,
    "command.setpoint_rad": _REACH,
    "command.force_times_s": _TIME,
    "command.force_n": Range(0.0, 1e3),
    "simulation.duration_s": Range(0.0, 1e6, low_open=True),
    "simulation.control_rate_hz": Range(100.0, 1e6),
    "simulation.integration_substeps": Range(1, 10_000),
    "simulation.record_rate_hz": Range(10.0, 1e6),
    "simulation.initial_angle_rad": _REACH,
}
# [sensors], per channel: its unit suffix and the largest plausible noise, bias or step. The
# bandwidth is also checked against the loop's Nyquist rate, the delay against the run (build).
_SENSOR_SPANS = {
    "theta1": ("rad", math.pi),
    "theta1_rate": ("rad_s", 1e3),
    "contact_force": ("n", 1e3),
    "slip_velocity": ("m_s", 10.0),
}
for _channel, (_unit, _span) in _SENSOR_SPANS.items():
    RANGES[f"sensors.{_channel}_noise_rms_{_unit}"] = Range(0.0, _span)
    RANGES[f"sensors.{_channel}_bias_{_unit}"] = Range(-_span, _span)
    RANGES[f"sensors.{_channel}_quantisation_step_{_unit}"] = Range(0.0, _span)
    RANGES[f"sensors.{_channel}_delay_s"] = _TIME
    RANGES[f"sensors.{_channel}_bandwidth_hz"] = Range(0.0, math.inf, low_open=True)  # inf: none
RANGES["sensors.seed"] = Range(0, 2**63 - 1)

# Piecewise-constant schedules: (switching times key, values key).
SCHEDULES: tuple[tuple[str, str], ...] = (
    ("object.mass_over_mu_times_s", "object.mass_over_mu_kg"),
    ("command.setpoint_times_s", "command.setpoint_rad"),
    ("command.force_times_s", "command.force_n"),
)

# The name of a scenario names its files (NAME-mujoco-compare-diff.png): keep it well below the
# 255 bytes a file name may have on common filesystems.
MAX_NAME_CHARS = 100


def numeric_keys() -> list[str]:
    """Every ``section.key`` whose value is a number or a list of numbers."""
    keys = []
    for section, cls in SECTIONS.items():
        hints = field_types(cls)
        for f in fields(cls):
            tp = hints[f.name]
            while typing.get_origin(tp) is tuple:
                tp = typing.get_args(tp)[0]
            if tp in (int, float):
                keys.append(f"{section}.{f.name}")
    return keys


def _flatten(value: Any) -> list[Any]:
    if isinstance(value, tuple):
        return [v for item in value for v in _flatten(item)]
    return [value]


def check_ranges(config: ScenarioConfig) -> None:
    """Check every numeric key against :data:`RANGES` and every schedule's switching times.

    Every section is checked, enabled or not, so that a config never holds a value that would
    be rejected the day its section is switched on.

    Raises
    ------
    ConfigError
        Naming the first key (and entry) out of range, its value and the range.
    """
    for key, allowed in RANGES.items():
        section, name = key.split(".", 1)
        value = getattr(getattr(config, section), name)
        entries = _flatten(value)
        for i, v in enumerate(entries):
            if not allowed.contains(v):
                where = f"{key}[{i}]" if isinstance(value, tuple) else key
                raise ConfigError(f"{where} must be in {allowed.describe()}, got {v!r}")
    for times_key, values_key in SCHEDULES:
        times = _lookup(config, times_key)
        values = _lookup(config, values_key)
        if len(times) == 0:
            raise ConfigError(f"{times_key} must hold at least one switching time, got []")
        if times[0] != 0.0:
            raise ConfigError(f"{times_key} must start at 0 s, got {times[0]!r}")
        for a, b in itertools.pairwise(times):
            if b <= a:
                raise ConfigError(f"{times_key} must increase strictly, got {list(times)!r}")
        if len(values) != len(times):
            raise ConfigError(
                f"{values_key} has {len(values)} entries but {times_key} has {len(times)}"
            )


def _lookup(config: ScenarioConfig, key: str) -> Any:
    section, name = key.split(".", 1)
    return getattr(getattr(config, section), name)


# --- reading -------------------------------------------------------------------------------


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is tuple:
        args = typing.get_args(tp)
        inner = _type_name(args[0])
        return f"list of {inner}"
    return {float: "number", int: "integer", bool: "boolean", str: "string"}.get(tp, str(tp))


def _coerce(value: Any, tp: Any, key: str) -> Any:
    """Check ``value`` against the annotated type ``tp`` and convert it; raise naming ``key``.

    NumPy scalars and arrays are accepted where plain numbers and lists would be.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist() if value.ndim > 0 else value.item()
    elif isinstance(value, np.generic):
        value = value.item()
    origin = typing.get_origin(tp)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key} must be a {_type_name(tp)}, got {value!r}")
        inner = typing.get_args(tp)[0]
        return tuple(_coerce(v, inner, key) for v in value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} must be an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key} must be a number, got {value!r}")
        try:
            return float(value)
        except OverflowError:
            raise ConfigError(f"{key} = {value!r} is too large for a number") from None
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, got {value!r}")
        return value
    raise ConfigError(f"{key}: unsupported type {tp!r}")  # pragma: no cover - schema bug


@functools.cache
def field_types(cls: type) -> dict[str, Any]:
    """The resolved type of each field of the config dataclass ``cls`` (cached; do not modify)."""
    return typing.get_type_hints(cls)


def _apply(obj: Any, data: dict[str, Any], prefix: str) -> Any:
    """Return a copy of dataclass ``obj`` with the entries of ``data`` applied, strictly."""
    hints = field_types(type(obj))
    known = {f.name for f in fields(obj)}
    changes: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}{key}"
        if key not in known:
            options = ", ".join(sorted(known))
            raise ConfigError(f"unknown key {path!r} (known here: {options})")
        tp = hints[key]
        if dataclasses.is_dataclass(tp) or (isinstance(tp, type) and dataclasses.is_dataclass(tp)):
            if not isinstance(value, dict):
                raise ConfigError(f"{path} must be a table of keys, got {value!r}")
            changes[key] = _apply(getattr(obj, key), value, f"{path}.")
        else:
            changes[key] = _coerce(value, tp, path)
    return replace(obj, **changes)


def from_dict(data: dict[str, Any], base: ScenarioConfig | None = None) -> ScenarioConfig:
    """Build a config from nested dicts, starting from ``base`` (default: the paper defaults)."""
    return _apply(base if base is not None else ScenarioConfig(), data, "")


# A scenario config is a few kilobytes; a larger file is not one.
MAX_CONFIG_BYTES = 1_000_000


def read_text_file(path: Path, max_bytes: int, what: str = "config file") -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    The file is opened without blocking and checked before it is read, so that a FIFO, a
    device (``/dev/zero``) or a directory is refused instead of hanging or filling the memory.

    Raises
    ------
    ConfigError
        If ``path`` cannot be opened, is not a regular file or is larger than ``max_bytes``;
        the message calls it ``what`` (a config file, a sweep spec, a tune spec).
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {str(path)!r}: {exc.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(f"{what} {str(path)!r} is not a regular file")
        if info.st_size > max_bytes:
            raise ConfigError(
                f"{what} {str(path)!r} has {info.st_size} bytes, more than the "
                f"{max_bytes} it may have"
            )
        chunks = []
        size = 0
        while size <= max_bytes:
            chunk = os.read(fd, max_bytes + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {str(path)!r}: {exc.strerror}") from None
    finally:
        os.close(fd)
    if size > max_bytes:  # the file grew while it was read
        raise ConfigError(f"{what} {str(path)!r} has more than {max_bytes} bytes")
    return b"".join(chunks)


def load_toml(
    path: str | Path, registry: dict[str, ScenarioConfig] | None = None
) -> ScenarioConfig:
    """Read a scenario from a TOML file.

    Keys the file omits take the values of the registered scenario named by its top-level
    ``base`` key, or of its ``name`` if that is registered, else the paper defaults. A top-level
    ``conditions = "PRESET"`` key applies that conditions preset to the base first; the file's
    own keys override both.
    """
    p = Path(path)
    try:
        text = read_text_file(p, MAX_CONFIG_BYTES).decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"config file {str(p)!r} is not UTF-8 text") from None
    try:
        data = toml_loads(text, f"config file {str(p)!r}", ConfigError)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {str(p)!r} is not valid TOML: {exc}") from None
    registry = registry or {}
    base_name = data.pop("base", None)
    if base_name is not None:
        if not isinstance(base_name, str) or base_name not in registry:
            raise ConfigError(
                f"base = {base_name!r} is not a registered scenario (known: {', '.join(registry)})"
            )
        base = registry[base_name]
    else:
        base = registry.get(data.get("name", ""), ScenarioConfig())
    conditions = data.pop("conditions", None)
    if conditions is not None:
        if not isinstance(conditions, str):
            raise ConfigError(f"conditions must be the name of a preset, got {conditions!r}")
        base = base.with_conditions(conditions)
    return from_dict(data, base)


# --- writing -------------------------------------------------------------------------------

_SECTION_NOTES = {
    "impedance": (
        "gain_units: 'contact-normal' = M kg, B N s/m, K N/m along the contact normal (default); "
        "'joint-n-mm' = kg mm^2, N mm s/rad, N mm/rad; 'joint-si' = kg m^2, N m s/rad, N m/rad; "
        "law = 'paper' | 'robust' (the keys after law are the robust law's)"
    ),
    "coupling": "A q = c with q in rad; independent_joint is theta1 (0-based)",
    "actuation": (
        "tau = r tau_a; torque_limit_n_m = inf for none; joint friction per joint (Coulomb, "
        "breakaway >= Coulomb, viscous); motor_bandwidth_hz = inf for an instant motor"
    ),
    "object": (
        "m/mu schedule: mass_over_mu_kg[i] holds from mass_over_mu_times_s[i] on; a support "
        "holds the object until lift_time_s (0: none); crush_limit_n: a contact force above it "
        "crushes the object (0: 3 x the largest m g)"
    ),
    "command": "piecewise-constant: value[i] holds from times_s[i] on",
    "reflex": (
        "adaptive gain alpha in 1/(N^2 s); b in 1/s; slip_threshold_m_s: the slip sensor's "
        "noise floor (0 for an ideal sensor); grasp_time_s: no grip force is demanded before it; "
        "force_ceiling_n (0: none) caps the demand at force_ceiling_n - ceiling_lead_s df/dt; "
        "law = 'paper' | 'robust' (the keys after law are the robust law's)"
    ),
    "sensor_limits": (
        "a measurement outside these ranges (or NaN, inf) is a fault: the controller holds its "
        "last safe command and raises its fault flag"
    ),
    "controller_model": (
        "the controller's model of the finger; an empty list takes the plant's value; the "
        "controller believes the object at contact.object_angle_rad + object_angle_offset_rad"
    ),
    "sensors": (
        "measured = quantise(delayed(low-pass(true)) + bias + noise); delay rounded to whole "
        "control periods (halves up); bandwidth inf = none; one noise stream per channel from seed"
    ),
}


_TOML_ESCAPES = {
    "\\": "\\\\",
    '"': '\\"',
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def _toml_char(ch: str) -> str:
    """One character of a TOML basic string: control characters escaped (TOML 1.0, 2.4)."""
    if ch in _TOML_ESCAPES:
        return _TOML_ESCAPES[ch]
    if ord(ch) < 0x20 or ord(ch) == 0x7F:
        return f"\\u{ord(ch):04X}"
    return ch


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if math.isnan(value):
            return "nan"
        return repr(value)
    if isinstance(value, str):
        return '"' + "".join(_toml_char(ch) for ch in value) + '"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")  # pragma: no cover - schema bug


def to_toml(config: ScenarioConfig) -> str:
    """The full config as TOML text, with units in the keys; :func:`from_dict` reads it back."""
    lines = [
        f"# bionic-reflex scenario {config.name!r}. Every key's unit is in its name (SI).",
        f"name = {_toml_value(config.name)}",
        f"description = {_toml_value(config.description)}",
    ]
    for section in SECTIONS:
        lines.append("")
        lines.append(f"[{section}]")
        if section in _SECTION_NOTES:
            lines.append(f"# {_SECTION_NOTES[section]}")
        obj = getattr(config, section)
        for f in fields(obj):
            lines.append(f"{f.name} = {_toml_value(getattr(obj, f.name))}")
    return "\n".join(lines) + "\n"


def parse_override(text: str) -> tuple[str, Any]:
    """Parse a command-line override ``section.key=value`` (the value in TOML syntax)."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like section.key=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    try:
        value = toml_loads(f"v = {raw.strip()}", f"--set {key}", ConfigError)["v"]
    except tomllib.TOMLDecodeError:
        # A bare word is taken as a string, so gain_units=joint-si works without quotes.
        value = raw.strip()
    return key, value


__all__ = [
    "MAX_CONFIG_BYTES",
    "MAX_NAME_CHARS",
    "RANGES",
    "SCHEDULES",
    "SECTIONS",
    "ConfigError",
    "ControllerModelSection",
    "Range",
    "ScenarioConfig",
    "check_ranges",
    "from_dict",
    "load_toml",
    "numeric_keys",
    "parse_override",
    "to_toml",
]

"""The complete scenario config, :class:`ScenarioConfig`: one section per concept.

The sections themselves, derived from the parameter classes they configure, are in
:mod:`.scenario.sections`; they are re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from bionic_reflex.scenario.fields import ConfigError, apply_data, nest_overrides
from bionic_reflex.scenario.presets import preset_overrides
from bionic_reflex.scenario.sections import (
    JOINT_FRICTION_KEYS,
    SECTIONS,
    ActuationSection,
    CommandSection,
    ContactSection,
    ControllerModelSection,
    CouplingSection,
    FingerSection,
    ImpedanceSection,
    ObjectSection,
    ReflexSection,
    SensorLimitsSection,
    SensorsSection,
    SimulationSection,
)

__all__ = [
    "JOINT_FRICTION_KEYS",
    "SECTIONS",
    "ActuationSection",
    "CommandSection",
    "ContactSection",
    "ControllerModelSection",
    "CouplingSection",
    "FingerSection",
    "ImpedanceSection",
    "ObjectSection",
    "ReflexSection",
    "ScenarioConfig",
    "SensorLimitsSection",
    "SensorsSection",
    "SimulationSection",
    "from_dict",
]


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
        return apply_data(self, nest_overrides(overrides, SECTIONS), "")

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


def from_dict(data: dict[str, Any], base: ScenarioConfig | None = None) -> ScenarioConfig:
    """Build a config from nested dicts, starting from ``base`` (default: the paper defaults)."""
    return apply_data(base if base is not None else ScenarioConfig(), data, "")

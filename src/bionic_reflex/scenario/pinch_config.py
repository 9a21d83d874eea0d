"""The pinch scenario's config, :class:`PinchConfig`: one section per concept, as TOML.

The sections are derived from the parameter classes they configure
(:mod:`.scenario.pinch_sections`). ``--set section.key=value`` overrides and the tables of a
TOML file apply strictly, as for a single-finger scenario (:func:`~.scenario.fields.apply_data`:
an unknown key or a wrong type is a :class:`ConfigError` naming the key); :meth:`PinchConfig.check`
checks every range. A pinch TOML file says ``kind = "pinch"`` (:func:`pinch_to_toml` writes it).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, fields, replace
from typing import Any

from bionic_reflex._validation import Range, range_error
from bionic_reflex.control.load_reflex import ALL_REFLEX_LAWS
from bionic_reflex.control.robust_force import IMPEDANCE_LAWS
from bionic_reflex.model.pinch_shapes import SHAPES
from bionic_reflex.scenario.fields import ConfigError, apply_data, nest_overrides
from bionic_reflex.scenario.pinch_sections import (
    FINGER_ACTUATION_KEYS,
    PINCH_SECTIONS,
    PinchContactSection,
    PinchFingerSection,
    PinchGraspSection,
    PinchImpedanceSection,
    PinchLoadReflexSection,
    PinchObjectSection,
    PinchReflexSection,
    PinchRobustForceSection,
    PinchRobustReflexSection,
    PinchSimulationSection,
    PinchSupportSection,
)
from bionic_reflex.scenario.presets import preset_overrides
from bionic_reflex.scenario.toml_io import _key_comment, _toml_value

# The top-level key that marks a pinch config in TOML, and its value.
KIND_KEY, PINCH_KIND = "kind", "pinch"
# The conditions a pinch can run under: ideal sensors, or the real-hand preset's for each finger.
PINCH_CONDITIONS = ("ideal", "real-hand")

# One range per numeric key (``section.key`` -> Range), from the sections' fields.
PINCH_RANGES: dict[str, Range] = {
    f"{section}.{f.name}": f.metadata["range"]
    for section, cls in PINCH_SECTIONS.items()
    for f in fields(cls)
    if "range" in f.metadata
}


@dataclass(frozen=True)
class PinchConfig:
    """A complete pinch scenario: every parameter of a run."""

    name: str = "pinch"
    description: str = ""
    conditions: str = "ideal"
    object: PinchObjectSection = field(default_factory=PinchObjectSection)
    finger: PinchFingerSection = field(default_factory=PinchFingerSection)
    thumb: PinchFingerSection = field(default_factory=PinchFingerSection)
    contact: PinchContactSection = field(default_factory=PinchContactSection)
    support: PinchSupportSection = field(default_factory=PinchSupportSection)
    impedance: PinchImpedanceSection = field(default_factory=PinchImpedanceSection)
    robust_force: PinchRobustForceSection = field(default_factory=PinchRobustForceSection)
    reflex: PinchReflexSection = field(default_factory=PinchReflexSection)
    robust_reflex: PinchRobustReflexSection = field(default_factory=PinchRobustReflexSection)
    load_reflex: PinchLoadReflexSection = field(default_factory=PinchLoadReflexSection)
    grasp: PinchGraspSection = field(default_factory=PinchGraspSection)
    simulation: PinchSimulationSection = field(default_factory=PinchSimulationSection)

    def sections(self) -> dict[str, Any]:
        """Section name to section."""
        return {name: getattr(self, name) for name in PINCH_SECTIONS}

    def with_overrides(self, overrides: dict[str, Any]) -> PinchConfig:
        """A copy with ``{"section.key": value}`` or ``{"section": {key: value}}`` applied.

        Raises
        ------
        ConfigError
            Naming the key: unknown, or of the wrong type (ranges: :meth:`check`).
        """
        return apply_data(self, nest_overrides(overrides, PINCH_SECTIONS), "")

    def with_conditions(self, conditions: str) -> PinchConfig:
        """A copy run under ``conditions`` (one of :data:`PINCH_CONDITIONS`).

        The sensors are the preset's (built from ``conditions``); its joint friction and motor
        (``actuation.*``) are set on both fingers' keys, as the preset sets the single finger's.
        """
        config = replace(self, conditions=conditions)._checked_conditions()
        return config.with_overrides(finger_overrides(conditions))

    def _checked_conditions(self) -> PinchConfig:
        if self.conditions not in PINCH_CONDITIONS:
            raise ConfigError(
                f"conditions {self.conditions!r}: the pinch runs under "
                f"{' or '.join(PINCH_CONDITIONS)}"
            )
        return self

    def check(self) -> None:
        """Check every numeric key's range, the schedule and the names; ConfigError names the key.

        The checks that need the geometry (the object between the fingers, the coupling's
        shape) are :func:`~bionic_reflex.scenario.pinch_build.build_pinch`'s.
        """
        self._checked_conditions()
        for key, allowed in PINCH_RANGES.items():
            section, name = key.split(".", 1)
            message = range_error(key, getattr(getattr(self, section), name), allowed)
            if message is not None:
                raise ConfigError(message)
        if self.object.shape not in SHAPES:
            raise ConfigError(
                f"object.shape must be one of {', '.join(SHAPES)}, got {self.object.shape!r}"
            )
        for name in ("finger", "thumb"):
            law = getattr(self, name).force_law
            if law not in IMPEDANCE_LAWS:
                raise ConfigError(f"{name}.force_law must be one of {IMPEDANCE_LAWS}, got {law!r}")
            law = getattr(self, name).reflex_law
            if law not in ALL_REFLEX_LAWS:
                raise ConfigError(
                    f"{name}.reflex_law must be one of {ALL_REFLEX_LAWS}, got {law!r}"
                )
        times, masses = self.object.mass_times_s, self.object.mass_kg
        if not times or times[0] != 0.0:
            raise ConfigError(f"object.mass_times_s must start at 0 s, got {list(times)!r}")
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ConfigError(f"object.mass_times_s must increase strictly, got {list(times)!r}")
        if len(masses) != len(times):
            raise ConfigError(
                f"object.mass_kg has {len(masses)} entries but object.mass_times_s has {len(times)}"
            )


def finger_overrides(conditions: str) -> dict[str, Any]:
    """The preset's joint friction and motor keys (``actuation.*``) on ``finger`` and ``thumb``."""
    preset = preset_overrides(conditions)
    return {
        f"{name}.{key}": preset[f"actuation.{key}"]
        for name in ("finger", "thumb")
        for key in FINGER_ACTUATION_KEYS
        if f"actuation.{key}" in preset
    }


def configured(
    config: PinchConfig, overrides: dict[str, Any] | None = None, conditions: str | None = None
) -> PinchConfig:
    """``config`` under ``conditions`` with ``{"section.key": value}`` set, its ranges checked."""
    if conditions is not None:
        config = config.with_conditions(conditions)
    config = config.with_overrides(overrides) if overrides else config
    config.check()
    return config


def is_pinch_data(data: dict[str, Any], registry: dict[str, PinchConfig]) -> bool:
    """Whether parsed TOML describes a pinch: ``kind = "pinch"`` or a pinch ``base``.

    Raises
    ------
    ConfigError
        If ``kind`` is present with another value.
    """
    kind = data.get(KIND_KEY)
    if kind is not None and kind != PINCH_KIND:
        raise ConfigError(
            f"{KIND_KEY} = {kind!r}: the only kind is {PINCH_KIND!r} (leave it out for a "
            "single-finger scenario)"
        )
    base = data.get("base")
    return kind == PINCH_KIND or (isinstance(base, str) and base in registry)


def pinch_from_data(data: dict[str, Any], registry: dict[str, PinchConfig]) -> PinchConfig:
    """A pinch config from parsed TOML: the keys it omits from ``base`` (or its ``name``)."""
    data = {k: v for k, v in data.items() if k != KIND_KEY}
    base_name = data.pop("base", None)
    if base_name is not None and base_name not in registry:
        raise ConfigError(
            f"base = {base_name!r} is not a registered pinch scenario (known: "
            f"{', '.join(registry)})"
        )
    base = registry.get(base_name or data.get("name", ""), PinchConfig())
    config = apply_data(base, data, "")
    config.check()
    return config


def pinch_to_toml(config: PinchConfig, *, key_docs: bool = False) -> str:
    """The full pinch config as TOML; :func:`pinch_from_data` of the parsed text gives it back."""
    lines = [
        f"# bionic-reflex pinch scenario {config.name!r}. Every key's unit is in its name (SI).",
        f"{KIND_KEY} = {_toml_value(PINCH_KIND)}",
        f"name = {_toml_value(config.name)}",
        f"description = {_toml_value(config.description)}",
        f"conditions = {_toml_value(config.conditions)}  # {' or '.join(PINCH_CONDITIONS)}",
    ]
    for section, obj in config.sections().items():
        lines.extend(["", f"[{section}]"])
        if type(obj).note:
            lines.append(f"# {type(obj).note}")
        for f in fields(obj):
            if key_docs:
                lines.extend(_key_comment(f))
            lines.append(f"{f.name} = {_toml_value(getattr(obj, f.name))}")
    return "\n".join(lines) + "\n"

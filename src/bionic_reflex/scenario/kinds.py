"""The two kinds of scenario, single-finger and pinch, behind one set of functions.

A scenario is a :class:`~.scenario.schema.ScenarioConfig` (one finger against a face) or a
:class:`~.scenario.pinch_config.PinchConfig` (two fingers and a free object). The CLI, the
sweeps and the tuner name, load, write, override and build either through these functions, so
that a pinch is used like any scenario. A TOML file is a pinch's if it says ``kind = "pinch"``
or its ``base`` is a registered pinch scenario.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeGuard

from bionic_reflex._validation import Range
from bionic_reflex.scenario.build import BuiltScenario, build
from bionic_reflex.scenario.fields import ConfigError, Section
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, BuiltPinch, build_pinch
from bionic_reflex.scenario.pinch_config import (
    PINCH_RANGES,
    PinchConfig,
    is_pinch_data,
    pinch_from_data,
    pinch_to_toml,
)
from bionic_reflex.scenario.pinch_sections import PINCH_SECTIONS
from bionic_reflex.scenario.presets import preset_overrides
from bionic_reflex.scenario.ranges import RANGES
from bionic_reflex.scenario.registry import REGISTRY
from bionic_reflex.scenario.schema import SECTIONS, ScenarioConfig
from bionic_reflex.scenario.toml_io import config_from_data, read_config_data, to_toml

AnyConfig = ScenarioConfig | PinchConfig
AnyBuilt = BuiltScenario | BuiltPinch


def is_pinch(config: object) -> TypeGuard[PinchConfig]:
    """Whether ``config`` is a pinch scenario."""
    return isinstance(config, PinchConfig)


def known_names() -> list[str]:
    """Every registered scenario's name, single-finger first."""
    return [*REGISTRY, *PINCH_REGISTRY]


def get_any(name: str) -> AnyConfig:
    """The registered scenario ``name`` of either kind; ConfigError lists the known ones."""
    if name in REGISTRY:
        return REGISTRY[name]
    if name in PINCH_REGISTRY:
        return PINCH_REGISTRY[name]
    raise ConfigError(f"unknown scenario {name!r} (known: {', '.join(known_names())})")


def load_any_toml(path: str | Path) -> AnyConfig:
    """A config file of either kind (a pinch's says ``kind = "pinch"`` or has a pinch base)."""
    data = read_config_data(path)
    if is_pinch_data(data, PINCH_REGISTRY):
        return pinch_from_data(data, PINCH_REGISTRY)
    return config_from_data(data, REGISTRY)


def load_any(name_or_path: str) -> AnyConfig:
    """A registered scenario by name, or a config file by path."""
    if name_or_path in REGISTRY or name_or_path in PINCH_REGISTRY:
        return get_any(name_or_path)
    if name_or_path.endswith(".toml") or Path(name_or_path).exists():
        return load_any_toml(name_or_path)
    raise ConfigError(
        f"{name_or_path!r} is neither a registered scenario ({', '.join(known_names())}) nor a "
        "config file"
    )


def any_to_toml(config: AnyConfig, *, key_docs: bool = False) -> str:
    """The full config as TOML (a pinch's with ``kind = "pinch"``)."""
    if is_pinch(config):
        return pinch_to_toml(config, key_docs=key_docs)
    assert isinstance(config, ScenarioConfig)
    return to_toml(config, key_docs=key_docs)


def with_preset(config: AnyConfig, preset: str) -> AnyConfig:
    """``config`` under the conditions preset ``preset`` (a pinch: ideal or real-hand)."""
    if is_pinch(config):
        return config.with_conditions(preset)
    try:
        return config.with_overrides(preset_overrides(preset))
    except KeyError as exc:
        raise ConfigError(str(exc.args[0])) from None


def with_overrides(config: AnyConfig, overrides: dict[str, Any]) -> AnyConfig:
    """``config`` with dotted overrides applied; a pinch's ranges are checked too."""
    if is_pinch(config):
        changed = config.with_overrides(overrides)
        changed.check()
        return changed
    assert isinstance(config, ScenarioConfig)
    return config.with_overrides(overrides)


def build_any(config: AnyConfig) -> AnyBuilt:
    """Build a config of either kind; ConfigError names the offending key."""
    if is_pinch(config):
        return build_pinch(config)
    assert isinstance(config, ScenarioConfig)
    return build(config)


def sections_of(config: AnyConfig) -> dict[str, type[Section]]:
    """Section name -> section class of the config's kind."""
    return PINCH_SECTIONS if is_pinch(config) else SECTIONS


def ranges_of(config: AnyConfig) -> dict[str, Range]:
    """``section.key`` -> physical range, for the config's kind."""
    return PINCH_RANGES if is_pinch(config) else RANGES

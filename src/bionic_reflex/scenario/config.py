"""Scenario configuration: complete, typed, TOML-serialisable descriptions of a run.

The one import path of the config's public names. They live by role in :mod:`.scenario.sections`
(the sections, derived from the parameter classes), :mod:`.scenario.schema`
(:class:`ScenarioConfig`), :mod:`.scenario.fields` (how a key is declared and applied),
:mod:`.scenario.ranges` (the physical ranges and their check) and :mod:`.scenario.toml_io`
(reading and writing TOML). Every key carries its unit in its name; defaults are the paper's
values. :func:`to_toml` writes a config that :func:`load_toml` reads back to an equal config.
Reading rejects unknown keys, wrong types and non-physical values with a :class:`ConfigError`
whose one-line message names the key and the value.
"""

from __future__ import annotations

from bionic_reflex._validation import Range
from bionic_reflex.scenario.fields import ConfigError, Key, field_types
from bionic_reflex.scenario.ranges import (
    DOCS,
    MAX_NAME_CHARS,
    RANGES,
    SCHEDULES,
    check_ranges,
    numeric_keys,
)
from bionic_reflex.scenario.schema import (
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
    ScenarioConfig,
    SensorLimitsSection,
    SensorsSection,
    SimulationSection,
    from_dict,
)
from bionic_reflex.scenario.toml_io import (
    MAX_CONFIG_BYTES,
    load_toml,
    parse_override,
    read_text_file,
    to_toml,
)

__all__ = [
    "DOCS",
    "MAX_CONFIG_BYTES",
    "MAX_NAME_CHARS",
    "RANGES",
    "SCHEDULES",
    "SECTIONS",
    "ActuationSection",
    "CommandSection",
    "ConfigError",
    "ContactSection",
    "ControllerModelSection",
    "CouplingSection",
    "FingerSection",
    "ImpedanceSection",
    "Key",
    "ObjectSection",
    "Range",
    "ReflexSection",
    "ScenarioConfig",
    "SensorLimitsSection",
    "SensorsSection",
    "SimulationSection",
    "check_ranges",
    "field_types",
    "from_dict",
    "load_toml",
    "numeric_keys",
    "parse_override",
    "read_text_file",
    "to_toml",
]

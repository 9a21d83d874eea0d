"""Physical ranges of the config keys, derived from the sections' fields, and their check.

Each numeric key's range is declared once, on the parameter class field it configures or on the
section's own key (:mod:`.scenario.sections`); :data:`RANGES` collects them, so every numeric key
has one (a test checks it) and the parameter classes refuse the same values at construction.
"""

from __future__ import annotations

import itertools
import typing
from dataclasses import fields
from typing import Any

from bionic_reflex._validation import Range, range_error
from bionic_reflex.control.tuning import DERIVE
from bionic_reflex.scenario.fields import ConfigError, derived_number_type, field_types
from bionic_reflex.scenario.schema import SECTIONS, ScenarioConfig

# One range per numeric key, from the sections' fields (``section.key`` -> Range).
RANGES: dict[str, Range] = {
    f"{section}.{f.name}": f.metadata["range"]
    for section, cls in SECTIONS.items()
    for f in fields(cls)
    if "range" in f.metadata
}

# Each key's doc (``section.key`` -> text), from the same fields.
DOCS: dict[str, str] = {
    f"{section}.{f.name}": f.metadata.get("doc", "")
    for section, cls in SECTIONS.items()
    for f in fields(cls)
}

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
    """Every ``section.key`` whose value is a number or a list of numbers (or ``"derive"``)."""
    keys = []
    for section, cls in SECTIONS.items():
        hints = field_types(cls)
        for f in fields(cls):
            tp = hints[f.name]
            while typing.get_origin(tp) is tuple:
                tp = typing.get_args(tp)[0]
            tp = derived_number_type(tp) or tp
            if tp in (int, float):
                keys.append(f"{section}.{f.name}")
    return keys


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
        value = _lookup(config, key)
        if value == DERIVE:  # its rule's number is checked once derived (build)
            continue
        message = range_error(key, value, allowed)
        if message is not None:
            raise ConfigError(message)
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

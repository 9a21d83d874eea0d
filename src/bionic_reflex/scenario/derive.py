"""Resolve a config's ``"derive"`` keys to the numbers their rules give for the run.

The rules (:mod:`bionic_reflex.control.tuning`) read the run's own ``[sensors]``,
``[simulation]`` and law choice, so the numbers follow the config: change a sensor key and the
derived thresholds follow it; an explicit number is kept as given. :func:`resolved` is what
:func:`~bionic_reflex.scenario.build.build` runs on; it is idempotent, and anything that reads a
derived key's number (the metrics, the claims, the work estimates) reads it off the resolved
config. A stored config keeps ``"derive"``, so it stays tuned when it is changed later.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from bionic_reflex.control.tuning import DERIVE, RULES
from bionic_reflex.scenario.fields import ConfigError
from bionic_reflex.scenario.schema import ScenarioConfig


@dataclass(frozen=True)
class Derived:
    """A derived key's number for one config and the keys it was derived from."""

    key: str
    value: Any
    inputs: tuple[str, ...]


def _lookup(config: ScenarioConfig, key: str) -> Any:
    section, name = key.split(".", 1)
    return getattr(getattr(config, section), name)


def derived_values(config: ScenarioConfig) -> dict[str, Derived]:
    """Each key of ``config`` that reads ``"derive"``, with its number; in the rules' order.

    Raises
    ------
    ConfigError
        If an input of a rule is itself invalid (e.g. a law's name is a number).
    """
    values: dict[str, Any] = {}
    out: dict[str, Derived] = {}
    for key, rule in RULES.items():
        if _lookup(config, key) != DERIVE:
            continue
        args = [values.get(k, _lookup(config, k)) for k in rule.inputs]
        if DERIVE in args:  # pragma: no cover - rules are ordered so that inputs come first
            raise ConfigError(f"{key}: its input {rule.inputs[args.index(DERIVE)]} is not derived")
        try:
            value = rule.compute(*args)
        except (TypeError, ValueError, ArithmeticError) as exc:
            inputs = ", ".join(rule.inputs)
            raise ConfigError(f"{key} cannot be derived from {inputs}: {exc}") from None
        values[key] = value
        out[key] = Derived(key, value, rule.inputs)
    return out


def resolved(config: ScenarioConfig) -> ScenarioConfig:
    """``config`` with every ``"derive"`` replaced by its rule's number (itself if none)."""
    derived = derived_values(config)
    if not derived:
        return config
    return config.with_overrides({key: d.value for key, d in derived.items()})


def number(config: ScenarioConfig, key: str) -> float:
    """The number of ``key`` in ``config``, derived if it reads ``"derive"``."""
    value = _lookup(config, key)
    if value == DERIVE:
        value = derived_values(config)[key].value
    return float(value)

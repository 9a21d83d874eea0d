"""Capture, once, what every registered scenario builds and writes; the test compares to it.

Run against the tree whose behaviour is the reference (the commit before the config schema was
derived from the parameter classes)::

    PYTHONPATH=<reference tree>/src python tests/scenario/baseline_params.py

It writes ``baseline_params.json`` beside itself: per scenario, the ``show-config`` text and
every parameter object of the built plant, controller, sensors and options, each float as its
exact hexadecimal form. :func:`describe` is the one description both the script and the test
use.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

FIXTURE = Path(__file__).with_name("baseline_params.json")


def describe(value: Any) -> Any:
    """A JSON-able, exact description of a parameter object (dataclass fields, recursively)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float | np.floating):
        return float(value).hex()
    if isinstance(value, np.ndarray):
        return [describe(v) for v in value.tolist()]
    if isinstance(value, tuple | list):
        return [describe(v) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {"type": type(value).__name__}
        for f in dataclasses.fields(value):
            if f.init:
                out[f.name] = describe(getattr(value, f.name))
        return out
    return type(value).__name__  # e.g. a reduced finger: its inputs are described elsewhere


def capture() -> dict[str, Any]:
    """The description of every registered scenario's build and TOML text."""
    from bionic_reflex.scenario.build import build
    from bionic_reflex.scenario.config import to_toml
    from bionic_reflex.scenario.registry import REGISTRY, get_scenario

    out = {}
    for name in sorted(REGISTRY):
        config = get_scenario(name)
        built = build(config)
        out[name] = {
            "toml": to_toml(config),
            "plant": describe(built.plant),
            "controller": describe(built.controller),
            "sensors": describe(built.sensors),
            "options": describe(built.options),
        }
    return out


if __name__ == "__main__":
    FIXTURE.write_text(json.dumps(capture(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {FIXTURE}")

"""The checks of a config that need more than one key: its name, rates, work and reach.

:func:`~bionic_reflex.scenario.build.build` makes them before anything is built, each with a
:class:`~bionic_reflex.scenario.config.ConfigError` naming the key.
"""

from __future__ import annotations

import math
import re

import numpy as np

from bionic_reflex.model.constraints import CouplingConstraints
from bionic_reflex.scenario.config import MAX_NAME_CHARS, ConfigError, ScenarioConfig
from bionic_reflex.scenario.sections import SimulationSection
from bionic_reflex.sim.simulate import (
    MAX_CONTROL_PERIODS,
    MAX_INTEGRATION_STEPS,
    MAX_RECORDED_SAMPLES,
)

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


def check_name(name: str) -> None:
    """A scenario's name names its output files: refuse one that cannot."""
    if not _NAME.fullmatch(name):
        raise ConfigError(
            f"name {name!r} must be letters, digits, '.', '_' or '-' (it names the output "
            "files), starting with a letter or digit"
        )
    if len(name) > MAX_NAME_CHARS:
        raise ConfigError(
            f"name has {len(name)} characters, more than {MAX_NAME_CHARS} (it names the "
            f"output files): {name[:20]}..."
        )


def check_rates(sim: SimulationSection) -> float:
    """Check the record rate and the work of one run; return the control period (s).

    The keys' ranges are checked already (:func:`~bionic_reflex.scenario.config.check_ranges`)
    and ``integration_substeps`` is derived (:mod:`bionic_reflex.scenario.derive`).
    """
    ratio = sim.control_rate_hz / sim.record_rate_hz
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ConfigError(
            f"simulation.record_rate_hz ({sim.record_rate_hz!r}) must divide control_rate_hz "
            f"({sim.control_rate_hz!r}) a whole number of times"
        )
    periods = sim.duration_s * sim.control_rate_hz
    samples = sim.duration_s * sim.record_rate_hz
    for keys, count, what, limit in (
        ("duration_s x control_rate_hz", periods, "control periods", MAX_CONTROL_PERIODS),
        (
            "duration_s x control_rate_hz x integration_substeps",
            periods * int(sim.integration_substeps),
            "integration steps",
            MAX_INTEGRATION_STEPS,
        ),
        ("duration_s x record_rate_hz", samples, "recorded samples", MAX_RECORDED_SAMPLES),
    ):
        if count > limit:
            raise ConfigError(
                f"simulation.{keys} = {count:.3g} {what} exceeds the bound of {limit:.0e} "
                "per run; shorten the run or lower the rates"
            )
    if samples < 1.0:
        raise ConfigError(
            f"simulation.duration_s ({sim.duration_s!r}) is shorter than one record period "
            f"(1 / record_rate_hz = {1.0 / sim.record_rate_hz:.3g} s): the run would record "
            "only its initial state"
        )
    return 1.0 / sim.control_rate_hz


# theta1 keys that place the finger; each joint they give must stay within a half turn.
_REACH_KEYS = ("contact.object_angle_rad", "command.setpoint_rad", "simulation.initial_angle_rad")


def check_reach(c: ScenarioConfig, constraints: CouplingConstraints) -> None:
    """Keep every angle the config places the finger at within the finger's reach.

    The reach is where every joint ``q = L theta1 + q0`` lies within ``[-pi, pi]``: beyond, a link
    folds back through its neighbour, which no finger does.
    """
    for key in _REACH_KEYS:
        section, name = key.split(".")
        value = getattr(getattr(c, section), name)
        for theta in value if isinstance(value, tuple) else (value,):
            q = constraints.joint_angles([theta])
            worst = int(np.argmax(np.abs(q)))
            if abs(q[worst]) > math.pi:
                raise ConfigError(
                    f"{key} = {theta!r} rad is out of the finger's reach: it turns joint "
                    f"{worst + 1} to {q[worst]:.4g} rad, beyond a half turn (pi rad)"
                )

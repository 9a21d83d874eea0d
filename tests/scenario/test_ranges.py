"""Physical ranges of the config keys and the bound on the work of one run.

The contract (scenario/ranges.py RANGES, scenario/build.py build): every numeric key has a range;
a value outside it, in any section whether enabled or not, is a ConfigError naming the key and
the value; angles stay within the finger's reach; a run whose control periods, integration steps
or recorded samples exceed the stated bounds is refused before anything is compiled or
allocated; numpy scalars and arrays are accepted wherever plain numbers and lists are.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import RANGES, ConfigError, check_ranges, numeric_keys
from bionic_reflex.scenario.registry import REGISTRY, resolve
from bionic_reflex.sim.simulate import (
    MAX_CONTROL_PERIODS,
    MAX_INTEGRATION_STEPS,
    MAX_RECORDED_SAMPLES,
    SimulationOptions,
)


def test_every_numeric_key_has_a_range():
    """A numeric key without a range would let any huge or negative value through.

    Fails when a section gains a number (or list of numbers) without an entry in RANGES, or
    RANGES names a key that does not exist.
    """
    assert sorted(RANGES) == sorted(numeric_keys())


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_registered_scenarios_are_within_range(name):
    """Every registered scenario passes its own range check (the ranges admit the paper)."""
    check_ranges(REGISTRY[name])


def _current(key: str):
    section, name = key.split(".")
    return getattr(getattr(REGISTRY["slip-reflex"], section), name)


def _just_outside(key: str) -> list[float]:
    """Values just beyond each finite end of the range of ``key`` (whole numbers for an int)."""
    r = RANGES[key]
    integer = isinstance(_current(key), int) and not isinstance(_current(key), bool)
    out = []
    if math.isfinite(r.low):
        step = 1 if integer else max(1.0, abs(r.low)) * 1e-3
        out.append(r.low if r.low_open else r.low - step)
    if math.isfinite(r.high):
        out.append(r.high + (1 if integer else max(1.0, abs(r.high)) * 1e-3))
    return out


def _override(key: str, value: float) -> dict:
    """An override that puts ``value`` in the first entry of ``key`` (the whole key if scalar)."""
    section, name = key.split(".")
    current = _current(key)
    if key.endswith("matrix"):  # a matrix, perhaps empty (the controller model's default)
        value = tuple((value, *row[1:]) for row in current) if current else ((value,),)
    elif isinstance(current, tuple):
        value = (value, *current[1:])
    return {section: {name: value}}


CASES = [(key, v) for key in sorted(RANGES) for v in _just_outside(key)]


@pytest.mark.parametrize(("key", "value"), CASES, ids=[f"{k}={v:g}" for k, v in CASES])
def test_a_value_just_outside_its_range_names_the_key(key, value):
    """Each end of each range is enforced, with the key (and entry) and the value in the
    message. Runs on slip-reflex (every section populated) and, for the reflex keys, on
    force-tracking too, where the reflex is off: disabled sections are validated as well.

    Fails if a key's range is not checked, checked only when its section is enabled, or the
    message does not say which key to change.
    """
    scenarios = ["slip-reflex", "force-tracking"] if key.startswith("reflex.") else ["slip-reflex"]
    for scenario in scenarios:
        with pytest.raises(ConfigError) as info:
            build(resolve(scenario, **_override(key, value)))
        message = str(info.value)
        assert key in message, message
        assert "\n" not in message


@pytest.mark.parametrize(
    ("key", "value", "joint"),
    [
        ("contact.object_angle_rad", 2.6, 2),  # q2 = 1.25 x 2.6 = 3.25 rad > pi
        ("command.setpoint_rad", -2.6, 2),
        ("simulation.initial_angle_rad", 2.52, 2),
    ],
)
def test_angles_beyond_the_fingers_reach_are_refused(key, value, joint):
    """theta1 within [-pi, pi] can still fold the coupled middle joint (q2 = 1.25 theta1) beyond
    a half turn; such an angle is out of the finger's reach.

    Fails if the reach is not checked through the coupling, or the message does not name the
    joint.
    """
    section, name = key.split(".")
    current = getattr(getattr(REGISTRY["step-response"], section), name)
    v = (value,) if isinstance(current, tuple) else value
    with pytest.raises(ConfigError, match=rf"{key}.*joint {joint}"):
        build(resolve("step-response", **{section: {name: v}}))


def test_just_within_reach_builds():
    """2.5 rad turns joint 2 to 3.125 rad, inside the half turn: it must build."""
    build(resolve("step-response", command={"setpoint_rad": (2.5,)}))


def test_unsorted_schedule_times_blame_the_times_key():
    """Unsorted force_times_s is reported on force_times_s, not on force_n (issue 8)."""
    with pytest.raises(ConfigError, match=r"command\.force_times_s must increase"):
        build(resolve("force-tracking", command={"force_times_s": (0.0, 6.0, 1.0)}))


@pytest.mark.parametrize(
    ("simulation", "needle"),
    [
        ({"duration_s": 20_000.0}, "control periods"),  # 2e8 periods at 10 kHz
        ({"duration_s": 2_000.0, "integration_substeps": 100}, "integration steps"),
        ({"duration_s": 2_000.0, "record_rate_hz": 10_000.0}, "recorded samples"),
    ],
)
def test_work_beyond_the_bound_names_the_keys(simulation, needle):
    """Each of the three bounds is enforced by build() with the keys that make it up.

    Fails if a bound is missing, or the message does not name the keys to change.
    """
    with pytest.raises(ConfigError) as info:
        build(resolve("step-response", simulation=simulation))
    assert needle in str(info.value)
    assert "simulation.duration_s" in str(info.value)


def test_the_bounds_hold_for_the_python_api_before_allocation():
    """SimulationOptions.grid, used by both backends, refuses work beyond the bounds (and an
    overflowing ratio) with a ValueError instead of allocating or looping.

    Fails if a huge duration reaches np.full or the compiled loop.
    """
    assert (MAX_CONTROL_PERIODS, MAX_INTEGRATION_STEPS, MAX_RECORDED_SAMPLES) == (1e8, 1e9, 1e7)
    for options, period in (
        (SimulationOptions(duration_s=1e300), 1e-300),
        (SimulationOptions(duration_s=2e4), 1e-4),
        (SimulationOptions(duration_s=2e3, integration_substeps=100), 1e-4),
        (SimulationOptions(duration_s=2e3, record_period_s=1e-4), 1e-4),
    ):
        with pytest.raises(ValueError, match="exceed the bound"):
            options.grid(period)
    assert SimulationOptions(duration_s=1.0).grid(1e-4) == (10_001, 10, 1_001)


def test_a_run_must_record_more_than_its_initial_state():
    """A run shorter than one record period would write a one-row CSV: refused."""
    with pytest.raises(ConfigError, match="shorter than one record period"):
        build(resolve("step-response", simulation={"duration_s": 0.05, "record_rate_hz": 10.0}))


def test_numpy_numbers_and_arrays_are_accepted_where_plain_ones_are():
    """run_scenario accepts np.int64, np.float64 and numpy arrays for numbers and lists, and
    gives the same config as the plain values (issue 8, API).
    """
    plain = resolve(
        "step-response",
        simulation={"integration_substeps": 2, "duration_s": 0.05},
        command={"setpoint_rad": [0.4]},
        finger={"link_lengths_m": [0.04, 0.03, 0.02]},
    )
    numpy = resolve(
        "step-response",
        simulation={"integration_substeps": np.int64(2), "duration_s": np.float64(0.05)},
        command={"setpoint_rad": np.array([0.4])},
        finger={"link_lengths_m": np.array([0.04, 0.03, 0.02])},
    )
    assert numpy == plain
    run = run_scenario(
        "step-response",
        simulation={"integration_substeps": np.int64(1), "duration_s": np.float64(0.02)},
    )
    assert len(run.result) == 21


def test_complex_and_boolean_values_are_refused_for_numbers():
    """A complex number is never truncated to its real part; a boolean is not a number."""
    with pytest.raises(ConfigError, match=r"contact\.stiffness_n_per_m"):
        resolve("force-tracking", contact={"stiffness_n_per_m": np.complex128(3e3 + 1j)})
    with pytest.raises(ConfigError, match=r"simulation\.integration_substeps"):
        resolve("step-response", simulation={"integration_substeps": np.bool_(True)})


@pytest.mark.parametrize(
    "simulation",
    [
        {"duration_s": 10_000.0},  # 1e8 control periods at 10 kHz
        {"duration_s": 1_000.0, "integration_substeps": 100},  # 1e9 integration steps
        {"duration_s": 1_000.0, "record_rate_hz": 10_000.0},  # 1e7 recorded samples
    ],
)
def test_a_run_exactly_at_a_bound_is_accepted_by_build_and_by_its_grid(simulation):
    """build() and SimulationOptions.grid count the work alike: a config that build() accepts
    never fails later in grid() (which would escape the CLI's input errors). Nothing is run.
    """
    built = build(resolve("step-response", simulation=simulation))
    n_periods, _, n_records = built.options.grid(built.controller.control_period_s)
    assert n_periods - 1 <= MAX_CONTROL_PERIODS and n_records - 1 <= MAX_RECORDED_SAMPLES

"""The config schema is derived from the parameter classes: one default, range and doc per key.

Contracts: every registered scenario builds exactly the parameter objects, and writes exactly the
``show-config`` text, that it did before the schema was derived (baseline_params.json, written
once by baseline_params.py from the reference tree), and that text reads back to the equal
config; each section default equals the default of the parameter class field it configures,
except for the overrides listed here; for every numeric key, a value just outside its range is
refused both by the config's range check (one line naming the key) and, where the key
configures a parameter class, by that class at construction (naming the field).
"""

from __future__ import annotations

import dataclasses
import json
import math
import pickle
import tomllib

import pytest
from baseline_params import FIXTURE, capture

from bionic_reflex.conditions.sensors import CHANNELS, SensorChannel, SensorModel
from bionic_reflex.control.grip import MeasurementLimits
from bionic_reflex.control.impedance import ImpedanceGains
from bionic_reflex.control.load_design import LoadReflexParams
from bionic_reflex.control.reflex import ReflexParams
from bionic_reflex.control.robust_force import RobustForceGains
from bionic_reflex.control.robust_reflex import RobustReflexParams
from bionic_reflex.control.tuning import DERIVE, RULES
from bionic_reflex.model.contact import SpringContact
from bionic_reflex.model.friction import SlippingObject
from bionic_reflex.model.joint_friction import JointFriction
from bionic_reflex.model.params import FingerParams
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.model.schedule import Schedule
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import (
    DOCS,
    RANGES,
    SECTIONS,
    ConfigError,
    ScenarioConfig,
    check_ranges,
    field_types,
    from_dict,
    numeric_keys,
    to_toml,
)
from bionic_reflex.scenario.fields import derived_number_type
from bionic_reflex.scenario.registry import REGISTRY, get_scenario

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("schema")

BASELINE = json.loads(FIXTURE.read_text())


def test_the_baseline_covers_every_registered_scenario():
    assert sorted(BASELINE) == sorted(REGISTRY)


@pytest.fixture(scope="module")
def captured() -> dict:
    return capture()


@pytest.mark.parametrize("name", sorted(BASELINE))
def test_built_parameters_and_toml_equal_the_baseline(name, captured):
    """Bit-identical parameters (floats compared by their exact hex form) and show-config text."""
    assert captured[name] == BASELINE[name]


@pytest.mark.parametrize("name", sorted(BASELINE))
def test_a_config_written_before_reads_back_to_the_equal_config(name):
    assert from_dict(tomllib.loads(BASELINE[name]["toml"])) == get_scenario(name)


# --- defaults: each written once, on the parameter class ------------------------------------

# The section defaults that are deliberately not the parameter field's own default.
_PAPER_FINGER = FingerParams.paper()
OVERRIDDEN = {
    **{f"finger.{k}": getattr(_PAPER_FINGER, k) for k in ("link_lengths_m", "link_masses_kg")},
    "finger.com_distances_m": _PAPER_FINGER.com_distances_m,  # resolved from None
    "finger.link_inertias_kg_m2": _PAPER_FINGER.link_inertias_kg_m2,
    "actuation.actuation_vector": (1.0, 0.0, 0.0),  # GraspPlant has no default
    "actuation.torque_limit_n_m": math.inf,
    "actuation.joint_coulomb_friction_n_m": (0.0, 0.0, 0.0),  # () means zeros too
    "actuation.joint_static_friction_n_m": (0.0, 0.0, 0.0),
    "actuation.joint_viscous_friction_n_m_s_per_rad": (0.0, 0.0, 0.0),
    "object.can_slip": False,  # the paper's first scenarios push on a fixed object
    **{
        f"controller_model.{k}": ()  # empty: the plant's value
        for k in ("link_lengths_m", "link_masses_kg", "com_distances_m", "link_inertias_kg_m2")
    },
}


def _sourced_fields():
    for section, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            if f.metadata.get("source") is not None:
                yield f"{section}.{f.name}", f


def test_each_section_default_is_the_parameter_class_default():
    """Every key taken from a parameter class defaults to that field's default, or to the
    stated override; and every override is one (it differs from the class's own default)."""
    checked = 0
    for key, f in _sourced_fields():
        cls, name = f.metadata["source"]
        own = next(g for g in dataclasses.fields(cls) if g.name == name).default
        if key in RULES:  # derived: "derive", and the rule's paper value is the class default
            assert f.default == DERIVE, key
        elif key in OVERRIDDEN:
            assert f.default == OVERRIDDEN[key], key
            assert f.default != own, f"{key} is listed as overridden but equals {own!r}"
        else:
            assert f.default == own, key
            checked += 1
    assert checked > 50  # the impedance, reflex, limits, contact and sensor keys at least
    assert set(OVERRIDDEN) <= {key for key, _ in _sourced_fields()}


def test_the_default_config_builds_the_parameter_classes_defaults():
    """The objects a default config builds are the classes' defaults (paper values)."""
    enabled = ScenarioConfig().with_overrides({"reflex.enabled": True})
    built = build(enabled)
    assert built.plant.finger == FingerParams.paper()
    assert built.plant.contact == SpringContact()
    assert built.plant.joint_friction.is_frictionless
    assert built.plant.grasped.gravity_m_s2 == SlippingObject.gravity_m_s2
    assert built.controller.impedance.gains == ImpedanceGains()
    assert built.controller.limits == MeasurementLimits()
    assert built.controller.reflex.params == ReflexParams()
    assert built.sensors == SensorModel()
    assert ImpedanceGains.paper() == ImpedanceGains()
    assert ReflexParams.paper() == ReflexParams()
    assert ReflexParams.gravity_m_s2 == SlippingObject.gravity_m_s2


def test_every_key_has_a_doc_and_every_numeric_key_a_range():
    assert all(len(doc) > 10 for doc in DOCS.values()), [k for k, d in DOCS.items() if not d]
    assert sorted(DOCS) == sorted(f"{s}.{f.name}" for s, c in SECTIONS.items()
                                  for f in dataclasses.fields(c))  # fmt: skip
    assert sorted(RANGES) == sorted(numeric_keys())


def test_sections_pickle():
    """Sweeps send configs to worker processes."""
    config = REGISTRY["slip-reflex"]
    assert pickle.loads(pickle.dumps(config)) == config
    assert to_toml(pickle.loads(pickle.dumps(config))) == to_toml(config)


# --- ranges: the config and the parameter classes agree --------------------------------------


def _just_outside(key: str, integer: bool) -> list[float]:
    r = RANGES[key]
    out = []
    if math.isfinite(r.low):
        out.append(r.low if r.low_open else r.low - (1 if integer else max(1.0, abs(r.low)) * 1e-3))
    if math.isfinite(r.high):
        out.append(r.high + (1 if integer else max(1.0, abs(r.high)) * 1e-3))
    return out


def _field(key: str) -> dataclasses.Field:
    section, name = key.split(".")
    return next(f for f in dataclasses.fields(SECTIONS[section]) if f.name == name)


def _with_entry(current, value):
    """``value`` in the first entry of ``current`` (a scalar, a list or a matrix)."""
    if isinstance(current, tuple):
        if current and isinstance(current[0], tuple):
            return tuple((value, *row[1:]) for row in current)
        return (value, *current[1:]) if current else (value,)
    return value


def _is_integer(key: str) -> bool:
    tp = field_types(SECTIONS[key.split(".")[0]])[key.split(".")[1]]
    return (derived_number_type(tp) or tp) is int


CASES = [(key, v) for key in sorted(RANGES) for v in _just_outside(key, _is_integer(key))]


@pytest.mark.parametrize(("key", "value"), CASES, ids=[f"{k}={v:g}" for k, v in CASES])
def test_the_config_refuses_a_value_just_outside_the_range(key, value):
    section, name = key.split(".")
    current = getattr(getattr(REGISTRY["slip-reflex"], section), name)
    if key.endswith("matrix") and not current:
        current = ((0.0,),)
    config = REGISTRY["slip-reflex"].with_overrides({key: _with_entry(current, value)})
    with pytest.raises(ConfigError) as info:
        check_ranges(config)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(key)


def _base_objects() -> dict[type, object]:
    plant = build(ScenarioConfig()).plant
    return {
        FingerParams: FingerParams.paper(),
        SpringContact: SpringContact(),
        SlippingObject: SlippingObject(Schedule((0.0,), (0.05,), "mass_over_mu_kg")),
        JointFriction: JointFriction((0.0,) * 3, (0.0,) * 3, (0.0,) * 3),
        GraspPlant: plant,
        ImpedanceGains: ImpedanceGains(),
        ReflexParams: ReflexParams(),
        RobustForceGains: RobustForceGains(),
        RobustReflexParams: RobustReflexParams(),
        LoadReflexParams: LoadReflexParams(),
        MeasurementLimits: MeasurementLimits(),
        SensorModel: SensorModel(),
    }


BASES = _base_objects()
CLASS_CASES = [(k, v) for k, v in CASES if _field(k).metadata.get("source") is not None]


def test_most_numeric_keys_configure_a_parameter_class():
    assert len({k for k, _ in CLASS_CASES}) > 60


@pytest.mark.parametrize(
    ("key", "value"), CLASS_CASES, ids=[f"{k}={v:g}" for k, v in CLASS_CASES]
)
def test_the_parameter_class_refuses_the_same_value(key, value):
    """The class the key configures refuses the value at construction, naming the field."""
    cls, name = _field(key).metadata["source"]
    if cls is SensorChannel:
        channel = next(
            c for c, u in CHANNELS if SensorChannel().config_keys(c, u)[name] == key.split(".")[1]
        )
        base = BASES[SensorModel]
        bad = dataclasses.replace(getattr(base, channel), **{name: value})
        with pytest.raises(ValueError, match=key.split(".")[1]):
            dataclasses.replace(base, **{channel: bad})
        return
    base = BASES[cls]
    changes = {name: _with_entry(getattr(base, name), value)}
    if cls is JointFriction and name == "coulomb_n_m":
        changes["static_n_m"] = changes[name]  # keep the breakaway >= Coulomb
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(base, **changes)


@pytest.mark.parametrize("name", ["slip-reflex", "slip-reflex-real-hand"])
def test_toml_with_key_docs_reads_back_and_documents_every_key(name):
    """The annotated TOML holds the same values, and each key's doc and range above it."""
    config = get_scenario(name)
    text = to_toml(config, key_docs=True)
    assert from_dict(tomllib.loads(text)) == config
    assert to_toml(config) != text
    lines = text.splitlines()
    for section, cls in SECTIONS.items():
        start = lines.index(f"[{section}]")
        for f in dataclasses.fields(cls):
            at = next(i for i in range(start, len(lines)) if lines[i].startswith(f"{f.name} = "))
            comment = []
            i = at - 1
            while lines[i].startswith("# "):
                comment.insert(0, lines[i][2:])
                i -= 1
            joined = " ".join(comment)
            assert " ".join(f.metadata["doc"].split()[:3]) in joined, f"{section}.{f.name}"
            if "range" in f.metadata:
                assert f"Range: {f.metadata['range'].describe()}." in joined, f"{section}.{f.name}"
    notes = {f"# {cls.note}" for cls in SECTIONS.values()}
    assert all(len(line) <= 100 for line in lines if line.startswith("# ") and line not in notes)

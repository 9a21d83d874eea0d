"""The pinch config on the scenario machinery: derived sections, TOML both ways, strict input."""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, fields

import pytest

from bionic_reflex import cli
from bionic_reflex._validation import Range, param
from bionic_reflex.control.grasp import GraspBalance
from bionic_reflex.control.load_reflex import LoadReflex
from bionic_reflex.control.reflex import BionicReflex, ReflexParams
from bionic_reflex.control.robust_reflex import RobustReflex
from bionic_reflex.model.pinch_plant import PinchContact, PinchFinger, PinchSupport
from bionic_reflex.model.pinch_shapes import SHAPES, Cylinder, Ellipse, RoundedBox, ShapeKind
from bionic_reflex.scenario import pinch_sections
from bionic_reflex.scenario.fields import ConfigError
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch
from bionic_reflex.scenario.pinch_config import (
    PinchConfig,
    is_pinch_data,
    pinch_from_data,
    pinch_to_toml,
)
from bionic_reflex.scenario.sections import CouplingSection


def _defaults(obj: object) -> dict[str, object]:
    return {f.name: getattr(obj, f.name) for f in fields(obj)}  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("section", "cls", "left_out"),
    [
        ("contact", PinchContact, set()),
        ("support", PinchSupport, {"height_m"}),  # set by the object's size
        ("reflex", ReflexParams, {"grasp_time_s"}),  # the grasp layer's grasp_time_s
        ("grasp", GraspBalance, set()),
    ],
)
def test_sections_take_their_keys_defaults_and_ranges_from_the_parameter_classes(
    section: str, cls: type, left_out: set[str]
) -> None:
    ours = {f.name: f for f in fields(getattr(PinchConfig(), section))}
    theirs = {f.name: f for f in fields(cls) if f.init}
    assert set(ours) == set(theirs) - left_out
    for name, f in ours.items():
        assert f.default == theirs[name].default
        assert f.metadata.get("range") == theirs[name].metadata.get("range")


def test_the_fingers_reuse_the_single_finger_keys_and_the_model_defaults() -> None:
    finger = PinchConfig().finger
    assert finger.coupling_matrix == CouplingSection().matrix
    fixed = {f.name: f.default for f in fields(PinchFinger) if f.init}
    assert finger.passive_stiffness_n_m_per_rad == fixed["passive_stiffness_n_m_per_rad"]
    assert finger.passive_damping_n_m_s_per_rad == fixed["passive_damping_n_m_s_per_rad"]
    assert finger.torque_limit_n_m == fixed["torque_limit_n_m"]
    assert PinchConfig().thumb == finger


def test_the_object_has_every_registered_shapes_size_keys() -> None:
    keys = {f.name for f in fields(PinchConfig().object)}
    for kind in SHAPES.values():
        assert {f.name for f in fields(kind.cls)} - dict(kind.fixed).keys() <= keys
    assert PinchConfig().object.radius_m == Cylinder().radius_m
    assert PinchConfig().object.half_height_m == RoundedBox().half_height_m
    assert PinchConfig().object.semi_axis_y_m == Ellipse().semi_axis_y_m
    assert "'ellipse'" in pinch_sections.PinchObjectSection.note
    (semi_axis,) = [k for k in pinch_sections._size_keys() if k.name == "semi_axis_x_m"]
    assert semi_axis.doc == "semi-axis along X (m)"


def test_a_shape_registered_in_the_model_adds_its_size_keys(monkeypatch) -> None:
    @dataclass(frozen=True)
    class Slot:
        slot_length_m: float = param(0.03, range=Range(1e-4, 0.5), doc="length (m)")
        slot_width_m: float = param(0.01, range=Range(1e-4, 0.5), doc="width (m)")

    monkeypatch.setitem(SHAPES, "slot", ShapeKind(Slot, "a slot", fixed=(("slot_width_m", 0.01),)))
    keys = {k.name: k for k in pinch_sections._size_keys()}
    assert keys["slot_length_m"].default == 0.03
    assert keys["slot_length_m"].range == Range(1e-4, 0.5)
    assert "slot_width_m" not in keys  # fixed by the registry
    assert "radius_m" in keys and "semi_axis_x_m" in keys  # the others stay
    monkeypatch.delitem(SHAPES, "slot")
    assert "slot_length_m" not in {k.name for k in pinch_sections._size_keys()}


@pytest.mark.parametrize("name", list(PINCH_REGISTRY))
def test_the_toml_reads_back_to_the_same_config(name: str) -> None:
    config = PINCH_REGISTRY[name]
    for docs in (False, True):
        data = tomllib.loads(pinch_to_toml(config, key_docs=docs))
        assert is_pinch_data(data, PINCH_REGISTRY)
        assert pinch_from_data(data, {}) == config  # complete: needs no base


def test_a_toml_on_a_pinch_base_is_a_pinch_and_kind_is_checked() -> None:
    data = {"base": "pinch-box-load-steps", "contact": {"friction_coefficient": 0.7}}
    assert is_pinch_data(data, PINCH_REGISTRY)
    config = pinch_from_data(data, PINCH_REGISTRY)
    assert config.object.shape == "box" and config.contact.friction_coefficient == 0.7
    assert not is_pinch_data({"base": "slip-reflex"}, PINCH_REGISTRY)
    with pytest.raises(ConfigError, match="kind = 'hand'"):
        is_pinch_data({"kind": "hand"}, PINCH_REGISTRY)


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ({"object.radius": 0.02}, "object.radius"),
        ({"hand.aperture_m": 0.02}, "hand"),
        ({"contact.friction_coefficient": "high"}, "contact.friction_coefficient"),
        ({"simulation.integration_substeps": 2.5}, "simulation.integration_substeps"),
        ({"object.mass_kg": [0.05, -1.0, 0.08]}, "object.mass_kg[1]"),
        ({"object.mass_times_s": [0.0, 5.0]}, "object.mass_kg"),
        ({"object.mass_times_s": [0.0, 5.0, 4.0]}, "object.mass_times_s"),
        ({"conditions": "noisy"}, "conditions"),
        ({"object.corner_radius_m": 0.04, "object.shape": "rounded-box"}, "corner_radius_m"),
    ],
)
def test_bad_overrides_name_the_key(override: dict[str, object], key: str) -> None:
    with pytest.raises(ConfigError) as info:
        build_pinch(PINCH_REGISTRY["pinch-lift"].with_overrides(override))
    assert key in str(info.value) and "\n" not in str(info.value)


def test_show_config_writes_a_toml_that_runs_bit_for_bit(tmp_path, capsys) -> None:
    short = ["--set", "simulation.duration_s=0.4", "--set", "support.lift_time_s=0.3"]
    assert cli.main(["show-config", "pinch-box-load-steps", *short]) == 0
    text = capsys.readouterr().out
    assert 'kind = "pinch"' in text and "duration_s = 0.4" in text
    path = tmp_path / "p.toml"
    path.write_text(text)
    assert cli.main(["run", "--config", str(path), "--out", str(tmp_path / "a")]) == 0
    assert cli.main(["run", "pinch-box-load-steps", *short, "--out", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    a = (tmp_path / "a" / "pinch-box-load-steps.csv").read_bytes()
    assert a == (tmp_path / "b" / "pinch-box-load-steps.csv").read_bytes()
    assert cli.main(["run", "pinch-box-load-steps", "--out", str(tmp_path / "c"), *short[:2]]) == 0
    assert (tmp_path / "c" / "pinch-box-load-steps.csv").read_bytes() != a  # the lift mattered


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("radius_m = 0.02", "radius_mm = 0.02"), "object.radius_mm"),  # unknown key
        (("friction_coefficient = 0.5\n", 'friction_coefficient = "x"\n'), "friction_coeff"),
        (("duration_s = 15.0", "duration_s = -1.0"), "simulation.duration_s"),  # range
        (("radius_m = 0.02", "radius_m = 0.08"), "object.radius_m"),  # does not fit
        (("max_angle_rad = 1.2", "max_angle_rad = 0.4"), "max_angle_rad"),  # cannot close
        (
            ("coupling_matrix = [[1.0, -0.8, 0.0], [1.0, 0.0, -1.2]]", "coupling_matrix = [[1.0]]"),
            "coupling_matrix",
        ),
    ],
)
def test_a_bad_config_file_is_one_line_and_writes_nothing(
    tmp_path, capsys, edit: tuple[str, str], key: str
) -> None:
    text = pinch_to_toml(PINCH_REGISTRY["pinch-lift"])
    assert edit[0] in text
    path = tmp_path / "p.toml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    out = tmp_path / "out"
    run = ["run", "--config", str(path), "--out", str(out)]
    for command in (run, ["show-config", "--config", str(path)]):
        assert cli.main(command) == 2
        captured = capsys.readouterr()
        err = captured.err.strip().splitlines()
        assert len(err) == 1 and key in err[0]
        assert captured.out == ""
    assert not out.exists() or list(out.iterdir()) == []


def test_a_pinch_config_and_a_single_finger_scenario_run_apart(tmp_path, capsys) -> None:
    path = tmp_path / "p.toml"
    path.write_text(pinch_to_toml(PINCH_REGISTRY["pinch-lift"]))
    assert cli.main(["run", "slip-reflex", "--config", str(path), "--out", str(tmp_path)]) == 2
    assert "apart" in capsys.readouterr().err
    assert cli.main(["run", "pinch-lift", "--config", str(path), "--out", str(tmp_path)]) == 2
    assert "more than once" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.toml"]


# From the run of each scenario on the code before its config moved onto the sections (15 s),
# at the old stepping: RK4 at 10 steps per period throughout.
_STORED = {
    "pinch-lift": {
        "object_drop_m": 0.00018595002445728884,
        "finger_slip_m": 0.00012624329265310835,
        "thumb_slip_m": 0.00012624329265306132,
        "internal_force_final_n": 0.8754837057829314,
        "internal_force_max_n": 0.876703003390966,
        "finger_estimate_final_kg": 0.07628502148180095,
    },
    "pinch-box-load-steps": {
        "object_drop_m": 0.00016303355549967795,
        "finger_slip_m": 0.0001029097728545882,
        "thumb_slip_m": 0.00010259454049534362,
        "object_rotation_max_rad": 3.119938596408217e-05,
        "internal_force_final_n": 0.8740509277743674,
        "thumb_estimate_final_kg": 0.07448111339044458,
    },
}
# The same at the default numerics (2 steps per period, the support's step before the lift),
# checked to differ from the above by the stepping alone (the test below).
_STORED_DEFAULT = {
    "pinch-lift": {
        "object_drop_m": 0.000194888598691245,
        "finger_slip_m": 0.0001339619446897138,
        "thumb_slip_m": 0.00013396194468977125,
        "internal_force_final_n": 0.8940188464473481,
        "internal_force_max_n": 0.8951363838538614,
        "finger_estimate_final_kg": 0.07792933582024823,
    },
    "pinch-box-load-steps": {
        "object_drop_m": 0.00016627017594888759,
        "finger_slip_m": 9.927618739106293e-05,
        "thumb_slip_m": 0.00010069781286968412,
        "object_rotation_max_rad": 7.382068243923291e-05,
        "internal_force_final_n": 0.8865379412108386,
        "thumb_estimate_final_kg": 0.07194950614345116,
    },
}


@pytest.mark.parametrize("name", list(_STORED))
def test_the_ideal_runs_are_those_of_before_at_the_old_stepping(name: str, monkeypatch) -> None:
    from bionic_reflex.analysis.pinch_metrics import pinch_metrics
    from bionic_reflex.sim import pinch_simulate

    # No extra steps on the support (its stable step then needs 10 for the cylinder, 14 for
    # the box), 10 throughout: the stepping of before.
    monkeypatch.setattr(pinch_simulate, "SUPPORT_STEP_RATE", 1e12)
    config = PINCH_REGISTRY[name].with_overrides({"simulation.integration_substeps": 10})
    metrics = pinch_metrics(build_pinch(config).simulate(), config.support.lift_time_s)
    assert metrics["outcome"] == "held"
    for key, value in _STORED[name].items():
        assert metrics[key] == pytest.approx(value, rel=1e-9, abs=0.0), key


@pytest.mark.parametrize("name", list(_STORED_DEFAULT))
def test_the_ideal_runs_at_the_default_numerics(name: str) -> None:
    from bionic_reflex.analysis.pinch_metrics import pinch_metrics

    config = PINCH_REGISTRY[name]
    metrics = pinch_metrics(build_pinch(config).simulate(), config.support.lift_time_s)
    assert metrics["outcome"] == "held"
    for key, value in _STORED_DEFAULT[name].items():
        assert metrics[key] == pytest.approx(value, rel=1e-9, abs=0.0), key
        if "rotation" not in key:  # the stepping moves them by a few percent only
            assert metrics[key] == pytest.approx(_STORED[name][key], rel=0.1), key


def test_sections_pickle_and_compare_by_value() -> None:
    import pickle

    config = PINCH_REGISTRY["pinch-lift"]
    assert pickle.loads(pickle.dumps(config)) == config
    assert dataclasses.replace(config.object, radius_m=0.021) != config.object


def test_the_reflex_laws_and_the_sensor_seed_are_keys_like_the_others(capsys) -> None:
    sets = {
        "finger.reflex_law": "load",
        "thumb.reflex_law": "robust",
        "simulation.sensor_seed": "3",
        "robust_reflex.detection_sigmas": "6.5",
        "load_reflex.load_friction_estimate": "0.6",
        "grasp.centring_stiffness_n_per_m": "15.0",
    }
    args = [a for key, value in sets.items() for a in ("--set", f"{key}={value}")]
    assert cli.main(["show-config", "pinch-lift", "--conditions", "real-hand", *args]) == 0
    text = capsys.readouterr().out
    for section in ("[robust_reflex]", "[load_reflex]"):
        assert section in text
    config = pinch_from_data(tomllib.loads(text), PINCH_REGISTRY)
    assert config.finger.reflex_law == "load" and config.thumb.reflex_law == "robust"
    assert config.simulation.sensor_seed == 3 and config.grasp.centring_stiffness_n_per_m == 15.0
    built = build_pinch(config)
    finger, thumb = built.controller.finger_reflex, built.controller.thumb_reflex
    assert isinstance(finger, LoadReflex) and finger.load.load_friction_estimate == 0.6
    assert isinstance(thumb, RobustReflex) and thumb.robust.detection_sigmas == 6.5
    assert built.sensors is not None
    assert [s.seed for s in built.sensors] == [3, 4]
    # The default config keeps the paper's reflex on both fingers and the seed 0.
    default = build_pinch(PINCH_REGISTRY["pinch-lift"])
    assert isinstance(default.controller.finger_reflex, BionicReflex)
    assert PINCH_REGISTRY["pinch-lift"].simulation.sensor_seed == 0


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("finger.reflex_law=fast", "finger.reflex_law"),
        ("thumb.reflex_law=3", "thumb.reflex_law"),
        ("simulation.sensor_seed=-1", "simulation.sensor_seed"),
        ("simulation.sensor_seed=1.5", "simulation.sensor_seed"),
        ("robust_reflex.detection_sigmas=0", "robust_reflex.detection_sigmas"),
        ("load_reflex.load_tracking_hz=-1", "load_reflex.load_tracking_hz"),
        ("load_reflex.friction=0.5", "load_reflex.friction"),
        ("grasp.centring_stiffness_n_per_m=-1", "grasp.centring_stiffness_n_per_m"),
        ("grasp.centring_integral_fraction=1", "grasp.centring_integral_fraction"),
        ("grasp.centring_integral_fraction=-0.1", "grasp.centring_integral_fraction"),
        ("grasp.centring_integral_fraction=fast", "grasp.centring_integral_fraction"),
    ],
)
def test_a_bad_new_key_exits_2_with_one_line(tmp_path, capsys, override: str, key: str) -> None:
    out = tmp_path / "out"
    assert cli.main(["run", "pinch-lift-real-hand-load", "--set", override, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and "Traceback" not in err[0]
    assert not out.exists()

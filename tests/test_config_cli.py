"""Scenario configs (TOML) and the ``bionic-reflex`` command line.

The contracts checked are the documented ones: ``to_toml`` is read back by ``from_dict`` to an
equal config; ``load_toml`` fills omitted keys from the ``base`` scenario; ``cli.main`` returns
the exit status, and every user mistake (cli.py docstring) prints one line and exits with status
2 before anything is written, with no traceback.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import bionic_reflex
from bionic_reflex import cli
from bionic_reflex.scenario.config import ConfigError, ScenarioConfig, from_dict, load_toml, to_toml
from bionic_reflex.scenario.registry import PAPER_SCENARIOS, REGISTRY
from bionic_reflex.sim.result import COLUMNS

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("config_cli")


def _main(argv: list[str]) -> int:
    """Run ``cli.main``; an argparse exit (``--version``, usage errors) gives its status too."""
    try:
        return cli.main(argv)
    except SystemExit as exc:  # argparse exits instead of returning
        return int(exc.code or 0)


# --------------------------------------------------------------------------------------------
# TOML round trip
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_to_toml_round_trips_every_registered_scenario(name):
    """from_dict(tomllib.loads(to_toml(c))) == c for every registered scenario.

    Fails if a key is not written, written in a lossy form (float repr, inf, nested tuples),
    or read back with another type.
    """
    config = REGISTRY[name]
    assert from_dict(tomllib.loads(to_toml(config))) == config


def test_to_toml_round_trips_awkward_but_legal_values():
    """Round trip of strings with quotes, backslashes, newlines, tabs and non-ASCII, and of
    non-default numbers (inf torque limit, tiny and huge floats, a 4-entry schedule).

    Fails if the writer's escaping or float formatting loses information.
    """
    base = REGISTRY["slip-reflex"]
    config = replace(
        base,
        name='odd "name" \\ with\ttab',
        description="line 1\nline 2 — µ = 0.5, ½ mm",
        actuation=replace(base.actuation, torque_limit_n_m=float("inf")),
        contact=replace(base.contact, stiffness_n_per_m=1.0000000000000002e4),
        reflex=replace(base.reflex, slip_threshold_m_s=5e-324),
        object=replace(
            base.object,
            mass_over_mu_times_s=(0.0, 1.5, 2.25, 3.125),
            mass_over_mu_kg=(0.05, 0.1, 0.3, 1e3),
        ),
    )
    assert from_dict(tomllib.loads(to_toml(config))) == config


def test_to_toml_escapes_control_characters():
    """TOML forbids raw control characters (other than tab) in basic strings; to_toml must
    escape them so that ``show-config`` output is always valid TOML.

    A description with a carriage return (e.g. from a Windows-edited file) or an escape
    character must still round-trip. Fails if a control character is written raw.
    """
    for char in ("\r", "\x01", "\x1b", "\x7f"):
        config = replace(REGISTRY["force-tracking"], description=f"a{char}b")
        assert from_dict(tomllib.loads(to_toml(config))) == config, repr(char)


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_show_config_output_loads_back_to_the_same_config(name, tmp_path, capsys):
    """`bionic-reflex show-config NAME` writes a complete TOML file that load_toml reads back.

    Fails if the printed config is incomplete, not TOML, or differs from the registered one.
    """
    assert _main(["show-config", name]) == 0
    path = tmp_path / f"{name}.toml"
    path.write_text(capsys.readouterr().out, encoding="utf-8")
    assert load_toml(path, REGISTRY) == REGISTRY[name]
    assert load_toml(path) == REGISTRY[name]  # complete: needs no registry to fill gaps


def test_partial_file_takes_omitted_keys_from_its_base(tmp_path):
    """A file with ``base = "force-tracking"`` and one changed key gives that scenario with only
    that key changed.

    Fails if omitted keys come from the paper defaults instead of the base scenario, or if
    the base key leaks into the config.
    """
    path = tmp_path / "soft.toml"
    path.write_text('base = "force-tracking"\n\n[contact]\nstiffness_n_per_m = 3000\n')
    expected = REGISTRY["force-tracking"]
    expected = replace(expected, contact=replace(expected.contact, stiffness_n_per_m=3000.0))
    loaded = load_toml(path, REGISTRY)
    assert loaded == expected
    assert isinstance(loaded.contact.stiffness_n_per_m, float)


def test_from_dict_rejects_unknown_keys_and_wrong_types():
    """from_dict is strict: unknown keys and wrong types raise ConfigError naming the key.

    Fails if a typo is silently ignored or a string/bool is accepted for a number.
    """
    cases = [
        ({"contact": {"stifness_n_per_m": 1.0}}, "contact.stifness_n_per_m"),
        ({"contakt": {}}, "contakt"),
        ({"contact": {"stiffness_n_per_m": "3000"}}, "contact.stiffness_n_per_m"),
        ({"contact": {"stiffness_n_per_m": True}}, "contact.stiffness_n_per_m"),
        ({"contact": {"enabled": 1}}, "contact.enabled"),
        ({"simulation": {"integration_substeps": 2.0}}, "simulation.integration_substeps"),
        ({"command": {"force_n": 2.0}}, "command.force_n"),
        ({"contact": 3.0}, "contact"),
    ]
    for data, key in cases:
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            from_dict(data)
    assert from_dict({}) == ScenarioConfig()


# --------------------------------------------------------------------------------------------
# CLI: normal use
# --------------------------------------------------------------------------------------------


def test_cli_list_shows_the_paper_scenarios(capsys):
    """`bionic-reflex list` names every registered scenario and marks the paper's three.

    Fails if a paper scenario is missing or the list command errors.
    """
    assert _main(["list"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    for name in REGISTRY:
        assert any(name in line for line in lines)
    for name in PAPER_SCENARIOS:
        assert any(line.startswith("*") and name in line for line in lines)


def test_cli_version(capsys):
    """`bionic-reflex --version` prints the installed package version and exits 0.

    Fails if the version is missing or differs from the package metadata.
    """
    assert _main(["--version"]) == 0
    out = capsys.readouterr().out
    assert bionic_reflex.__version__ in out
    assert bionic_reflex.__version__ != "0.0.0+unknown"  # installed: metadata found


def test_cli_show_config_slip_reflex(capsys):
    """`bionic-reflex show-config slip-reflex` prints that scenario as TOML.

    Fails if the output is not TOML or not the registered config.
    """
    assert _main(["show-config", "slip-reflex"]) == 0
    text = capsys.readouterr().out
    assert from_dict(tomllib.loads(text)) == REGISTRY["slip-reflex"]


@pytest.fixture(scope="module")
def step_outputs(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run-step")
    assert cli.main(["run", "step-response", "--out", str(out)]) == 0
    return out


def test_cli_run_writes_csv_png_json(step_outputs):
    """`run step-response --out DIR` writes DIR/step-response.{csv,png,json}.

    The CSV has the documented columns and one row per record period over 0.4 s; the PNG is
    a PNG; the JSON has the metrics, the config as TOML (reading back to the scenario) and
    the package version. Fails if any output is missing or incomplete.
    """
    csv = step_outputs / "step-response.csv"
    png = step_outputs / "step-response.png"
    js = step_outputs / "step-response.json"
    for p in (csv, png, js):
        assert p.is_file() and p.stat().st_size > 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    config = REGISTRY["step-response"]
    lines = csv.read_text().splitlines()
    assert lines[0].split(",") == list(COLUMNS)
    n_expected = round(config.simulation.duration_s * config.simulation.record_rate_hz) + 1
    assert len(lines) - 1 == n_expected
    payload = json.loads(js.read_text())
    assert payload["scenario"] == "step-response"
    assert payload["package_version"] == bionic_reflex.__version__
    assert from_dict(tomllib.loads(payload["config_toml"])) == config
    step = payload["metrics"]["step"]
    assert step["overshoot_pct"] <= 2.0  # Fig. 3 (paper claim), consistent with the CSV
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    theta = data[:, list(COLUMNS).index("theta1_rad")]
    assert np.max(theta) <= 0.5 * 1.02


def test_cli_run_honours_set_override(tmp_path):
    """`run --set contact.stiffness_n_per_m=3000 force-tracking --out DIR` runs that config.

    The JSON's config_toml must show 3000 N/m with every other key as registered, and the
    force still tracks (Figs. 4-5 claim for unknown stiffness). Fails if the override is
    dropped or applied to the wrong key.
    """
    out = tmp_path / "out"
    argv = ["run", "--set", "contact.stiffness_n_per_m=3000", "force-tracking", "--out", str(out)]
    assert _main(argv) == 0
    payload = json.loads((out / "force-tracking.json").read_text())
    written = from_dict(tomllib.loads(payload["config_toml"]))
    base = REGISTRY["force-tracking"]
    assert written == replace(base, contact=replace(base.contact, stiffness_n_per_m=3000.0))
    for step in payload["metrics"]["force"]["force_steps"]:
        assert abs(step["steady_state_error_pct"]) < 1.0


def test_cli_run_grasp_and_lift_writes_its_figure_and_null_metrics(tmp_path, capsys):
    """`bionic-reflex run grasp-and-lift` writes its three files; in the JSON an arrest time that
    does not apply (nothing slipped at the lift) is null, and "no slip" in the printed table.

    Fails if a metric that does not apply is reported as 0, or the figure of the scenario kind
    cannot be drawn.
    """
    assert _main(["run", "grasp-and-lift", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "grasp-and-lift.csv",
        "grasp-and-lift.json",
        "grasp-and-lift.png",
    ]
    record = json.loads((tmp_path / "grasp-and-lift.json").read_text())
    lift = record["metrics"]["reflex"]["lift"]
    assert lift["slip_arrest_time_s"] is None and lift["held"] is True
    line = next(ln for ln in out.splitlines() if "lift: arrest time" in ln)
    assert line.split()[-2:] == ["no", "slip"]
    assert record["metrics"]["acquisition"]["touch_time_s"] >= 0.2


# --------------------------------------------------------------------------------------------
# CLI: user mistakes
# --------------------------------------------------------------------------------------------


UNKNOWN_KEY_TOML = 'base = "force-tracking"\n[contact]\nstifnes_n_per_m = 1.0\n'
STRING_NUMBER_TOML = 'base = "force-tracking"\n[contact]\nstiffness_n_per_m = "3e3"\n'

# id -> (argv with {d} = tmp dir and {o} = out dir, files to create in {d}, message needles)
BAD_INPUTS: dict[str, tuple[list[str], dict[str, str], list[str]]] = {
    "unknown-scenario": (["run", "no-such-scenario"], {}, ["no-such-scenario"]),
    "unknown-key-in-config-file": (
        ["run", "--config", "{d}/c.toml"],
        {"c.toml": UNKNOWN_KEY_TOML},
        ["contact.stifnes_n_per_m"],
    ),
    "unknown-key-in-set": (
        ["run", "force-tracking", "--set", "contact.stifnes_n_per_m=1"],
        {},
        ["contact.stifnes_n_per_m"],
    ),
    "unknown-section-in-set": (
        ["run", "force-tracking", "--set", "contakt.stiffness_n_per_m=1"],
        {},
        ["contakt"],
    ),
    "string-for-number-in-set": (
        ["run", "force-tracking", "--set", "contact.stiffness_n_per_m=abc"],
        {},
        ["contact.stiffness_n_per_m", "abc"],
    ),
    "string-for-number-in-file": (
        ["run", "--config", "{d}/c.toml"],
        {"c.toml": STRING_NUMBER_TOML},
        ["contact.stiffness_n_per_m", "3e3"],
    ),
    "negative-stiffness": (
        ["run", "force-tracking", "--set", "contact.stiffness_n_per_m=-1"],
        {},
        ["contact.stiffness_n_per_m", "-1"],
    ),
    "zero-link-length": (
        ["run", "step-response", "--set", "finger.link_lengths_m=[0.04, 0.0, 0.02]"],
        {},
        ["finger.link_lengths_m", "0.0"],
    ),
    "zero-control-rate": (
        ["run", "step-response", "--set", "simulation.control_rate_hz=0"],
        {},
        ["simulation.control_rate_hz", "0"],
    ),
    "unwritable-out-dir": (
        ["run", "step-response", "--out", "{d}/file.txt/sub"],
        {"file.txt": "a regular file\n"},
        ["file.txt"],
    ),
    "malformed-toml": (
        ["run", "--config", "{d}/bad.toml"],
        {"bad.toml": "[contact\nk = "},
        ["bad.toml", "TOML"],
    ),
    "missing-config-file": (["run", "--config", "{d}/missing.toml"], {}, ["missing.toml"]),
    "bad-set-syntax": (
        ["run", "force-tracking", "--set", "contact.stiffness_n_per_m"],
        {},
        ["contact.stiffness_n_per_m"],
    ),
    "unknown-gain-units": (
        ["run", "force-tracking", "--set", "impedance.gain_units=si"],
        {},
        ["impedance.gain_units", "si"],
    ),
    "name-with-a-slash": (["run", "step-response", "--set", "name=a/b"], {}, ["name", "a/b"]),
    "name-escaping-the-out-dir": (
        ["run", "step-response", "--set", "name=../x"],
        {},
        ["name", "../x"],
    ),
    "empty-name": (["run", "step-response", "--set", 'name=""'], {}, ["name"]),
    "one-name-for-three-scenarios": (["run", "--set", "name=x"], {}, ["x", "more than once"]),
    "mujoco-time-step-too-long": (
        ["run", "step-response", "--backend", "mujoco", "--set", "simulation.control_rate_hz=1000"],
        {},
        ["simulation.integration_substeps", "MuJoCo"],
    ),
    "settled-grasp-out-of-reach": (
        [
            "run",
            "slip-reflex",
            "--set",
            "reflex.initial_estimate_kg=10",
            "--set",
            "contact.stiffness_n_per_m=100",
        ],
        {},
        ["simulation.settled_grasp", "contact.stiffness_n_per_m"],
    ),
    "too-many-samples": (
        [
            "run",
            "step-response",
            "--set",
            "simulation.duration_s=2000",
            "--set",
            "simulation.record_rate_hz=10000",
        ],
        {},
        ["simulation.duration_s x record_rate_hz", "2e+07", "recorded samples"],
    ),
    "record-rate-not-a-divisor": (
        ["run", "step-response", "--set", "simulation.record_rate_hz=3000"],
        {},
        ["simulation.record_rate_hz", "3000"],
    ),
    "negative-lift-time": (
        ["run", "grasp-and-lift", "--set", "object.lift_time_s=-1"],
        {},
        ["object.lift_time_s", "-1"],
    ),
    "lift-time-not-a-number": (
        ["run", "grasp-and-lift", "--set", "object.lift_time_s=soon"],
        {},
        ["object.lift_time_s", "soon"],
    ),
    "negative-grasp-time": (
        ["run", "grasp-and-lift", "--set", "reflex.grasp_time_s=-0.1"],
        {},
        ["reflex.grasp_time_s", "-0.1"],
    ),
    "negative-grasp-time-reflex-off": (
        ["run", "step-response", "--set", "reflex.grasp_time_s=-1"],
        {},
        ["reflex.grasp_time_s", "-1"],
    ),
    "infinite-grasp-time": (
        ["run", "grasp-and-lift", "--set", "reflex.grasp_time_s=inf"],
        {},
        ["reflex.grasp_time_s", "inf"],
    ),
    "controller-model-too-few-masses": (
        ["run", "step-response", "--set", "controller_model.link_masses_kg=[0.007]"],
        {},
        ["controller_model.link_masses_kg"],
    ),
    "controller-model-zero-length": (
        ["run", "step-response", "--set", "controller_model.link_lengths_m=[0.04, 0.0, 0.02]"],
        {},
        ["controller_model.link_lengths_m", "0.0"],
    ),
    "controller-model-two-links": (
        [
            "run",
            "step-response",
            "--set",
            "controller_model.link_lengths_m=[0.04, 0.03]",
            "--set",
            "controller_model.link_masses_kg=[0.007, 0.005]",
            "--set",
            "controller_model.com_distances_m=[0.02, 0.015]",
            "--set",
            "controller_model.link_inertias_kg_m2=[1e-6, 1e-6]",
        ],
        {},
        ["controller_model.link_lengths_m", "3 links"],
    ),
    "controller-model-coupling-columns": (
        [
            "run",
            "step-response",
            "--set",
            "controller_model.coupling_matrix=[[1.0, -0.8]]",
            "--set",
            "controller_model.coupling_offset_rad=[0.0]",
        ],
        {},
        ["controller_model.coupling_matrix", "2 columns"],
    ),
    "controller-model-redundant-coupling": (
        [
            "run",
            "step-response",
            "--set",
            "controller_model.coupling_matrix=[[1.0, -0.8, 0.0], [2.0, -1.6, 0.0]]",
        ],
        {},
        ["controller_model.coupling_matrix", "redundant"],
    ),
    "controller-model-coupling-not-a-matrix": (
        ["run", "step-response", "--set", "controller_model.coupling_matrix=[1.0, 2.0]"],
        {},
        ["controller_model.coupling_matrix"],
    ),
    "controller-model-angle-offset-nan": (
        ["run", "force-tracking", "--set", "controller_model.object_angle_offset_rad=nan"],
        {},
        ["controller_model.object_angle_offset_rad", "nan"],
    ),
    "controller-model-unknown-key": (
        ["run", "step-response", "--set", "controller_model.link_mass_kg=[1.0]"],
        {},
        ["controller_model.link_mass_kg"],
    ),
    # Issue 8: hostile values that used to run, crash in numba or blame another key.
    "name-too-long-for-a-file": (
        ["run", "step-response", "--set", f"name={'a' * 250}"],
        {},
        ["name", "250 characters"],
    ),
    "integer-beyond-int64": (
        ["run", "step-response", "--set", "simulation.integration_substeps=99999999999999999999"],
        {},
        ["simulation.integration_substeps", "99999999999999999999"],
    ),
    "control-rate-1e300": (
        ["run", "step-response", "--set", "simulation.control_rate_hz=1e300"],
        {},
        ["simulation.control_rate_hz", "1e+300"],
    ),
    "record-rate-1e-300": (
        ["run", "step-response", "--set", "simulation.record_rate_hz=1e-300"],
        {},
        ["simulation.record_rate_hz", "1e-300"],
    ),
    "rates-of-1-hz": (
        [
            "run",
            "step-response",
            "--set",
            "simulation.control_rate_hz=1",
            "--set",
            "simulation.record_rate_hz=1",
        ],
        {},
        ["simulation.control_rate_hz", "1.0"],
    ),
    "too-many-control-periods": (
        ["run", "step-response", "--set", "simulation.duration_s=1e6"],
        {},
        ["simulation.duration_s x control_rate_hz", "control periods"],
    ),
    "negative-gain-of-a-disabled-reflex": (
        ["run", "force-tracking", "--set", "reflex.adaptive_gain_per_n2_s=-5"],
        {},
        ["reflex.adaptive_gain_per_n2_s", "-5"],
    ),
    "object-angle-beyond-reach": (
        ["run", "force-tracking", "--set", "contact.object_angle_rad=100"],
        {},
        ["contact.object_angle_rad", "100"],
    ),
    "centre-of-mass-off-its-link": (
        ["run", "step-response", "--set", "finger.com_distances_m=[0.02, 0.04, 0.01]"],
        {},
        ["finger.com_distances_m[1]", "0.04"],
    ),
    "initial-angle-1e308": (
        ["run", "step-response", "--set", "simulation.initial_angle_rad=1e308"],
        {},
        ["simulation.initial_angle_rad", "1e+308"],
    ),
    "link-lengths-1e308": (
        ["run", "step-response", "--set", "finger.link_lengths_m=[1e308, 1e308, 1e308]"],
        {},
        ["finger.link_lengths_m[0]", "1e+308"],
    ),
    "unsorted-force-times": (
        ["run", "force-tracking", "--set", "command.force_times_s=[0.0, 6.0, 1.0]"],
        {},
        ["command.force_times_s", "increase"],
    ),
    "config-larger-than-the-limit": (
        ["run", "--config", "{d}/big.toml"],
        {"big.toml": "# " + "x" * 1_000_001 + "\n"},
        ["big.toml", "bytes"],
    ),
    "config-is-a-directory": (
        ["run", "--config", "{d}"],
        {},
        ["not a regular file"],
    ),
    "export-name-too-long": (
        ["export-mjcf", "slip-reflex", "{d}/" + "f" * 300 + ".xml"],
        {},
        ["FILE", "too long"],
    ),
    "negative-sensor-noise": (
        ["run", "slip-reflex", "--set", "sensors.contact_force_noise_rms_n=-0.01"],
        {},
        ["sensors.contact_force_noise_rms_n", "-0.01"],
    ),
    "sensor-bandwidth-above-nyquist": (
        ["run", "slip-reflex-real-hand", "--set", "sensors.slip_velocity_bandwidth_hz=600"],
        {},
        ["sensors.slip_velocity_bandwidth_hz", "Nyquist"],
    ),
    "sensor-delay-longer-than-the-run": (
        ["run", "step-response", "--set", "sensors.theta1_delay_s=1"],
        {},
        ["sensors.theta1_delay_s", "longer than the run"],
    ),
    "unknown-conditions-preset": (
        ["run", "slip-reflex", "--conditions", "moon"],
        {},
        ["moon", "real-hand"],
    ),
    "unknown-conditions-in-config-file": (
        ["run", "--config", "{d}/c.toml"],
        {"c.toml": 'base = "slip-reflex"\nconditions = "moon"\n'},
        ["moon", "real-hand"],
    ),
    "breakaway-below-coulomb-friction": (
        ["run", "step-response", "--set", "actuation.joint_coulomb_friction_n_m=[1e-3, 0, 0]"],
        {},
        ["actuation.joint_static_friction_n_m", "joint 1"],
    ),
    "independent-joint-out-of-range": (
        ["run", "step-response", "--set", "coupling.independent_joint=5"],
        {},
        ["coupling.independent_joint", "5"],
    ),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS), ids=list(BAD_INPUTS))
def test_cli_bad_input_exits_2_with_one_line_and_writes_nothing(case, tmp_path, capsys):
    """Each user mistake: exit status 2, one stderr line naming the key/value, no traceback,
    nothing written to the output directory.

    Fails if validation happens after files are written, if an exception escapes as a
    traceback, or if the message does not say what to fix.
    """
    template, files, needles = BAD_INPUTS[case]
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    argv = [a.format(d=tmp_path, o=out) for a in template]
    if "--out" not in argv and argv[0] != "export-mjcf":
        argv += ["--out", str(out)]
    status = _main(argv)
    captured = capsys.readouterr()
    assert status == 2, captured.err
    err_lines = captured.err.strip().splitlines()
    assert len(err_lines) == 1, captured.err
    assert "Traceback" not in captured.err
    for needle in needles:
        assert needle in err_lines[0], err_lines[0]
    assert not out.exists() or not any(out.iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(files)  # nothing else made
    assert "wrote" not in captured.out


def test_conditions_preset_from_the_cli_and_from_a_config_file(tmp_path, capsys):
    """``--conditions real-hand`` and a config's ``conditions = "real-hand"`` give the
    registered slip-reflex-real-hand (name and description aside); the file's own keys and
    ``--set`` override the preset.
    """
    expected = REGISTRY["slip-reflex-real-hand"]
    assert _main(["show-config", "slip-reflex", "--conditions", "real-hand"]) == 0
    from_cli = from_dict(tomllib.loads(capsys.readouterr().out))
    assert replace(from_cli, name=expected.name, description=expected.description) == expected
    path = tmp_path / "c.toml"
    path.write_text('base = "slip-reflex"\nconditions = "real-hand"\n[sensors]\nseed = 4\n')
    from_file = load_toml(path, REGISTRY)
    assert from_file.sensors.seed == 4
    assert replace(from_file, sensors=expected.sensors, name=expected.name,
                   description=expected.description) == expected  # fmt: skip
    assert _main(["show-config", "slip-reflex-real-hand", "--set", "sensors.seed=9"]) == 0
    assert from_dict(tomllib.loads(capsys.readouterr().out)).sensors.seed == 9


def test_cli_non_utf8_config_file_is_a_user_error(tmp_path, capsys):
    """A --config file that is not UTF-8 text is a user mistake: status 2, one line, no traceback.

    Fails if the UnicodeDecodeError of a binary or Latin-1 file escapes as a traceback.
    """
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('description = "caf\xe9"\n'.encode("latin-1"))
    out = tmp_path / "out"
    try:
        status = _main(["run", "--config", str(bad), "--out", str(out)])
    except UnicodeDecodeError as exc:  # pragma: no cover - would be a bug
        pytest.fail(f"uncaught {exc!r}")
    err = capsys.readouterr().err
    assert status == 2
    assert len(err.strip().splitlines()) == 1 and "latin1.toml" in err
    assert not out.exists() or not any(out.iterdir())


def test_cli_run_of_valid_config_without_a_step_does_not_crash(tmp_path, capsys):
    """A valid free-space config whose set-point equals the initial angle (no step) must run.

    Expected: status 0 with no step section in the metrics (there is no step to measure) or a
    one-line status-2 message, never an uncaught exception. Fails if the metrics of a run
    without a step raise.
    """
    out = tmp_path / "out"
    argv = ["run", "step-response", "--set", "command.setpoint_rad=[0.0]", "--out", str(out)]
    try:
        status = _main(argv)
    except ValueError as exc:
        pytest.fail(f"uncaught {exc!r}")
    err = capsys.readouterr().err
    assert status in (0, 2)
    assert "Traceback" not in err


# --------------------------------------------------------------------------------------------
# The installed console script
# --------------------------------------------------------------------------------------------


def _console_script() -> list[str]:
    script = Path(sys.executable).with_name("bionic-reflex")
    return [str(script)] if script.exists() else [sys.executable, "-m", "bionic_reflex.cli"]


def test_console_script_entry_point():
    """The ``bionic-reflex`` entry point works as a process: `list` exits 0 and names the paper
    scenarios; an unknown scenario exits 2 with one stderr line and no traceback.

    Fails if the entry point is not installed or wired to a wrong function (e.g. one whose
    return value is not used as the exit status).
    """
    ok = subprocess.run(
        [*_console_script(), "list"], capture_output=True, text=True, timeout=120, check=False
    )
    assert ok.returncode == 0, ok.stderr
    for name in PAPER_SCENARIOS:
        assert name in ok.stdout
    bad = subprocess.run(
        [*_console_script(), "show-config", "no-such-scenario"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert bad.returncode == 2
    assert "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    assert "no-such-scenario" in bad.stderr


@pytest.mark.parametrize("target", ["missing-dir/finger.xml", "a-directory"])
def test_export_mjcf_to_an_unwritable_target_is_a_user_error(target, tmp_path, capsys):
    """`export-mjcf NAME FILE` with FILE in a missing directory, or FILE a directory: status 2,
    one line naming FILE, and no file (temporary or not) left behind.

    Fails if the path is only discovered by the writer (a traceback) or a temporary file stays.
    """
    (tmp_path / "a-directory").mkdir()
    before = sorted(p.name for p in tmp_path.rglob("*"))
    status = _main(["export-mjcf", "slip-reflex", str(tmp_path / target)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "FILE" in err[0]
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_cli_config_that_is_not_a_regular_file_is_refused_at_once(kind, tmp_path, capsys):
    """A FIFO (which used to hang) or /dev/zero (a MemoryError traceback) as --config: exit 2,
    one line, without reading it.
    """
    if kind == "fifo":
        path = tmp_path / "c.toml"
        os.mkfifo(path)
    else:
        path = Path("/dev/zero")
        if not path.exists():  # pragma: no cover - exotic platform
            pytest.skip("no /dev/zero")
    status = _main(["show-config", "--config", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and str(path) in err[0] and "not a regular file" in err[0]


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs the proc filesystem")
@pytest.mark.parametrize(
    "argv",
    [
        ["run", "step-response", "--out", "/proc/bionic-reflex-out"],
        ["export-mjcf", "slip-reflex", "/proc/bionic-reflex.xml"],
    ],
)
def test_cli_target_on_the_proc_filesystem_is_refused_even_as_root(argv, capsys):
    """The proc filesystem takes no new files, even for root: exit 2 with one line naming the
    target, before any run (issue 8: a traceback, or a misleading "No such file").
    """
    status = _main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and argv[-1] in err[0] and "/proc" in err[0]
    assert "No such file" not in err[0]

"""What `bionic-reflex run` prints and names: headline tables against the run's own JSON, the
paper's claims beside them, "no slip" where nothing slipped, file names that carry the kind of
run, a quiet closed pipe, and help with defaults on every option."""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from bionic_reflex import cli, cli_parser
from bionic_reflex.runner import result_stem
from bionic_reflex.scenario.registry import REGISTRY

SRC = Path(__file__).resolve().parents[1] / "src"
# A headline value as printed: a number and its display unit.
_VALUE = re.compile(r"^(?P<number>-?[\d.]+(?:e[-+]\d+)?) (?P<unit>ms|mm|mm/s|N|%)$")
_FACTOR = {"ms": 1e3, "mm": 1e3, "mm/s": 1e3, "N": 1.0, "%": 1.0}


def _run(args: list[str], capsys) -> str:
    assert cli.main(["run", *args]) == 0
    return capsys.readouterr().out


def _table(out: str) -> dict[str, list[str]]:
    """The headline rows, label -> [value, claim...], split on runs of two spaces."""
    lines = out.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("figure"))
    rows = {}
    for line in lines[start + 1 :]:
        if line.startswith("  wrote") or not line.startswith("  "):
            break
        cells = [c.strip() for c in re.split(r"\s{2,}", line.strip())]
        rows[cells[0]] = cells[1:]
    return rows


def _number(cell: str, si: float) -> None:
    """``cell`` shows the SI value ``si`` in its display unit, to the 4 digits printed."""
    match = _VALUE.match(cell)
    assert match, cell
    shown = float(match["number"]) / _FACTOR[match["unit"]]
    assert shown == pytest.approx(si, rel=1e-3, abs=1e-12)


def test_force_tracking_table_shows_the_steps_with_the_paper_claims(tmp_path, capsys) -> None:
    out = _run(["force-tracking", "--out", str(tmp_path)], capsys)
    rows = _table(out)
    metrics = json.loads((tmp_path / "force-tracking.json").read_text())["metrics"]
    steps = metrics["force"]["force_steps"]
    assert len(rows) == 3 * len(steps) <= 12  # a compact table, not the metric dump
    assert "force_steps[0]" not in out and "steady_state_error" not in out
    for step in steps:
        name = f"{step['target_n']:g} N step"
        _number(rows[f"{name}: settling time (2 %)"][0], step["settling_time_2pct_s"])
        _number(rows[f"{name}: overshoot"][0], step["overshoot_pct"])
        # Physically: the ideal loop settles within the step's interval (s), and does not overshoot.
        assert 0.0 < step["settling_time_2pct_s"] < 5.0 and step["overshoot_pct"] < 1.0
        for key in ("settling time (2 %)", "overshoot", "steady error (RMS)"):
            claim = rows[f"{name}: {key}"][1]
            assert claim.startswith("Figs. 4-5: ") and claim.endswith(" ok"), claim


def test_slip_reflex_table_and_verbose_say_no_slip_where_nothing_slipped(tmp_path, capsys) -> None:
    out = _run(["slip-reflex", "--out", str(tmp_path), "--verbose"], capsys)
    rows = _table(out)
    metrics = json.loads((tmp_path / "slip-reflex.json").read_text())["metrics"]
    events = metrics["reflex"]["load_steps"]
    assert len(events) == 2
    for e in events:
        where = f"load at {e['time_s']:g} s"
        _number(rows[f"{where}: slip"][0], e["slip_distance_to_arrest_m"])
        _number(rows[f"{where}: arrest time"][0], e["slip_arrest_time_s"])
        _number(rows[f"{where}: reflex latency"][0], e["latency_s"])
        # Physically: arrested well before the next load step, after a slip of millimetres.
        assert 0.0 < e["slip_arrest_time_s"] < 5.0 and 1e-4 < e["slip_distance_to_arrest_m"] < 0.05
        assert rows[f"{where}: slip"][1].startswith("Fig. 6: ")
        assert rows[f"{where}: reflex latency"][1].startswith("abstract: ")
    assert rows["outcome"] == [metrics["grasp"]["outcome"]]
    peak = next(k for k in rows if k.startswith("peak contact force"))
    _number(rows[peak][0], metrics["grasp"]["peak_contact_force_n"])
    # Nothing slipped before the first load step: --verbose says so instead of "arrested yes".
    assert metrics["reflex"]["initial_interval"]["slipped"] is False
    line = next(ln for ln in out.splitlines() if "initial_interval.arrested" in ln)
    assert line.split()[1:] == ["n/a", "(no", "slip)"]
    assert "reflex.load_steps[1].creep_rate_m_s" in out  # every metric under --verbose


def test_grasp_and_lift_table_has_its_outcome_and_no_claims(tmp_path, capsys) -> None:
    out = _run(["grasp-and-lift", "--out", str(tmp_path)], capsys)
    rows = _table(out)
    metrics = json.loads((tmp_path / "grasp-and-lift.json").read_text())["metrics"]
    assert rows["outcome"] == [metrics["grasp"]["outcome"]]
    assert rows["lift: slip"] == ["no slip"] and rows["lift: arrest time"] == ["no slip"]
    assert "paper's claim" not in out  # the paper has no figure of this scenario
    assert len(rows) <= 14


def test_file_stems_carry_conditions_laws_and_backend() -> None:
    ft = REGISTRY["force-tracking"]
    assert result_stem(ft) == "force-tracking"
    assert result_stem(ft.with_conditions("ideal")) == "force-tracking"
    assert result_stem(ft.with_conditions("real-hand")) == "force-tracking--real-hand"
    assert result_stem(ft, "mujoco") == "force-tracking--mujoco"
    slip = REGISTRY["slip-reflex"]
    robust = slip.with_conditions("real-hand").with_overrides({"reflex.law": "robust"})
    assert result_stem(robust, "mujoco") == "slip-reflex--real-hand--robust-reflex--mujoco"
    # A preset with one key changed by --set still names the preset it was given.
    seeded = slip.with_conditions("real-hand").with_overrides({"sensors.seed": 5})
    assert result_stem(seeded) == "slip-reflex"
    assert result_stem(seeded, conditions="real-hand") == "slip-reflex--real-hand"
    # A registered real-hand scenario carries its preset in its name already.
    assert result_stem(REGISTRY["slip-reflex-real-hand"]) == "slip-reflex-real-hand"
    assert result_stem(ft.with_overrides({"contact.stiffness_n_per_m": 3000.0})) == ft.name


def test_a_run_of_another_kind_keeps_the_files_of_the_first(tmp_path, capsys) -> None:
    _run(["force-tracking", "--out", str(tmp_path)], capsys)
    ideal = (tmp_path / "force-tracking.csv").read_bytes()
    out = _run(["force-tracking", "--conditions", "real-hand", "--out", str(tmp_path)], capsys)
    assert "force-tracking--real-hand.csv" in out
    assert (tmp_path / "force-tracking.csv").read_bytes() == ideal
    assert (tmp_path / "force-tracking--real-hand-measured.png").is_file()
    # A rerun of the same kind replaces its own files, and says so when its settings differ.
    out = _run(["force-tracking", "--set", "impedance.desired_damping=150", "--out", str(tmp_path)],
               capsys)  # fmt: skip
    assert "replaced the files of an earlier force-tracking run with other settings" in out
    assert (tmp_path / "force-tracking.csv").read_bytes() != ideal
    assert len(list(tmp_path.glob("force-tracking*.csv"))) == 2


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}


def test_a_closed_pipe_ends_the_run_quietly(tmp_path) -> None:
    """`run ... | head -1`: no message, status 141 (128 + SIGPIPE), as a shell pipe reports."""
    command = (
        f"{sys.executable} -m bionic_reflex.cli run step-response force-tracking --out "
        f"{tmp_path} | head -n 1; echo \"status=${{PIPESTATUS[0]}}\""
    )
    done = subprocess.run(
        ["bash", "-c", command], capture_output=True, text=True, env=_env(), timeout=600
    )
    lines = done.stdout.splitlines()
    assert lines[0].startswith("running step-response")
    assert lines[-1] == "status=141"
    assert done.stderr == ""


@pytest.mark.parametrize(
    "argv", [["tune", "--example"], ["list"], ["show-config", "slip-reflex"], ["--help"]]
)
def test_output_into_a_pipe_closed_before_it_is_written_is_quiet(argv) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "bionic_reflex.cli", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=_env(),
    )
    proc.stdout.close()  # the reader is gone before the interpreter has even started
    err = proc.stderr.read()
    status = proc.wait(timeout=300)
    assert err == b""
    # argparse swallows the error of writing --help (its text may be gone with it): then 0.
    assert status == 141 or (argv == ["--help"] and status == 0)


def _options(parser: argparse.ArgumentParser, path: str = "bionic-reflex"):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _options(sub, f"{path} {name}")
        elif action.option_strings and not isinstance(
            action, (argparse._HelpAction, argparse._VersionAction)
        ):
            yield path, action


def test_every_option_of_every_subcommand_has_help_and_says_its_default() -> None:
    options = list(_options(cli_parser.parser()))
    commands = {path for path, _ in options}
    assert {"bionic-reflex run", "bionic-reflex tune", "bionic-reflex sweep"} <= commands
    assert len(options) > 40
    for path, action in options:
        where = f"{path} {action.option_strings[0]}"
        assert action.help and len(action.help) > 10, where
        if action.nargs != 0:  # an option with a value: its default is stated
            assert "default" in action.help, where
            if action.default not in (None, []):
                assert "%(default)s" in action.help, where

"""Sweeps and tunes on a pinch base, end to end through the CLI, against the single runs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from bionic_reflex import cli
from bionic_reflex.scenario.fields import ConfigError
from bionic_reflex.scenario.pinch_build import BuiltPinch
from bionic_reflex.study.sweep_spec import expand, load_spec
from bionic_reflex.study.tune_spec import load_tune_spec

DOCS = Path(__file__).resolve().parents[2] / "docs"
# Short runs: the lift at 0.3 s, a load step at 0.6 s, 1 s in all.
FIXED = {
    "simulation.duration_s": 1.0,
    "support.lift_time_s": 0.3,
    "object.mass_times_s": [0.0, 0.6],
    "object.mass_kg": [0.05, 0.07],
}


def _set_table(values: dict[str, object]) -> str:
    return "\n".join(f'"{k}" = {json.dumps(v)}' for k, v in values.items())


def _single(tmp_path: Path, name: str, settings: dict[str, object], capsys) -> dict[str, object]:
    """The metrics of ``run pinch-lift`` with ``settings`` (the JSON it writes)."""
    out = tmp_path / name
    args = ["run", "pinch-lift", "--out", str(out)]
    for key, value in settings.items():
        args += ["--set", f"{key}={json.dumps(value)}"]
    assert cli.main(args) == 0
    capsys.readouterr()
    metrics: dict[str, object] = json.loads((out / "pinch-lift.json").read_text())["metrics"]
    return metrics


def test_a_pinch_sweep_records_what_the_single_runs_measure(tmp_path, capsys) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(
        f'base = "pinch-lift"\n[set]\n{_set_table(FIXED)}\n[grid]\n'
        '"object.radius_m" = [0.019, 0.021]\n"object.mass_kg[1]" = [0.07, 0.3]\n'
    )
    out = tmp_path / "sweep"
    args = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-progress"]
    assert cli.main(args) == 0
    capsys.readouterr()
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [(float(r["object.radius_m"]), float(r["object.mass_kg[1]"])) for r in rows] == [
        (0.019, 0.07), (0.019, 0.3), (0.021, 0.07), (0.021, 0.3),
    ]  # fmt: skip
    for i, row in enumerate(rows):
        radius, load = float(row["object.radius_m"]), float(row["object.mass_kg[1]"])
        settings = {**FIXED, "object.radius_m": radius, "object.mass_kg": [0.05, load]}
        single = _single(tmp_path, f"single-{i}", settings, capsys)
        assert row["status"] == single["outcome"] == row["metrics.pinch.outcome"]
        for key in ("finger_slip_m", "thumb_slip_m", "object_rotation_max_rad",
                    "internal_force_final_n", "object_drop_m"):  # fmt: skip
            assert float(row[f"metrics.pinch.{key}"]) == pytest.approx(single[key], rel=1e-12)
        assert float(row["worst_contact_slip_m"]) == pytest.approx(
            max(single["finger_slip_m"], single["thumb_slip_m"]), rel=1e-12
        )
    # The swept keys act: the loads differ in their slip, and the heavy one is dropped (0.3 kg
    # at both radii and at 2 to 10 steps per period; 0.12 kg was at the edge, held or dropped
    # by the stepping).
    slips = [float(r["metrics.pinch.finger_slip_m"]) for r in rows]
    assert len(set(slips)) == 4
    assert [r["status"] for r in rows] == ["held", "dropped", "held", "dropped"]


def test_a_pinch_tune_scores_its_trials_as_the_single_runs_do(tmp_path, capsys) -> None:
    spec = tmp_path / "tune.toml"
    spec.write_text(
        f'base = "pinch-lift"\nseed = 4\nn_trials = 3\n[set]\n{_set_table(FIXED)}\n'
        '[params]\n"contact.friction_coefficient" = { low = 0.3, high = 0.9 }\n'
        '[objective]\nmetric = "contact_slip_m"\nstatistic = "max"\n'
        '[[constraints]]\nmetric = "internal_force_n"\nstatistic = "min"\nmin = 0.1\n'
    )
    out = tmp_path / "tune"
    assert cli.main(["tune", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    capsys.readouterr()
    trials = list(csv.DictReader((out / "trials.csv").open()))
    assert len(trials) == 3
    assert float(trials[0]["contact.friction_coefficient"]) == 0.5  # trial 0: the base's own
    best = min(trials, key=lambda t: float(t["objective"]))
    for trial in trials:
        mu = float(trial["contact.friction_coefficient"])
        settings = {**FIXED, "contact.friction_coefficient": mu}
        single = _single(tmp_path, f"t{trial['trial']}", settings, capsys)
        slip = max(single["finger_slip_m"], single["thumb_slip_m"])
        assert float(trial["objective"]) == pytest.approx(slip, rel=1e-12)
        assert float(trial["min(internal_force_n)"]) == pytest.approx(
            single["internal_force_final_n"], rel=1e-12
        )
    assert len({t["objective"] for t in trials}) == 3  # friction changes the slip
    text = (out / "best.toml").read_text()
    assert 'kind = "pinch"' in text
    assert f"friction_coefficient = {float(best['contact.friction_coefficient'])!r}" in text
    assert cli.main(["run", "--config", str(out / "best.toml"), "--out", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    ran = json.loads((tmp_path / "b" / "pinch-lift.json").read_text())["metrics"]
    assert max(ran["finger_slip_m"], ran["thumb_slip_m"]) == pytest.approx(
        float(best["objective"]), rel=1e-12
    )


def test_the_example_specs_expand_to_valid_pinch_runs() -> None:
    sweep = load_spec(DOCS / "sweeps" / "pinch-radius-x-friction.toml")
    runs = expand(sweep)  # builds every run: each fits between the fingers
    assert len(runs) == 9
    assert {r.values["object.radius_m"] for r in runs} == {0.018, 0.02, 0.022}
    tune = load_tune_spec(DOCS / "tune" / "pinch-grip.toml")
    assert [p.key for p in tune.params] == ["reflex.slip_gain_per_s", "reflex.safety_margin"]
    assert len(expand(tune.sweep)) == 3


def test_a_pinch_sweep_names_a_bad_key_and_writes_nothing(tmp_path, capsys) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text('base = "pinch-lift"\n[grid]\n"object.radius_mm" = [0.02, 0.021]\n')
    out = tmp_path / "sweep"
    assert cli.main(["sweep", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "object.radius_mm" in err[0]
    assert not out.exists()
    spec.write_text('base = "pinch-lift"\n[grid]\n"object.radius_m" = [0.02, 0.09]\n')
    assert cli.main(["sweep", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "object.radius_m" in err[0] and "fit" in err[0]
    assert not out.exists()


def test_a_pinch_sweep_replicates_over_the_sensor_seed(tmp_path) -> None:
    path = tmp_path / "spec.toml"
    path.write_text(
        'base = "pinch-lift-real-hand-robust"\n[grid]\n"contact.friction_coefficient" = [0.5]\n'
        '[replicates]\nn = 3\nkey = "simulation.sensor_seed"\nfirst_seed = 7\n'
    )
    built: dict[int, BuiltPinch] = {}
    runs = expand(load_spec(path), keep_built=built)  # type: ignore[arg-type]
    assert [r.overrides["simulation.sensor_seed"] for r in runs] == [7, 8, 9]
    # Each replicate's fingers get their own noise streams: the seed and the next.
    seeds = [[s.seed for s in built[r.run_id].sensors or ()] for r in runs]
    assert seeds == [[7, 8], [8, 9], [9, 10]]
    # The single finger's default key is no pinch key: the error names it.
    path.write_text(path.read_text().replace('key = "simulation.sensor_seed"\n', ""))
    with pytest.raises(ConfigError, match=r"sensors\.seed"):
        expand(load_spec(path))

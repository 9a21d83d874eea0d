"""Sweep specs: parsing, deterministic expansion, and bad input (one ConfigError each)."""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.scenario.registry import REGISTRY
from bionic_reflex.study.sweep_spec import (
    EXAMPLE_SPEC,
    base_config,
    expand,
    parse_spec,
    random_draws,
    run_config,
)

SPEC = """
base = "step-response"
seed = 7
[set]
"simulation.duration_s" = 0.05
[grid]
"impedance.desired_damping" = [150.0, 190.0, 250.0]
"impedance.desired_stiffness" = { linspace = [8000.0, 10000.0, 2] }
[random]
n_samples = 2
"finger.link_masses_kg[0]" = { uniform = [0.006, 0.008] }
"contact.stiffness_n_per_m" = { loguniform = [3000.0, 30000.0] }
[replicates]
n = 2
key = "simulation.integration_substeps"
first_seed = 1
"""


def test_expansion_is_the_documented_product_in_a_fixed_order() -> None:
    spec = parse_spec(SPEC)
    runs = expand(spec)
    assert spec.n_runs == len(runs) == 3 * 2 * 2 * 2
    assert [r.run_id for r in runs] == list(range(24))
    # Last axis fastest: replicate, then sample, then stiffness, then damping.
    assert [r.replicate for r in runs[:4]] == [0, 1, 0, 1]
    assert [r.overrides["simulation.integration_substeps"] for r in runs[:2]] == [1, 2]
    assert runs[0].values["impedance.desired_stiffness"] == 8000.0
    assert runs[4].values["impedance.desired_stiffness"] == 10000.0
    assert runs[8].values["impedance.desired_damping"] == 190.0
    # Common random numbers: sample j is the same draw at every grid point.
    key = "contact.stiffness_n_per_m"
    assert {runs[i].values[key] for i in (0, 4, 8, 20)} == {runs[0].values[key]}
    assert runs[0].values[key] != runs[2].values[key]
    # Deterministic: a second expansion of the same text gives the same runs.
    assert expand(parse_spec(SPEC)) == runs


def test_random_draws_follow_their_seed_and_bounds() -> None:
    spec = parse_spec(SPEC.replace("n_samples = 2", "n_samples = 400"))
    draws = random_draws(spec)
    assert draws.shape == (400, 2)
    assert np.all((draws[:, 0] >= 0.006) & (draws[:, 0] < 0.008))
    assert np.all((draws[:, 1] >= 3000.0) & (draws[:, 1] < 30000.0))
    # Log-uniform: the median sits near the geometric mean (9487 N/m), not the arithmetic one.
    assert 7500.0 < np.median(draws[:, 1]) < 12000.0
    np.testing.assert_array_equal(draws, random_draws(spec))
    other = parse_spec(SPEC.replace("seed = 7", "seed = 8"))
    assert not np.array_equal(random_draws(other)[:2], draws[:2])


def test_indexed_key_replaces_one_element_and_grid_forms() -> None:
    spec = parse_spec(
        'base = "slip-reflex"\n[grid]\n"object.mass_over_mu_kg[1]" = [0.06, 0.09]\n'
        '"contact.stiffness_n_per_m" = { logspace = [1000.0, 100000.0, 3] }\n'
        '"simulation.integration_substeps" = { linspace = [1, 3, 3] }\n'
    )
    runs = expand(spec, validate=False)
    assert spec.grid[1][1] == pytest.approx((1e3, 1e4, 1e5), rel=1e-12)
    config = run_config(base_config(spec), runs[-1])
    assert config.object.mass_over_mu_kg == (0.05, 0.09, 0.08)
    assert config.simulation.integration_substeps == 3
    assert isinstance(runs[1].values["simulation.integration_substeps"], int)


def test_example_spec_expands() -> None:
    spec = parse_spec(EXAMPLE_SPEC)
    assert spec.base in REGISTRY
    assert len(expand(spec, validate=False)) == spec.n_runs == 48


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[grid]\n"contact.stiffnes_n_per_m" = [1.0]', "unknown key 'contact.stiffnes_n_per_m'"),
        ('[grid]\n"sensor.seed" = [1]', "unknown key 'sensor.seed'"),
        ('[grid]\n"contact.stiffness_n_per_m" = []', "is empty"),
        ('[grid]\n"contact.stiffness_n_per_m" = { linspace = [1.0, 2.0, 0] }', "integer >= 1"),
        ('[grid]\n"contact.stiffness_n_per_m" = { logspace = [0.0, 2.0, 3] }', "must be > 0"),
        ('[random]\n"contact.stiffness_n_per_m" = { uniform = [2.0, 1.0] }', "low < high"),
        ('[random]\n"contact.stiffness_n_per_m" = { normal = [1e4, 0.0] }', "deviation must be"),
        ('[random]\n"contact.stiffness_n_per_m" = { loguniform = [0.0, 1.0] }', "low > 0"),
        ('[random]\n"contact.stiffness_n_per_m" = { beta = [1.0, 1.0] }', "must be one of"),
        ('[random]\nn_samples = 0\n"reflex.slip_gain_per_s" = { uniform = [1, 2] }', ">= 1"),
        ('[grid]\n"contact.stiffness_n_per_m" = [-5.0]', "contact.stiffness_n_per_m"),
        ('[grid]\n"simulation.integration_substeps" = [1.5]', "integer"),
        ('[replicates]\nn = 2\nkey = "sensors.sead"', "unknown key 'sensors.sead'"),
        ('[replicates]\nn = 2\nkey = "contact.stiffness_n_per_m"', "must be an integer key"),
        ("colour = 1", "unknown entry 'colour'"),
        (
            '[grid]\n"contact.stiffness_n_per_m" = [1e4, 2e4]\n[replicates]\nn = 2\n'
            'key = "contact.stiffness_n_per_m"',
            "more than one axis",
        ),
    ],
)
def test_bad_specs_are_one_config_error(text: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        expand(parse_spec('base = "step-response"\n' + text))
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_more_runs_than_the_maximum_need_confirmation() -> None:
    text = 'base = "step-response"\nmax_runs = 3\n[grid]\n"reflex.slip_gain_per_s" = [1, 2, 3, 4]'
    with pytest.raises(ConfigError, match="4 runs, more than max_runs = 3"):
        expand(parse_spec(text))
    assert len(expand(parse_spec(text), confirm_large=True)) == 4


def test_base_may_be_a_config_file_beside_the_spec_with_a_preset(tmp_path) -> None:
    from bionic_reflex.study.sweep_spec import load_spec

    (tmp_path / "soft.toml").write_text(
        'base = "step-response"\n[contact]\nstiffness_n_per_m = 3000.0\n', encoding="utf-8"
    )
    (tmp_path / "spec.toml").write_text(
        'base = "soft.toml"\nconditions = "ideal"\n[grid]\n"reflex.slip_gain_per_s" = [5.0]\n',
        encoding="utf-8",
    )
    spec = load_spec(tmp_path / "spec.toml")
    assert base_config(spec).contact.stiffness_n_per_m == 3000.0
    with pytest.raises(ConfigError, match="unknown conditions preset 'wet'"):
        base_config(parse_spec('base = "step-response"\nconditions = "wet"'))
    with pytest.raises(ConfigError, match="neither a registered scenario"):
        base_config(parse_spec('base = "no-such-scenario"'))


def test_default_replicate_key_is_the_sensor_seed() -> None:
    spec = parse_spec('base = "slip-reflex"\nseed = 5\n[replicates]\nn = 3\n')
    runs = expand(spec)
    base = base_config(spec)
    assert [run_config(base, r).sensors.seed for r in runs] == [5, 6, 7]


SCALE_SPEC = """
base = "slip-reflex"
conditions = "real-hand"
seed = 3
[scale]
noise = ["sensors.contact_force_noise_rms_n", "sensors.slip_velocity_noise_rms_m_s"]
friction = ["actuation.joint_coulomb_friction_n_m", "actuation.joint_static_friction_n_m[1]"]
[grid]
"scale.noise" = [0.5, 1.5]
[random]
n_samples = 2
"scale.friction" = { uniform = [0.5, 1.5] }
"""


def test_a_scale_factor_multiplies_every_key_it_names_by_one_value() -> None:
    """``scale.NAME`` sets each listed key to its preset value times the factor (a list key
    element by element, an indexed key alone); the factor, not the keys, is the table column."""
    spec = parse_spec(SCALE_SPEC)
    runs = expand(spec)
    base = base_config(spec)
    assert spec.axis_keys == ("scale.noise", "scale.friction")
    assert len(runs) == 4
    for run in runs:
        noise, friction = run.values["scale.noise"], run.values["scale.friction"]
        config = run_config(base, run)
        assert config.sensors.contact_force_noise_rms_n == pytest.approx(0.02 * noise)
        assert config.sensors.slip_velocity_noise_rms_m_s == pytest.approx(5e-4 * noise)
        assert config.actuation.joint_coulomb_friction_n_m == pytest.approx(
            tuple(2.5e-3 * friction for _ in range(3))
        )
        assert config.actuation.joint_static_friction_n_m == pytest.approx(
            (3e-3, 3e-3 * friction, 3e-3)
        )
        rate_noise = config.sensors.theta1_rate_noise_rms_rad_s
        assert rate_noise == base.sensors.theta1_rate_noise_rms_rad_s
        assert "scale.noise" not in run.overrides
    assert {r.values["scale.noise"] for r in runs} == {0.5, 1.5}
    assert 0.5 <= min(r.values["scale.friction"] for r in runs)
    assert max(r.values["scale.friction"] for r in runs) <= 1.5


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[scale]\nnoise = ["sensors.contact_force_noise_rms_n"]', "not swept by any axis"),
        ('[grid]\n"scale.noise" = [1.0]', "names no factor of [scale]"),
        ('[scale]\nNoise = ["contact.stiffness_n_per_m"]', "lower_case"),
        ('[scale]\nnoise = []\n[grid]\n"scale.noise" = [1.0]', "non-empty list"),
        (
            '[scale]\na = ["contact.stiffness_n_per_m"]\nb = ["contact.stiffness_n_per_m"]\n'
            '[grid]\n"scale.a" = [1.0]\n"scale.b" = [1.0]',
            "scaled by both",
        ),
        (
            '[scale]\na = ["contact.stiffness_n_per_m"]\n'
            '[grid]\n"scale.a" = [1.0]\n"contact.stiffness_n_per_m" = [1e4]',
            "both scaled by 'a' and swept",
        ),
        ('[scale]\na = ["contact.stiffnes_n_per_m"]\n[grid]\n"scale.a" = [1.0]', "unknown key"),
        ('[scale]\na = ["contact.stiffness_n_per_m"]\n[grid]\n"scale.a" = [-1.0]', "stiffness"),
        ('[scale]\na = ["reflex.law"]\n[grid]\n"scale.a" = [1.0]', "not a number"),
    ],
)
def test_bad_scale_factors_are_one_config_error(text: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        expand(parse_spec('base = "step-response"\n' + text))
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_the_real_hand_monte_carlo_specs_draw_the_same_conditions_for_both_laws() -> None:
    """docs/sweeps/real-hand-monte-carlo-{paper,robust}.toml: the same draws, +-50 % factors,
    10-100 % load steps, 3-30 kN/m, 1000 runs; only the base scenario differs."""
    from pathlib import Path

    from bionic_reflex.study.sweep_spec import load_spec

    root = Path(__file__).resolve().parents[2] / "docs" / "sweeps"
    paper = load_spec(root / "real-hand-monte-carlo-paper.toml")
    robust = load_spec(root / "real-hand-monte-carlo-robust.toml")
    assert (paper.base, robust.base) == ("slip-reflex-real-hand", "slip-reflex-real-hand-robust")
    assert paper.random == robust.random and paper.scales == robust.scales
    assert paper.n_runs == robust.n_runs == 1000
    draws = random_draws(paper)
    np.testing.assert_array_equal(draws, random_draws(robust))
    assert draws[:, :3].min() >= 0.5 and draws[:, :3].max() <= 1.5
    assert 0.055 <= draws[:, 3].min() and draws[:, 3].max() <= 0.1
    assert 3000.0 <= draws[:, 4].min() and draws[:, 4].max() <= 30000.0

"""The laws' "derive" keys: computed from the run's own sensors and rates at build time.

Contracts: a registered ``*-real-hand-robust`` scenario is its base scenario, the preset and
the law keys; choosing the laws with ``--set`` on the base builds the same controller; a sensor
key changed on a robust run retunes what the laws derive from it, while an explicit number is
kept; the paper's laws derive the values they had before; ``show-config`` shows each derived
number and its text loads back; and the touch thresholds the robust force law derives keep
noise from switching its phase (a Gaussian tail over the run's control periods).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import pytest
from baseline_params import describe

from bionic_reflex import cli
from bionic_reflex.control import tuning
from bionic_reflex.control.impedance import ImpedanceGains
from bionic_reflex.control.robust_force import RobustForceControl
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import from_dict
from bionic_reflex.scenario.derive import derived_values, resolved
from bionic_reflex.scenario.registry import REGISTRY

ROBUST = {"impedance.law": "robust", "reflex.law": "robust"}


def _laws(base: str) -> dict[str, str]:
    return ROBUST if REGISTRY[base].reflex.enabled else {"impedance.law": "robust"}


@pytest.mark.parametrize("base", ["force-tracking", "slip-reflex"])
def test_a_robust_scenario_is_its_base_the_preset_and_the_law_keys(base):
    """Same config but for name and description, and the same built parameters as choosing
    the laws with --set on the base under the preset."""
    registered = REGISTRY[f"{base}-real-hand-robust"]
    chosen = REGISTRY[base].with_conditions("real-hand").with_overrides(_laws(base))
    assert replace(chosen, name=registered.name, description=registered.description) == registered
    a, b = build(registered), build(chosen)
    for part in ("plant", "controller", "sensors", "options"):
        assert describe(getattr(a, part)) == describe(getattr(b, part)), part


def _thresholds(config):
    gains = build(config).controller.impedance.paper.gains
    return gains.contact_on_force_n, gains.contact_off_force_n


@pytest.mark.parametrize("sigma", [0.005, 0.02, 0.05])
def test_the_touch_thresholds_follow_the_force_noise_and_an_explicit_number_is_kept(sigma):
    """Oracle: the bias's size plus 2.5 and 5 sigma, floored at the paper's 10 and 20 mN; an
    explicit release threshold is kept and the touch threshold sits 2.5 sigma above it."""
    config = REGISTRY["force-tracking-real-hand-robust"].with_overrides(
        {"sensors.contact_force_noise_rms_n": sigma, "sensors.contact_force_bias_n": -0.004}
    )
    on, off = _thresholds(config)
    assert off == pytest.approx(max(0.01, 0.004 + 2.5 * sigma), rel=1e-12)
    assert on == pytest.approx(max(0.02, 0.004 + 5.0 * sigma), rel=1e-12)
    on, off = _thresholds(config.with_overrides({"impedance.contact_off_force_n": 0.3}))
    assert off == 0.3 and on == pytest.approx(0.3 + 2.5 * sigma, rel=1e-12)


def test_the_robust_laws_on_a_scenario_without_the_preset_integrate_at_10_khz():
    """At 2 kHz control the robust law steps the plant 5 times a period; the paper's law once;
    an explicit number is kept."""
    base = REGISTRY["force-tracking"].with_overrides({"simulation.control_rate_hz": 2000.0})
    assert build(base).options.integration_substeps == 1
    robust = base.with_overrides({"impedance.law": "robust"})
    assert build(robust).options.integration_substeps == 5
    explicit = robust.with_overrides({"simulation.integration_substeps": 3})
    assert build(explicit).options.integration_substeps == 3


@pytest.mark.parametrize("name", ["slip-reflex", "slip-reflex-real-hand", "grasp-and-lift"])
def test_the_papers_laws_derive_the_values_the_keys_had_before(name):
    """Under the paper's laws, with or without noise, every derived key is the parameter
    class's default (the paper's thresholds, margin 0, no slip lag, one plant step)."""
    c = resolved(REGISTRY[name])
    assert (c.impedance.contact_on_force_n, c.impedance.contact_off_force_n) == (0.02, 0.01)
    assert c.reflex.safety_margin == 0.0 and c.reflex.slip_lag_s == 0.0
    assert c.impedance.reference_lag_s == 0.023
    if "real-hand" not in name:
        assert c.simulation.integration_substeps == 1


def test_show_config_shows_each_derived_number_and_loads_back(tmp_path, capsys):
    """The written TOML keeps "derive" (so it stays tuned), with the number it ran with as a
    comment; read back, it is the same config."""
    argv = ["show-config", "force-tracking-real-hand-robust", "--set",
            "sensors.contact_force_noise_rms_n=0.05"]  # fmt: skip
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    line = next(x for x in text.splitlines() if x.startswith("contact_on_force_n = "))
    # 5 mN of bias + 5 sigma
    assert line.startswith('contact_on_force_n = "derive"  # 0.255, derived from ')
    assert "sensors.contact_force_noise_rms_n" in line
    config = REGISTRY["force-tracking-real-hand-robust"].with_overrides(
        {"sensors.contact_force_noise_rms_n": 0.05}
    )
    assert from_dict(tomllib.loads(text)) == config
    assert set(derived_values(config)) <= set(tuning.RULES)


# --- the touch thresholds from the noise ------------------------------------------------------


def _tail(z: float) -> float:
    """``P(N(0, 1) > z)``."""
    return 0.5 * math.erfc(z / math.sqrt(2.0))


def false_switches(config) -> tuple[float, float]:
    """From the noise alone: the expected false touches per run, and the chance that a release
    stays unseen for 3 periods.

    A free (or released) fingertip's true force is 0, so its measured force is the channel's
    bias plus white Gaussian noise of RMS sigma, rounded to the quantisation step ``q``. The law
    senses a touch when it reads at least ``f_on``: per period ``P = Q((f_on - q/2 - b) / sigma)``
    (``Q`` the Gaussian tail), so over the run's ``N`` control periods it expects ``N P``
    false touches. A release is seen when it reads at most ``f_off``; it stays unseen for a
    period with ``Q((f_off + q/2 - b) / sigma)``.
    """
    built = build(config)
    law = built.controller.impedance
    assert isinstance(law, RobustForceControl)
    gains: ImpedanceGains = law.paper.gains
    channel = built.sensors.contact_force
    sigma, bias, q = channel.noise_rms, channel.bias, channel.quantisation_step
    periods = built.options.duration_s / built.controller.control_period_s
    touch = periods * _tail((gains.contact_on_force_n - 0.5 * q - bias) / sigma)
    unseen = _tail((gains.contact_off_force_n + 0.5 * q - bias) / sigma) ** 3
    return touch, unseen


CASES = [
    (name, sigma)
    for name in ("force-tracking-real-hand-robust", "slip-reflex-real-hand-robust")
    for sigma in (0.005, 0.02, 0.05)
]


@pytest.mark.parametrize(("name", "sigma"), CASES)
def test_noise_does_not_switch_the_robust_laws_phase(name, sigma):
    """Expected false touches per run at most 0.05 (one run in 20), a release unseen for 3
    periods at most once in 10 000; and the touch threshold not so high that the noise could
    never reach it in a hundred runs (the rule is not merely "very large").
    """
    config = REGISTRY[name].with_overrides({"sensors.contact_force_noise_rms_n": sigma})
    touch, unseen = false_switches(config)
    assert touch <= 0.05, touch
    assert unseen <= 1e-4, unseen
    assert touch >= 1e-6 or sigma * 5.0 < 0.02  # at 5 sigma; the 20 mN floor above it


def test_a_release_threshold_at_1_sigma_of_the_noise_lets_noise_switch_the_phase():
    """The injected bug: the release threshold at 1 sigma (so the touch threshold at 3.5
    sigma) expects several false touches a run, and the test above rejects it; so does the
    touch threshold itself at 1 sigma."""
    config = REGISTRY["force-tracking-real-hand-robust"]
    sigma = config.sensors.contact_force_noise_rms_n
    touch, _ = false_switches(config.with_overrides({"impedance.contact_off_force_n": sigma}))
    assert touch > 1.0
    untuned = {"impedance.contact_on_force_n": sigma, "impedance.contact_off_force_n": sigma / 2}
    touch, _ = false_switches(config.with_overrides(untuned))
    assert touch > 1.0


def test_the_rule_with_its_release_at_1_sigma_is_rejected(monkeypatch):
    """The same bug injected in the rule itself (control/tuning.py)."""
    monkeypatch.setattr(tuning, "RELEASE_SIGMAS", 1.0)
    touch, _ = false_switches(REGISTRY["slip-reflex-real-hand-robust"])
    assert touch > 1.0


def test_the_reference_lag_is_the_force_loops_lag_and_an_explicit_number_is_kept():
    """Under real-hand (1 kHz, 50 Hz motor, force channel 2 ms late behind 100 Hz, the law's
    10 Hz force filter) the lag is T/2 + the three time constants + the delay, summed here by
    hand; a slower motor lengthens it by the difference of time constants; a number is kept."""
    c = resolved(REGISTRY["force-tracking-real-hand-robust"])
    tau = [1.0 / (2.0 * math.pi * hz) for hz in (50.0, 100.0, 10.0)]
    assert c.impedance.reference_lag_s == pytest.approx(0.5e-3 + 2e-3 + sum(tau), rel=1e-12)
    assert 0.022 < c.impedance.reference_lag_s < 0.024
    slow = resolved(REGISTRY["force-tracking-real-hand-robust"].with_overrides(
        {"actuation.motor_bandwidth_hz": 25.0}
    ))  # fmt: skip
    extra = 1.0 / (2.0 * math.pi * 25.0) - tau[0]
    assert slow.impedance.reference_lag_s - c.impedance.reference_lag_s == pytest.approx(extra)
    given = REGISTRY["force-tracking-real-hand-robust"].with_overrides(
        {"impedance.reference_lag_s": 0.03}
    )
    assert resolved(given).impedance.reference_lag_s == 0.03


def test_the_load_law_chosen_on_any_scenario_grips_with_its_40_percent_margin():
    """``--set reflex.law=load`` alone gives the law's margin; an explicit number is kept.

    With the paper's margin of 0 the law grips at the load it measures, at the edge of
    slipping: on grasp-and-lift under real-hand (seed 1000, 0.5 N preload, 0.1 s loading phase)
    the object then slid 7.5 mm at the lift and 14 mm at the 5 s step. With the 40 % margin it
    does not slip at the lift and slides well under a millimetre at the step.
    """
    base = REGISTRY["grasp-and-lift"].with_conditions("real-hand").with_overrides(
        {
            "impedance.law": "robust",
            "reflex.law": "load",
            "reflex.load_preload_n": 0.5,
            "object.lift_duration_s": 0.1,
            "sensors.seed": 1000,
            "simulation.duration_s": 6.0,
        }
    )
    assert resolved(base).reflex.safety_margin == 0.4
    assert resolved(base.with_overrides({"reflex.safety_margin": 0.1})).reflex.safety_margin == 0.1
    held = build(resolved(base)).simulate()
    edge = build(resolved(base.with_overrides({"reflex.safety_margin": 0.0}))).simulate()
    lift = base.object.lift_time_s
    at_lift = float(held.slip_distance_m[held.time_s < lift][-1])
    assert float(held.slip_distance_m[held.time_s < 5.0][-1]) - at_lift < 1e-4
    assert float(held.slip_distance_m[-1]) < 1e-3
    assert float(edge.slip_distance_m[edge.time_s < 5.0][-1]) > 3e-3

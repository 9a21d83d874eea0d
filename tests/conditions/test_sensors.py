"""The sensor model (conditions/sensors.py): properties of each non-ideality, and the seed.

Each test feeds :func:`sense` a known sequence of true values and checks the measured one
against what the module docstring states: noise of the set RMS, a delay of exactly the stated
number of periods, measurements on the quantisation grid, the exact first-order step response.
"""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from bionic_reflex.conditions.sensors import CHANNELS, SensorChannel, SensorModel, sense
from bionic_reflex.scenario.build import sensor_model
from bionic_reflex.scenario.config import ScenarioConfig, SensorsSection

PERIOD_S = 1e-3


def _measure(model: SensorModel, true_values: np.ndarray) -> np.ndarray:
    """Run :func:`sense` over ``true_values`` (n, channels); return the measurements."""
    n = true_values.shape[0]
    params = model.packed(PERIOD_S)
    noise = model.noise(n)
    filt, line = model.memory(PERIOD_S)
    out = np.empty_like(true_values)
    measured = np.zeros(len(CHANNELS))
    for k in range(n):
        sense(params, noise, k, filt, line, np.ascontiguousarray(true_values[k]), measured)
        out[k] = measured
    return out


def _only(channel: int, **settings: float) -> SensorModel:
    """A model with ``settings`` on channel ``channel`` and the others ideal."""
    channels = [SensorChannel() for _ in CHANNELS]
    channels[channel] = SensorChannel(**settings)
    return SensorModel(*channels, seed=7)


def test_ideal_sensors_pass_the_true_values_unchanged():
    """Ideal channels return exactly the input, including -0.0 and tiny values.

    Fails if the ideal path does arithmetic on the value (the ideal run must stay bit-identical).
    """
    x = np.array([[0.5, -0.0, 1e-300, -3.25, -0.0], [np.pi, 2.0, 5.0, 1e-17, 1e-300]])
    y = _measure(SensorModel(), x)
    assert np.array_equal(y.view(np.int64), x.view(np.int64))
    assert SensorModel().is_ideal


@pytest.mark.parametrize("channel", range(len(CHANNELS)))
def test_noise_rms_matches_the_setting_within_its_sampling_error(channel):
    """Over 20 000 periods the RMS of (measured - true) is sigma within 4 standard errors
    (sigma / sqrt(2 n)), and its mean is 0 within 4 sigma / sqrt(n).

    Fails if the noise is scaled wrongly, biased or correlated with the wrong channel.
    """
    sigma, n = 0.02, 20_000
    x = np.full((n, len(CHANNELS)), 0.3)
    y = _measure(_only(channel, noise_rms=sigma), x)
    error = y[:, channel] - x[:, channel]
    rms = float(np.sqrt(np.mean(error**2)))
    assert abs(rms - sigma) < 4.0 * sigma / math.sqrt(2.0 * n)
    assert abs(float(np.mean(error))) < 4.0 * sigma / math.sqrt(n)
    others = [c for c in range(len(CHANNELS)) if c != channel]
    assert np.array_equal(y[:, others], x[:, others])


@pytest.mark.parametrize(("delay_s", "periods"), [(0.001, 1), (0.0014, 1), (0.0015, 2), (0.02, 20)])
def test_delay_shifts_the_signal_by_exactly_the_stated_periods(delay_s, periods):
    """A ramp x_k = k comes out as x_{k-d}, with d = delay / T rounded to the nearest integer
    (halves up), and x_0 before the first d periods (the sensor rests at the initial value).

    Fails on an off-by-one in the delay line or a different rounding than the one documented.
    """
    n = 60
    x = np.zeros((n, len(CHANNELS)))
    x[:, 1] = np.arange(n, dtype=float)
    model = _only(1, delay_s=delay_s)
    assert model.delay_periods(PERIOD_S)[1] == periods
    y = _measure(model, x)[:, 1]
    expected = np.concatenate([np.zeros(periods), np.arange(n - periods, dtype=float)])
    assert np.array_equal(y, expected)


def test_quantisation_step_is_respected():
    """Every measurement is a multiple of the step q, within q/2 of the biased true value.

    Fails if quantisation truncates instead of rounding, or is applied before the bias.
    """
    q, bias = 1e-3, 2.5e-4
    x = np.zeros((2000, len(CHANNELS)))
    x[:, 2] = np.linspace(-0.3, 0.7, 2000)
    y = _measure(_only(2, quantisation_step=q, bias=bias), x)[:, 2]
    levels = y / q
    assert np.allclose(levels, np.round(levels), rtol=0, atol=1e-9)
    assert np.all(np.abs(y - (x[:, 2] + bias)) <= 0.5 * q + 1e-12)
    assert len(np.unique(np.round(levels))) > 990  # every level of the 1 N span is used


def test_bandwidth_gives_the_exact_first_order_step_response():
    """A unit step at k = 1 comes out as 1 - exp(-2 pi f_c k T) at the samples (to 1e-12).

    Fails if the filter coefficient is the forward-Euler one or the filter starts elsewhere.
    """
    fc = 50.0
    n = 200
    x = np.zeros((n, len(CHANNELS)))
    x[1:, 3] = 1.0
    y = _measure(_only(3, bandwidth_hz=fc), x)[:, 3]
    k = np.arange(n)
    expected = np.where(k >= 1, 1.0 - np.exp(-2.0 * np.pi * fc * k * PERIOD_S), 0.0)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-12)


def test_same_seed_same_noise_and_channels_draw_independent_streams():
    """The noise depends on the seed and the channel only: another channel's setting does not
    change it, another seed does.

    Fails if the channels share one generator (switching a channel on would shift the others).
    """
    a = _only(3, noise_rms=1e-3).noise(1000)[3]
    channels = [SensorChannel(noise_rms=0.5) for _ in CHANNELS]
    channels[3] = SensorChannel(noise_rms=1e-3)
    b = SensorModel(*channels, seed=7).noise(1000)[3]
    c = SensorModel(*channels, seed=8).noise(1000)[3]
    assert np.array_equal(a, b)
    assert not np.array_equal(b, c)


@pytest.mark.parametrize(
    ("settings", "needle"),
    [
        ({"noise_rms": -1e-3}, "contact_force_noise_rms_n"),
        ({"quantisation_step": -1.0}, "contact_force_quantisation_step_n"),
        ({"delay_s": -0.1}, "contact_force_delay_s"),
        ({"bandwidth_hz": 0.0}, "contact_force_bandwidth_hz"),
        ({"bias": math.nan}, "contact_force_bias_n"),
    ],
)
def test_bad_settings_name_the_config_key(settings, needle):
    """Non-physical settings raise ValueError naming the config key of the channel."""
    with pytest.raises(ValueError, match=needle):
        _only(2, **settings)


def test_check_rejects_bandwidth_above_nyquist_and_delay_longer_than_the_run():
    """f_c above 1/(2T) and a delay longer than the run are rejected, naming the key."""
    with pytest.raises(ValueError, match=r"theta1_rate_bandwidth_hz.*Nyquist"):
        _only(1, bandwidth_hz=501.0).check(PERIOD_S, 1.0)
    _only(1, bandwidth_hz=500.0).check(PERIOD_S, 1.0)
    with pytest.raises(ValueError, match=r"slip_velocity_delay_s.*longer than the run"):
        _only(3, delay_s=1.5).check(PERIOD_S, 1.0)


def test_config_section_has_exactly_the_keys_of_the_channels():
    """The ``[sensors]`` config section holds one key per channel setting, named as the sensor
    model names it in its messages, plus ``seed``; its defaults build the ideal model.

    Fails if a key is renamed in one place and not the other (a config error would then name a
    key the user cannot set).
    """
    expected = {"seed"}
    for name, unit in CHANNELS:
        expected |= set(SensorChannel().config_keys(name, unit).values())
    assert {f.name for f in fields(SensorsSection)} == expected
    assert sensor_model(ScenarioConfig()) == SensorModel()


@pytest.mark.parametrize(
    ("delay_s", "periods"), [(2.5e-3, 3), (3.5e-3, 4), (20.5e-3, 21), (2.0e-3, 2), (2.4999e-3, 2)]
)
def test_the_reflex_aligns_with_the_delay_the_sensor_applies(delay_s, periods):
    """The robust reflex lines its force history up with the slip channel's delay, so both must
    round a delay to the same whole number of periods. Halves go up in both (review finding:
    the reflex used Python's round(), which sends 2.5 periods to 2 while the sensor delays 3).
    """
    from bionic_reflex.control.robust_reflex import RobustReflexParams

    period = 1e-3
    model = SensorModel(slip_velocity=SensorChannel(delay_s=delay_s))
    assert model.delay_periods(period)[3] == periods
    assert RobustReflexParams(slip_lag_s=delay_s).alignment_periods(period) == periods


def test_noise_beyond_its_memory_bound_is_refused_before_anything_runs(tmp_path, capsys):
    """The noise of a run is drawn before it (32 bytes a control period), so 1e8 periods would
    take 3.2 GB although the loop's own bound allows them (review finding). Within the loop's
    bounds but past MAX_NOISY_PERIODS: exit 2, one line naming the keys, nothing written.
    """
    from bionic_reflex import cli
    from bionic_reflex.conditions.sensors import MAX_NOISY_PERIODS

    out = tmp_path / "out"
    duration = 1.5 * MAX_NOISY_PERIODS / 1000.0  # at the preset's 1 kHz
    argv = ["run", "slip-reflex-real-hand", "--out", str(out)]
    argv += ["--set", f"simulation.duration_s={duration}", "--set", "simulation.record_rate_hz=10"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "simulation.duration_s x control_rate_hz" in err[0], err
    assert "sensor noise" in err[0] and not out.exists()
    with pytest.raises(ValueError, match="sensor noise exceed the bound"):
        SensorModel(slip_velocity=SensorChannel(noise_rms=1e-3)).noise(MAX_NOISY_PERIODS + 2)


def test_the_tangential_channel_leaves_the_other_channels_noise_as_it_was():
    """Each existing channel's noise is ``default_rng([seed, i])`` whether or not the tangential
    channel (added last) is noisy, so existing noisy runs keep their streams for a seed.

    Fails if the new channel were inserted before the others or drew from a shared generator.
    """
    n = 500
    base = [SensorChannel(noise_rms=0.1 * (i + 1)) for i in range(len(CHANNELS) - 1)]
    quiet = SensorModel(*base, SensorChannel(), seed=11).noise(n)
    loud = SensorModel(*base, SensorChannel(noise_rms=0.3), seed=11).noise(n)
    for i in range(len(CHANNELS) - 1):
        oracle = 0.1 * (i + 1) * np.random.default_rng([11, i]).standard_normal(n)
        assert np.array_equal(quiet[i], oracle)
        assert np.array_equal(loud[i], oracle)
    assert np.all(quiet[-1] == 0.0)
    assert np.array_equal(loud[-1], 0.3 * np.random.default_rng([11, 4]).standard_normal(n))
    assert CHANNELS[-1] == ("tangential_force", "n")


def test_the_tangential_channel_has_every_non_ideality_of_the_others():
    """Delay and quantisation on the tangential channel act on it alone, as on any channel."""
    index = len(CHANNELS) - 1
    model = _only(index, delay_s=3e-3, quantisation_step=0.01)
    x = np.zeros((20, len(CHANNELS)))
    x[:, index] = np.where(np.arange(20) >= 5, 0.123, 0.0)
    x[:, 2] = 1.0
    y = _measure(model, x)
    assert np.array_equal(y[:, 2], x[:, 2])
    expected = np.where(np.arange(20) >= 8, 0.12, 0.0)
    np.testing.assert_allclose(y[:, index], expected, rtol=0, atol=1e-15)

"""The laws by name in the config: defaults, TOML round trip, bad input.

The paper's law stays the default of every paper scenario; ``impedance.law`` and
``reflex.law`` select the robust ones; a bad name or value exits 2 with one line naming the key.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bionic_reflex import cli
from bionic_reflex.conditions.sensors import SensorChannel, SensorModel, sense
from bionic_reflex.control.robust_force import RobustForceControl
from bionic_reflex.control.robust_reflex import RobustReflex
from bionic_reflex.scenario.build import build, sensor_model
from bionic_reflex.scenario.config import from_dict, to_toml
from bionic_reflex.scenario.derive import resolved
from bionic_reflex.scenario.registry import PAPER_SCENARIOS, REGISTRY


def _main(argv: list[str]) -> int:
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def test_paper_scenarios_keep_the_papers_laws_and_robust_ones_select_theirs():
    """Every paper scenario (and its real-hand twin) builds the paper's laws; the -robust
    scenarios build the robust ones, and their configs survive a TOML round trip."""
    import tomllib

    for name in (*PAPER_SCENARIOS, "force-tracking-real-hand", "slip-reflex-real-hand"):
        config = REGISTRY[name]
        assert config.impedance.law == "paper" and config.reflex.law == "paper"
        controller = build(config).controller
        assert not isinstance(controller.impedance, RobustForceControl)
        assert not isinstance(controller.reflex, RobustReflex)
    for name in ("force-tracking-real-hand-robust", "slip-reflex-real-hand-robust"):
        config = REGISTRY[name]
        controller = build(config).controller
        assert isinstance(controller.impedance, RobustForceControl)
        assert isinstance(controller.reflex, RobustReflex) == config.reflex.enabled
        assert from_dict(tomllib.loads(to_toml(config))) == config


@pytest.mark.parametrize(
    ("override", "needles"),
    [
        ("impedance.law=pid", ["impedance.law", "pid", "robust"]),
        ("reflex.law=neural", ["reflex.law", "neural", "robust"]),
        ("impedance.integral_rate_per_s=-5", ["impedance.integral_rate_per_s", "-5"]),
        ("reflex.detection_sigmas=0", ["reflex.detection_sigmas", "0"]),
        ("reflex.slip_lag_s=0.2", ["reflex.slip_lag_s", "64"]),
        ("reflex.slip_lag_s=derivee", ["reflex.slip_lag_s", "derivee", '"derive"']),
        ("reflex.slip_lag_s=-0.001", ["reflex.slip_lag_s", "-0.001"]),
        ("impedance.contact_off_force_n=-1", ["impedance.contact_off_force_n", "-1"]),
        ("impedance.contact_on_force_n=Derive", ["impedance.contact_on_force_n", "Derive"]),
        ("reflex.safety_margin=[0.1]", ["reflex.safety_margin", "0.1"]),
        ("simulation.integration_substeps=2.5", ["simulation.integration_substeps", "2.5"]),
        ("simulation.integration_substeps=0", ["simulation.integration_substeps", "0"]),
        # A derived number out of range names its key and what it was derived from.
        ("sensors.slip_velocity_delay_s=0.2", ["reflex.slip_lag_s", "derived from", "64"]),
    ],
)
def test_bad_law_input_exits_2_with_one_line(override, needles, tmp_path, capsys):
    """Exit status 2, one stderr line naming the key and the value, nothing written."""
    out = tmp_path / "out"
    status = _main(["run", "slip-reflex-real-hand-robust", "--set", override, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "Traceback" not in err[0]
    for needle in needles:
        assert needle in err[0], err[0]
    assert not out.exists()


def _mean_lag_s(channel: SensorChannel, period_s: float) -> float:
    """The mean lag of a channel's step response, ``T sum_k (1 - y_k)`` for a unit step.

    Measured by driving the compiled sensor (:func:`bionic_reflex.conditions.sensors.sense`) with
    a step on that channel alone; noise, bias and quantisation are off, so what remains is the
    channel's own filter and delay line.
    """
    clean = replace(channel, noise_rms=0.0, bias=0.0, quantisation_step=0.0)
    model = SensorModel(slip_velocity=clean)
    params = model.packed(period_s)
    filt, line = model.memory(period_s)
    noise = np.zeros((4, 0))
    measured = np.zeros(4)
    truth = np.zeros(4)
    lag = 0.0
    for k in range(int(2.0 / period_s)):
        truth[3] = 0.0 if k == 0 else 1.0
        sense(params, noise, k, filt, line, truth, measured)
        if k > 0:
            lag += (1.0 - measured[3]) * period_s
    return lag


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"sensors.slip_velocity_bandwidth_hz": 20.0, "sensors.contact_force_bandwidth_hz": 50.0},
        {"sensors.slip_velocity_delay_s": 0.005, "sensors.contact_force_delay_s": 0.0},
    ],
    ids=["real-hand", "slow-slip-filter", "short-delays"],
)
def test_slip_lag_is_the_difference_of_the_channels_step_response_lags(overrides):
    """The robust reflex's ``slip_lag_s`` is how much later the slip channel reports than the
    force channel: the difference of the two channels' mean step-response lags (delay plus the
    filter's own lag), measured on the compiled sensor, to 0.1 ms (a tenth of a 1 ms period). The
    discrete filter's lag is ``T / (exp(x) - 1) = tau - T/2 + T x/12`` with ``x = 2 pi f T``: the
    ``T/2`` cancels in the difference, and ``T x/12`` is at most 0.05 ms for the filters here
    (at most 100 Hz at 1 kHz).

    Fails if the lag leaves out either channel's filter (1.6 ms off under real-hand) or delay.
    """
    config = REGISTRY["slip-reflex-real-hand-robust"].with_overrides(overrides)
    period = 1.0 / config.simulation.control_rate_hz
    sensors = sensor_model(config)
    expected = _mean_lag_s(sensors.slip_velocity, period) - _mean_lag_s(
        sensors.contact_force, period
    )
    assert config.reflex.slip_lag_s == "derive"
    derived = resolved(config).reflex.slip_lag_s
    assert derived == pytest.approx(expected, abs=1e-4)
    assert build(config).controller.reflex.robust.slip_lag_s == derived


def test_a_slip_lag_without_the_filters_time_constants_is_rejected(monkeypatch):
    """The injected bug (each channel's lag taken as its delay alone) is 1.6 ms off under
    real-hand, far beyond the 0.1 ms the test above allows."""
    from bionic_reflex.control import tuning

    monkeypatch.setattr(tuning, "channel_lag_s", lambda delay_s, bandwidth_hz: delay_s)
    config = REGISTRY["slip-reflex-real-hand-robust"]
    sensors = sensor_model(config)
    period = 1.0 / config.simulation.control_rate_hz
    expected = _mean_lag_s(sensors.slip_velocity, period) - _mean_lag_s(
        sensors.contact_force, period
    )
    assert abs(resolved(config).reflex.slip_lag_s - expected) > 1e-3

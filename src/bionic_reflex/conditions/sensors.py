"""What the controller measures: noisy, biased, quantised, delayed, band-limited sensors.

Each of the five measured channels (``theta1``, its rate, the contact force, the slip velocity,
the tangential force) turns the true value ``x_k`` at control period ``k`` into the measurement
``y_k`` in this order:

1. **bandwidth**: a first-order low-pass of cut-off ``f_c``,
   ``s_k = s_{k-1} + a (x_k - s_{k-1})`` with ``a = 1 - exp(-2 pi f_c T)`` (the exact response
   of ``tau s_dot = x - s`` to an input held over the period ``T``); ``f_c = inf`` passes ``x``;
2. **delay**: ``d`` whole control periods, ``delay_s / T`` rounded to the nearest integer
   (halves up); the measurement at period ``k`` is the filtered value of period ``k - d``;
3. **bias and noise**: ``+ bias + sigma n_k`` with ``n_k`` standard normal, one independent
   stream per channel from the one seed (:meth:`SensorModel.noise`);
4. **quantisation**: rounded to the nearest multiple of the step ``q`` (halves up).

Before the run the sensors are at rest at the initial true values (the filter starts at
``x_0``, the delay line is filled with it). The noise is drawn on the controller's side before
the run, so every backend that feeds the controller sees the same noise sequence for a seed.
Defaults are ideal: ``y_k = x_k`` exactly, with no arithmetic on the value.

**The tangential (shear) channel** is the third axis of a 3-axis fingertip force sensor: the
friction force the object exerts on the fingertip along the face, in the face's tangent out of
the finger plane (the world's Z axis, the slip direction), positive along -Z, the way the load
pulls (the object's weight drags the fingertip down). While the object hangs and sticks it reads
the load the fingertip carries, ``mu m g`` (``m = m'/mu``; ``mu`` is
``object.friction_coefficient``); while it slips, the kinetic friction ``mu f_e``; while a
support holds the object (before ``object.lift_time_s``) or the object is fixed, 0. The in-plane
tangential axis reads 0 (the contact is frictionless in the finger plane) and is not a channel.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from bionic_reflex._jit import step_jit
from bionic_reflex._validation import OPEN_RATE, TIME, Range, check_field_ranges, param, range_error
from bionic_reflex.control.base import whole_periods
from bionic_reflex.model.finger import FloatArray

# The noise is drawn before the run (five float64 channels: 40 bytes a control period), so a run
# with noise is bounded tighter than the loop's own bound: 1e7 periods are 400 MB.
MAX_NOISY_PERIODS = 10_000_000

# The measured channels: (name, unit suffix of the config keys), in the packed order.
CHANNELS: tuple[tuple[str, str], ...] = (
    ("theta1", "rad"),
    ("theta1_rate", "rad_s"),
    ("contact_force", "n"),
    ("slip_velocity", "m_s"),
    ("tangential_force", "n"),
)
# The largest plausible noise, bias or quantisation step of each channel, in its unit.
CHANNEL_SPANS: dict[str, float] = {
    "theta1": math.pi,
    "theta1_rate": 1e3,
    "contact_force": 1e3,
    "slip_velocity": 10.0,
    "tangential_force": 1e3,
}
# Columns of the packed parameters.
_NOISE, _BIAS, _STEP, _DELAY, _ALPHA, _ACTIVE = range(6)


@dataclass(frozen=True)
class SensorChannel:
    """Non-idealities of one measured channel; values in the channel's unit.

    Parameters
    ----------
    noise_rms : float
        Standard deviation of the white measurement noise, >= 0.
    bias : float
        Constant offset added to the measurement.
    quantisation_step : float
        Resolution: the measurement is a multiple of it; 0 for none.
    delay_s : float
        Transport delay (s), >= 0; applied as a whole number of control periods.
    bandwidth_hz : float
        First-order cut-off frequency (Hz), > 0; ``inf`` for none.

    :class:`SensorModel` validates its channels, naming each value by its config key.
    """

    noise_rms: float = 0.0
    bias: float = 0.0
    quantisation_step: float = 0.0
    delay_s: float = 0.0
    bandwidth_hz: float = math.inf

    @staticmethod
    def ranges(span: float) -> dict[str, Range]:
        """The range of each field of a channel whose noise, bias and step are within ``span``.

        The bandwidth is also checked against the loop's Nyquist rate and the delay against the
        run (:meth:`SensorModel.check`).
        """
        return {
            "noise_rms": Range(0.0, span),
            "bias": Range(-span, span),
            "quantisation_step": Range(0.0, span),
            "delay_s": TIME,
            "bandwidth_hz": OPEN_RATE,  # inf: none
        }

    def config_keys(self, channel: str, unit: str) -> dict[str, str]:
        """Field name -> the config key of this channel, e.g. ``contact_force_noise_rms_n``."""
        return {
            "noise_rms": f"{channel}_noise_rms_{unit}",
            "bias": f"{channel}_bias_{unit}",
            "quantisation_step": f"{channel}_quantisation_step_{unit}",
            "delay_s": f"{channel}_delay_s",
            "bandwidth_hz": f"{channel}_bandwidth_hz",
        }

    @property
    def is_ideal(self) -> bool:
        """True if the channel passes the true value unchanged."""
        return (
            self.noise_rms == 0.0
            and self.bias == 0.0
            and self.quantisation_step == 0.0
            and self.delay_s == 0.0
            and math.isinf(self.bandwidth_hz)
        )


@dataclass(frozen=True)
class SensorModel:
    """The five measured channels and the seed of their noise.

    Parameters
    ----------
    theta1, theta1_rate, contact_force, slip_velocity, tangential_force : SensorChannel
        In rad, rad/s, N, m/s and N (the tangential force: module docstring).
    seed : int
        Seed of the noise (>= 0); the same seed gives the same noise on every backend.
    """

    theta1: SensorChannel = field(default_factory=SensorChannel)
    theta1_rate: SensorChannel = field(default_factory=SensorChannel)
    contact_force: SensorChannel = field(default_factory=SensorChannel)
    slip_velocity: SensorChannel = field(default_factory=SensorChannel)
    tangential_force: SensorChannel = field(default_factory=SensorChannel)
    seed: int = param(0, range=Range(0, 2**63 - 1))

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        for (name, unit), channel in zip(CHANNELS, self.channels(), strict=True):
            keys = channel.config_keys(name, unit)
            for f in fields(channel):
                value = getattr(channel, f.name)
                key = keys[f.name]
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ValueError(f"{key} must be a number, got {value!r}")
                if math.isnan(value) or (math.isinf(value) and f.name != "bandwidth_hz"):
                    raise ValueError(f"{key} must be finite, got {value!r}")
                if f.name == "bandwidth_hz" and not value > 0.0:
                    raise ValueError(f"{key} must be > 0 (inf for none), got {value!r}")
                if f.name in ("noise_rms", "quantisation_step", "delay_s") and value < 0.0:
                    raise ValueError(f"{key} must be >= 0, got {value!r}")
            ranges = SensorChannel.ranges(CHANNEL_SPANS[name])
            for f in fields(channel):
                message = range_error(keys[f.name], getattr(channel, f.name), ranges[f.name])
                if message is not None:
                    raise ValueError(message)
        check_field_ranges(self)

    @classmethod
    def from_channels(cls, channels: Sequence[SensorChannel], seed: int = 0) -> SensorModel:
        """The model of ``channels`` in the order of :data:`CHANNELS`, with ``seed``."""
        if len(channels) != len(CHANNELS):
            raise ValueError(f"expected {len(CHANNELS)} channels, got {len(channels)}")
        return cls(**dict(zip((name for name, _ in CHANNELS), channels, strict=True)), seed=seed)

    def channels(self) -> tuple[SensorChannel, ...]:
        """The channels in the packed order of :data:`CHANNELS`."""
        return (
            self.theta1,
            self.theta1_rate,
            self.contact_force,
            self.slip_velocity,
            self.tangential_force,
        )

    @property
    def is_ideal(self) -> bool:
        """True if every channel is ideal (the measurement is the true value)."""
        return all(c.is_ideal for c in self.channels())

    def delay_periods(self, control_period_s: float) -> tuple[int, ...]:
        """Delay of each channel in whole control periods (nearest integer, halves up)."""
        return tuple(whole_periods(c.delay_s, control_period_s) for c in self.channels())

    def check(self, control_period_s: float, duration_s: float) -> None:
        """Check the settings against the control loop and the run; ValueError names the key.

        A bandwidth must not exceed the loop's Nyquist rate ``1 / (2 T)``, a delay must not
        exceed the run's duration, and a run with noise must not exceed
        :data:`MAX_NOISY_PERIODS` control periods.
        """
        periods = duration_s / control_period_s
        if self.has_noise and periods > MAX_NOISY_PERIODS:
            raise ValueError(
                f"simulation.duration_s x control_rate_hz = {periods:.3g} control periods with "
                f"sensor noise exceeds the bound of {MAX_NOISY_PERIODS:.0e} per run (the noise "
                "is drawn before the run); shorten the run or lower the control rate"
            )
        nyquist = 0.5 / control_period_s
        for (name, unit), channel in zip(CHANNELS, self.channels(), strict=True):
            keys = channel.config_keys(name, unit)
            if channel.bandwidth_hz > nyquist and not math.isinf(channel.bandwidth_hz):
                raise ValueError(
                    f"{keys['bandwidth_hz']} = {channel.bandwidth_hz!r} Hz exceeds the Nyquist "
                    f"rate of the control loop ({nyquist:.6g} Hz); use at most that, or inf"
                )
            if channel.delay_s > duration_s:
                raise ValueError(
                    f"{keys['delay_s']} = {channel.delay_s!r} s is longer than the run "
                    f"(simulation.duration_s = {duration_s!r} s)"
                )

    def packed(self, control_period_s: float) -> np.ndarray:
        """Parameters for compiled code, (5, 6): noise, bias, step, delay, alpha, active."""
        out = np.zeros((len(CHANNELS), 6))
        delays = self.delay_periods(control_period_s)
        for i, channel in enumerate(self.channels()):
            alpha = (
                1.0
                if math.isinf(channel.bandwidth_hz)
                else -math.expm1(-2.0 * math.pi * channel.bandwidth_hz * control_period_s)
            )
            out[i] = (
                channel.noise_rms,
                channel.bias,
                channel.quantisation_step,
                float(delays[i]),
                alpha,
                0.0 if channel.is_ideal else 1.0,
            )
        return out

    @property
    def has_noise(self) -> bool:
        """Whether any channel has white noise (which is drawn before the run)."""
        return any(c.noise_rms > 0.0 for c in self.channels())

    def noise(self, n_periods: int) -> np.ndarray:
        """The noise of each channel at each control period, (5, n) in the channel's unit.

        Channel ``i`` draws from ``numpy.random.default_rng([seed, i])``, so its sequence depends
        on the seed and the channel only: a channel added at the end leaves the others' streams
        as they were. A channel without noise gets zeros. Without any noise the array is (5, 0),
        which compiled code treats as zero.
        """
        sigmas = [c.noise_rms for c in self.channels()]
        if not any(s > 0.0 for s in sigmas):
            return np.zeros((len(CHANNELS), 0))
        if n_periods > MAX_NOISY_PERIODS + 1:  # the initial sample is one more than the config
            raise ValueError(
                f"{n_periods:.3g} control periods with sensor noise exceed the bound of "
                f"{MAX_NOISY_PERIODS:.0e} per run"
            )
        out = np.zeros((len(CHANNELS), n_periods))
        for i, sigma in enumerate(sigmas):
            if sigma > 0.0:
                out[i] = sigma * np.random.default_rng([self.seed, i]).standard_normal(n_periods)
        return out

    def memory(self, control_period_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Fresh sensor memory ``(filter state (5,), delay line (5, max delay + 1))``."""
        depth = max(self.delay_periods(control_period_s)) + 1
        return np.zeros(len(CHANNELS)), np.zeros((len(CHANNELS), depth))


@step_jit
def sense(
    params: FloatArray, noise: FloatArray, k: int, filt: FloatArray, line: FloatArray,
    true_values: FloatArray, measured: FloatArray,
) -> None:  # fmt: skip
    """Measure the channels at control period ``k`` (compiled); fills ``measured``.

    ``filt`` and ``line`` are the sensor memory (:meth:`SensorModel.memory`), updated in place;
    at ``k == 0`` they are set to rest at ``true_values``.
    """
    depth = line.shape[1]
    slot = k % depth
    for c in range(true_values.shape[0]):
        x = true_values[c]
        if params[c, _ACTIVE] < 0.5:
            measured[c] = x
            continue
        if k == 0:
            filt[c] = x
            for j in range(depth):
                line[c, j] = x
        elif params[c, _ALPHA] >= 1.0:
            filt[c] = x
        else:
            filt[c] += params[c, _ALPHA] * (x - filt[c])
        line[c, slot] = filt[c]
        read = slot - int(params[c, _DELAY])  # delay < depth, so one wrap at most
        if read < 0:
            read += depth
        y = line[c, read] + params[c, _BIAS]
        if noise.shape[1] > 0:
            y += noise[c, k]
        step = params[c, _STEP]
        if step > 0.0:
            y = step * math.floor(y / step + 0.5)
        measured[c] = y


__all__ = ["CHANNELS", "SensorChannel", "SensorModel", "sense"]

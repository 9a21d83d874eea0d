"""The design of the load-following reflex: its keys, and what it derives from the sensors.

:func:`load_sensing` reads a run's ``[sensors]`` (noise, quantisation, delay, bandwidth of the
tangential, normal and slip channels) and :func:`kalman_design` turns one channel's figures
into the steady-state Kalman filter the compiled step runs (:mod:`.load_reflex`). Pure Python
and numpy: computed once, at build time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from bionic_reflex._validation import Range, check_field_ranges, param
from bionic_reflex.control.base import whole_periods

# Bounds of the friction estimate.
MU_MIN, MU_MAX = 0.05, 5.0


@dataclass(frozen=True)
class LoadReflexParams:
    """Design parameters of :class:`LoadReflex` (the sensor figures come from ``[sensors]``).

    Parameters
    ----------
    load_friction_estimate : float
        Initial ``mu_hat``, before any slip has measured it (> 0): a low value grips harder.
    load_tracking_hz : float
        Bandwidth of the load filter (Hz, > 0): the process noise is ``R T (2 pi f)^4``. Its
        settling time is how long a load must last to end the preload
        (:func:`load_settling_time_s`).
    load_detection_sigmas : float
        The slip channel's detection threshold in its noise RMS (> 0).
    load_slip_gain_n_s_per_m : float
        Slip boost per m/s above the threshold (N s/m, >= 0).
    load_slip_boost_limit : float
        Bound of the slip boost as a fraction of the holding force (>= 0).
    load_arrest_distance_m : float
        Distance (m, > 0) within which the arrest boost stops a measured slide: the grip
        surplus ``(m/mu)_hat v^2 / (2 d)`` whose extra friction decelerates the object at
        ``v^2 / (2 d)``, for the slip speed ``v`` above the threshold (it replaces the slip
        boost where it is the larger: a fast slide, not a load step's slow slip).
    load_release_time_s : float
        Time constant (s, > 0) with which the holding force follows a falling load; a rising
        load is followed at once.
    load_preload_n : float
        Grip force (N, >= 0) demanded until the load is measured, whatever the initial
        estimate (a light preload for a lift with a loading phase, ``object.lift_duration_s``);
        0: the initial estimate's holding force ``(1 + margin) m_0 g``.
    """

    load_friction_estimate: float = param(1.0, range=Range(MU_MIN, MU_MAX))
    load_tracking_hz: float = param(30.0, range=Range(0.0, 1e4, low_open=True))
    load_detection_sigmas: float = param(5.0, range=Range(0.0, 100.0, low_open=True))
    load_slip_gain_n_s_per_m: float = param(60.0, range=Range(0.0, 1e6))
    load_slip_boost_limit: float = param(0.1, range=Range(0.0, 100.0))
    load_arrest_distance_m: float = param(3e-3, range=Range(0.0, 1.0, low_open=True))
    load_release_time_s: float = param(0.2, range=Range(0.0, 100.0, low_open=True))
    load_preload_n: float = param(0.0, range=Range(0.0, 1e3))

    def __post_init__(self) -> None:
        check_field_ranges(self)


class ChannelLag(NamedTuple):
    """What the load law takes from one force channel: noise variance and lag."""

    variance: float  # N^2: noise RMS^2 + quantisation step^2 / 12
    alpha: float  # the channel's first-order filter coefficient per period (1: none)
    delay_periods: int
    time_constant_s: float  # of the filter; 0 for none


class LoadSensing(NamedTuple):
    """The sensor figures :class:`LoadReflex` is derived from (:func:`load_sensing`)."""

    tangential: ChannelLag
    normal: ChannelLag
    slip_noise_rms_m_s: float
    slip_lag_s: float  # how much later the slip channel reports than the tangential one


class SensorFigures(Protocol):
    """A sensor channel's figures (:class:`~bionic_reflex.conditions.sensors.SensorChannel`)."""

    @property
    def noise_rms(self) -> float:
        """White-noise RMS, in the channel's unit."""
        ...

    @property
    def quantisation_step(self) -> float:
        """Resolution, in the channel's unit (0: none)."""
        ...

    @property
    def delay_s(self) -> float:
        """Transport delay (s)."""
        ...

    @property
    def bandwidth_hz(self) -> float:
        """First-order cut-off (Hz; inf: none)."""
        ...


def _lag(channel: SensorFigures, period_s: float) -> ChannelLag:
    delay_periods = whole_periods(channel.delay_s, period_s)  # as the sensors round it
    fc = channel.bandwidth_hz
    alpha = 1.0 if math.isinf(fc) else -math.expm1(-2.0 * math.pi * fc * period_s)
    tau = 0.0 if math.isinf(fc) else 1.0 / (2.0 * math.pi * fc)
    variance = channel.noise_rms**2 + channel.quantisation_step**2 / 12.0
    return ChannelLag(variance, alpha, delay_periods, tau)


def load_sensing(
    tangential_force: SensorFigures,
    contact_force: SensorFigures,
    slip_velocity: SensorFigures,
    control_period_s: float,
) -> LoadSensing:
    """The load law's view of a run's sensors, derived at build time from ``[sensors]``.

    Pass the sensor model's channels (``SensorModel.tangential_force`` and so on).
    """
    tangential = _lag(tangential_force, control_period_s)
    normal = _lag(contact_force, control_period_s)
    slip = _lag(slip_velocity, control_period_s)
    slip_lag = (slip.delay_periods * control_period_s + slip.time_constant_s) - (
        tangential.delay_periods * control_period_s + tangential.time_constant_s
    )
    return LoadSensing(tangential, normal, slip_velocity.noise_rms, max(0.0, slip_lag))


def kalman_design(lag: ChannelLag, tracking_hz: float, period_s: float) -> np.ndarray:
    """``(A row-major (9,), K (3,))`` of the steady-state filter of one channel, concatenated.

    :func:`kalman_fixed_point` says how.
    """
    big_a, gain, _ = kalman_fixed_point(lag, tracking_hz, period_s)
    return np.concatenate([big_a.ravel(), gain])


def estimate_rms(lag: ChannelLag, tracking_hz: float, period_s: float) -> float:
    """The steady-state filter's error RMS of its estimate of the force (N): ``sqrt(P_00)``."""
    return float(math.sqrt(kalman_fixed_point(lag, tracking_hz, period_s)[2][0, 0]))


def load_settling_time_s(tracking_hz: float) -> float:
    """The load filter's settling time (s): how long a load must last to end the preload.

    The filter's continuous poles are those of ``s^2 + sqrt(2) omega s + omega^2``
    (:func:`kalman_fixed_point`: ``omega = 2 pi
    tracking_hz``, damping ``zeta = 1/sqrt 2``); the usual 2 % settling time is
    ``4 / (zeta omega)``.
    """
    return 4.0 * math.sqrt(2.0) / (2.0 * math.pi * tracking_hz)


def kalman_fixed_point(
    lag: ChannelLag, tracking_hz: float, period_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, K, P)`` of the steady-state filter of one channel, ``P`` the corrected covariance.

    State ``(x, x_dot, s)``; ``s`` the sensor filter's state, measured. White-noise
    acceleration of density ``q = R T omega^4`` (``omega = 2 pi tracking_hz``), which puts the
    continuous filter's bandwidth at ``omega``; the discrete ``Q`` is its exact integral over a
    period, entering ``s`` through ``a``. ``R`` is floored at 1e-12 N^2 (an ideal channel).
    """
    t, a = period_s, lag.alpha
    big_a = np.array([[1.0, t, 0.0], [0.0, 1.0, 0.0], [a, a * t, 1.0 - a]])
    r = max(lag.variance, 1e-12)
    q = r * t * (2.0 * math.pi * tracking_hz) ** 4
    q2 = q * np.array([[t**3 / 3.0, t**2 / 2.0], [t**2 / 2.0, t]])
    m = np.array([[1.0, 0.0], [0.0, 1.0], [a, 0.0]])
    big_q = m @ q2 @ m.T
    c = np.array([0.0, 0.0, 1.0])
    p = np.eye(3) * r
    gain = np.zeros(3)
    for _ in range(20_000):
        p_pred = big_a @ p @ big_a.T + big_q
        new_gain = p_pred @ c / (c @ p_pred @ c + r)
        p = (np.eye(3) - np.outer(new_gain, c)) @ p_pred
        if np.allclose(new_gain, gain, rtol=1e-13, atol=0.0):
            gain = new_gain
            break
        gain = new_gain
    return big_a, gain, p


__all__ = [
    "MU_MAX",
    "MU_MIN",
    "ChannelLag",
    "LoadReflexParams",
    "LoadSensing",
    "SensorFigures",
    "estimate_rms",
    "kalman_design",
    "kalman_fixed_point",
    "load_sensing",
    "load_settling_time_s",
]

"""The targets of a reflex that holds on a real hand, as checks: plain functions of a run.

Each check takes the scenario's config and the run's result, measures one target and returns a
:class:`ClaimCheck` (what was measured, the limit, met or not). A run that cannot support the
claim (non-finite samples, no force step or load step to measure, no estimate, a load step
without a sample before it) raises :class:`BrokenRunError` instead of passing or failing
quietly, so a check never reports success on a run that did not happen.

:func:`minimum_slip_distance_m` is the physical bound on slip per event for a given slip-sensor
lag, motor bandwidth and allowed overshoot (docs/robust-laws.md).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np

from bionic_reflex.analysis.metrics import HELD_SLIDE_M, SLIP_ARRESTED_M_S
from bionic_reflex.model.friction import STANDARD_GRAVITY_M_S2
from bionic_reflex.model.schedule import Schedule
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.scenario.derive import number
from bionic_reflex.sim.result import SimulationResult

# The window before the next event over which a grip is "at rest" or "settled" (s).
REST_WINDOW_S = 0.5


class BrokenRunError(ValueError):
    """The run cannot support the claim; the message says why."""


class ClaimCheck(NamedTuple):
    """One measured target.

    Attributes
    ----------
    name : str
        The target, with its unit.
    measured : tuple of float
        The worst value per event (or one value), in the unit of ``limit``.
    limit : float
        The target's bound.
    met : bool
        True if every measured value is within the bound.
    """

    name: str
    measured: tuple[float, ...]
    limit: float
    met: bool


def _check_finite(result: SimulationResult, *columns: str) -> None:
    if result.time_s.size < 2:
        raise BrokenRunError("the run has fewer than two samples")
    for name in columns:
        values = getattr(result, name)
        if not np.all(np.isfinite(values)):
            raise BrokenRunError(f"{name} has non-finite samples")


def _force_steps(
    config: ScenarioConfig, result: SimulationResult
) -> list[tuple[float, float, float]]:
    """(start, end, target) of each positive desired-force level held 0.5 s or more in the run."""
    if config.reflex.enabled or not config.contact.enabled:
        raise BrokenRunError("force claims need a force-tracking run (contact, no reflex)")
    force = Schedule(config.command.force_times_s, config.command.force_n, "force_n")
    end = float(result.time_s[-1]) + 1e-12
    times = [float(t) for t in force.times_s]
    steps = []
    for i, (t0, value) in enumerate(zip(times, force.values, strict=True)):
        t1 = min(times[i + 1], end) if i + 1 < len(times) else end
        if value > 0.0 and t1 - t0 >= REST_WINDOW_S:
            steps.append((t0, t1, float(value)))
    if not steps:
        raise BrokenRunError("the run has no force level held long enough to settle")
    return steps


def _windows(
    config: ScenarioConfig, result: SimulationResult, starts: list[float]
) -> Iterator[tuple[float, float]]:
    end = float(result.time_s[-1]) + 1e-12
    edges = [*starts, end]
    for i, t0 in enumerate(starts):
        yield t0, min(edges[i + 1], end)


def force_settling_claim(
    config: ScenarioConfig, result: SimulationResult, limit_s: float = 0.1, band: float = 0.02
) -> ClaimCheck:
    """2 % settling time (s) of the true contact force after each force step, within ``limit_s``.

    A step that never settles counts as infinite.
    """
    _check_finite(result, "contact_force_n")
    times = []
    for t0, t1, target in _force_steps(config, result):
        w = (result.time_s >= t0) & (result.time_s < t1)
        t, f = result.time_s[w], result.contact_force_n[w]
        outside = np.nonzero(np.abs(f - target) > band * target)[0]
        if outside.size == 0:
            times.append(0.0)
        elif outside[-1] + 1 >= f.size:
            times.append(math.inf)
        else:
            times.append(float(t[outside[-1] + 1] - t0))
    return ClaimCheck("force settling 2 % (s)", tuple(times), limit_s, max(times) <= limit_s)


def force_rest_error_claim(
    config: ScenarioConfig, result: SimulationResult, limit: float = 0.02
) -> ClaimCheck:
    """RMS force error at rest over the last 0.5 s of each level, as a fraction of the target."""
    _check_finite(result, "contact_force_n")
    errors = []
    for _, t1, target in _force_steps(config, result):
        w = (result.time_s >= t1 - REST_WINDOW_S) & (result.time_s < t1)
        e = result.contact_force_n[w] - target
        errors.append(float(np.sqrt(np.mean(e * e)) / target))
    met = max(errors) <= limit
    return ClaimCheck("force error at rest (RMS fraction)", tuple(errors), limit, met)


class _Event(NamedTuple):
    t0: float
    t1: float
    mass_kg: float
    window: np.ndarray


def _load_events(config: ScenarioConfig, result: SimulationResult) -> list[_Event]:
    if not (config.reflex.enabled and config.object.can_slip):
        raise BrokenRunError("reflex claims need a run with the reflex and a slipping object")
    _check_finite(result, "contact_force_n", "slip_velocity_m_s", "slip_distance_m")
    mass = Schedule(config.object.mass_over_mu_times_s, config.object.mass_over_mu_kg)
    end = float(result.time_s[-1])
    starts = [t for t in mass.step_times_s if 0.0 < t < end]
    if not starts:
        raise BrokenRunError("the run has no load step to measure")
    events = []
    for t0, t1 in _windows(config, result, starts):
        if not np.any(result.time_s < t0):
            raise BrokenRunError(f"no sample before the load step at {t0} s")
        w = (result.time_s >= t0) & (result.time_s < t1)
        events.append(_Event(t0, t1, float(mass(t0)), w))
    return events


def slip_arrest_claim(
    config: ScenarioConfig, result: SimulationResult, limit_s: float = 0.06
) -> ClaimCheck:
    """Time (s) from each load step until the slip stays below 1 mm/s, within ``limit_s``."""
    times = []
    for ev in _load_events(config, result):
        t, v = result.time_s[ev.window], result.slip_velocity_m_s[ev.window]
        fast = np.nonzero(v >= SLIP_ARRESTED_M_S)[0]
        if fast.size == 0:
            times.append(0.0)
        elif fast[-1] + 1 >= v.size:
            times.append(math.inf)
        else:
            times.append(float(t[fast[-1] + 1] - ev.t0))
    return ClaimCheck("slip arrest (s)", tuple(times), limit_s, max(times) <= limit_s)


def slip_distance_claim(
    config: ScenarioConfig, result: SimulationResult, limit_m: float = 1.0e-3
) -> ClaimCheck:
    """Slip distance (m) between each load step and the next, within ``limit_m``."""
    dist = []
    for ev in _load_events(config, result):
        z = result.slip_distance_m[ev.window]
        dist.append(float(z[-1] - z[0]))
    return ClaimCheck("slip distance per event (m)", tuple(dist), limit_m, max(dist) <= limit_m)


def grip_overshoot_claim(
    config: ScenarioConfig, result: SimulationResult, limit: float = 0.3
) -> ClaimCheck:
    """Peak grip force over the new holding force, minus 1, after each load step.

    The new holding force is the grip the hand means to hold the new load with,
    ``(1 + reflex.safety_margin) m_after g``: fixed by the load and the margin, so a law that
    settles too high cannot hide its peak behind its own settled force (a review finding: the
    claim divided by the median force before the next event). A dropped object fails the claim.
    """
    over = []
    for ev in _load_events(config, result):
        f = result.contact_force_n[ev.window]
        z = result.slip_distance_m[ev.window]
        if z[-1] - z[0] > HELD_SLIDE_M:
            over.append(math.inf)
            continue
        margin = number(config, "reflex.safety_margin")
        holding = (1.0 + margin) * ev.mass_kg * config.object.gravity_m_s2
        over.append(float(np.max(f) / holding - 1.0))
    met = max(over) <= limit
    return ClaimCheck("grip overshoot (fraction of holding)", tuple(over), limit, met)


def _estimate(result: SimulationResult) -> np.ndarray:
    m_hat = result.m_over_mu_estimate_kg
    if not np.all(np.isfinite(m_hat)):
        raise BrokenRunError("m_over_mu_estimate_kg has non-finite samples (no reflex?)")
    return m_hat


def estimate_after_event_claim(
    config: ScenarioConfig, result: SimulationResult, limit: float = 0.1
) -> ClaimCheck:
    """``|m_hat - m| / m`` at the last sample before the next event, within ``limit``."""
    m_hat = _estimate(result)
    errors = []
    for ev in _load_events(config, result):
        last = np.nonzero(ev.window)[0][-1]
        errors.append(float(abs(m_hat[last] - ev.mass_kg) / ev.mass_kg))
    return ClaimCheck("estimate error after each event", tuple(errors), limit, max(errors) <= limit)


def _held(result: SimulationResult) -> bool:
    return bool(
        result.slip_distance_m[-1] - result.slip_distance_m[0] <= HELD_SLIDE_M
        and result.slip_velocity_m_s[-1] < SLIP_ARRESTED_M_S
    )


def _constant_object(config: ScenarioConfig, result: SimulationResult) -> float:
    if not (config.reflex.enabled and config.object.can_slip):
        raise BrokenRunError("estimate claims need a run with the reflex and a slipping object")
    _check_finite(result, "contact_force_n", "slip_velocity_m_s", "slip_distance_m")
    values = set(config.object.mass_over_mu_kg)
    if len(values) != 1:
        raise BrokenRunError("this claim needs a constant m/mu (no load step)")
    return float(config.object.mass_over_mu_kg[0])


def estimate_bounded_claim(
    config: ScenarioConfig,
    result: SimulationResult,
    after_s: float = 2.0,
    limit: float = 0.1,
) -> ClaimCheck:
    """Over a hold of a constant object: ``max |m_hat - m| / m`` after ``after_s`` (s).

    The estimate must stay bounded while the object sticks under sensor noise; a dropped
    object fails.
    """
    m = _constant_object(config, result)
    m_hat = _estimate(result)
    w = result.time_s >= after_s
    if not np.any(w):
        raise BrokenRunError(f"the run ends before {after_s} s")
    worst = float(np.max(np.abs(m_hat[w] - m)) / m) if _held(result) else math.inf
    return ClaimCheck("estimate drift while holding", (worst,), limit, worst <= limit)


def estimate_recovery_claim(
    config: ScenarioConfig, result: SimulationResult, limit: float = 0.1
) -> ClaimCheck:
    """From a wrong initial estimate: ``|m_hat - m| / m`` at the end, object held."""
    m = _constant_object(config, result)
    m_hat = _estimate(result)
    error = float(abs(m_hat[-1] - m) / m) if _held(result) else math.inf
    return ClaimCheck("estimate error after recovery", (error,), limit, error <= limit)


def relaxation_claim(
    config: ScenarioConfig,
    result: SimulationResult,
    within_s: float = 2.0,
    band: float = 0.1,
) -> ClaimCheck:
    """From above: the time (s) after which the grip stays within ``band`` of ``(1+margin) m g``.

    The object must be held; a grip that never enters the band counts as infinite.
    """
    m = _constant_object(config, result)
    target = (1.0 + number(config, "reflex.safety_margin")) * m * config.object.gravity_m_s2
    f = result.contact_force_n
    outside = np.nonzero(np.abs(f - target) > band * target)[0]
    if not _held(result) or (outside.size and outside[-1] + 1 >= f.size):
        t = math.inf
    elif outside.size == 0:
        t = 0.0
    else:
        t = float(result.time_s[outside[-1] + 1] - result.time_s[0])
    return ClaimCheck("grip relaxed to (1 + margin) m g (s)", (t,), within_s, t <= within_s)


def detection_time_s(
    acceleration_m_s2: float, threshold_m_s: float, filter_bandwidth_hz: float = math.inf
) -> float:
    """When a slip that accelerates from rest at ``a_0`` is seen above ``threshold`` (s).

    Without a filter, ``threshold / a_0``. Through a first-order filter of time constant
    ``tau``, the measured ramp is ``a_0 (t - tau (1 - exp(-t / tau)))``, which crosses the
    threshold earlier than a pure lag of ``tau`` would (``tau + threshold / a_0``); solved by
    bisection. The sensor's delay comes on top.
    """
    direct = threshold_m_s / acceleration_m_s2
    if math.isinf(filter_bandwidth_hz):
        return direct
    tau = 1.0 / (2.0 * math.pi * filter_bandwidth_hz)
    low, high = direct, direct + tau  # the measured ramp lags the true one by at most tau

    def seen(t: float) -> float:
        return acceleration_m_s2 * (t + tau * math.expm1(-t / tau)) - threshold_m_s

    for _ in range(100):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if seen(mid) < 0.0 else (low, mid)
    return 0.5 * (low + high)


def minimum_slip_distance_m(
    mass_before_kg: float,
    mass_after_kg: float,
    safety_margin: float,
    slip_lag_s: float,
    detection_threshold_m_s: float,
    motor_bandwidth_hz: float,
    overshoot: float,
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
    step_s: float = 1e-5,
    slip_filter_bandwidth_hz: float = math.inf,
) -> tuple[float, float]:
    """The least slip (m) and its duration (s) of a load step, for any reflex of this kind.

    The grip holds ``(1 + margin) m_before g`` when the load steps to ``m_after``. No reflex
    can know of the slip before its measured velocity crosses the detection threshold: after
    the channel's delay ``slip_lag_s`` plus :func:`detection_time_s` (through the channel's
    first-order filter, if ``slip_filter_bandwidth_hz`` is given). The best it can then do is
    command the highest grip the overshoot target allows, ``(1 + overshoot)(1 + margin)
    m_after g``, which the motor delivers through its first-order lag. Integrates the object's
    motion until it stops. The assumptions are the margin, the threshold and the overshoot cap
    given: a reflex with a larger margin or cap, or a lower threshold, can slide less.
    """
    g = gravity_m_s2
    f0 = (1.0 + safety_margin) * mass_before_kg * g
    f_max = (1.0 + overshoot) * (1.0 + safety_margin) * mass_after_kg * g
    a0 = g - f0 / mass_after_kg
    if a0 <= 0.0:
        return 0.0, 0.0
    t_detect = slip_lag_s + detection_time_s(a0, detection_threshold_m_s, slip_filter_bandwidth_hz)
    tau = 0.0 if math.isinf(motor_bandwidth_hz) else 1.0 / (2.0 * math.pi * motor_bandwidth_hz)
    t = v = z = 0.0
    while True:
        if t < t_detect:
            f = f0
        elif tau == 0.0:
            f = f_max
        else:
            f = f0 + (f_max - f0) * -math.expm1(-(t - t_detect) / tau)
        v += (g - f / mass_after_kg) * step_s
        t += step_s
        if v <= 0.0:
            return z, t
        z += v * step_s


__all__ = [
    "BrokenRunError",
    "ClaimCheck",
    "detection_time_s",
    "estimate_after_event_claim",
    "estimate_bounded_claim",
    "estimate_recovery_claim",
    "force_rest_error_claim",
    "force_settling_claim",
    "grip_overshoot_claim",
    "minimum_slip_distance_m",
    "relaxation_claim",
    "slip_arrest_claim",
    "slip_distance_claim",
]

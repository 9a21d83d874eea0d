"""The paper's figure claims as plain functions of a result: accept the real run, reject others.

Each function takes the :class:`~bionic_reflex.sim.result.SimulationResult` of the scenario its
figure shows and returns a :class:`ClaimCheck`: the quantities the claim rests on, each measured
from the recorded arrays and bounded on both sides. It never reads the config, so a bug in what is
built from a config that still reads the paper's values is noticed. What each figure claims
(docs/guide/interpretations.md):

* Fig. 3 (:func:`fig3_step_response`): "position tracking is in near real time";
* Figs. 4-5 (:func:`fig4_5_force_tracking`): the force "almost follows the input", the error
  "quickly settles down to zero";
* Fig. 6 (:func:`fig6_slip_arrest`): the slip velocity "becomes zero in near real time";
* Fig. 7 (:func:`fig7_estimate`): the estimates are "almost equal to the original";
* abstract (:func:`abstract_reflex_latency`): reflex response time "of the order of
  milliseconds".

**Where the bounds come from.** Each bound is ``reference +/- margin``. The reference is the
quantity measured on the built-in model at the registered settings (10 kHz control, one RK4 step
per period, 1 kHz record). The margin is what the numerics justify, from the convergence study of
``benchmarks/claim_margins.py``: twice the larger of the change when the integration step is
halved and the difference to the MuJoCo backend (full 3-joint finger, soft contact and soft
coupling), and at least the record resolution (1 ms for times). Where the claim itself is a limit
(an error near zero, a creep rate below the "held" threshold) the bound is ``[0, limit]`` or
``[-limit, limit]``. The study's numbers are in docs/guide/paper.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bionic_reflex.analysis.metrics import (
    HELD_CREEP_RATE_M_S,
    force_metrics,
    reflex_metrics,
    step_metrics,
)
from bionic_reflex.model.friction import STANDARD_GRAVITY_M_S2
from bionic_reflex.model.schedule import Schedule
from bionic_reflex.sim.result import SimulationResult

# The paper's scenarios (Sec. IV), stated here and not read from a config.
PAPER_OMEGA_RAD_S = 95.0  # sqrt(K/M) with K = 9025, M = 1 (Sec. IV-A); B = 190 gives zeta = 1
PAPER_FORCE = Schedule((0.0, 1.0, 6.0), (0.0, 2.0, 5.0), "force_n")  # Figs. 4-5
PAPER_MASS_OVER_MU = Schedule((0.0, 5.0, 10.0), (0.05, 0.07, 0.08), "m_over_mu_kg")  # Figs. 6-7
GRAVITY_M_S2 = STANDARD_GRAVITY_M_S2
RECORD_PERIOD_S = 1e-3  # record resolution of the registered scenarios


@dataclass(frozen=True)
class Bound:
    """One quantity of a claim and its two-sided bound.

    Attributes
    ----------
    quantity : str
        Name, with its unit in the name.
    measured : float or None
        Value measured on the result (None if it does not exist, e.g. no arrest).
    low, high : float
        Bounds, in the quantity's unit.
    """

    quantity: str
    measured: float | None
    low: float
    high: float

    @property
    def holds(self) -> bool:
        """True if the measured value exists and lies in ``[low, high]``.

        The bounds are widened by a rounding slack of ``1e-9`` of their magnitude, so that a time
        quantised to the record period (``k * 1e-3 - t0`` in floating point) on a bound's edge
        counts as on it.
        """
        if self.measured is None or not math.isfinite(self.measured):
            return False
        slack = 1e-9 * max(abs(self.low), abs(self.high), 1e-300)
        return self.low - slack <= self.measured <= self.high + slack

    def __str__(self) -> str:
        value = "none" if self.measured is None else f"{self.measured:.6g}"
        mark = "ok" if self.holds else "FAILS"
        return f"{self.quantity} = {value} in [{self.low:.6g}, {self.high:.6g}]: {mark}"


@dataclass(frozen=True)
class ClaimCheck:
    """The verdict on one figure's claim: every bound must hold."""

    figure: str
    claim: str
    bounds: tuple[Bound, ...]

    @property
    def passed(self) -> bool:
        """True if every bound holds."""
        return all(b.holds for b in self.bounds)

    def failures(self) -> list[Bound]:
        """The bounds that do not hold."""
        return [b for b in self.bounds if not b.holds]

    def __str__(self) -> str:
        lines = [f"{self.figure} ({self.claim!r}): {'passed' if self.passed else 'FAILED'}"]
        lines += [f"  {b}" for b in self.bounds]
        return "\n".join(lines)


def _around(quantity: str, measured: float | None, reference: float, margin: float) -> Bound:
    return Bound(quantity, measured, reference - margin, reference + margin)


# --- reference values and margins (benchmarks/claim_margins.py; docs/guide/paper.md) ---------

# Fig. 3: (reference, margin). The halved step and MuJoCo agree to the record resolution.
FIG3 = {
    "settling_time_2pct_s": (0.062, 0.001),
    "rise_time_10_90_s": (0.035, 0.001),
    "overshoot_pct": (0.0, 0.001),
    "max_deviation_from_analytic_pct": (0.1814, 0.001),
}
# Figs. 4-5, per force step (2 N at 1 s, 5 N at 6 s); MuJoCo's 5 N step-relative settling is
# 1 ms later (119 ms).
FIG4_5 = (
    {
        "settling_time_2pct_s": (0.118, 0.001),
        "settling_time_2pct_of_step_s": (0.118, 0.001),
        "overshoot_pct": (0.0, 0.001),
    },
    {
        "settling_time_2pct_s": (0.103, 0.001),
        "settling_time_2pct_of_step_s": (0.118, 0.002),
        "overshoot_pct": (0.0, 0.001),
    },
)
# |error| RMS and max abs over the last 0.5 s, % of the target, per step: twice MuJoCo's
# (0.0081 % and 0.0207 %, unmodelled joint torque of the soft coupling; builtin: 1e-9 %).
FIG4_5_STEADY_ERROR_PCT = (0.0162, 0.0413)
# The least force once gripping: the grip enters the 2 % band of 2 N and never dips below it.
FIG4_5_MIN_FORCE_N = (1.96, 2.0)
# Fig. 6, per load step (50 -> 70 g at 5 s, 70 -> 80 g at 10 s).
FIG6 = (
    {
        "slip_arrest_time_s": (0.156, 0.002),
        "slip_distance_to_arrest_m": (7.3496e-3, 6.8e-6),
        "peak_slip_velocity_m_s": (84.377e-3, 0.26e-3),
    },
    {
        "slip_arrest_time_s": (0.149, 0.001),
        "slip_distance_to_arrest_m": (2.7062e-3, 36.5e-6),
        "peak_slip_velocity_m_s": (31.832e-3, 0.5e-3),
    },
)
# Fig. 7: |estimate error| before the first step and before each next step, %: twice MuJoCo's
# (0.091 % and 0.033 % at its noise floor; builtin: 1e-11 %).
FIG7_ESTIMATE_ERROR_PCT = (0.001, 0.183, 0.0652)
# abstract: latency per load step (s): a 1 % rise of the grip force after 8 ms and 10 ms.
LATENCY_S = ((0.008, 0.001), (0.010, 0.001))


# --- the claims ------------------------------------------------------------------------------


def max_deviation_from_analytic_pct(result: SimulationResult) -> float:
    """Largest ``|theta1 - analytic|`` over the step, % of the step (Fig. 3).

    The analytic response of the paper's critically damped target impedance is
    ``theta0 + (theta_d - theta0) (1 - (1 + w t) e^{-w t})`` with w = 95 rad/s.
    """
    t = result.time_s
    th0 = float(result.theta1_rad[0])
    th_d = float(result.theta1_desired_rad[-1])
    w = PAPER_OMEGA_RAD_S
    analytic = th0 + (th_d - th0) * (1.0 - (1.0 + w * t) * np.exp(-w * t))
    return float(np.max(np.abs(result.theta1_rad - analytic)) / abs(th_d - th0) * 100.0)


def fig3_step_response(result: SimulationResult) -> ClaimCheck:
    """Fig. 3, "position tracking is in near real time": the step of theta1 (0 -> 0.5 rad).

    Bounds the 2 % settling time (analytic 61.4 ms), the 10-90 % rise time, the overshoot
    (none: critically damped) and the largest deviation from the analytic response.
    """
    m = step_metrics(result)
    m["max_deviation_from_analytic_pct"] = max_deviation_from_analytic_pct(result)
    bounds = tuple(_around(k, m[k], ref, margin) for k, (ref, margin) in FIG3.items())
    return ClaimCheck("Fig. 3", "position tracking is in near real time", bounds)


def fig4_5_force_tracking(result: SimulationResult) -> ClaimCheck:
    """Figs. 4-5, the force "almost follows the input", the error "quickly settles down to zero".

    Per force step (2 N at 1 s, 5 N at 6 s): 2 % settling relative to the target and to the step
    size, overshoot, and the steady-state error (RMS and max abs over the last 0.5 s); and the
    least contact force once gripping (contact never lost).
    """
    m = force_metrics(result, PAPER_FORCE)
    steps = m["force_steps"]
    bounds: list[Bound] = []
    if len(steps) != len(FIG4_5):
        bounds.append(Bound("force_step_count", float(len(steps)), len(FIG4_5), len(FIG4_5)))
    for step, expected, lim in zip(steps, FIG4_5, FIG4_5_STEADY_ERROR_PCT, strict=False):
        name = f"{step['target_n']:g}N"
        for key, (ref, margin) in expected.items():
            bounds.append(_around(f"{name}.{key}", step[key], ref, margin))
        bounds.append(
            Bound(f"{name}.steady_state_error_rms_pct", step["steady_state_error_rms_pct"], 0, lim)
        )
        bounds.append(
            Bound(
                f"{name}.steady_state_error_max_abs_pct",
                step["steady_state_error_max_abs_pct"],
                0.0,
                lim,
            )
        )
    low, high = FIG4_5_MIN_FORCE_N
    bounds.append(Bound("min_contact_force_n", m["min_contact_force_n"], low, high))
    return ClaimCheck("Figs. 4-5", "force almost follows the input", tuple(bounds))


def _reflex(result: SimulationResult) -> dict[str, Any]:
    return reflex_metrics(result, PAPER_MASS_OVER_MU, GRAVITY_M_S2)


def fig6_slip_arrest(result: SimulationResult) -> ClaimCheck:
    """Fig. 6, the slip velocity "becomes zero in near real time", after each load step.

    Per load step: arrest time (back below 1 mm/s), slip distance until the arrest, peak slip
    velocity, and the creep rate over the last 0.5 s before the next step (held: below
    :data:`~bionic_reflex.analysis.metrics.HELD_CREEP_RATE_M_S`); and the object held before the
    first step.
    """
    m = _reflex(result)
    events = m["load_steps"]
    held = HELD_CREEP_RATE_M_S
    bounds = [Bound("initial.creep_rate_m_s", m["initial_interval"]["creep_rate_m_s"], 0.0, held)]
    if len(events) != len(FIG6):
        bounds.append(Bound("load_step_count", float(len(events)), len(FIG6), len(FIG6)))
    for event, expected in zip(events, FIG6, strict=False):
        name = f"{event['time_s']:g}s"
        for key, (ref, margin) in expected.items():
            bounds.append(_around(f"{name}.{key}", event[key], ref, margin))
        bounds.append(Bound(f"{name}.creep_rate_m_s", event["creep_rate_m_s"], 0.0, held))
    return ClaimCheck("Fig. 6", "slip velocity becomes zero in near real time", tuple(bounds))


def fig7_estimate(result: SimulationResult) -> ClaimCheck:
    """Fig. 7, the m/mu estimates are "almost equal to the original", before each next step.

    Bounds ``(m_hat - m)/m`` at the last sample before each load step and at the end.
    """
    m = _reflex(result)
    entries = [("initial", m["initial_interval"])]
    entries += [(f"{e['time_s']:g}s", e) for e in m["load_steps"]]
    bounds = [
        Bound(f"{n}.estimate_error_pct", e["estimate_error_pct"], -lim, lim)
        for (n, e), lim in zip(entries, FIG7_ESTIMATE_ERROR_PCT, strict=False)
    ]
    if len(m["load_steps"]) != len(FIG6):
        bounds.append(Bound("load_step_count", float(len(m["load_steps"])), len(FIG6), len(FIG6)))
    return ClaimCheck("Fig. 7", "estimates almost equal to the original", tuple(bounds))


def abstract_reflex_latency(result: SimulationResult) -> ClaimCheck:
    """Abstract, reflex response time "of the order of milliseconds", per load step.

    The latency is the time from the load step to a 1 % rise of the grip force.
    """
    events = _reflex(result)["load_steps"]
    bounds = [
        _around(f"{e['time_s']:g}s.latency_s", e["latency_s"], ref, margin)
        for e, (ref, margin) in zip(events, LATENCY_S, strict=False)
    ]
    if len(events) != len(LATENCY_S):
        bounds.append(Bound("load_step_count", float(len(events)), len(LATENCY_S), len(LATENCY_S)))
    return ClaimCheck("abstract", "reflex response of the order of milliseconds", tuple(bounds))


# Which claims each paper scenario's result must meet.
CLAIMS = {
    "step-response": (fig3_step_response,),
    "force-tracking": (fig4_5_force_tracking,),
    "slip-reflex": (fig6_slip_arrest, fig7_estimate, abstract_reflex_latency),
}


def check_claims(scenario: str, result: SimulationResult) -> list[ClaimCheck]:
    """Every claim of the paper scenario ``scenario`` checked on ``result``."""
    return [claim(result) for claim in CLAIMS[scenario]]


__all__ = [
    "CLAIMS",
    "Bound",
    "ClaimCheck",
    "abstract_reflex_latency",
    "check_claims",
    "fig3_step_response",
    "fig4_5_force_tracking",
    "fig6_slip_arrest",
    "fig7_estimate",
    "max_deviation_from_analytic_pct",
]

"""What the laws take from the run's own sensors and rates: the rules behind ``"derive"``.

A config key listed here defaults to the string ``"derive"``; at build time its value is
computed by its rule from the run's own ``[sensors]``, ``[simulation]`` and law choice
(:func:`bionic_reflex.scenario.derive.resolved`), and an explicit number overrides it. So
``--set reflex.law=robust`` on any scenario, or a sweep of a sensor key, gives the law tuned for
those sensors. Each rule is a function of the config keys it names (its ``inputs``), in order;
a rule may read a key an earlier rule derived.

Under the paper's laws every rule gives the value the key had before it could be derived (the
parameter class's own default), so paper runs are unchanged; the robust laws' fixed gains are
their parameter classes' own defaults (:mod:`.control.robust_force`, :mod:`.control.robust_reflex`).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

from bionic_reflex.control.base import whole_periods
from bionic_reflex.control.impedance import ImpedanceGains
from bionic_reflex.control.load_reflex import LOAD_LAW
from bionic_reflex.control.reflex import ReflexParams
from bionic_reflex.control.robust_force import RobustForceGains
from bionic_reflex.control.robust_force_gains import loop_lag_s
from bionic_reflex.control.robust_reflex import RobustReflexParams

# The value of a key whose number its rule computes.
DERIVE = "derive"
ROBUST = "robust"

# The hysteresis of the robust force law's phase switch, in force-noise RMS: a released
# fingertip reads below the release threshold, and the touch threshold sits this far above it.
RELEASE_SIGMAS = 2.5
TOUCH_BAND_SIGMAS = 2.5
# The robust reflex's grip margin over the holding force (docs/robust-laws.md: sensor errors
# below it do not let the object slip; below the +14 % step, so that step still slips and is
# measured; humans hold with 10-40 %).
ROBUST_SAFETY_MARGIN = 0.10
# The load-following reflex's margin over the measured load: the buffer a human grip keeps
# over its slip force, 40 % (Johansson and Westling 1984; docs/guide/load-following.md). It
# follows the load itself, so the margin is all it has against the shear channel's noise and a
# load that rises faster than it can follow: at 0 it grips at the edge of slipping and lets the
# object creep and slide.
LOAD_SAFETY_MARGIN = 0.40
# The force reference filter when a reflex sets the demand: the force must follow a reflex's
# demand faster than a commanded step; 120 Hz arrests the +40 % step within 60 ms in 58 of
# noise seeds 0-59 (against 40 of 0-49 at 80 Hz) under the 2 ms force delay.
REFLEX_REFERENCE_FILTER_HZ = 120.0
# The robust laws' plant step: the contact resonance is 143-452 Hz for 3-30 kN/m, resolved
# (and RK4 kept well inside its stability limit) at 10 kHz.
ROBUST_INTEGRATION_RATE_HZ = 10_000.0
# The paper's laws: one plant step a control period (the paper runs at 10 kHz).
PAPER_INTEGRATION_SUBSTEPS = 1


def _default(cls: type, name: str) -> Any:
    """The declared default of field ``name`` of the parameter class ``cls``."""
    return next(f.default for f in fields(cls) if f.name == name)


@dataclass(frozen=True)
class Rule:
    """How the config key ``key`` is derived: ``compute(*values of inputs)``."""

    key: str
    inputs: tuple[str, ...]
    compute: Callable[..., Any]

    @property
    def doc(self) -> str:
        """Why the rule is what it is (its function's docstring)."""
        return inspect.getdoc(self.compute) or ""


RULES: dict[str, Rule] = {}


def _rule(key: str, *inputs: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    def register(compute: Callable[..., Any]) -> Callable[..., Any]:
        RULES[key] = Rule(key, inputs, compute)
        return compute

    return register


def channel_lag_s(delay_s: float, bandwidth_hz: float) -> float:
    """The mean lag (s) of a sensor channel's step response.

    Its delay plus its first-order filter's time constant ``1 / (2 pi f)`` (0 for ``inf``).
    """
    return delay_s + (0.0 if math.isinf(bandwidth_hz) else 1.0 / (2.0 * math.pi * bandwidth_hz))


@_rule(
    "simulation.integration_substeps", "impedance.law", "reflex.law", "simulation.control_rate_hz"
)
def integration_substeps(impedance_law: str, reflex_law: str, control_rate_hz: float) -> int:
    """Plant steps a control period: 10 kHz at least under a robust law, else 1.

    The robust force loop rings the contact at its resonance (143-452 Hz for 3-30 kN/m), which
    one RK4 step a 1 ms period does not resolve. The paper's laws keep one step a period (the
    paper runs at 10 kHz).
    """
    if ROBUST not in (impedance_law, reflex_law):
        return PAPER_INTEGRATION_SUBSTEPS
    return max(1, math.ceil(ROBUST_INTEGRATION_RATE_HZ / control_rate_hz - 1e-9))


@_rule(
    "impedance.contact_off_force_n",
    "impedance.law",
    "sensors.contact_force_noise_rms_n",
    "sensors.contact_force_bias_n",
)
def contact_off_force_n(law: str, force_noise_rms_n: float, force_bias_n: float) -> float:
    """Release threshold (N): ``max(paper, |bias| + 2.5 sigma)`` under the robust law.

    A released fingertip reads its bias plus the noise: it then reads below the threshold on
    99.4 % of periods whatever the bias's sign, so a release is seen at once; the threshold is
    also the floor of the touch threshold's band (:func:`contact_on_force_n`). The bias is the
    data sheet's offset: the controller knows its size, not its sign. The paper's law keeps the
    paper's 10 mN.
    """
    paper = float(_default(ImpedanceGains, "contact_off_force_n"))
    if law != ROBUST:
        return paper
    return max(paper, abs(force_bias_n) + RELEASE_SIGMAS * force_noise_rms_n)


@_rule(
    "impedance.contact_on_force_n",
    "impedance.law",
    "impedance.contact_off_force_n",
    "sensors.contact_force_noise_rms_n",
)
def contact_on_force_n(law: str, off_force_n: float, force_noise_rms_n: float) -> float:
    """Touch threshold (N): ``max(paper, release + 2.5 sigma)`` under the robust law.

    With the derived release that is ``|bias| + 5 sigma``: the noise of a free fingertip
    crosses it once in 3.5 million periods, so noise does not switch the phase within a run (a
    15 s run at 1 kHz has 15 000 periods), and the band between the thresholds is 2.5 sigma.
    Built on the release threshold, the touch threshold stays above it whatever release is
    given. The paper's law keeps the paper's 20 mN.
    """
    paper = float(_default(ImpedanceGains, "contact_on_force_n"))
    if law != ROBUST:
        return paper
    return max(paper, off_force_n + TOUCH_BAND_SIGMAS * force_noise_rms_n)


@_rule("impedance.reference_filter_hz", "reflex.enabled")
def reference_filter_hz(reflex_enabled: bool) -> float:
    """The robust force law's reference filter (Hz): 120 with a reflex, else its default.

    The declared default serves commanded force steps (its design:
    :mod:`bionic_reflex.control.robust_force_gains`); with a reflex the force must follow its
    demand within the reflex's arrest time (:data:`REFLEX_REFERENCE_FILTER_HZ`).
    """
    if reflex_enabled:
        return REFLEX_REFERENCE_FILTER_HZ
    return float(_default(RobustForceGains, "reference_filter_hz"))


@_rule(
    "impedance.reference_lag_s",
    "impedance.law",
    "simulation.control_rate_hz",
    "actuation.motor_bandwidth_hz",
    "sensors.contact_force_delay_s",
    "sensors.contact_force_bandwidth_hz",
    "impedance.force_filter_hz",
)
def reference_lag_s(
    law: str,
    control_rate_hz: float,
    motor_bandwidth_hz: float,
    force_delay_s: float,
    force_bandwidth_hz: float,
    force_filter_hz: float,
) -> float:
    """The robust force law's reference lag (s): the loop's lag from command to filtered force.

    The integrator compares the filtered force measurement with the reference passed through
    this first-order lag, so the lag is the one between them: half a period of zero-order hold,
    the motor's time constant, the force channel's delay (whole periods, as the sensors round it)
    and filter time constant, and the law's own force filter (``loop_lag_s`` of
    :mod:`bionic_reflex.control.robust_force_gains`). Under ``real-hand`` that is 23.2 ms. The
    paper's law does not use the key: it keeps the class default.
    """
    if law != ROBUST:
        return float(_default(RobustForceGains, "reference_lag_s"))
    period = 1.0 / control_rate_hz
    delay = whole_periods(force_delay_s, period) * period
    return loop_lag_s(period, motor_bandwidth_hz, delay, force_bandwidth_hz, force_filter_hz)


# The robust force law's joint-rate damping where nothing lags the rate feedback (N m s/rad).
UNDELAYED_RATE_DAMPING_N_M_S_PER_RAD = 0.01


@_rule(
    "impedance.rate_damping_n_m_s_per_rad",
    "sensors.theta1_rate_delay_s",
    "sensors.theta1_rate_bandwidth_hz",
    "actuation.motor_bandwidth_hz",
)
def rate_damping_n_m_s_per_rad(
    rate_delay_s: float, rate_bandwidth_hz: float, motor_bandwidth_hz: float
) -> float:
    """Joint-rate damping (N m s/rad): 0.01 when the rate channel and the motor do not lag, else 0.

    Rate feedback damps the contact resonance only when it reaches the joint in phase. Behind a
    motor lag or a late, filtered rate channel it reaches the resonance (83-829 Hz for 1-100
    kN/m) lagging by more than 90 degrees at some stiffness of that range, and is negative
    damping there (:mod:`bionic_reflex.control.robust_force_gains`); with ideal sensors and
    motor it is the only dissipation a frictionless finger has.
    """
    ideal = rate_delay_s == 0.0 and math.isinf(rate_bandwidth_hz) and math.isinf(motor_bandwidth_hz)
    if ideal:
        return UNDELAYED_RATE_DAMPING_N_M_S_PER_RAD
    return float(_default(RobustForceGains, "rate_damping_n_m_s_per_rad"))


@_rule("reflex.safety_margin", "reflex.law")
def safety_margin(law: str) -> float:
    """The grip margin: 10 % for the robust reflex, 40 % for the load law, the paper's 0 for its.

    :data:`ROBUST_SAFETY_MARGIN` and :data:`LOAD_SAFETY_MARGIN` say why; the paper's law holds at
    the edge of slipping.
    """
    if law == ROBUST:
        return ROBUST_SAFETY_MARGIN
    if law == LOAD_LAW:
        return LOAD_SAFETY_MARGIN
    return float(_default(ReflexParams, "safety_margin"))


@_rule("reflex.slip_noise_rms_m_s", "sensors.slip_velocity_noise_rms_m_s")
def slip_noise_rms_m_s(slip_noise_rms_m_s: float) -> float:
    """The noise the robust reflex's dead zone scales with is its slip sensor's own."""
    return float(slip_noise_rms_m_s)


@_rule(
    "reflex.slip_lag_s",
    "reflex.law",
    "sensors.slip_velocity_delay_s",
    "sensors.slip_velocity_bandwidth_hz",
    "sensors.contact_force_delay_s",
    "sensors.contact_force_bandwidth_hz",
)
def slip_lag_s(
    law: str,
    slip_delay_s: float,
    slip_bandwidth_hz: float,
    force_delay_s: float,
    force_bandwidth_hz: float,
) -> float:
    """How much later the slip channel reports than the force channel (s), at least 0.

    The
    difference of their mean step-response lags, delay plus filter time constant each
    (:func:`channel_lag_s`). The robust reflex delays the force by as much before it enters
    the slip window. The paper's reflex does not align (0).
    """
    if law != ROBUST:
        return float(_default(RobustReflexParams, "slip_lag_s"))
    lag = channel_lag_s(slip_delay_s, slip_bandwidth_hz) - channel_lag_s(
        force_delay_s, force_bandwidth_hz
    )
    return max(0.0, lag)

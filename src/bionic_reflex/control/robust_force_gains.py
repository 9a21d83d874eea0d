"""The gains of the robust force law (:mod:`bionic_reflex.control.robust_force`), and their design.

The defaults are the design for the ``real-hand`` preset (docs/guide/stability.md derives each
one; :mod:`bionic_reflex.analysis.stability` checks the margins they give):

* **no rate damping** (``B_d = 0``): behind a 50 Hz motor and a 1 ms rate channel, rate feedback
  reaches the contact resonance (83-829 Hz for 1-100 kN/m) lagging by 140-440 degrees, so it
  is negative damping at some stiffness in the range whatever its sign; with frictionless joints
  the force then grows without bound. No causal filter of the sensors restores a damping phase
  over that decade of frequency, so the law leaves the resonance alone;
* **integral rate** ``lambda`` from the phase margin of the loop it closes,
  ``L(s) = lambda exp(-s T_L) / s`` with ``T_L`` the loop's lag (:func:`loop_lag_s`):
  ``PM = 90 deg - lambda T_L`` (:func:`integral_rate_for_phase_margin`); 60 degrees at 23.2 ms
  allow 22.6/s, and 20/s is used;
* **force filter** 10 Hz: it is part of ``T_L`` and keeps the integrator's reach into the
  resonance (its only path there) below 0.04 per second of growth at any stiffness;
* **reference filter** 25 Hz: its own 2 % settling is ``5.83 / w_r`` = 37 ms, within the
  60 ms target with room for the integrator to remove joint friction;
* **reference lag** ``T_L``: the integrator compares the force with the reference through it;
* **approach**: before the touch, the finger closes at most at the speed whose kinetic energy
  in the hardest contact of the design range (``approach_stiffness_n_per_m``) would produce
  half the demanded force, ``v = max(f_d / 2, f_on) / sqrt(k_max D')`` (rad/s), so that the
  impact stays below 1.5 times the demand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bionic_reflex._validation import (
    OPEN_RATE,
    Range,
    check_field_ranges,
    non_negative,
    param,
    positive,
)
from bionic_reflex.control.impedance import PAPER_IMPEDANCE_PARAMS
from bionic_reflex.control.layout import Slot

# The packed parameters: the paper's impedance parameters (free space and the phase switch),
# then the law's id, then this law's parameters.
ROBUST_FORCE_PARAMS = PAPER_IMPEDANCE_PARAMS.extend(
    Slot("lambda", unit="1/s", doc="integral rate"),
    Slot("b_d", unit="N m s/rad", doc="rate damping"),
    Slot("dz", unit="N", doc="dead zone of the force integrator"),
    Slot("z_max", unit="N", doc="bound of the force integral"),
    Slot("beta", doc="force low-pass factor per period"),
    Slot("a11", doc="reference filter A[0][0]"),
    Slot("a12", unit="s", doc="reference filter A[0][1]"),
    Slot("a21", unit="1/s", doc="reference filter A[1][0]"),
    Slot("a22", doc="reference filter A[1][1]"),
    Slot("b1", doc="reference filter b[0]"),
    Slot("b2", unit="1/s", doc="reference filter b[1]"),
    Slot("dt", unit="s", doc="control period"),
    Slot("ki_pos", unit="N m/(rad s)", doc="free-space position integral gain"),
    Slot("dz_pos", unit="rad", doc="dead zone of the position integrator"),
    Slot("f_comp", unit="N m", doc="friction compensation"),
    Slot("f_comp_rate", unit="N/s", doc="reference rate of half the compensation"),
    Slot("gamma", doc="reference lag factor per period"),
    Slot("p11", doc="position filter A[0][0]"),
    Slot("p12", unit="s", doc="position filter A[0][1]"),
    Slot("p21", unit="1/s", doc="position filter A[1][0]"),
    Slot("p22", doc="position filter A[1][1]"),
    Slot("pb1", doc="position filter b[0]"),
    Slot("pb2", unit="1/s", doc="position filter b[1]"),
    Slot("k_touch", unit="N/m", doc="hardest contact the approach speed is set for"),
    Slot("w_approach", unit="1/s", doc="rate of the approach to the face"),
    Slot("h_e", unit="m/rad", doc="lever arm H(theta1e) of the contact feed-forward"),
    Slot("t_press", unit="s", doc="the settled touch's press ramp (0: the touch at once)"),
)
LAW_INDEX = ROBUST_FORCE_PARAMS.offset("law")
IMPEDANCE_LAWS: tuple[str, ...] = ("paper", "robust")


def loop_lag_s(
    control_period_s: float,
    motor_bandwidth_hz: float,
    force_delay_s: float,
    force_bandwidth_hz: float,
    force_filter_hz: float,
) -> float:
    """The force loop's lag from the command to the filtered force (s), as one dead time.

    Half a period of zero-order hold, the motor's time constant, the force channel's delay and
    filter time constant, and the law's own force filter; ``inf`` bandwidths add nothing.
    """

    def tau(hz: float) -> float:
        return 0.0 if math.isinf(hz) else 1.0 / (2.0 * math.pi * hz)

    return (
        0.5 * control_period_s + tau(motor_bandwidth_hz) + force_delay_s
        + tau(force_bandwidth_hz) + tau(force_filter_hz)
    )  # fmt: skip


def integral_rate_for_phase_margin(lag_s: float, phase_margin_deg: float) -> float:
    """The integral rate (1/s) at which ``lambda exp(-s lag) / s`` has ``phase_margin_deg``.

    Its gain crosses 1 at ``w = lambda``, where its phase is ``-90 deg - lambda lag``; its gain
    margin is then ``pi / (2 lambda lag)``.
    """
    positive("lag_s", lag_s)
    if not 0.0 < phase_margin_deg < 90.0:
        raise ValueError(f"phase_margin_deg must be in (0, 90), got {phase_margin_deg!r}")
    return math.radians(90.0 - phase_margin_deg) / lag_s


@dataclass(frozen=True)
class RobustForceGains:
    """Gains of the contact phase of :class:`RobustForceControl` (module docstring).

    Parameters
    ----------
    integral_rate_per_s : float
        ``lambda`` (1/s), > 0: the integral action's rate; the force error decays as
        ``exp(-lambda t)``.
    rate_damping_n_m_s_per_rad : float
        ``B_d`` (N m s/rad), >= 0: joint-rate damping of the contact resonance (0: none; behind
        a lagging motor it is negative damping at some contact stiffness).
    reference_filter_hz : float
        Natural frequency of the critically damped reference filter (Hz), > 0; ``inf`` passes
        ``f_d`` unfiltered.
    force_filter_hz : float
        Cut-off of the first-order low-pass on the measured force fed to the integrator (Hz),
        > 0; ``inf`` for none.
    integral_dead_zone_n : float
        Force errors smaller than this (N) are not integrated, >= 0.
    integral_limit_n : float
        Bound of ``|z|`` (N), > 0 (anti-windup).
    position_integral_gain_n_m_per_rad_s : float
        ``K_ip`` (N m/(rad s)), >= 0: integral action on the free-space position error, added to
        the paper's free-space torque, so that joint friction does not stall the finger short
        of its set-point; 0 for none.
    position_dead_zone_rad : float
        Position errors smaller than this (rad) are not integrated, >= 0 (an encoder step).
    friction_compensation_n_m : float
        ``F_c`` (N m), >= 0: the joint's Coulomb friction reflected to ``theta1`` as the
        controller knows it, fed forward in the direction the reference force moves,
        ``F_c r_dot / (|r_dot| + friction_compensation_rate_n_s)``; 0 for none.
    friction_compensation_rate_n_s : float
        The reference rate (N/s), > 0, at which half of ``F_c`` is fed forward.
    reference_lag_s : float
        ``L`` (s), >= 0: the loop's lag from the reference to the filtered force measurement as
        the controller knows it (:func:`loop_lag_s`; the config derives it from the run's
        motor, force channel, rate and force filter, :mod:`bionic_reflex.control.tuning`). The
        integrator compares the measurement with the reference through a first-order lag of
        ``L``, so it does not wind up on the loop's own lag while the reference moves.
    position_filter_hz : float
        Natural frequency (Hz), > 0, of the critically damped filter of the free-space
        set-point, so that the finger reaches the object slowly enough not to bounce off it;
        ``inf`` passes the set-point as the paper does. Also the rate ``2 pi f`` of the
        approach to the face in the contact phase before the touch.
    approach_stiffness_n_per_m : float
        ``k_max`` (N/m), > 0: the hardest contact the approach is made for. Before the touch
        the finger closes on the face at most at ``max(f_d / 2, f_on) / sqrt(k_max D')`` rad/s
        (``f_d`` the demanded force, ``f_on`` the touch threshold, ``D'`` the finger's inertia
        on ``theta1``).
    touch_press_ramp_s : float
        ``T_p`` (s), >= 0: the settled touch (docs/guide/stability.md). 0 (default): the first
        measured force at ``f_on`` starts the force law, from that force. ``> 0``: once the
        finger rebounds from the face, or the approach's reference is past the face by
        ``5 (2 M_j / B_j)`` of its speed, the reference stops and the finger is held by the
        free-space law for ``0.6 T_p`` (its rebound damped), then pressed with a torque
        ``h_e p`` whose ``p`` ramps to ``max(f_d, f_on)`` over ``T_p`` (held while the finger
        moves toward the face faster than half the approach speed); the filtered force at
        ``f_on`` then starts the force law from the force that torque presses with.
    """

    integral_rate_per_s: float = param(20.0, range=Range(0.0, 1e4, low_open=True))
    rate_damping_n_m_s_per_rad: float = param(0.0, range=Range(0.0, 1e3))
    reference_filter_hz: float = param(25.0, range=OPEN_RATE)
    force_filter_hz: float = param(10.0, range=OPEN_RATE)
    integral_dead_zone_n: float = param(0.0, range=Range(0.0, 1e3))
    integral_limit_n: float = param(2.0, range=Range(0.0, 1e3, low_open=True))
    position_integral_gain_n_m_per_rad_s: float = param(6.0, range=Range(0.0, 1e4))
    position_dead_zone_rad: float = param(0.0, range=Range(0.0, math.pi))
    friction_compensation_n_m: float = param(0.0, range=Range(0.0, 10.0))
    friction_compensation_rate_n_s: float = param(1.0, range=Range(0.0, 1e6, low_open=True))
    reference_lag_s: float = param(0.023, range=Range(0.0, 1.0))
    position_filter_hz: float = param(3.0, range=OPEN_RATE)
    approach_stiffness_n_per_m: float = param(1e5, range=Range(1.0, 1e9))
    touch_press_ramp_s: float = param(0.0, range=Range(0.0, 1.0))

    def __post_init__(self) -> None:
        positive("integral_rate_per_s", self.integral_rate_per_s)
        non_negative("rate_damping_n_m_s_per_rad", self.rate_damping_n_m_s_per_rad)
        for name in ("reference_filter_hz", "force_filter_hz", "position_filter_hz"):
            value = getattr(self, name)
            if not (value > 0.0 and not math.isnan(value)):
                raise ValueError(f"{name} must be > 0 (inf for none), got {value!r}")
        non_negative("integral_dead_zone_n", self.integral_dead_zone_n)
        positive("integral_limit_n", self.integral_limit_n)
        non_negative(
            "position_integral_gain_n_m_per_rad_s", self.position_integral_gain_n_m_per_rad_s
        )
        non_negative("position_dead_zone_rad", self.position_dead_zone_rad)
        non_negative("friction_compensation_n_m", self.friction_compensation_n_m)
        positive("friction_compensation_rate_n_s", self.friction_compensation_rate_n_s)
        non_negative("reference_lag_s", self.reference_lag_s)
        positive("approach_stiffness_n_per_m", self.approach_stiffness_n_per_m)
        non_negative("touch_press_ramp_s", self.touch_press_ramp_s)
        check_field_ranges(self)

    def packed(self, control_period_s: float, lever_arm_m_per_rad: float) -> np.ndarray:
        """The law's block of the packed parameters (after the law's id), for compiled code.

        ``lever_arm_m_per_rad`` is ``H(theta1e)`` of the controller's model (m/rad): the lever
        arm of the contact feed-forward.

        The reference filter is discretised exactly (zero-order hold of ``f_d``): with
        ``w = 2 pi reference_filter_hz`` and ``e = exp(-w T)``,
        ``[r, r_dot] <- e [[1 + w T, T], [-w^2 T, 1 - w T]] [r, r_dot]``
        ``+ [1 - e (1 + w T), w^2 T e] f_d``.
        """
        dt = positive("control_period_s", control_period_s)
        reference = _critically_damped(self.reference_filter_hz, dt)
        position = _critically_damped(self.position_filter_hz, dt)
        beta = (
            1.0
            if math.isinf(self.force_filter_hz)
            else -math.expm1(-2.0 * math.pi * self.force_filter_hz * dt)
        )
        values = {
            "lambda": self.integral_rate_per_s,
            "b_d": self.rate_damping_n_m_s_per_rad,
            "dz": self.integral_dead_zone_n,
            "z_max": self.integral_limit_n,
            "beta": beta,
            **dict(zip(("a11", "a12", "a21", "a22", "b1", "b2"), reference, strict=True)),
            "dt": dt,
            "ki_pos": self.position_integral_gain_n_m_per_rad_s,
            "dz_pos": self.position_dead_zone_rad,
            "f_comp": self.friction_compensation_n_m,
            "f_comp_rate": self.friction_compensation_rate_n_s,
            "gamma": (
                -math.expm1(-dt / self.reference_lag_s) if self.reference_lag_s > 0.0 else 1.0
            ),
            **dict(zip(("p11", "p12", "p21", "p22", "pb1", "pb2"), position, strict=True)),
            "k_touch": self.approach_stiffness_n_per_m,
            "h_e": lever_arm_m_per_rad,
            "t_press": self.touch_press_ramp_s,
            # inf (no position filter): close at the approach speed from anywhere.
            "w_approach": (
                0.0
                if math.isinf(self.position_filter_hz)
                else 2.0 * math.pi * self.position_filter_hz
            ),
        }
        own = ROBUST_FORCE_PARAMS.pack(values)
        return np.array(own[LAW_INDEX + 1 :])


def _critically_damped(natural_hz: float, dt: float) -> tuple[float, ...]:
    """Exact zero-order-hold discretisation of a critically damped filter at ``natural_hz``.

    Returns ``(a11, a12, a21, a22, b1, b2)`` of ``[y, y'] <- A [y, y'] + b u``; ``inf`` gives
    ``y = u``.
    """
    if math.isinf(natural_hz):
        return 0.0, 0.0, 0.0, 0.0, 1.0, 0.0
    w = 2.0 * math.pi * natural_hz
    e = math.exp(-w * dt)
    return (
        e * (1.0 + w * dt), e * dt, -e * w * w * dt, e * (1.0 - w * dt),
        1.0 - e * (1.0 + w * dt), w * w * dt * e,
    )  # fmt: skip

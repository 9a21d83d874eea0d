"""A slip reflex for a real hand: an impulse-momentum estimate of m/mu and a slip feed-forward.

The paper's reflex (:mod:`bionic_reflex.control.reflex`) differentiates the measured slip
velocity and adapts ``a = -1/m`` by a gradient law whenever ``v > 0.1 mm/s``. On a real slip
sensor both steps fail: white noise of ``sigma_v`` becomes an acceleration noise of
``sqrt(2) sigma_v / T`` (0.7 m/s^2 for 0.5 mm/s at 1 kHz), and noise above the threshold keeps
the estimate moving while the object sticks, where the regressor carries no information
(static friction balances gravity whatever ``m`` is): the estimate runs away.

This reflex uses the slip equation ``m v_dot = m g - f_e`` (Eq. (16)) in integral form. Over a
window ``[t_s, t]`` in which the object slips,

    m (v(t) - v(t_s)) = m g (t - t_s) - integral f_e dt,
    m_run = S_f / D,   S_f = integral f_e dt,   D = g (t - t_s) - (v(t) - v(t_s)),

a least-squares estimate of one parameter with no derivative: the noise of ``v`` enters only
through the two end samples (``sqrt(2) sigma_v``, 0.7 mm/s against ``D`` of tens of mm/s), and a
delay common to ``v`` and ``f_e`` does not bias it. Why each piece:

* **Dead zone scaled to the noise**: a window opens while the measured slip velocity exceeds
  ``v_th = max(slip_threshold_m_s, n_sigma sigma_v)``. With ``n_sigma = 5`` a sticking object
  crosses it once in 3.5 million samples (about once an hour at 1 kHz), and a window of one
  sample carries no estimate, so the estimate does not move while the object sticks.
* **Minimum window**: ``m_run`` is used only once ``D >= g t_min`` (``t_min`` of slip), so the
  end-sample noise is below ``sqrt(2) sigma_v / (g t_min)`` (2.4 % for 3 ms).
* **Projection**: ``m_run`` is clipped to ``[estimate_min_kg, estimate_max_kg]``.
* **Estimate used while slipping**: ``max(m_committed, m_run)``: a slip means the grip is too
  small, so the estimate never falls during one. When the window closes (slip arrested), a valid
  ``m_run`` becomes the committed estimate.
* **Slip-velocity feed-forward** ``K_v (v - v_th)``: raises the grip as soon as the slip is seen,
  before the estimate has a window to work with; it vanishes when the slip stops.
* **Safety margin**: ``f_d = (1 + margin) m_hat g + K_v (v - v_th)_+`` holds the object with
  ``margin`` to spare, so sensor and model errors below it do not let it slip.
* **No relaxation by default**: while the object sticks no information arrives, and a sticking
  object may not be loading the grip at all (it rests on its support before a lift). Decaying
  the estimate then relaxes it for lack of a load the reflex cannot feel (from 50 to 30 g before
  the lift of ``grasp-and-lift``, which then slid 4.3-4.7 mm). With ``relaxation_rate_per_s``
  above 0, an estimate no slip has confirmed decays at that rate while the object sticks, until
  the object slips (at ``m_hat = m / (1 + margin)``), which the window then measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from bionic_reflex._jit import step_jit
from bionic_reflex._validation import Range, check_field_ranges, non_negative, param, positive
from bionic_reflex.control.base import Measurement, whole_periods
from bionic_reflex.control.layout import Slot
from bionic_reflex.control.reflex import PAPER_REFLEX_PARAMS, ReflexParams
from bionic_reflex.control.robust_reflex_state import (
    HISTORY_LENGTH,
    MAX_ALIGNMENT_PERIODS,
    RobustReflexState,
)
from bionic_reflex.model.finger import FloatArray

# This law's parameters follow the paper's block and the law's id.
ROBUST_REFLEX_PARAMS = PAPER_REFLEX_PARAMS.extend(
    Slot("v_detect", unit="m/s", doc="slip detection threshold v_th"),
    Slot("k_v", unit="N s/m", doc="slip feed-forward gain"),
    Slot("relax", unit="1/s", doc="relaxation rate of an unconfirmed estimate"),
    Slot("d_min", unit="m/s", doc="least window denominator g t_min"),
    Slot("align", doc="force alignment in control periods (whole number)"),
    Slot("ff_max", doc="feed-forward bound per holding force"),
)
# The paper reflex's parameters this law reads, then its own.
_DT, _G, _M_MAX, _M_MIN, _MARGIN = ROBUST_REFLEX_PARAMS.offsets(
    "dt", "g", "m_max", "m_min", "margin"
)
LAW_INDEX = ROBUST_REFLEX_PARAMS.offset("law")
_V_DETECT, _K_V, _RELAX, _D_MIN, _ALIGN, _FF_MAX = ROBUST_REFLEX_PARAMS.offsets(
    "v_detect", "k_v", "relax", "d_min", "align", "ff_max"
)
REFLEX_LAWS: tuple[str, ...] = ("paper", "robust")


@dataclass(frozen=True)
class RobustReflexParams:
    """Parameters of :class:`RobustReflex` beyond the shared :class:`ReflexParams`.

    Parameters
    ----------
    slip_noise_rms_m_s : float
        RMS noise of the slip-velocity sensor (m/s), >= 0: the controller's knowledge of it.
    detection_sigmas : float
        The dead zone in noise RMS, > 0: a slip is seen above ``detection_sigmas`` times the
        noise (and above ``ReflexParams.slip_threshold_m_s``).
    slip_feedforward_n_s_per_m : float
        ``K_v`` (N s/m), >= 0: grip force per m/s of slip above the dead zone.
    relaxation_rate_per_s : float
        Decay rate (1/s), >= 0, of an estimate no slip has confirmed yet, while sticking; 0
        (default) for none: the reflex cannot tell a grip too firm from a load not yet lifted.
    min_window_s : float
        Slip time (s), > 0, before the window's estimate is used: ``D >= g min_window_s``.
    slip_lag_s : float
        How much later than the force channel the slip channel reports (s), >= 0, as the
        controller knows it (the difference of their delays and filter time constants). The
        force is delayed by as many control periods (at most 64) before it enters the window,
        and the slip velocity is predicted over that lag.
    feedforward_limit : float
        Bound of the slip feed-forward as a fraction of the holding force
        ``(1 + margin) m_hat g``, > 0: it caps the grip-force overshoot of an event.
    """

    slip_noise_rms_m_s: float = param(0.0, range=Range(0.0, 10.0))
    detection_sigmas: float = param(5.0, range=Range(0.0, 100.0, low_open=True))
    slip_feedforward_n_s_per_m: float = param(60.0, range=Range(0.0, 1e6))
    relaxation_rate_per_s: float = param(0.0, range=Range(0.0, 1e3))
    min_window_s: float = param(3e-3, range=Range(0.0, 10.0, low_open=True))
    slip_lag_s: float = param(0.0, range=Range(0.0, 1.0))  # and at most 64 control periods
    feedforward_limit: float = param(0.2, range=Range(0.0, 100.0, low_open=True))

    def __post_init__(self) -> None:
        non_negative("slip_noise_rms_m_s", self.slip_noise_rms_m_s)
        positive("detection_sigmas", self.detection_sigmas)
        non_negative("slip_feedforward_n_s_per_m", self.slip_feedforward_n_s_per_m)
        non_negative("relaxation_rate_per_s", self.relaxation_rate_per_s)
        positive("min_window_s", self.min_window_s)
        non_negative("slip_lag_s", self.slip_lag_s)
        positive("feedforward_limit", self.feedforward_limit)
        check_field_ranges(self)

    def alignment_periods(self, control_period_s: float) -> int:
        """``slip_lag_s`` in whole control periods; ValueError above 64.

        Rounded as the sensors' delays are (nearest, halves up:
        :func:`~bionic_reflex.control.base.whole_periods`).
        """
        periods = whole_periods(self.slip_lag_s, positive("control_period_s", control_period_s))
        if periods > MAX_ALIGNMENT_PERIODS:
            raise ValueError(
                f"slip_lag_s = {self.slip_lag_s!r} s is {periods} control periods, above the "
                f"{MAX_ALIGNMENT_PERIODS} the reflex can align"
            )
        return periods

    def detection_threshold_m_s(self, shared: ReflexParams) -> float:
        """``v_th = max(slip_threshold_m_s, detection_sigmas * slip_noise_rms_m_s)`` (m/s)."""
        return max(shared.slip_threshold_m_s, self.detection_sigmas * self.slip_noise_rms_m_s)

    def packed(self, shared: ReflexParams, control_period_s: float) -> np.ndarray:
        """The law's block of the packed parameters (after the law's id)."""
        values = {
            "v_detect": self.detection_threshold_m_s(shared),
            "k_v": self.slip_feedforward_n_s_per_m,
            "relax": self.relaxation_rate_per_s,
            "d_min": shared.gravity_m_s2 * self.min_window_s,
            "align": float(self.alignment_periods(control_period_s)),
            "ff_max": self.feedforward_limit,
        }
        return np.array(ROBUST_REFLEX_PARAMS.pack(values)[LAW_INDEX + 1 :])


@step_jit
def robust_reflex_step(
    params: FloatArray, history: FloatArray, history_start: int, m_used: float,
    m_committed: float, confirmed: bool, in_window: bool, force_integral: float,
    window_time: float, start_velocity: float, previous_velocity: float, previous_force: float,
    history_position: float, history_sum: float, primed: bool, velocity: float, force: float,
) -> tuple[
    float, float, float, bool, bool, float, float, float, float, float, float, float, bool
]:  # fmt: skip
    """One period of the robust reflex (compiled); updates the force history in place.

    ``history[history_start + j]``, ``j`` in ``0 .. HISTORY_LENGTH - 1``, is a ring of the last
    measured forces; ``history_position`` (a whole number) is the slot the next force goes to,
    ``history_sum`` the sum of the last ``D`` forces (``D`` the alignment in periods; an output,
    recomputed each period). Returns
    ``(f_d, m_used, m_committed, confirmed, in_window, force_integral, window_time,
    start_velocity, previous_velocity, previous_force, history_position, history_sum,
    primed)``: the desired grip force (N) and the next state (kg, kg, flag, flag, N s, s, m/s,
    m/s, N, slot, N, flag). ``previous_force`` is the last aligned force.
    """
    dt = params[_DT]
    g = params[_G]
    m_lo = params[_M_MIN]
    m_hi = params[_M_MAX]
    v_th = params[_V_DETECT]
    depth = params[_ALIGN]
    if not primed:
        for j in range(HISTORY_LENGTH):
            history[history_start + j] = force
        history_position = 0.0
        previous_force = force
    # Align the force with the slip channel: the force of ``depth`` periods ago. The slots are
    # found by comparison, so the ring needs no integer conversion (the C export's subset).
    read = history_position - depth
    if read < 0.0:
        read += HISTORY_LENGTH
    aligned = force
    for j in range(HISTORY_LENGTH):
        if depth > 0.0 and j == read:
            aligned = history[history_start + j]
    for j in range(HISTORY_LENGTH):
        if j == history_position:
            history[history_start + j] = force
    history_position += 1.0
    if history_position >= HISTORY_LENGTH:
        history_position -= HISTORY_LENGTH
    # The sum of the last ``depth`` forces, summed afresh (a running sum would drift in float).
    history_sum = 0.0
    for j in range(HISTORY_LENGTH):
        age = history_position - j
        if age <= 0.0:
            age += HISTORY_LENGTH
        if age <= depth:
            history_sum += history[history_start + j]
    m_used = m_committed
    if velocity > v_th:
        if in_window:
            force_integral += 0.5 * (previous_force + aligned) * dt
            window_time += dt
        else:
            in_window = True
            force_integral = 0.0
            window_time = 0.0
            start_velocity = velocity
        denominator = g * window_time - (velocity - start_velocity)
        if denominator >= params[_D_MIN]:
            m_run = force_integral / denominator
            if m_run < m_lo:
                m_run = m_lo
            elif m_run > m_hi:
                m_run = m_hi
            if m_run > m_used:
                m_used = m_run
        # The slip now: the measured (late) velocity plus what the slip equation adds over the
        # lag with the forces of the last ``depth`` periods.
        predicted = velocity + g * depth * dt - history_sum * dt / m_used
        excess = predicted - v_th
        if excess < 0.0:
            excess = 0.0
    else:
        if in_window:
            # The slip is over: a window long enough commits its estimate.
            denominator = g * window_time - (previous_velocity - start_velocity)
            if denominator >= params[_D_MIN]:
                m_run = force_integral / denominator
                if m_run < m_lo:
                    m_run = m_lo
                elif m_run > m_hi:
                    m_run = m_hi
                m_committed = m_run
                confirmed = True
            in_window = False
        elif not confirmed:
            m_committed *= math.exp(-params[_RELAX] * dt)
            if m_committed < m_lo:
                m_committed = m_lo
        m_used = m_committed
        excess = 0.0
    holding = (1.0 + params[_MARGIN]) * m_used * g
    boost = params[_K_V] * excess
    if boost > params[_FF_MAX] * holding:
        boost = params[_FF_MAX] * holding
    f_d = holding + boost
    return (
        f_d, m_used, m_committed, confirmed, in_window, force_integral, window_time,
        start_velocity, velocity, aligned, history_position, history_sum, True,
    )  # fmt: skip


@dataclass(frozen=True)
class RobustReflex:
    """Slip reflex for a real hand (module docstring).

    Parameters
    ----------
    params : ReflexParams
        Shared parameters: initial estimate, bounds, the floor of the dead zone, gravity, safety
        margin (the paper's adaptive gain, slip gain and filter are not used).
    robust : RobustReflexParams
    control_period_s : float
        Period of ``step`` (s).
    """

    params: ReflexParams
    robust: RobustReflexParams
    control_period_s: float
    if TYPE_CHECKING:  # derived in __post_init__; declared for the type checker only
        _packed: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        packed = np.concatenate(
            [
                self.params.packed(self.control_period_s),
                [1.0],
                self.robust.packed(self.params, self.control_period_s),
            ]
        )
        object.__setattr__(self, "_packed", packed)

    def packed(self) -> np.ndarray:
        """Parameters for compiled code (a copy): the paper's, the law's id (1), the law's own."""
        return self._packed.copy()

    def init(self) -> RobustReflexState:
        """Initial state: the initial estimate, not yet confirmed by a slip."""
        m0 = self.params.initial_estimate_kg
        return RobustReflexState(a_hat_per_kg=-1.0 / m0, committed_estimate_kg=m0)

    def step(
        self, state: RobustReflexState, measurement: Measurement
    ) -> tuple[float, RobustReflexState]:
        """One control period; returns the desired grip force ``f_d`` (N) and the next state."""
        history = np.array(state.force_history_n, dtype=float)
        out = robust_reflex_step(
            self._packed,
            history,
            0,
            state.mass_over_mu_estimate_kg,
            float(state.committed_estimate_kg),
            bool(state.confirmed),
            bool(state.in_window),
            float(state.force_integral_n_s),
            float(state.window_time_s),
            float(state.start_velocity_m_s),
            float(state.previous_velocity_m_s),
            float(state.previous_force_n),
            float(state.force_history_position),
            float(state.force_history_sum_n),
            bool(state.primed),
            float(measurement.slip_velocity_m_s),
            float(measurement.contact_force_n),
        )
        f_d, m_used, m_c, confirmed, in_window, s_f, s_t, v_s, v_p, f_p, pos, h_sum, primed = out
        return float(f_d), RobustReflexState(
            -1.0 / float(m_used), float(m_c), bool(confirmed), bool(in_window), float(s_f),
            float(s_t), float(v_s), float(v_p), float(f_p), tuple(float(v) for v in history),
            float(pos), float(h_sum), bool(primed),
        )  # fmt: skip

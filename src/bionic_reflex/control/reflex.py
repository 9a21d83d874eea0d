"""The bionic reflex: adaptive estimate of m = m'/mu and the grip force that stops slip.

Paper Eqs. (15)-(23). While the object slips, ``u = v_d - g = a f_e`` with ``a = -1/m``. The
gradient law ``a_hat_d = alpha eps f_e``, ``eps = u - a_hat f_e`` (Eq. (19)) estimates ``a``; the
desired grip force is ``f_d = m_hat (g + b v)``, ``m_hat = -1/a_hat`` (Eqs. (20), (22)), which
makes ``v_d = -b v`` once ``m_hat = m`` (Eq. (21)).

Choices the paper leaves open, made explicit here:

* **Slip acceleration.** ``v_d`` comes from the measured velocity by a backward difference over the
  control period, low-passed with time constant ``derivative_filter_time_s``. The same filter is
  applied to ``f_e`` in the regressor, so that ``u`` and ``f_e`` stay aligned in time.
* **No drift while sticking.** While the object sticks, static friction balances gravity whatever
  ``m`` is and the regressor carries no information; the update runs only while the measured slip
  velocity exceeds ``slip_threshold_m_s``. The threshold is a noise floor, not a dead band: with
  an ideal sensor it is 0 (a sticking object reads exactly 0); with a noisy slip sensor it should
  sit a few noise standard deviations above 0. A threshold above the noise level freezes the
  estimate while the object still creeps below it, and the paper's zero-margin law then lets it
  creep for ever (at 1e-4 m/s the estimate froze 0.0065 % low and the object crept at 3e-5 m/s).
* **Grasp command.** The reflex demands its grip force from ``grasp_time_s`` on; before it the
  demanded force is 0 and the finger is position-controlled (it closes on the object first).
* **Discretisation.** Over one control period ``T`` with ``u`` and ``f_e`` held, the gradient law is
  linear in ``a_hat`` and is integrated exactly:
  ``a_hat <- u/f + (a_hat - u/f) exp(-alpha f^2 T)``. Unlike forward Euler, which is unstable once
  ``alpha f^2 T > 2`` (about 2.5 N at 1 kHz with alpha = 320), this is stable at any rate.
* **Bounds.** ``a_hat`` is projected onto ``[-1/m_min, -1/m_max]``, so ``m_hat`` stays positive
  and bounded.
* **Safety margin** (our addition, off by default): ``f_d = (1 + margin) m_hat (g + b v)``. The
  paper's law (margin 0) holds the object exactly at the edge of slipping.
* **Force ceiling** (our addition for fragile objects, off by default): with
  ``force_ceiling_n = F > 0`` the demand is limited to ``F - T_lead max(0, df/dt)``, where
  ``df/dt`` is the rate of the low-passed contact force. The contact stiffness is unknown to the
  controller, but the force rate it produces is measured: ``df/dt = k_e d(delta)/dt``, so the
  term is the force still to come within ``T_lead`` from the finger's motion into a contact of
  that stiffness. A stiff contact (fast rise) backs the demand off early; a soft one lets it
  approach the ceiling.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from bionic_reflex._jit import step_jit
from bionic_reflex._validation import TIME, Range, check_field_ranges, non_negative, param, positive
from bionic_reflex.control.base import Measurement
from bionic_reflex.control.layout import LAW_ID, Layout, Slot
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.friction import GRAVITY_RANGE, STANDARD_GRAVITY_M_S2

# The packed parameter vector passed to compiled code.
REFLEX_PARAMS = Layout(
    Slot("alpha", unit="1/(N^2 s)", doc="adaptive gain"),
    Slot("b", unit="1/s", doc="slip gain"),
    Slot("g", unit="m/s^2", doc="gravity compensated"),
    Slot("m_min", unit="kg", doc="lower bound of m_hat"),
    Slot("m_max", unit="kg", doc="upper bound of m_hat"),
    Slot("v_th", unit="m/s", doc="slip threshold of adaptation"),
    Slot("tau_f", unit="s", doc="derivative filter time constant"),
    Slot("dt", unit="s", doc="control period"),
    Slot("margin", doc="safety margin on the grip force"),
    Slot("t_grasp", unit="s", doc="time of the grasp command"),
    Slot("f_ceil", unit="N", doc="force ceiling (0: none)"),
    Slot("t_lead", unit="s", doc="anticipation of the ceiling"),
)
_ALPHA, _B, _G, _M_MIN, _M_MAX, _V_TH, _TAU_F, _DT, _MARGIN, _T_GRASP, _F_CEIL, _T_LEAD = (
    REFLEX_PARAMS.offsets(*REFLEX_PARAMS.names)
)
N_REFLEX_PARAMS = REFLEX_PARAMS.size
# The grip controller's view: the law's id after the paper's parameters (0: paper, 1: robust).
PAPER_REFLEX_PARAMS = REFLEX_PARAMS.extend(LAW_ID)
# Index of the grasp time in the packed parameters (read by the grip controller's compiled step).
REFLEX_GRASP_TIME = _T_GRASP


@dataclass(frozen=True)
class ReflexParams:
    """Parameters of the bionic reflex (paper Sec. IV-C: alpha = 320, b = 20).

    Parameters
    ----------
    adaptive_gain_per_n2_s : float
        ``alpha`` (1/(N^2 s)), > 0: ``alpha f_e^2`` is the estimate's convergence rate (1/s).
    slip_gain_per_s : float
        ``b`` (1/s), the slip velocity decay rate of Eq. (21), > 0.
    initial_estimate_kg : float
        ``m_hat(0) = -1/a_0`` (kg).
    estimate_min_kg, estimate_max_kg : float
        Bounds of ``m_hat`` (kg).
    slip_threshold_m_s : float
        Slip velocity above which the estimate adapts (m/s): the slip sensor's noise floor, 0 for
        an ideal sensor (default). Above the noise level it is a dead band that freezes the
        estimate while the object creeps below it.
    derivative_filter_time_s : float
        Time constant of the low-pass on the differentiated velocity and on ``f_e`` (s); 0 turns
        the filter off.
    gravity_m_s2 : float
        Gravity the reflex compensates (m/s^2).
    safety_margin : float
        Fraction added to the grip force, ``f_d = (1 + margin) m_hat (g + b v)`` (>= 0). The
        paper's law is ``0``: it holds the object exactly at the edge of slipping, so the object
        creeps once the estimate is a hair low; a few percent makes the grasp stick.
    grasp_time_s : float
        Time of the grasp command (s, >= 0): the reflex demands no force before it, so the finger
        closes on the object under position control first. 0 (default): from the start.
    force_ceiling_n : float
        Largest grip force demanded (N, >= 0), for a fragile object: set it below the object's
        crush limit. 0 (default): no ceiling, the paper's law.
    ceiling_lead_s : float
        Anticipation ``T_lead`` (s, >= 0) of the ceiling: the demand is limited to
        ``force_ceiling_n - T_lead max(0, df/dt)`` with ``df/dt`` the filtered force's rate.
    """

    adaptive_gain_per_n2_s: float = param(320.0, range=Range(0.0, 1e8, low_open=True))
    slip_gain_per_s: float = param(20.0, range=Range(0.0, 1e4, low_open=True))
    initial_estimate_kg: float = param(0.05, range=Range(1e-4, 1e3))
    estimate_min_kg: float = param(1e-3, range=Range(1e-4, 1e3))
    estimate_max_kg: float = param(10.0, range=Range(1e-4, 1e3))
    slip_threshold_m_s: float = param(0.0, range=Range(0.0, 10.0))
    derivative_filter_time_s: float = param(1e-3, range=Range(0.0, 10.0))
    gravity_m_s2: float = param(STANDARD_GRAVITY_M_S2, range=GRAVITY_RANGE)
    safety_margin: float = param(0.0, range=Range(0.0, 10.0))
    grasp_time_s: float = param(0.0, range=TIME)
    force_ceiling_n: float = param(0.0, range=Range(0.0, 1e4))
    ceiling_lead_s: float = param(0.0, range=Range(0.0, 1.0))

    def __post_init__(self) -> None:
        positive("adaptive_gain_per_n2_s", self.adaptive_gain_per_n2_s)
        positive("slip_gain_per_s", self.slip_gain_per_s)
        lo = positive("estimate_min_kg", self.estimate_min_kg)
        hi = positive("estimate_max_kg", self.estimate_max_kg)
        if hi <= lo:
            raise ValueError(f"estimate_max_kg ({hi!r}) must exceed estimate_min_kg ({lo!r})")
        m0 = positive("initial_estimate_kg", self.initial_estimate_kg)
        if not lo <= m0 <= hi:
            raise ValueError(
                f"initial_estimate_kg must lie in [estimate_min_kg, estimate_max_kg] = "
                f"[{lo!r}, {hi!r}], got {m0!r}"
            )
        non_negative("slip_threshold_m_s", self.slip_threshold_m_s)
        non_negative("derivative_filter_time_s", self.derivative_filter_time_s)
        positive("gravity_m_s2", self.gravity_m_s2)
        non_negative("safety_margin", self.safety_margin)
        non_negative("grasp_time_s", self.grasp_time_s)
        non_negative("force_ceiling_n", self.force_ceiling_n)
        non_negative("ceiling_lead_s", self.ceiling_lead_s)
        check_field_ranges(self)

    @classmethod
    def paper(cls) -> ReflexParams:
        """The paper's reflex (Sec. IV-C: alpha = 320, b = 20) starting from a 50 g estimate."""
        return cls()  # the defaults are the paper's

    def packed(self, control_period_s: float) -> np.ndarray:
        """Parameter vector for compiled code."""
        values = {
            "alpha": self.adaptive_gain_per_n2_s,
            "b": self.slip_gain_per_s,
            "g": self.gravity_m_s2,
            "m_min": self.estimate_min_kg,
            "m_max": self.estimate_max_kg,
            "v_th": self.slip_threshold_m_s,
            "tau_f": self.derivative_filter_time_s,
            "dt": positive("control_period_s", control_period_s),
            "margin": self.safety_margin,
            "t_grasp": self.grasp_time_s,
            "f_ceil": self.force_ceiling_n,
            "t_lead": self.ceiling_lead_s,
        }
        return np.array(REFLEX_PARAMS.pack(values))


@step_jit
def reflex_step(
    params: FloatArray, a_hat: float, v_prev: float, u_filt: float, f_filt: float, primed: bool,
    velocity: float, force: float,
) -> tuple[float, float, float, float, float, bool]:  # fmt: skip
    """One period of the reflex (compiled).

    Returns ``(f_d, a_hat, v_prev, u_filt, f_filt, primed)``: the desired grip force (N) and the
    next state. ``u_filt`` (m/s^2) and ``f_filt`` (N) are the filtered regressor signals.
    """
    dt = params[_DT]
    g = params[_G]
    f_filt_before = f_filt
    if primed:
        u = (velocity - v_prev) / dt - g
        beta = dt / (params[_TAU_F] + dt)
        u_filt += beta * (u - u_filt)
        f_filt += beta * (force - f_filt)
    else:
        u_filt = -g
        f_filt = force
    # The first sample has no derivative yet, so it does not adapt; nor does a zero regressor
    # (no contact force, no information about m), hence the floor.
    if primed and velocity > params[_V_TH] and f_filt > 1e-12:
        target = u_filt / f_filt
        a_hat = target + (a_hat - target) * np.exp(-params[_ALPHA] * f_filt * f_filt * dt)
    a_lo = -1.0 / params[_M_MIN]
    a_hi = -1.0 / params[_M_MAX]
    if a_hat < a_lo:
        a_hat = a_lo
    elif a_hat > a_hi:
        a_hat = a_hi
    m_hat = -1.0 / a_hat
    v_pos = velocity if velocity > 0.0 else 0.0
    f_d = (1.0 + params[_MARGIN]) * m_hat * (g + params[_B] * v_pos)
    if params[_F_CEIL] > 0.0:
        rate = (f_filt - f_filt_before) / dt if primed else 0.0
        rate_pos = rate if rate > 0.0 else 0.0
        limit = params[_F_CEIL] - params[_T_LEAD] * rate_pos
        if f_d > limit:
            f_d = limit
        if f_d < 0.0:
            f_d = 0.0
    return f_d, a_hat, velocity, u_filt, f_filt, True


# The law's part of the grip controller's packed state, by field of ReflexState.
REFLEX_STATE = Layout(
    Slot("a_hat", unit="1/kg", doc="estimate a_hat = -1/m_hat in use"),
    Slot("v_prev", unit="m/s", doc="last measured slip velocity"),
    Slot("u_filt", unit="m/s^2", doc="low-passed u = v_d - g"),
    Slot("f_filt", unit="N", doc="low-passed contact force"),
    Slot("primed", doc="flag: 0 until the first sample"),
)
REFLEX_STATE_FIELDS = {
    "a_hat": "a_hat_per_kg",
    "v_prev": "previous_velocity_m_s",
    "u_filt": "filtered_slip_accel_m_s2",
    "f_filt": "filtered_force_n",
    "primed": "primed",
}


class ReflexState(NamedTuple):
    """State of :class:`BionicReflex`.

    Attributes
    ----------
    a_hat_per_kg : float
        Estimate ``a_hat = -1/m_hat`` (1/kg).
    previous_velocity_m_s : float
        Last measured slip velocity, for the backward difference (m/s).
    filtered_slip_accel_m_s2 : float
        Low-passed ``u = v_d - g`` (m/s^2).
    filtered_force_n : float
        Low-passed contact force, the regressor (N).
    primed : bool
        False until the first sample.
    """

    a_hat_per_kg: float
    previous_velocity_m_s: float = 0.0
    filtered_slip_accel_m_s2: float = 0.0
    filtered_force_n: float = 0.0
    primed: bool = False

    @property
    def mass_over_mu_estimate_kg(self) -> float:
        """``m_hat = -1/a_hat`` (kg)."""
        return -1.0 / self.a_hat_per_kg


@dataclass(frozen=True)
class BionicReflex:
    """Adaptive slip reflex: estimates ``m = m'/mu`` and sets ``f_d = m_hat (g + b v)``.

    Parameters
    ----------
    params : ReflexParams
    control_period_s : float
        Period of ``step`` (s); the velocity is differentiated over it.
    """

    params: ReflexParams
    control_period_s: float
    if TYPE_CHECKING:  # derived in __post_init__; declared for the type checker only
        _packed: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_packed", self.params.packed(self.control_period_s))

    def packed(self) -> np.ndarray:
        """Parameter vector for compiled code (a copy)."""
        return self._packed.copy()

    def init(self) -> ReflexState:
        """Initial state: ``a_hat = a_0 = -1/initial_estimate_kg``."""
        return ReflexState(a_hat_per_kg=-1.0 / self.params.initial_estimate_kg)

    def step(self, state: ReflexState, measurement: Measurement) -> tuple[float, ReflexState]:
        """One control period; returns the desired grip force ``f_d`` (N) and the next state."""
        f_d, a_hat, v_prev, u_f, f_f, primed = reflex_step(
            self._packed,
            state.a_hat_per_kg,
            state.previous_velocity_m_s,
            state.filtered_slip_accel_m_s2,
            state.filtered_force_n,
            state.primed,
            float(measurement.slip_velocity_m_s),
            float(measurement.contact_force_n),
        )
        return float(f_d), ReflexState(
            float(a_hat), float(v_prev), float(u_f), float(f_f), bool(primed)
        )

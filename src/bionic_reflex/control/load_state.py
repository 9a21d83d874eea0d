"""The load-following reflex's layouts (:mod:`.load_reflex`) and its state's Python record.

The law's parameters and state are packed for compiled code; their slots are declared here.
"""

from __future__ import annotations

from typing import NamedTuple

from bionic_reflex.control.layout import Layout, Slot
from bionic_reflex.control.reflex import PAPER_REFLEX_PARAMS
from bionic_reflex.control.robust_reflex import REFLEX_LAWS
from bionic_reflex.control.robust_reflex_state import HISTORY_LENGTH

LOAD_LAW = "load"
# Every reflex law by name; the packed id is the index (0 paper, 1 robust, 2 load).
ALL_REFLEX_LAWS: tuple[str, ...] = (*REFLEX_LAWS, LOAD_LAW)
LOAD_LAW_ID = float(ALL_REFLEX_LAWS.index(LOAD_LAW))


def _filter_slots(prefix: str, what: str) -> tuple[Slot, ...]:
    return (
        Slot(f"{prefix}_model", size=9, doc=f"{what} filter's transition matrix, row-major"),
        Slot(f"{prefix}_gain", size=3, doc=f"{what} filter's steady-state Kalman gain"),
        Slot(f"{prefix}_lead", unit="s", doc=f"{what} channel's delay, predicted over"),
    )


LOAD_REFLEX_PARAMS = PAPER_REFLEX_PARAMS.extend(
    *_filter_slots("lt", "tangential"),
    *_filter_slots("ln", "normal"),
    Slot("l_mu0", doc="initial friction estimate"),
    Slot("l_m0", unit="kg", doc="m/mu of the preload (the initial estimate's, or load_preload_n)"),
    Slot("l_vth", unit="m/s", doc="slip detection threshold"),
    Slot("l_kv", unit="N s/m", doc="slip boost gain"),
    Slot("l_boost", doc="slip boost bound per holding force"),
    Slot("l_align", doc="slip channel's lag behind the tangential one, in periods"),
    Slot("l_tmin", unit="s", doc="least slip time that measures mu"),
    Slot("l_release", doc="fraction of a fall in the holding force followed per period"),
    Slot("l_slide", doc="ratio over mu_hat above which the contact is taken to slide"),
    Slot("l_tmotion", unit="s", doc="least slip time that measures the load from the motion"),
    Slot("l_band", unit="N", doc="noise band of the load estimate"),
    Slot("l_detect", unit="N", doc="filtered load that ends the preload, whatever its level"),
    Slot("l_tload", unit="s", doc="time the load stays measured before the preload ends"),
    Slot("l_fmin", unit="N", doc="least demand: the force loop's touch threshold"),
    Slot("l_arrest", unit="1/m", doc="1 / (2 d): the boost that stops a slide within d"),
)

# The law's part of the grip controller's packed state (the estimate in use is a_hat).
LOAD_REFLEX_STATE = Layout(
    Slot("l_xt", size=3, unit="N, N/s, N", doc="load, its rate, the sensor filter's state"),
    Slot("l_xn", size=3, unit="N, N/s, N", doc="normal force, its rate, the filter's state"),
    Slot("l_mu", doc="friction estimate"),
    Slot("l_hold", unit="N", doc="holding force demanded at the last period"),
    Slot("l_ep", doc="mean aligned ratio of the slip being seen, once the filters settled"),
    Slot("l_mu_start", doc="friction estimate when the slip was first seen"),
    Slot("l_len", unit="s", doc="how long the slip has been seen"),
    Slot("l_pos", doc="the ratio ring's next slot (whole number)"),
    Slot("l_ring", size=HISTORY_LENGTH, doc="ring of the last tangential-to-normal ratios"),
    Slot("l_loaded", doc="flag: the load has been seen"),
    Slot("l_primed", doc="flag: 0 until the first sample"),
    Slot("l_settle", unit="s", doc="time left in which the grip follows a falling load at once"),
    Slot("l_shear_ring", size=HISTORY_LENGTH, doc="ring of the last load filter estimates"),
    Slot("l_impulse", unit="N s", doc="friction impulse since the slip channel saw the slip"),
    Slot("l_v0", unit="m/s", doc="slip velocity when the slip channel first saw the slip"),
    Slot("l_motion", unit="N", doc="load measured from the slip's motion (0: none)"),
    Slot("l_count", doc="how many ratios of the slip the mean holds"),
    Slot("l_loading", unit="s", doc="how long the load has been measured under the preload"),
)
LOAD_REFLEX_STATE_FIELDS = {
    "l_xt": "load_filter",
    "l_xn": "normal_filter",
    "l_mu": "friction_estimate",
    "l_hold": "holding_force_n",
    "l_ep": "slip_ratio",
    "l_mu_start": "slip_start_friction",
    "l_len": "slip_time_s",
    "l_pos": "ring_position",
    "l_ring": "ratio_ring",
    "l_loaded": "loaded",
    "l_primed": "primed",
    "l_settle": "settle_time_s",
    "l_shear_ring": "shear_ring",
    "l_impulse": "slip_impulse_n_s",
    "l_v0": "slip_start_velocity_m_s",
    "l_motion": "motion_load_n",
    "l_count": "slip_ratio_count",
    "l_loading": "loading_time_s",
}


class LoadReflexState(NamedTuple):
    """State of :class:`LoadReflex` (the packed slots of :data:`LOAD_REFLEX_STATE`)."""

    a_hat_per_kg: float
    load_filter: tuple[float, ...] = (0.0, 0.0, 0.0)
    normal_filter: tuple[float, ...] = (0.0, 0.0, 0.0)
    friction_estimate: float = 0.0
    holding_force_n: float = 0.0
    slip_ratio: float = 0.0
    slip_start_friction: float = 0.0
    slip_time_s: float = 0.0
    ring_position: float = 0.0
    ratio_ring: tuple[float, ...] = (0.0,) * HISTORY_LENGTH
    loaded: bool = False
    primed: bool = False
    settle_time_s: float = 0.0
    shear_ring: tuple[float, ...] = (0.0,) * HISTORY_LENGTH
    slip_impulse_n_s: float = 0.0
    slip_start_velocity_m_s: float = 0.0
    motion_load_n: float = 0.0
    slip_ratio_count: float = 0.0
    loading_time_s: float = 0.0

    @property
    def mass_over_mu_estimate_kg(self) -> float:
        """``m_hat`` in use (kg)."""
        return -1.0 / self.a_hat_per_kg


__all__ = [
    "ALL_REFLEX_LAWS",
    "LOAD_LAW",
    "LOAD_LAW_ID",
    "LOAD_REFLEX_PARAMS",
    "LOAD_REFLEX_STATE",
    "LOAD_REFLEX_STATE_FIELDS",
    "LoadReflexState",
]

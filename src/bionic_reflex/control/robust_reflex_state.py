"""The robust reflex's state: its slots in the grip controller's packed state, and its record.

:class:`~bionic_reflex.control.robust_reflex.RobustReflex` keeps, beyond the estimate in use (the
paper reflex's ``a_hat``), the slip window's sums and a ring of the last measured forces that
aligns the force with the slower slip channel (:data:`MAX_ALIGNMENT_PERIODS`).
"""

from __future__ import annotations

from typing import NamedTuple

from bionic_reflex.control.layout import Layout, Slot

# Longest alignment of the force with the slip channel, in control periods, and the length of
# the force history that holds it.
MAX_ALIGNMENT_PERIODS = 64
HISTORY_LENGTH = MAX_ALIGNMENT_PERIODS + 1


# The law's part of the grip controller's packed state (beyond the estimate in use, the paper
# reflex's a_hat), by field of RobustReflexState.
ROBUST_REFLEX_STATE = Layout(
    Slot("x_commit", unit="kg", doc="committed estimate"),
    Slot("x_confirmed", doc="flag: a slip window has set the estimate"),
    Slot("x_window", doc="flag: in a slip window"),
    Slot("x_sf", unit="N s", doc="force integral over the window"),
    Slot("x_st", unit="s", doc="length of the window"),
    Slot("x_vs", unit="m/s", doc="slip velocity at the window's start"),
    Slot("x_vp", unit="m/s", doc="last measured slip velocity"),
    Slot("x_fp", unit="N", doc="last aligned force"),
    Slot("x_pos", doc="the force ring's next slot (whole number)"),
    Slot("x_sum", unit="N", doc="sum of the last D forces"),
    Slot("x_primed", doc="flag: 0 until the first sample"),
    Slot("x_history", size=HISTORY_LENGTH, unit="N", doc="ring of the last measured forces"),
)
ROBUST_REFLEX_STATE_FIELDS = {
    "x_commit": "committed_estimate_kg",
    "x_confirmed": "confirmed",
    "x_window": "in_window",
    "x_sf": "force_integral_n_s",
    "x_st": "window_time_s",
    "x_vs": "start_velocity_m_s",
    "x_vp": "previous_velocity_m_s",
    "x_fp": "previous_force_n",
    "x_pos": "force_history_position",
    "x_sum": "force_history_sum_n",
    "x_primed": "primed",
    "x_history": "force_history_n",
}


class RobustReflexState(NamedTuple):
    """State of :class:`RobustReflex`.

    Attributes
    ----------
    a_hat_per_kg : float
        ``-1/m_hat`` of the estimate in use (1/kg), as in the paper's state.
    committed_estimate_kg : float
        The estimate of the last completed slip window (or the relaxing initial one), kg.
    confirmed : bool
        True once a slip window has set the estimate.
    in_window : bool
        True while the measured slip velocity is above the dead zone.
    force_integral_n_s : float
        ``S_f``, the integral of the measured force over the window (N s).
    window_time_s : float
        Length of the window (s).
    start_velocity_m_s : float
        Measured slip velocity at the window's start (m/s).
    previous_velocity_m_s, previous_force_n : float
        Last measured slip velocity (m/s) and last aligned force (N).
    force_history_n : tuple of float
        A ring of the last :data:`HISTORY_LENGTH` measured forces (N).
    force_history_position : float
        The ring's slot for the next force (a whole number).
    force_history_sum_n : float
        Sum of the forces of the last ``D`` periods (N).
    primed : bool
        False until the first sample.
    """

    a_hat_per_kg: float
    committed_estimate_kg: float
    confirmed: bool = False
    in_window: bool = False
    force_integral_n_s: float = 0.0
    window_time_s: float = 0.0
    start_velocity_m_s: float = 0.0
    previous_velocity_m_s: float = 0.0
    previous_force_n: float = 0.0
    force_history_n: tuple[float, ...] = (0.0,) * HISTORY_LENGTH
    force_history_position: float = 0.0
    force_history_sum_n: float = 0.0
    primed: bool = False

    @property
    def mass_over_mu_estimate_kg(self) -> float:
        """``m_hat`` in use (kg)."""
        return -1.0 / self.a_hat_per_kg

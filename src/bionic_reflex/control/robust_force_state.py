"""The packed state of the robust force law (:mod:`bionic_reflex.control.robust_force`)."""

from __future__ import annotations

from typing import NamedTuple

from bionic_reflex.control.layout import Layout, Slot

# The law's part of the grip controller's packed state (beyond the phase), by field of
# RobustForceState.
ROBUST_FORCE_STATE = Layout(
    Slot("r_ref", unit="N", doc="filtered reference r (rad in free space)"),
    Slot("r_ref_rate", unit="N/s", doc="its rate r_dot (rad/s in free space)"),
    Slot("r_int", unit="N", doc="integral z (N m in free space)"),
    Slot("r_ff", unit="N", doc="low-passed measured force f_f"),
    Slot("r_rm", unit="N", doc="reference through the loop's lag"),
    Slot("r_primed", doc="flag: 0 until the first sample"),
)
ROBUST_FORCE_STATE_FIELDS = {
    "r_ref": "reference_force_n",
    "r_ref_rate": "reference_rate_n_s",
    "r_int": "integral_n",
    "r_ff": "filtered_force_n",
    "r_rm": "model_reference_n",
    "r_primed": "primed",
}


class RobustForceState(NamedTuple):
    """State of :class:`RobustForceControl`.

    Attributes
    ----------
    in_contact : bool
        Phase (True: contact).
    reference_force_n : float
        Filtered reference ``r`` (N); in free space the filtered position set-point (rad).
    reference_rate_n_s : float
        Its rate ``r_dot`` (N/s; rad/s in free space).
    integral_n : float
        Integral action: ``z`` (N) in contact; in free space the position integral (N m).
    filtered_force_n : float
        Low-passed measured force ``f_f`` (N).
    model_reference_n : float
        The reference through the loop's lag ``L``, the integrator's target (N).
    primed : bool
        False until the first sample.
    """

    in_contact: bool = False
    reference_force_n: float = 0.0
    reference_rate_n_s: float = 0.0
    integral_n: float = 0.0
    filtered_force_n: float = 0.0
    model_reference_n: float = 0.0
    primed: bool = False

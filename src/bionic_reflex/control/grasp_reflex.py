"""Each pinch contact's reflex by name: the paper's, the robust one or the load-following one.

The grasp layer (:mod:`bionic_reflex.control.grasp`) asks each finger's reflex for its demand
once a control period, on that contact's measured slip (positive downwards), normal force and
tangential force (the load the contact carries, positive upwards on the object). The three
laws are the single finger's compiled steps, unchanged:

* ``paper``: :func:`~bionic_reflex.control.reflex.reflex_step` on the five-slot state
  ``rstate`` (``a_hat, v_prev, u_filt, f_filt, primed``), exactly the arithmetic the pinch ran
  before the other laws could be chosen;
* ``robust``: :func:`~bionic_reflex.control.robust_reflex.robust_reflex_step` (slip dead zone
  from the slip sensor's noise, the estimate from the force integral over a slip window);
* ``load``: :func:`~bionic_reflex.control.load_reflex.load_reflex_step` (the grip follows the
  estimated tangential load at a learnt friction ratio).

The robust and load laws keep their state in a full grip-state vector ``xstate``
(:data:`~bionic_reflex.control.grip_state.GRIP_STATE`, the single finger's layout); each law
mirrors its estimate in use into ``rstate[0]`` as ``a_hat = -1 / m_hat`` so that the loop
records every law's estimate the same way.
"""

from __future__ import annotations

from numba import njit

from bionic_reflex._jit import step_jit
from bionic_reflex.control.grip_state import GRIP_STATE
from bionic_reflex.control.load_reflex import LOAD_REFLEX_STATE, load_reflex_step
from bionic_reflex.control.reflex import PAPER_REFLEX_PARAMS, reflex_step
from bionic_reflex.control.robust_reflex import robust_reflex_step
from bionic_reflex.control.robust_reflex_state import ROBUST_REFLEX_STATE
from bionic_reflex.model.finger import FloatArray

# Where the packed reflex parameters carry the law's id (0 paper, 1 robust, 2 load).
_LAW = PAPER_REFLEX_PARAMS.offset("law")
_A_HAT = GRIP_STATE.offset("a_hat")
(
    _X_COMMIT, _X_CONFIRMED, _X_WINDOW, _X_SF, _X_ST, _X_VS, _X_VP, _X_FP, _X_POS, _X_SUM,
    _X_PRIMED, _X_HISTORY,
) = GRIP_STATE.offsets(*ROBUST_REFLEX_STATE.names)  # fmt: skip
_L_BASE = GRIP_STATE.offset(LOAD_REFLEX_STATE.names[0])


@njit(cache=True)
def paper_contact_reflex(
    reflex: FloatArray, rstate: FloatArray, velocity: float, force: float
) -> float:
    """The paper's reflex on a contact's slip (m/s) and force (N): its demand (N).

    ``rstate`` (the five slots) is updated in place. The C grasp layer is translated from it.
    """
    f_d, a_hat, v_prev, u_f, f_f, primed = reflex_step(
        reflex, rstate[0], rstate[1], rstate[2], rstate[3], rstate[4] > 0.5, velocity, force
    )
    rstate[0] = a_hat
    rstate[1] = v_prev
    rstate[2] = u_f
    rstate[3] = f_f
    rstate[4] = 1.0 if primed else 0.0
    return f_d


@step_jit
def robust_reflex_on_state(
    reflex: FloatArray, x: FloatArray, velocity: float, force: float
) -> float:
    """The robust reflex's step on a grip-state vector ``x``: its demand (N).

    On the measured slip (m/s) and normal force (N); ``x``'s robust-reflex slots and ``a_hat``
    are updated in place. The single finger's compiled step and the pinch's contacts share it.
    """
    f_d, m_used, m_c, confirmed, window, s_f, s_t, v_s, v_p, f_p, pos, h_sum, primed = (
        robust_reflex_step(
            reflex, x, _X_HISTORY, -1.0 / x[_A_HAT], x[_X_COMMIT], x[_X_CONFIRMED] > 0.5,
            x[_X_WINDOW] > 0.5, x[_X_SF], x[_X_ST], x[_X_VS], x[_X_VP], x[_X_FP], x[_X_POS],
            x[_X_SUM], x[_X_PRIMED] > 0.5, velocity, force,
        )
    )  # fmt: skip
    x[_A_HAT] = -1.0 / m_used
    x[_X_COMMIT] = m_c
    x[_X_CONFIRMED] = 1.0 if confirmed else 0.0
    x[_X_WINDOW] = 1.0 if window else 0.0
    x[_X_SF] = s_f
    x[_X_ST] = s_t
    x[_X_VS] = v_s
    x[_X_VP] = v_p
    x[_X_FP] = f_p
    x[_X_POS] = pos
    x[_X_SUM] = h_sum
    x[_X_PRIMED] = 1.0 if primed else 0.0
    return f_d


@njit(cache=True)
def contact_reflex(
    reflex: FloatArray, rstate: FloatArray, xstate: FloatArray, velocity: float, force: float,
    shear: float,
) -> float:  # fmt: skip
    """One period of a contact's reflex, by the law its parameters name: its demand (N).

    ``velocity`` (m/s, downwards), ``force`` and ``shear`` (N) as measured; updates the states
    in place (module docstring).
    """
    if reflex[_LAW] > 1.5:
        f_d, m_load = load_reflex_step(reflex, xstate, _L_BASE, velocity, force, shear)
        rstate[0] = -1.0 / m_load
        return float(f_d)
    if reflex[_LAW] > 0.5:
        f_d = robust_reflex_on_state(reflex, xstate, velocity, force)
        rstate[0] = xstate[_A_HAT]
        return f_d
    return paper_contact_reflex(reflex, rstate, velocity, force)

"""A grip that follows the load: the tangential force estimated, friction learnt at slips.

Human grasping couples grip to load (Johansson and Westling 1984): the grip force rises and
falls in parallel with the load force, at a ratio set by the friction of the surfaces plus a
safety margin, the friction is learnt from the slips that occur, and a slip that does occur
triggers a fast grip increase. This law does the same with the tangential (shear) channel of a
3-axis fingertip force sensor (:mod:`bionic_reflex.conditions.sensors`):

    f_d = (1 + margin) L_hat / mu_hat + boost,

* **Load estimate** ``L_hat``: a steady-state Kalman filter on the load ``L`` and its rate, with
  the white-noise-acceleration (constant-velocity) model of tracking, augmented with the
  sensor's own first-order filter state ``s`` (``s_k = s_{k-1} + a (L_k - s_{k-1})``), so the
  filter's lag is in the model rather than a bias of the estimate. The measurement is
  ``y_k = s_{k-d} + noise``: the filter runs on the delayed time line and its estimate is
  predicted forward over the known ``d`` periods (only upwards: the grip rises ahead of a rising
  load and falls with a falling one). Its measurement noise is the channel's noise and
  quantisation (``sigma^2 + q^2 / 12``) and its lag the channel's delay and bandwidth, taken
  from the run's ``[sensors]`` at build time (:func:`load_sensing`); the process noise sets the
  filter's bandwidth, ``load_tracking_hz``. The gains come from the Riccati recursion iterated
  to its fixed point, so the compiled step is a fixed-gain filter.
* **Friction** ``mu_hat``: the normal force is filtered the same way, and the ratio of the two
  estimates held at its peak for the slip channel's lag (a peak detector with a hold time).
  The ratio never exceeds ``mu`` (Coulomb) and equals it while the object slips, so when the
  slip channel reports a slip, ``mu_hat`` takes the ratio of that time (aligned in a ring by
  the slip channel's lag, its mean over the slip from the time the slip has lasted three of
  the filter's time constants on: the largest would be the noise's largest where the forces
  are a few times the noise); one slip moves it by at most a factor ``MU_STEP``.
* **Slip backup**: above ``v_th = max(slip_threshold_m_s, load_detection_sigmas sigma_v)`` the
  boost ``load_slip_gain_n_s_per_m (v - v_th)`` (at most ``load_slip_boost_limit`` of the
  holding force) raises the grip as the other reflexes do. A fast slide (a grip far below the
  load's, a settled grasp from too low an estimate) gets the larger arrest boost
  ``m_hat (v - v_th)^2 / (2 load_arrest_distance_m)``: the grip surplus whose friction stops
  the object within that distance (the slide's kinetic energy over the distance).
* **Least grip**: the demand is never below the force loop's touch threshold
  (``least_grip_n``): the loop cannot tell a lower force from no contact, and lets go.
* **Release**: the holding force follows a rising load at once and a falling one with the
  time constant ``load_release_time_s`` (a grip released gently, as people do, and a demand
  the force loop can follow without undershooting into a slip).
* **Preload**: until the load is measured, the grip holds at least the preload,
  ``load_preload_n`` or (0) the initial estimate's force (an object on its support loads the
  fingertip only at the lift), and follows a load above it at once. The load is measured once
  the estimate reaches half the preload's load, or the filtered load (not predicted) passes
  ``load_detection_sigmas`` of its steady-state error RMS (a load far below the preload's), and
  goes on doing so for the filter's settling time, ``4 / (zeta omega)`` with ``zeta = 1/sqrt 2``
  and ``omega = 2 pi load_tracking_hz`` (30 ms at 30 Hz): the touch's transient shear, which
  the filter passes for a few ms, does not end the preload; a sustained load does, and from
  then on the grip follows the measured load whatever the initial estimate.
* **Sliding** (the ratio at ``SLIDE_RATIO mu_hat`` or more): the shear is the grip's own
  friction ``mu f_n``, not the load, so it is not predicted over the delay; once the slip
  channel has seen the slip for ``MOTION_TIME_S``, the load is measured from the motion (the
  load is the weight, ``m = L / g``: ``m (v - v0) = L T - J``, ``J`` the friction impulse,
  aligned with the slip channel), and when the contact sticks again the filter's rate is set to
  0 and the grip follows the shear down at once for the filter's settling time.
* **Noise band**: rises beyond ``BAND_SIGMAS`` of the estimate's steady-state error RMS are
  followed at once, anything else with the release time (noise is not rectified upwards).

The recorded estimate ``m_hat`` is ``L_hat / (mu_hat g)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from bionic_reflex._jit import step_jit
from bionic_reflex._validation import non_negative, positive
from bionic_reflex.control.base import whole_periods
from bionic_reflex.control.load_design import (
    MU_MAX,
    MU_MIN,
    LoadReflexParams,
    LoadSensing,
    estimate_rms,
    kalman_design,
    load_sensing,
    load_settling_time_s,
)
from bionic_reflex.control.load_state import (
    ALL_REFLEX_LAWS,
    LOAD_LAW,
    LOAD_LAW_ID,
    LOAD_REFLEX_PARAMS,
    LOAD_REFLEX_STATE,
    LoadReflexState,
)
from bionic_reflex.control.reflex import ReflexParams
from bionic_reflex.control.robust_reflex_state import HISTORY_LENGTH, MAX_ALIGNMENT_PERIODS
from bionic_reflex.model.finger import FloatArray

_DT, _G, _M_MIN, _M_MAX, _MARGIN = LOAD_REFLEX_PARAMS.offsets("dt", "g", "m_min", "m_max", "margin")
_LAW = LOAD_REFLEX_PARAMS.offset("law")
_LT_A, _LT_K, _LT_LEAD, _LN_A, _LN_K, _LN_LEAD = LOAD_REFLEX_PARAMS.offsets(
    "lt_model", "lt_gain", "lt_lead", "ln_model", "ln_gain", "ln_lead"
)
_MU0, _M0, _VTH, _KV, _BOOST, _ALIGN, _TMIN, _RELEASE = LOAD_REFLEX_PARAMS.offsets(
    "l_mu0", "l_m0", "l_vth", "l_kv", "l_boost", "l_align", "l_tmin", "l_release"
)
_SLIDE, _TMOTION, _BAND, _DETECT, _TLOAD, _FMIN, _ARREST = LOAD_REFLEX_PARAMS.offsets(
    "l_slide", "l_tmotion", "l_band", "l_detect", "l_tload", "l_fmin", "l_arrest"
)
# A slip's measurement moves the friction estimate by at most this factor either way.
MU_STEP = 1.5
# The contact slides when the ratio reaches this fraction of mu_hat (it holds at 1/(1 + margin)).
SLIDE_RATIO = 0.9
# Slip time on the slip channel's time line after which its motion measures the load (s).
MOTION_TIME_S = 0.003
# The holding force's noise band, in RMS of the load estimate's steady-state error.
BAND_SIGMAS = 1.0

(_XT, _XN, _MU, _HOLDF, _EP, _MU_START, _LEN, _POS, _RING, _LOADED, _PRIMED, _SETTLE, _FRING,
 _IMPULSE, _V0, _MOTION, _COUNT,
 _LOADING) = LOAD_REFLEX_STATE.offsets(*LOAD_REFLEX_STATE.names)  # fmt: skip


@step_jit
def _filter_step(
    params: FloatArray, pa: int, pk: int, state: FloatArray, x: int, y: float
) -> float:
    """Predict and correct one channel's filter state ``state[x : x + 3]`` with ``y``.

    Returns the corrected estimate ``state[x]`` (N).
    """
    z0 = state[x]
    z1 = state[x + 1]
    z2 = state[x + 2]
    p0 = params[pa] * z0 + params[pa + 1] * z1 + params[pa + 2] * z2
    p1 = params[pa + 3] * z0 + params[pa + 4] * z1 + params[pa + 5] * z2
    p2 = params[pa + 6] * z0 + params[pa + 7] * z1 + params[pa + 8] * z2
    e: float = y - p2
    state[x] = p0 + params[pk] * e
    state[x + 1] = p1 + params[pk + 1] * e
    state[x + 2] = p2 + params[pk + 2] * e
    estimate: float = state[x]
    return estimate


@step_jit
def load_reflex_step(
    params: FloatArray, state: FloatArray, base: int, velocity: float, force: float,
    shear: float,
) -> tuple[float, float]:  # fmt: skip
    """One period of the load law (compiled); updates ``state[base + ...]`` in place.

    Returns ``(f_d, m_hat)`` (N, kg).
    """
    g = params[_G]
    xt = base + _XT
    xn = base + _XN
    estimate_t = shear
    estimate_n = force
    if state[base + _PRIMED] < 0.5:
        state[xt] = shear
        state[xt + 1] = 0.0
        state[xt + 2] = shear
        state[xn] = force
        state[xn + 1] = 0.0
        state[xn + 2] = force
        state[base + _MU] = params[_MU0]
        for j in range(HISTORY_LENGTH):
            state[base + _RING + j] = 0.0
            state[base + _FRING + j] = shear
        state[base + _IMPULSE] = 0.0
        state[base + _V0] = 0.0
        state[base + _MOTION] = 0.0
        state[base + _POS] = 0.0
        state[base + _EP] = 0.0
        state[base + _LEN] = 0.0
        state[base + _HOLDF] = 0.0
        state[base + _SETTLE] = 0.0
        state[base + _PRIMED] = 1.0
    else:
        estimate_t = _filter_step(params, _LT_A, _LT_K, state, xt, shear)
        estimate_n = _filter_step(params, _LN_A, _LN_K, state, xn, force)
    # Friction: the ratio at the delayed time, aligned with the slip channel in a ring (its
    # slots found by comparison, so the ring needs no integer conversion: the C export's subset).
    lr_ratio = 0.0
    if estimate_n > 1e-6:
        lr_ratio = estimate_t / estimate_n
    lr_position = state[base + _POS]
    lr_read = lr_position - params[_ALIGN]
    if lr_read < 0.0:
        lr_read += HISTORY_LENGTH
    lr_aligned = lr_ratio
    lr_shear = estimate_t
    for j in range(HISTORY_LENGTH):
        if params[_ALIGN] > 0.0 and j == lr_read:
            lr_aligned = state[base + _RING + j]
            lr_shear = state[base + _FRING + j]
    for j in range(HISTORY_LENGTH):
        if j == lr_position:
            state[base + _RING + j] = lr_ratio
            state[base + _FRING + j] = estimate_t
    lr_position += 1.0
    if lr_position >= HISTORY_LENGTH:
        lr_position -= HISTORY_LENGTH
    state[base + _POS] = lr_position
    lr_excess = velocity - params[_VTH]
    if lr_excess > 0.0:
        # A slip, seen a lag late: the ratio of that time is the friction limit, mu. Its mean
        # over the slip, from the time the filters have settled on, stands (and goes on
        # standing while the slip lasts: a grip too weak to arrest it learns); the largest
        # ratio would be the noise's largest where the forces are a few times the noise.
        if state[base + _LEN] <= 0.0:
            state[base + _COUNT] = 0.0
            state[base + _EP] = 0.0
            state[base + _MU_START] = state[base + _MU]
            state[base + _IMPULSE] = 0.0
            state[base + _V0] = velocity
        state[base + _LEN] += params[_DT]
        if state[base + _LEN] >= params[_TMIN]:
            state[base + _COUNT] += 1.0
            state[base + _EP] += (lr_aligned - state[base + _EP]) / state[base + _COUNT]
        # The load from the motion (the object's weight is the load, L = m g): over the slip,
        # m (v - v0) = L T - J with J the friction impulse, so L = J / (T - (v - v0) / g).
        state[base + _IMPULSE] += lr_shear * params[_DT]
        lr_span = state[base + _LEN] - (velocity - state[base + _V0]) / g
        if state[base + _LEN] >= params[_TMOTION] and lr_span > 0.25 * state[base + _LEN]:
            state[base + _MOTION] = state[base + _IMPULSE] / lr_span
        if state[base + _LEN] >= params[_TMIN]:
            lr_mu = state[base + _EP]
            if lr_mu > MU_STEP * state[base + _MU_START]:
                lr_mu = MU_STEP * state[base + _MU_START]
            elif lr_mu * MU_STEP < state[base + _MU_START]:
                lr_mu = state[base + _MU_START] / MU_STEP
            if lr_mu < MU_MIN:
                lr_mu = MU_MIN
            elif lr_mu > MU_MAX:
                lr_mu = MU_MAX
            state[base + _MU] = lr_mu
    else:
        lr_excess = 0.0
        state[base + _LEN] = 0.0
        state[base + _MOTION] = 0.0
    lr_mu_hat = state[base + _MU]
    # Sliding (the ratio at the friction limit): the shear is this grip's friction, whose rise
    # is no load rate. It is not predicted over the delay, and the filter's rate is set to 0
    # as the contact sticks again (the load is then the shear, constant).
    lr_sliding = lr_ratio >= params[_SLIDE] * lr_mu_hat
    if not lr_sliding and state[base + _SETTLE] >= params[_TMIN] - 0.5 * params[_DT]:
        state[xt + 1] = 0.0
    # The load now: the delayed estimate predicted forward over the delay, upwards only; the
    # load measured from the slip's motion once there is one.
    lr_load = state[xt]
    lr_rate = state[xt + 1]
    if lr_rate > 0.0 and not lr_sliding:
        lr_load += lr_rate * params[_LT_LEAD]
    if state[base + _MOTION] > 0.0:
        lr_load = state[base + _MOTION]
    lr_preload = params[_MU0] * params[_M0] * g
    if state[base + _LOADED] < 0.5:
        # Half the preload's load, or a load clear of the filter's noise (a light object
        # under a heavy preload), for the filter's settling time (not the touch's transient):
        # the load is measured, and followed from now on. Until then at least the preload.
        state[base + _LOADING] += params[_DT]
        if lr_load < 0.5 * lr_preload and state[xt] < params[_DETECT]:
            state[base + _LOADING] = 0.0
        if state[base + _LOADING] >= params[_TLOAD] - 0.5 * params[_DT]:
            state[base + _LOADED] = 1.0
        elif lr_load * params[_MU0] < lr_preload * lr_mu_hat:
            lr_load = lr_preload * lr_mu_hat / params[_MU0]
    lr_m_hat = lr_load / (lr_mu_hat * g)
    if lr_m_hat < params[_M_MIN]:
        lr_m_hat = params[_M_MIN]
    elif lr_m_hat > params[_M_MAX]:
        lr_m_hat = params[_M_MAX]
    lr_gain = 1.0 + params[_MARGIN]
    lr_settle = state[base + _SETTLE] - params[_DT]
    if lr_sliding:
        # Once the contact sticks again the shear is the load, and the grip follows it down
        # at once for the filter's settling time (no slow release of a friction peak).
        lr_settle = params[_TMIN]
    if lr_settle < 0.0:
        lr_settle = 0.0
    state[base + _SETTLE] = lr_settle
    lr_holding = lr_gain * lr_m_hat * g
    # A rise beyond the estimate's noise band at once, anything else with the release time (a
    # falling demand the force loop follows gently; inside the band symmetric, so that the
    # estimate's noise is not rectified into a grip above the load's).
    lr_band = lr_gain * params[_BAND] / lr_mu_hat
    if lr_sliding:
        lr_band = 0.0  # the ratchet follows the friction at once
    lr_last = state[base + _HOLDF]
    if lr_last > 0.0 and lr_settle <= 0.0:
        if lr_holding > lr_last + lr_band:
            lr_holding -= lr_band
        else:
            lr_holding = lr_last + (lr_holding - lr_last) * params[_RELEASE]
        lr_m_hat = lr_holding / (lr_gain * g)
    state[base + _HOLDF] = lr_holding
    lr_boost = params[_KV] * lr_excess
    if lr_boost > params[_BOOST] * lr_holding:
        lr_boost = params[_BOOST] * lr_holding
    # A fast slide (a grip far below the load's): the surplus whose friction stops it within
    # the arrest distance, (m/mu) v^2 / (2 d), where it is above the slip boost's bound.
    lr_arrest = params[_ARREST] * lr_m_hat * lr_excess * lr_excess
    if lr_arrest > lr_boost:
        lr_boost = lr_arrest
    # Never below the force loop's touch threshold: a lower demand is one the loop cannot tell
    # from no contact, and it lets go of the face (the impedance law's release rule). Only the
    # demand is floored; the holding force stored above goes on following the load.
    if lr_holding < params[_FMIN]:
        lr_holding = params[_FMIN]
    return lr_holding + lr_boost, lr_m_hat


@dataclass(frozen=True)
class LoadReflex:
    """Grip that follows the load (module docstring).

    Parameters
    ----------
    params : ReflexParams
        Shared: initial estimate (the preload, unless ``load.load_preload_n``), bounds, the
        threshold floor, gravity, margin.
    load : LoadReflexParams
    sensing : LoadSensing
        The run's sensor figures (:func:`load_sensing`).
    control_period_s : float
    least_grip_n : float
        The least demand (N): the force loop's touch threshold ``contact_on_force_n``. A
        demand at or above it keeps the loop in contact whatever the measured force; below it
        the loop lets go of the face once the measured force reads as no contact (a grip
        started from too low an estimate would otherwise not be held at all). 0: no floor.
    """

    params: ReflexParams
    load: LoadReflexParams
    sensing: LoadSensing
    control_period_s: float
    least_grip_n: float = 0.0
    if TYPE_CHECKING:  # derived in __post_init__
        _packed: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        period = positive("control_period_s", self.control_period_s)
        s, lp = self.sensing, self.load
        v_th = max(self.params.slip_threshold_m_s, lp.load_detection_sigmas * s.slip_noise_rms_m_s)
        align = min(whole_periods(s.slip_lag_s, period), MAX_ALIGNMENT_PERIODS)
        rms = estimate_rms(s.tangential, lp.load_tracking_hz, period)
        values: dict[str, float | list[float]] = {
            "l_mu0": lp.load_friction_estimate,
            "l_m0": self.preload_kg,
            "l_vth": v_th,
            "l_kv": lp.load_slip_gain_n_s_per_m,
            "l_boost": lp.load_slip_boost_limit,
            "l_align": float(align),
            # Three of the ratio filter's time constants of slip: its ratio has reached mu.
            "l_tmin": 3.0 / (2.0 * math.pi * lp.load_tracking_hz) + period,
            "l_release": -math.expm1(-period / lp.load_release_time_s),
            "l_slide": SLIDE_RATIO,
            "l_tmotion": MOTION_TIME_S,
            "l_band": BAND_SIGMAS * rms,
            "l_detect": lp.load_detection_sigmas * rms,
            "l_tload": load_settling_time_s(lp.load_tracking_hz),
            "l_fmin": non_negative("least_grip_n", self.least_grip_n),
            "l_arrest": 0.5 / lp.load_arrest_distance_m,
        }
        for prefix, lag in (("lt", s.tangential), ("ln", s.normal)):
            design = kalman_design(lag, lp.load_tracking_hz, period)
            values[f"{prefix}_model"] = list(design[:9])
            values[f"{prefix}_gain"] = list(design[9:])
            values[f"{prefix}_lead"] = lag.delay_periods * period
        own = np.array(LOAD_REFLEX_PARAMS.pack(values)[_LAW + 1 :])
        packed = np.concatenate([self.params.packed(period), [LOAD_LAW_ID], own])
        object.__setattr__(self, "_packed", packed)

    def packed(self) -> np.ndarray:
        """Parameters for compiled code (a copy): the paper's, the law's id (2), the law's own."""
        return self._packed.copy()

    @property
    def preload_kg(self) -> float:
        """``m/mu`` (kg) whose holding force is the preload.

        The initial estimate, or that of ``load_preload_n``, ``f / ((1 + margin) g)``, if set.
        """
        preload_n = self.load.load_preload_n
        if preload_n <= 0.0:
            return self.params.initial_estimate_kg
        p = self.params
        m = preload_n / ((1.0 + p.safety_margin) * p.gravity_m_s2)
        return min(max(m, p.estimate_min_kg), p.estimate_max_kg)

    def init(self) -> LoadReflexState:
        """Initial state: the preload's estimate, nothing measured yet."""
        return LoadReflexState(a_hat_per_kg=-1.0 / self.preload_kg)


__all__ = [
    "ALL_REFLEX_LAWS",
    "LOAD_LAW",
    "LOAD_REFLEX_PARAMS",
    "LOAD_REFLEX_STATE",
    "LoadReflex",
    "LoadReflexParams",
    "LoadReflexState",
    "LoadSensing",
    "kalman_design",
    "load_reflex_step",
    "load_sensing",
    "load_settling_time_s",
]

"""The grasped object: slides along Z under gravity against Coulomb friction with stiction.

Paper Eqs. (15)-(16): while the object slips, ``m' v_d = m' g - mu f_e``, or with the lumped
parameter ``m = m'/mu``, ``m v_d = m g - f_e``. ``m`` lumps the object's mass, the friction
coefficient and the number of frictional contacts (finger and palm press with the same normal
force). The object sticks while friction can hold it (``f_e >= m g``). The slip velocity
``v >= 0`` points down, along -Z; the object never slides up, since friction only resists motion.

The object moves out of the finger plane, so it does not change the fingertip's penetration: the
finger drives the object through ``f_e`` and the object does not act back on the planar model
(the tangential friction load on the fingertip is out of plane and does not move the finger).
That friction load is what a 3-axis fingertip sensor's tangential axis reads
(:func:`fingertip_friction_n`); it needs the fingertip's own friction coefficient ``mu``, which
the dynamics, written in ``m = m'/mu``, do not.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from bionic_reflex._validation import TIME, Range, check_field_ranges, non_negative, param, positive
from bionic_reflex.model.schedule import Schedule

# Standard gravity (m/s^2), and the range of any gravity a run may have.
STANDARD_GRAVITY_M_S2 = 9.81
GRAVITY_RANGE = Range(0.0, 100.0, low_open=True)


@dataclass(frozen=True)
class SlippingObject:
    """Parameters of the object that can slip out of the grasp.

    Parameters
    ----------
    mass_over_mu_kg : Schedule
        ``m = m'/mu`` (kg) over time; the paper: 50 g, 70 g from 5 s, 80 g from 10 s.
    gravity_m_s2 : float
        Magnitude of gravity along -Z (m/s^2).
    can_slip : bool
        If False the object is fixed (the force-tracking scenario pushes on a fixed object).
    lift_time_s : float
        The object rests on a support, which holds it whatever the grip, until this time (s,
        >= 0); from then on it hangs on the grasp. 0: no support.
    friction_coefficient : float
        ``mu`` of the fingertip against the object (> 0). Only the tangential force the fingertip
        feels depends on it (:func:`fingertip_friction_n`); the slip dynamics are in ``m``.
    lift_duration_s : float
        The loading phase (s, >= 0): from ``lift_time_s`` the share of the weight the grasp
        carries rises linearly from 0 to 1 over this time, the support carrying the rest
        (:func:`carried_share`; people take 0.1-0.3 s, Johansson and Westling 1984). 0: the
        support vanishes at once at ``lift_time_s``.
    """

    mass_over_mu_kg: Schedule
    gravity_m_s2: float = param(STANDARD_GRAVITY_M_S2, range=GRAVITY_RANGE)
    can_slip: bool = True
    lift_time_s: float = param(0.0, range=TIME)
    friction_coefficient: float = param(1.0, range=Range(0.0, 10.0, low_open=True))
    lift_duration_s: float = param(0.0, range=Range(0.0, 1e3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "gravity_m_s2", positive("gravity_m_s2", self.gravity_m_s2))
        object.__setattr__(self, "lift_time_s", non_negative("lift_time_s", self.lift_time_s))
        non_negative("lift_duration_s", self.lift_duration_s)
        positive("friction_coefficient", self.friction_coefficient)
        for t, v in zip(self.mass_over_mu_kg.times_s, self.mass_over_mu_kg.values, strict=True):
            if v <= 0.0:
                raise ValueError(f"object.mass_over_mu_kg must be > 0, got {v!r} at {t} s")
        check_field_ranges(self)


@njit(cache=True, inline="always")
def carried_share(time: float, lift_time: float, lift_duration: float) -> float:
    """Share of the object's weight the grasp carries at ``time`` (s), once it hangs on it.

    1 without a loading phase (``lift_duration <= 0``); else ``(time - lift_time) /
    lift_duration`` clipped to [0, 1]: the support carries the rest (an upward force ``(1 - r)
    m' g``), so the object's weight on the grasp is ``r m' g``.
    """
    if lift_duration <= 0.0:
        return 1.0
    share = (time - lift_time) / lift_duration
    if share <= 0.0:
        return 0.0
    if share >= 1.0:
        return 1.0
    return share


@njit(cache=True, inline="always")
def object_step(
    velocity: float,
    distance: float,
    force_start: float,
    force_end: float,
    mass_over_mu: float,
    gravity: float,
    dt: float,
) -> tuple[float, float]:
    """Advance the object's slip over one step ``dt`` (s) with the normal force linear in time.

    Stick-slip is handled as an event: a sticking object starts to slip only when ``m g`` exceeds
    the friction capacity ``f_e``; a slipping object whose velocity would turn negative stops
    within the step and sticks. Returns ``(v, z)`` in m/s and m.
    """
    accel = gravity - 0.5 * (force_start + force_end) / mass_over_mu
    if velocity <= 0.0 and accel <= 0.0:
        return 0.0, distance
    v_new = velocity + accel * dt
    if v_new <= 0.0:
        # Stops within the step at t* = v / -a; it covers v t* / 2.
        return 0.0, distance + 0.5 * velocity * velocity / (-accel)
    return v_new, distance + 0.5 * (velocity + v_new) * dt


@njit(cache=True, inline="always")
def fingertip_friction_n(
    velocity: float,
    normal_force: float,
    mass_over_mu: float,
    gravity: float,
    friction_coefficient: float,
    hanging: bool,
    share: float = 1.0,
) -> float:
    """Friction force (N) the object exerts on the fingertip along -Z (the load's direction).

    A slipping object (``v > 0``) drags with the kinetic friction ``mu f_e``; a sticking one
    with the load the fingertip carries, ``mu r m g`` (``m = m'/mu`` lumps the contacts, so
    ``mu m g`` is the fingertip's share of the weight; ``r`` the share of the weight the grasp
    carries in a loading phase, :func:`carried_share`), at most the friction capacity
    ``mu f_e``. An object that does not hang on the grasp (on its support, or fixed) pulls
    on nothing: 0.
    """
    if not hanging:
        return 0.0
    capacity = normal_force if normal_force > 0.0 else 0.0
    if velocity > 0.0:
        return friction_coefficient * capacity
    load = mass_over_mu * (gravity * share)
    return friction_coefficient * (load if load < capacity else capacity)

"""The named records the compiled loop (:mod:`bionic_reflex.sim.kernel`) takes.

Each is a NamedTuple of arrays and scalars, which numba passes to compiled code as a typed tuple
with named fields (no allocation, no reference-counted runtime needed), so the loop reads
``plant.face`` instead of its 20th positional argument. A second finger or a new law adds
fields to a record, not arguments to the loop.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np


class PlantRecord(NamedTuple):
    """The plant: the finger's model, the object and its face, the initial state.

    Attributes
    ----------
    lengths, masses, coms, inertias : numpy.ndarray
        The finger's links (m, kg, m, kg m^2), as ``FingerParams.arrays()`` gives them.
    basis, offset : numpy.ndarray
        The coupling's independent direction and particular solution (``theta = basis theta1 +
        offset``).
    face : numpy.ndarray, shape (5,)
        ``(present, point x, point y, normal x, normal y)`` of the object's face (m); present 0:
        no object.
    contact : numpy.ndarray, shape (2,)
        The contact's stiffness (N/m) and damping (N s/m).
    can_slip : bool
        Whether the object may slip (False: a fixed object).
    lift_time : float
        Time the support releases the object (s).
    lift_duration : float
        The loading phase from ``lift_time`` (s; 0: none), over which the share of the weight
        the grasp carries rises from 0 to 1 (:func:`~bionic_reflex.model.friction.carried_share`).
    gravity : float
        Gravity on the object (m/s^2).
    friction_coefficient : float
        The fingertip's ``mu`` against the object: scales the tangential force it feels.
    mass_times, mass_values : numpy.ndarray
        The schedule of ``m/mu`` (s, kg).
    theta0, dtheta0 : float
        Initial ``theta1`` (rad) and its rate (rad/s).
    """

    lengths: np.ndarray
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray
    basis: np.ndarray
    offset: np.ndarray
    face: np.ndarray
    contact: np.ndarray
    can_slip: bool
    lift_time: float
    lift_duration: float
    gravity: float
    friction_coefficient: float
    mass_times: np.ndarray
    mass_values: np.ndarray
    theta0: float
    dtheta0: float


class ActuationRecord(NamedTuple):
    """From the command to the joints: gain, saturation, motor lag and joint friction.

    Attributes
    ----------
    gain : float
        ``L^T r``, the actuator torque's reduced gain.
    torque_limit : float
        Saturation of ``|tau_a|`` (N m).
    friction : numpy.ndarray, shape (3,)
        ``(c', s', b')``, the joint friction reflected onto theta1
        (:mod:`bionic_reflex.model.joint_friction`).
    motor_lag : numpy.ndarray, shape (2,)
        The motor's decay factors over half and a whole integration step (zeros: no lag).
    """

    gain: float
    torque_limit: float
    friction: np.ndarray
    motor_lag: np.ndarray


class SensorRecord(NamedTuple):
    """What the controller measures (:mod:`bionic_reflex.conditions.sensors`).

    Attributes
    ----------
    params, noise, filter, line : numpy.ndarray
        The sensor model's packed parameters, drawn noise and memories (all channels inactive
        for ideal sensors).
    sensed : numpy.ndarray, shape (2, 5)
        Scratch for the true and the measured values of the five channels.
    """

    params: np.ndarray
    noise: np.ndarray
    filter: np.ndarray
    line: np.ndarray
    sensed: np.ndarray


class ControllerRecord(NamedTuple):
    """The grip controller: its fixed arguments, its packed state, and how the loop calls it.

    Attributes
    ----------
    args : tuple
        :meth:`~bionic_reflex.control.grip.GripController.kernel_args`.
    state : numpy.ndarray
        The packed state (:data:`~bionic_reflex.control.grip.GRIP_STATE`), updated in place.
    share_terms : bool
        The controller's model is the plant's and it reads the angle exactly: the loop passes
        the model terms the integrator computed instead of having the step compute them again.
    """

    args: tuple[Any, ...]
    state: np.ndarray
    share_terms: bool


class RecordingRecord(NamedTuple):
    """The run's time grid, where the loop records, and its stop flag.

    Attributes
    ----------
    control_period : float
        ``T`` (s).
    substeps : int
        Integration steps per control period.
    n_periods : int
        Control periods to run.
    record_every : int
        Control periods per recorded sample.
    out : numpy.ndarray
        Rows in the order of :data:`~bionic_reflex.sim.kernel.RESULT_ROWS`, one column a record.
    stop : numpy.ndarray of int64, shape (1,)
        Set to stop the loop (checked once per control period).
    """

    control_period: float
    substeps: int
    n_periods: int
    record_every: int
    out: np.ndarray
    stop: np.ndarray

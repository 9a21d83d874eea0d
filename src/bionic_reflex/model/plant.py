"""The grasp plant: the coupled finger, its actuator, the contact spring and the slipping object.

Reduced dynamics (paper Eq. (8)) with the contact of :mod:`bionic_reflex.model.contact`::

    D'(theta) theta_dd + 1/2 dD'/dtheta theta_d^2 + H(theta) f_e = L^T r tau_a

and the object of :mod:`bionic_reflex.model.friction`. The plant is pure data; the simulation loop
integrates it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.optimize

from bionic_reflex._validation import (
    OPEN_RATE,
    Range,
    as_float_tuple,
    check_field_ranges,
    param,
)
from bionic_reflex.model.constraints import CouplingConstraints, ReducedFinger
from bionic_reflex.model.contact import ContactFace, SpringContact
from bionic_reflex.model.finger import PlanarFinger
from bionic_reflex.model.friction import SlippingObject
from bionic_reflex.model.joint_friction import JointFriction
from bionic_reflex.model.params import FingerParams


@dataclass(frozen=True)
class GraspPlant:
    """Everything physical about the grasp.

    Parameters
    ----------
    finger : FingerParams
    constraints : CouplingConstraints
        Must leave one independent coordinate ``theta1``.
    actuation_vector : tuple of float
        ``r`` in ``tau = r tau_a`` (Eq. (8)); dimensionless.
    torque_limit_n_m : float
        The actuator saturates ``|tau_a|`` here (N m); ``inf`` for none.
    face : ContactFace or None
        The object face; None for a finger moving in free space.
    contact : SpringContact
    grasped : SlippingObject
    joint_friction : JointFriction
        Friction at the finger's joints (default: frictionless, as in the paper).
    motor_bandwidth_hz : float
        First-order bandwidth of the motor (Hz): the applied torque follows ``tau_a`` with the
        time constant ``1 / (2 pi f_c)``; ``inf`` (default) applies ``tau_a`` at once.
    """

    finger: FingerParams
    constraints: CouplingConstraints
    # field(), not param(), for the fields without a default: a type checker takes any other
    # call for a default. The metadata (range, doc) is param()'s.
    actuation_vector: tuple[float, ...] = field(metadata=param(range=Range(-1e3, 1e3)).metadata)
    torque_limit_n_m: float = field(metadata=param(range=OPEN_RATE).metadata)  # inf: no limit
    face: ContactFace | None
    contact: SpringContact
    grasped: SlippingObject
    joint_friction: JointFriction = field(default_factory=JointFriction)
    motor_bandwidth_hz: float = param(math.inf, range=OPEN_RATE)

    def __post_init__(self) -> None:
        r = as_float_tuple("actuation_vector", self.actuation_vector)
        if len(r) != self.finger.n_links:
            raise ValueError(
                f"actuation_vector must have {self.finger.n_links} entries (one per joint), "
                f"got {r!r}"
            )
        object.__setattr__(self, "actuation_vector", r)
        if not self.torque_limit_n_m > 0.0:
            raise ValueError(f"torque_limit_n_m must be > 0, got {self.torque_limit_n_m!r}")
        self.joint_friction.per_joint(self.finger.n_links)
        if not self.motor_bandwidth_hz > 0.0:
            raise ValueError(f"motor_bandwidth_hz must be > 0, got {self.motor_bandwidth_hz!r}")
        if self.constraints.n_joints != self.finger.n_links:
            raise ValueError(
                f"coupling matrix has {self.constraints.n_joints} columns but the finger has "
                f"{self.finger.n_links} joints"
            )
        if self.constraints.n_independent != 1:
            raise ValueError(
                "coupling must leave exactly one independent joint for the grasp plant, got "
                f"{self.constraints.n_independent}"
            )
        check_field_ranges(self)

    @cached_property
    def reduced(self) -> ReducedFinger:
        """The finger reduced by the coupling (built once)."""
        return self.constraints.reduce(PlanarFinger(self.finger))

    def contact_force_n(self, theta_rad: float, rate_rad_s: float = 0.0) -> float:
        """Normal force (N) the fingertip exerts on the face at ``theta1``."""
        if self.face is None:
            return 0.0
        red = self.reduced
        tip = red.fingertip_position([theta_rad])
        rate = 0.0
        if rate_rad_s != 0.0:  # the static force (a settled grasp's search) needs no Jacobian
            jacobian = red.fingertip_jacobian([theta_rad])[:, 0]
            rate = float(np.dot(jacobian, self.face.normal)) * rate_rad_s
        return self.contact.normal_force_n(self.face.penetration_m(tip), rate)

    def angle_for_force(self, force_n: float, object_angle_rad: float) -> float:
        """The ``theta1`` (rad) at which the static contact force is ``force_n`` (N).

        Searched beyond ``object_angle_rad`` (where the force is zero), for a settled grasp.
        """
        if self.face is None:
            raise ValueError("angle_for_force needs a contact face")
        if force_n <= 0.0:
            return float(object_angle_rad)
        lever = float(self.reduced.contact_gain([object_angle_rad], self.face.normal)[0])
        guess = force_n / (self.contact.stiffness_n_per_m * max(abs(lever), 1e-9))
        hi = object_angle_rad + 4.0 * guess + 1e-9
        return float(
            scipy.optimize.brentq(
                lambda th: self.contact_force_n(th) - force_n, object_angle_rad, hi, xtol=1e-14
            )
        )

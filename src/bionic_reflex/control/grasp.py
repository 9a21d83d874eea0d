"""The grasp-level layer of the pinch: two grip controllers, one per finger, and their balance.

Each finger runs the single finger's compiled force loop
(:func:`~bionic_reflex.control.grip.grip_law`, the paper's impedance law or the robust one,
with its measurement fault handling) on its own model, its own contact force and its own
actuated joint, and the paper's bionic reflex (:func:`~bionic_reflex.control.reflex.reflex_step`)
on its own contact's slip and force. The grasp layer combines them:

* the grip force ``f_g = max(f_d,finger, f_d,thumb)``: the contact whose reflex asks for more
  limits the grasp, so both press with it (zero before the grasp command);
* the balance: ``f_d,finger = f_g - u/2``, ``f_d,thumb = f_g + u/2`` with
  ``u_d = k_b (f_finger - f_thumb)`` (``|u| <= f_g``), an integral action that removes a
  persistent difference of the two normal forces, the net push on the object, which the force
  loops leave when their models differ from the plant (e.g. the fingers' own weight);
* the centring: ``u`` adds ``k_x dx``, ``dx = (H_f e_f - H_t e_t) / 2`` the object's sideways
  offset (m, towards the thumb) that the fingers' angle errors ``e = theta - theta1e`` and
  lever arms ``H`` (m/rad) at their contact angles say, and the balance integral adds
  ``lambda_x k_x dx`` to its rate: ``u_d = k_b (f_finger - f_thumb) + lambda_x k_x dx`` with
  ``lambda_x = a_x k_b`` (``a_x`` the ``centring_integral_fraction``). Force loops alone leave
  the sideways motion of the object together with both fingers without stiffness (a pure
  force balance holds any position): under noisy force readings the pair drifts sideways until
  a finger runs out of reach. ``k_x`` (N/m) gives that mode a spring; the balance's integral of
  the net push (the object's momentum) is its damping. But the normal forces' difference is
  the net push only while the contact normals are level: a held object tilts them as it moves
  sideways (the pads' paths rise past the design angle, the more the softer the contact), so
  at rest the forces differ by ``g dx`` (``g`` N/m, the weight's share of the tilt), and an
  integral of that difference alone winds until it cancels the spring, ``dx`` running away at
  ``k_b g / k_x`` (1/s). Its centring term makes the mode's integral act on the offset: with
  force loops that track, the mode ``M s^3 + k_b M s^2 + (k_x - g) s + (lambda_x k_x - k_b g)``
  is stable for ``k_b g / k_x < lambda_x < k_b``, i.e. ``g < a_x k_x`` and ``a_x < 1``;
* gravity compensation: the fingers move in the object's plane, so each adds the torque
  ``G'(theta) / (L^T r)`` that its model's weight needs (the paper's law has no gravity term,
  its gravity being normal to the finger plane).

Each contact's reflex is the paper's, the robust one or the load-following one
(:mod:`bionic_reflex.control.grasp_reflex`), chosen per finger.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from bionic_reflex._jit import step_jit
from bionic_reflex._validation import Range, check_field_ranges, param
from bionic_reflex.control.grasp_reflex import contact_reflex
from bionic_reflex.control.grip import GripController, grip_law
from bionic_reflex.control.grip_state import GripState, pack_state
from bionic_reflex.control.load_reflex import LoadReflex
from bionic_reflex.control.reflex import BionicReflex
from bionic_reflex.control.robust_reflex import RobustReflex
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.finger_kernels import reduced_terms_1dof
from bionic_reflex.model.pinch_kernels import gravity_1dof

# Per-finger reflex state: a_hat, v_prev, u_filt, f_filt, primed.
N_REFLEX_STATE = 5


@dataclass(frozen=True)
class GraspBalance:
    """Parameters of the grasp layer.

    Parameters
    ----------
    balance_gain_per_s : float
        ``k_b`` (1/s) of the integral balance of the two normal forces; 0 turns it off.
    gravity_compensation : bool
        Add each finger's model gravity torque to its command.
    grasp_time_s : float
        Time of the grasp command (s): no force is demanded before it, the fingers close under
        position control.
    centring_stiffness_n_per_m : float
        ``k_x`` (N/m) of the centring (module docstring); 0 (default) turns it off.
    centring_integral_fraction : float
        ``a_x`` in [0, 1): the centring's integral rate ``lambda_x = a_x k_b`` (1/s) as a
        fraction of the balance gain (module docstring). 0 is the spring alone, which an
        offset-dependent force difference (a tilted grasp) defeats; at 1 the sideways mode
        loses its damping. The default 0.1 holds against a tilt's ``g`` up to ``k_x / 10``
        (2 N/m at 20 N/m, seven times the tilt of 80 g on a 2 kN/m contact), removes an
        offset at 2.3 to 2.5 1/s and keeps the mode's damping ratio at 0.37 to 0.64 for 55
        to 90 g behind the robust loop's 25 Hz reference filter and the 50 Hz motor; a
        faster integral hunts wider against the joints' stiction (docs/guide/pinch.md).
    """

    balance_gain_per_s: float = param(20.0, range=Range(0.0, 1e4))
    gravity_compensation: bool = True
    grasp_time_s: float = param(0.2, range=Range(0.0, 1e6))
    centring_stiffness_n_per_m: float = param(0.0, range=Range(0.0, 1e5))
    centring_integral_fraction: float = param(0.1, range=Range(0.0, 1.0))

    def __post_init__(self) -> None:
        check_field_ranges(self)
        if self.centring_integral_fraction >= 1.0:
            raise ValueError(
                "centring_integral_fraction must be below 1 (at 1 the sideways mode loses its "
                f"damping), got {self.centring_integral_fraction!r}"
            )

    def packed(self) -> FloatArray:
        """``(k_b, gravity compensation flag, grasp time, k_x, lambda_x k_x)`` for compiled code."""
        k_x = self.centring_stiffness_n_per_m
        return np.array(
            [
                self.balance_gain_per_s,
                float(self.gravity_compensation),
                self.grasp_time_s,
                k_x,
                self.centring_integral_fraction * self.balance_gain_per_s * k_x,
            ]
        )


@step_jit
def gravity_torque_1(
    model: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    gravity_local: FloatArray,
    theta: float,
) -> float:
    """``L_1^T G(q)`` (N m) of a controller's model at ``theta`` for gravity in its base frame."""
    lengths, masses, coms, _, basis, offset = model
    return gravity_1dof(
        lengths, masses, coms, basis, offset, theta, gravity_local[0], gravity_local[1]
    )


@njit(cache=True)
def finger_command(
    imp: FloatArray, reflex: FloatArray, model: tuple[FloatArray, FloatArray, FloatArray,
    FloatArray, FloatArray, FloatArray], direction: FloatArray, sp_times: FloatArray,
    sp_values: FloatArray, fd_times: FloatArray, fd_values: FloatArray, limits: FloatArray,
    state: FloatArray, t: float, theta: float, dtheta: float, force: float, desired: float,
) -> float:  # fmt: skip
    """One finger's force loop toward ``desired`` (N): the actuator torque (N m)."""
    lengths, masses, coms, inertias, basis, offset = model
    dp, slope, _, _, jx, jy = reduced_terms_1dof(
        lengths, masses, coms, inertias, basis, offset, theta
    )
    fd_values[0] = desired
    # No slip and no shear reading: the grasp layer sets the demand, the reflex is off here.
    tau, _, _ = grip_law(
        imp, reflex, False, sp_times, sp_values, fd_times, fd_values, limits, state, t, theta,
        dtheta, force, 0.0, 0.0, dp, slope, jx * direction[0] + jy * direction[1],
    )  # fmt: skip
    return tau


@njit(cache=True)
def balance_step(
    grasp: FloatArray, balance: FloatArray, t: float, dt: float, demand_f: float,
    demand_t: float, force_f: float, force_t: float,
) -> tuple[float, float]:  # fmt: skip
    """The grasp layer without centring: :func:`grasp_demands` at no offset."""
    return grasp_demands(grasp, balance, t, dt, demand_f, demand_t, force_f, force_t, 0.0)


@njit(cache=True)
def grasp_demands(
    grasp: FloatArray, balance: FloatArray, t: float, dt: float, demand_f: float,
    demand_t: float, force_f: float, force_t: float, offset_m: float,
) -> tuple[float, float]:  # fmt: skip
    """The grasp layer: the two fingers' desired forces (N); ``balance[0]`` holds ``u`` (N).

    ``offset_m`` is the object's sideways offset towards the thumb (m,
    :func:`sideways_offset_m`), which the centring turns into a part of ``u``.
    """
    if t < grasp[2]:
        balance[0] = 0.0
        return 0.0, 0.0
    grip = demand_f if demand_f > demand_t else demand_t
    u = balance[0] + grasp[0] * dt * (force_f - force_t)
    if grasp[3] > 0.0:
        # The centring's integral on the offset (module docstring).
        u += grasp[4] * dt * offset_m
    if u > grip:
        u = grip
    elif u < -grip:
        u = -grip
    balance[0] = u
    if grasp[3] > 0.0:
        u += grasp[3] * offset_m
        if u > grip:
            u = grip
        elif u < -grip:
            u = -grip
    return grip - 0.5 * u, grip + 0.5 * u


class FingerControl(NamedTuple):
    """One finger's controller for compiled code.

    The packed impedance and reflex parameters, its model ``(lengths, masses, coms, inertias, basis,
    offset)`` and force direction (base frame), the set-point schedule, a one-entry desired-force
    schedule the grasp layer writes, the measurement limits, the grip state
    (:data:`~bionic_reflex.control.grip.GRIP_STATE`), the reflex state (the paper law's five
    slots, ``a_hat`` first for every law) and the robust and load laws' state (a grip-state
    vector), gravity in the base frame (m/s^2), the torque limit (N m), the actuation gain
    ``L^T r`` and the lever arm ``H`` (m/rad) at the contact angle.
    """

    imp: FloatArray
    reflex: FloatArray
    model: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]
    direction: FloatArray
    sp_times: FloatArray
    sp_values: FloatArray
    fd_times: FloatArray
    fd_values: FloatArray
    limits: FloatArray
    state: FloatArray
    rstate: FloatArray
    xstate: FloatArray
    gravity_local: FloatArray
    torque_limit: float
    act_gain: float
    lever_m_per_rad: float


@njit(cache=True)
def sideways_offset_m(
    fc_f: FingerControl, theta_f: float, fc_t: FingerControl, theta_t: float
) -> float:
    """The object's sideways offset towards the thumb (m) that the fingers' angles say.

    ``(H_f (theta_f - theta1e_f) - H_t (theta_t - theta1e_t)) / 2``, with each finger's contact
    angle its set-point and ``H`` its lever arm there.
    """
    e_f = theta_f - fc_f.sp_values[0]
    e_t = theta_t - fc_t.sp_values[0]
    return float(0.5 * (fc_f.lever_m_per_rad * e_f - fc_t.lever_m_per_rad * e_t))


@njit(cache=True)
def reflex_demand(fc: FingerControl, velocity: float, force: float, shear: float) -> float:
    """One period of a finger's reflex: its demand (N).

    On its contact's slip (m/s, downwards), normal force and tangential force (N, the load the
    contact carries).
    """
    return contact_reflex(fc.reflex, fc.rstate, fc.xstate, velocity, force, shear)


@njit(cache=True)
def finger_step(
    fc: FingerControl, gravity_on: bool, t: float, theta: float, dtheta: float, force: float,
    desired: float,
) -> float:  # fmt: skip
    """A finger's actuator torque (N m), with its model's gravity torque when asked, saturated."""
    tau = finger_command(
        fc.imp, fc.reflex, fc.model, fc.direction, fc.sp_times, fc.sp_values, fc.fd_times,
        fc.fd_values, fc.limits, fc.state, t, theta, dtheta, force, desired,
    )  # fmt: skip
    if gravity_on:
        tau += gravity_torque_1(fc.model, fc.gravity_local, theta) / fc.act_gain
    if tau > fc.torque_limit:
        tau = fc.torque_limit
    elif tau < -fc.torque_limit:
        tau = -fc.torque_limit
    return tau


@dataclass(frozen=True)
class PinchController:
    """The pinch's controller: a grip controller and a reflex per finger, and the grasp layer.

    Parameters
    ----------
    finger, thumb : GripController
        Each finger's force loop on its own model (built without a reflex: the grasp layer
        sets their desired forces).
    finger_reflex, thumb_reflex : BionicReflex, RobustReflex or LoadReflex
        Each contact's reflex.
    balance : GraspBalance
    """

    finger: GripController
    thumb: GripController
    finger_reflex: BionicReflex | RobustReflex | LoadReflex
    thumb_reflex: BionicReflex | RobustReflex | LoadReflex
    balance: GraspBalance

    def __post_init__(self) -> None:
        for name in ("finger", "thumb"):
            grip = getattr(self, name)
            if grip.reflex is not None:
                raise ValueError(f"{name}: the grasp layer runs the reflex; build it without one")
            if getattr(self, f"{name}_reflex").control_period_s != grip.control_period_s:
                raise ValueError(f"{name}_reflex.control_period_s differs from the controller's")

    @property
    def control_period_s(self) -> float:
        """The control period (s)."""
        return float(self.finger.control_period_s)

    def finger_control(
        self, which: int, gravity_local: FloatArray, torque_limit_n_m: float = math.inf
    ) -> FingerControl:
        """Fresh compiled-code controller of finger ``which`` (0 finger, 1 thumb).

        Its torque is saturated at ``torque_limit_n_m`` (N m), the finger's motor's limit.
        """
        grip = self.finger if which == 0 else self.thumb
        reflex = self.finger_reflex if which == 0 else self.thumb_reflex
        imp, _, _, lengths, masses, coms, inertias, basis, offset, direction, sp_t, sp_v, *_ = (
            grip.kernel_args()
        )
        limits = grip.kernel_args()[-1]
        init = reflex.init()
        packed = (
            np.append(reflex.packed(), 0.0)
            if isinstance(reflex, BionicReflex)
            else reflex.packed()
        )
        return FingerControl(
            imp, packed, (lengths, masses, coms, inertias, basis, offset),
            direction, sp_t, sp_v, np.zeros(1), np.zeros(1), limits,
            grip.packed_state(grip.init()),
            np.array([init.a_hat_per_kg, 0.0, 0.0, 0.0, 0.0]),
            pack_state(GripState(grip.impedance.init(False), init)),
            np.ascontiguousarray(gravity_local, dtype=float),
            min(float(getattr(grip.impedance, "torque_limit_n_m", np.inf)), torque_limit_n_m),
            float(imp[_act_gain_index(grip)]),
            float(grip.impedance.lever_arm_m_per_rad),
        )  # fmt: skip


def _act_gain_index(grip: GripController) -> int:
    """Where the packed force law holds ``L^T r``."""
    return grip.kernel_layouts()["imp"].offset("act_gain")

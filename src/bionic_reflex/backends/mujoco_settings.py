"""Choices of the MuJoCo model that the plant does not fix, and the time step's bound.

:class:`MujocoSettings` holds the solver's impedances, the friction and integrator settings and
the sizes of the generated bodies, each with the measurement that chose its default;
:func:`check_timestep` refuses a time step above :data:`MAX_TIMESTEP_S`. The model itself is
described in :mod:`bionic_reflex.backends.mujoco_model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

# Impedance of the joints' friction-loss constraints: d = 0.9999 (MuJoCo's default 0.9 lets a
# "sticking" joint creep at a tenth of the unopposed rate).
STIFF_FRICTION = "0.9999 0.9999 0.001 0.5 2"

MAX_TIMESTEP_S = 5e-4  # at 1e-3 s the fingertip passed through the object


def motor_actuator(attributes: str, bandwidth_hz: float) -> str:
    """The MJCF element of a motor with the given ``attributes`` (name, target, gear, ...).

    An instant motor (``bandwidth_hz`` infinite) is a ``<motor>``; a slow one a ``<general>``
    whose exact first-order filter (``filterexact``) has the time constant ``1 / (2 pi f)`` (s),
    the plant's motor lag.
    """
    if math.isinf(bandwidth_hz):
        return f"<motor {attributes}/>"
    time_constant = 1.0 / (2.0 * math.pi * bandwidth_hz)
    return f'<general {attributes} dyntype="filterexact" dynprm="{time_constant!r}" gainprm="1"/>'


@dataclass(frozen=True)
class MujocoSettings:
    """Numerical and geometric choices of the MuJoCo model that the plant does not fix.

    Parameters
    ----------
    contact_impedance : float
        Constant solver impedance ``d`` of the pad contact (``solimp = (d, d, ...)``), in
        [0.0001, 0.9999]. A soft MuJoCo contact obeys ``f = k delta + c delta_d + m_c delta_dd``
        with an apparent mass ``m_c = d / ((1 - d) A)``: 1.1e-6 kg at the default 0.0001 against
        the fingertip's 3.7 g along the normal. At d = 0.5 (m_c = 11 g) the 2 N step settled in
        162 ms instead of 118 ms and the slip run lost the object; at 0.01 the object slipped at
        5 mm/s before the first load step.
    friction_coefficient : float
        ``mu`` of the pad-object contact along Z, the slip direction (dimensionless); the object's
        mass is ``mu m``.
    in_plane_friction : float
        Friction coefficient along the face in the finger plane. Default MuJoCo's minimum, 1e-5:
        the built-in model has none, and in MuJoCo an in-plane friction competes with the soft
        joint coupling (the solver lets friction carry part of the coupling's load). With
        ``mu = 1`` in the plane the 2 N step took 0.24 s to settle (soft friction) or never settled
        in 5 s (with noslip), against 0.12 s.
    friction_damping_n_s_per_m : float
        Damping ``b_f`` of the friction rows in the main solver
        (``solreffriction = (-1, -b_f (1 - d) A)``), N s/m. While the object slides, the
        elliptic cone's solution raises the normal force by about ``mu b_f v`` above the
        spring's: at 10 N s/m that is 0.19 N at 2 cm/s and slowed the arrest of slip from 0.16 s
        to 0.64 s. Sticking is made hard by the noslip solver instead, so ``b_f`` is kept small.
    impratio : float
        Ratio of friction to normal impedance (MuJoCo ``impratio``). With noslip it has no
        measurable effect; MuJoCo's default 1.
    integrator : {"Euler", "implicitfast", "RK4"}
        MuJoCo integrator. Default RK4: like the built-in model, the contact force then varies
        within a step while the torque is held. Semi-implicit Euler at dt = T holds the contact
        force over the step as well, which the controller's ``tau_c = H f_e`` term then cancels
        exactly: the 2 N step settled in 53 ms instead of 118 ms and the 70 g load step slipped
        6.8 mm instead of 10.3 mm. Euler converges to RK4 as dt shrinks (104 ms at T/4, 113 ms at
        T/10).
    noslip_iterations : int
        Iterations of MuJoCo's noslip post-processor (0: off), which recomputes the friction forces
        without regularisation: a sticking object does not creep and a sliding one feels
        ``mu f_e``. Without it the Z friction row is soft whenever MuJoCo's contact frame puts Z
        first (faces with ``|n_y| >= 0.5``: its regularisation is then ``R_n / impratio`` instead of
        ``R_n (1e-5 / mu)^2 / impratio``), and at theta1e = 1.2 rad the object fell 0.1 m in
        0.14 s.
    coupling_time_constant_steps : float
        Time constant of the equality coupling in time steps (``solref[0] = this * dt``, >= 2).
    coupling_impedance : float
        Impedance ``d`` of the equality coupling (``solimp = (d, d, ...)``), close to 1: stiff.
    pad_radius_m : float
        Radius of the fingertip sphere pad (m). It does not change the contact law (the face is
        shifted by it) but bounds the penetration the model can represent (5 N at 3 kN/m is
        1.7 mm).
    object_thickness_m, object_half_width_m, object_half_height_m : float
        Object box: thickness along the face normal, half-extent along the face in the finger
        plane, half-extent along Z (m). The half-height bounds the slip distance the model can
        represent.
    palm_thickness_m : float
        Thickness of the palm box along the normal (m).
    """

    contact_impedance: float = 0.0001
    friction_coefficient: float = 1.0
    in_plane_friction: float = 1e-5
    friction_damping_n_s_per_m: float = 0.01
    impratio: float = 1.0
    integrator: Literal["Euler", "implicitfast", "RK4"] = "RK4"
    noslip_iterations: int = 10
    coupling_time_constant_steps: float = 2.0
    coupling_impedance: float = 0.9999
    pad_radius_m: float = 5e-3
    object_thickness_m: float = 0.02
    object_half_width_m: float = 0.02
    object_half_height_m: float = 0.1
    palm_thickness_m: float = 0.01

    def __post_init__(self) -> None:
        if not 1e-4 <= self.contact_impedance <= 0.9999:
            raise ValueError(
                f"contact_impedance must lie in [0.0001, 0.9999], got {self.contact_impedance!r}"
            )
        if not 1e-4 <= self.coupling_impedance <= 0.9999:
            raise ValueError(
                f"coupling_impedance must lie in [0.0001, 0.9999], got {self.coupling_impedance!r}"
            )
        for name in (
            "friction_coefficient", "in_plane_friction", "friction_damping_n_s_per_m",
            "impratio", "pad_radius_m", "object_thickness_m", "object_half_width_m",
            "object_half_height_m", "palm_thickness_m",
        ):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if self.integrator not in ("Euler", "implicitfast", "RK4"):
            raise ValueError(
                f"integrator must be 'Euler', 'implicitfast' or 'RK4', got {self.integrator!r}"
            )
        if not isinstance(self.noslip_iterations, int) or self.noslip_iterations < 0:
            raise ValueError(
                f"noslip_iterations must be an integer >= 0, got {self.noslip_iterations!r}"
            )
        if not self.coupling_time_constant_steps >= 2.0:
            raise ValueError(
                "coupling_time_constant_steps must be >= 2 (MuJoCo's stability limit), got "
                f"{self.coupling_time_constant_steps!r}"
            )
        if self.object_half_width_m <= self.pad_radius_m:
            raise ValueError(
                f"object_half_width_m ({self.object_half_width_m!r}) must exceed pad_radius_m "
                f"({self.pad_radius_m!r})"
            )


def check_timestep(timestep_s: float) -> float:
    """Return ``timestep_s`` (s) if it is in ``(0, 5e-4]``, else raise :class:`ValueError`."""
    dt = float(timestep_s)
    if not (math.isfinite(dt) and 0.0 < dt <= MAX_TIMESTEP_S):
        raise ValueError(
            f"timestep_s must lie in (0, {MAX_TIMESTEP_S}] s (the fingertip passes through the "
            f"object at 1e-3 s), got {timestep_s!r}"
        )
    return dt

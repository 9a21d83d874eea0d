"""The grip controller's state and parameters as Python values and as packed float vectors.

:data:`GRIP_STATE` declares the packed state that the compiled step updates in place, composed
of each law's own part (declared beside the law) and the controller's fault handling;
:data:`LIMITS` the packed measurement limits. The offsets the kernels index with, the
conversions between :class:`GripState` and the packed vector, and the exported C header's layout
are all computed from these declarations.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, cast

import numpy as np

from bionic_reflex._validation import Range, check_field_ranges, param
from bionic_reflex.control.impedance import IMPEDANCE_STATE, ImpedanceState
from bionic_reflex.control.layout import Layout, Slot
from bionic_reflex.control.load_state import (
    LOAD_REFLEX_STATE,
    LOAD_REFLEX_STATE_FIELDS,
    LoadReflexState,
)
from bionic_reflex.control.reflex import REFLEX_STATE, REFLEX_STATE_FIELDS, ReflexState
from bionic_reflex.control.robust_force import (
    ROBUST_FORCE_STATE,
    ROBUST_FORCE_STATE_FIELDS,
    RobustForceState,
)
from bionic_reflex.control.robust_reflex_state import (
    ROBUST_REFLEX_STATE,
    ROBUST_REFLEX_STATE_FIELDS,
    RobustReflexState,
)

# Fault handling: the flag and the last safe command.
FAULT_STATE = Layout(
    Slot("fault", doc="flag: 1 if the last measurement was rejected"),
    Slot("tau_safe", unit="N m", doc="actuator torque of the last accepted measurement"),
    Slot("fd_safe", unit="N", doc="desired force of the last accepted measurement"),
    Slot("sp_safe", unit="rad", doc="set-point of the last accepted measurement"),
)
# Which laws the state holds, for unpacking; the kernels do not read them.
LAW_IDS = Layout(
    Slot("imp_law", doc="force law held: 0 paper, 1 robust"),
    Slot("reflex_law", doc="reflex held: 0 paper, 1 robust, 2 load"),
)
# The packed state: room for every law, so one compiled step serves every combination. The
# robust reflex's estimate in use is the paper reflex's a_hat.
GRIP_STATE = Layout.compose(
    IMPEDANCE_STATE, REFLEX_STATE, FAULT_STATE, LAW_IDS, ROBUST_FORCE_STATE, ROBUST_REFLEX_STATE,
    LOAD_REFLEX_STATE,
)  # fmt: skip
N_STATE = GRIP_STATE.size
# The packed measurement limits.
LIMITS = Layout(
    Slot("angle_lim", unit="rad", doc="largest |theta1|"),
    Slot("rate_lim", unit="rad/s", doc="largest |theta1_dot|"),
    Slot("force_min", unit="N", doc="least contact-force reading"),
    Slot("force_max", unit="N", doc="largest contact-force reading"),
    Slot("slip_lim", unit="m/s", doc="largest |v| of the slip sensor"),
)


@dataclass(frozen=True)
class MeasurementLimits:
    """Ranges of plausible measurements; a reading outside them is a sensor fault.

    Parameters
    ----------
    angle_limit_rad : float
        Largest ``|theta1|`` (rad) a finger joint can reach (> 0).
    rate_limit_rad_s : float
        Largest ``|theta1_dot|`` (rad/s) (> 0).
    force_min_n, force_max_n : float
        Range of the contact-force reading (N); slightly negative readings (sensor noise around
        zero) are plausible, so the default lower bound is -1 N.
    slip_velocity_limit_m_s : float
        Largest ``|v|`` of the slip sensor (m/s) (> 0).
    """

    angle_limit_rad: float = param(math.pi, range=Range(0.0, 2.0 * math.pi, low_open=True))
    rate_limit_rad_s: float = param(1.0e3, range=Range(0.0, 1e5, low_open=True))
    force_min_n: float = param(-1.0, range=Range(-1e4, 1e4))  # and below force_max_n
    force_max_n: float = param(1.0e3, range=Range(0.0, 1e4, low_open=True))
    slip_velocity_limit_m_s: float = param(10.0, range=Range(0.0, 100.0, low_open=True))

    def __post_init__(self) -> None:
        for name in ("angle_limit_rad", "rate_limit_rad_s", "slip_velocity_limit_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        lo, hi = self.force_min_n, self.force_max_n
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(
                f"force_min_n ({lo!r}) and force_max_n ({hi!r}) must be finite with "
                "force_min_n < force_max_n"
            )
        check_field_ranges(self)

    def packed(self) -> np.ndarray:
        """Parameter vector for compiled code (:data:`LIMITS`)."""
        return np.array(
            LIMITS.pack(
                {
                    "angle_lim": self.angle_limit_rad,
                    "rate_lim": self.rate_limit_rad_s,
                    "force_min": self.force_min_n,
                    "force_max": self.force_max_n,
                    "slip_lim": self.slip_velocity_limit_m_s,
                }
            )
        )


class GripCommand(NamedTuple):
    """Output of one control period.

    Attributes
    ----------
    actuator_torque_n_m : float
        ``tau_a`` (N m); the joint torques are ``r tau_a``.
    desired_force_n : float
        Grip force demanded at this period (N).
    setpoint_rad : float
        Free-space position set-point at this period (rad).
    """

    actuator_torque_n_m: float
    desired_force_n: float
    setpoint_rad: float


# The safe command before any measurement has been accepted: no torque, no force.
_NO_COMMAND = GripCommand(0.0, 0.0, 0.0)


class GripState(NamedTuple):
    """Explicit state of :class:`GripController`: the states of its two parts and of its faults.

    Attributes
    ----------
    impedance : ImpedanceState or RobustForceState
        Phase (and memory) of the force law.
    reflex : ReflexState, RobustReflexState or LoadReflexState
        Estimate and memory of the reflex (kept, unused, when the reflex is off).
    fault : bool
        True if the last measurement was rejected (non-finite or out of range).
    safe_command : GripCommand
        The command of the last accepted measurement, held while measurements are rejected.
    """

    impedance: ImpedanceState | RobustForceState
    reflex: ReflexState | RobustReflexState | LoadReflexState
    fault: bool = False
    safe_command: GripCommand = _NO_COMMAND

    @property
    def in_contact(self) -> bool:
        """Phase of the impedance law (True: contact, K = 0)."""
        return self.impedance.in_contact

    @property
    def a_hat_per_kg(self) -> float:
        """Reflex estimate ``a_hat = -1/m_hat`` (1/kg)."""
        return self.reflex.a_hat_per_kg

    @property
    def mass_over_mu_estimate_kg(self) -> float:
        """``m_hat = -1/a_hat`` (kg)."""
        return self.reflex.mass_over_mu_estimate_kg


def pack_state(state: GripState) -> np.ndarray:
    """``state`` as the float vector (:data:`GRIP_STATE`) compiled code updates in place."""
    imp = state.impedance
    values: dict[str, float | tuple[float, ...]] = {"in_contact": float(imp.in_contact)}
    if isinstance(imp, RobustForceState):
        values["imp_law"] = 1.0
        values.update({s: float(getattr(imp, f)) for s, f in ROBUST_FORCE_STATE_FIELDS.items()})
    rx = state.reflex
    values["a_hat"] = rx.a_hat_per_kg
    if isinstance(rx, RobustReflexState):
        values["reflex_law"] = 1.0
        fields = ROBUST_REFLEX_STATE_FIELDS
    elif isinstance(rx, LoadReflexState):
        values["reflex_law"] = 2.0
        fields = LOAD_REFLEX_STATE_FIELDS
    else:
        fields = REFLEX_STATE_FIELDS
    for slot, field in fields.items():
        value = getattr(rx, field)
        values[slot] = value if isinstance(value, tuple) else float(value)
    values["fault"] = float(state.fault)
    values.update(zip(("tau_safe", "fd_safe", "sp_safe"), state.safe_command, strict=True))
    return np.array(GRIP_STATE.pack(values))


def _scalar(value: float | tuple[float, ...]) -> float:
    """The value of a slot of size 1 (:meth:`Layout.unpack` gives it as a float)."""
    return cast(float, value)


def _read(value: float | tuple[float, ...], like: object) -> Any:
    """A packed value as the type of the state field it fills (flags are stored 0.0 or 1.0).

    ``Any``: the type depends on the field (a bool, a float or a tuple of floats).
    """
    if isinstance(like, bool):
        return bool(_scalar(value) > 0.5)
    return value


def unpack_state(packed: np.ndarray) -> GripState:
    """Inverse of :func:`pack_state`."""
    v = GRIP_STATE.unpack(cast(Sequence[float], packed))  # indexed and sliced like a sequence
    in_contact = bool(_scalar(v["in_contact"]) > 0.5)
    imp: ImpedanceState | RobustForceState = ImpedanceState(in_contact)
    if _scalar(v["imp_law"]) > 0.5:
        imp = RobustForceState(
            in_contact,
            **{
                f: _read(v[s], getattr(RobustForceState(), f))
                for s, f in ROBUST_FORCE_STATE_FIELDS.items()
            },
        )
    like: object
    reflex: ReflexState | RobustReflexState | LoadReflexState
    if _scalar(v["reflex_law"]) > 1.5:
        like = LoadReflexState(0.0)
        reflex = LoadReflexState(
            a_hat_per_kg=_scalar(v["a_hat"]),
            **{
                f: _read(v[s], getattr(like, f))
                for s, f in LOAD_REFLEX_STATE_FIELDS.items()
            },
        )
    elif _scalar(v["reflex_law"]) > 0.5:
        like = RobustReflexState(0.0, 0.0)
        fields = ROBUST_REFLEX_STATE_FIELDS
        reflex = RobustReflexState(
            a_hat_per_kg=_scalar(v["a_hat"]),
            **{f: _read(v[s], getattr(like, f)) for s, f in fields.items()},
        )
    else:
        like = ReflexState(0.0)
        reflex = ReflexState(
            **{f: _read(v[s], getattr(like, f)) for s, f in REFLEX_STATE_FIELDS.items()}
        )
    return GripState(
        imp,
        reflex,
        fault=bool(_scalar(v["fault"]) > 0.5),
        safe_command=GripCommand(
            _scalar(v["tau_safe"]), _scalar(v["fd_safe"]), _scalar(v["sp_safe"])
        ),
    )

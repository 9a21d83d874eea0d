"""The discrete-time controller protocol shared by every plant (built-in model, MuJoCo, a hand).

A controller is an immutable object with ``init() -> state`` and
``step(state, measurement) -> (command, state)``, called once per control period. Its state is
explicit and returned, never hidden in an attribute, so the same object can drive several plants
or be restarted from any saved state.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Protocol, runtime_checkable


def whole_periods(duration_s: float, control_period_s: float) -> int:
    """``duration_s`` in whole control periods: the nearest integer, halves rounded up.

    One rule for every delay the loop rounds (the sensors' delays, the reflex's alignment with
    a late slip channel), so the two always agree; the 1e-9 keeps a delay that is a whole
    number of periods in decimal (2.5 ms at 1 kHz) from falling to the period below.
    """
    return math.floor(duration_s / control_period_s + 0.5 + 1e-9)


class Measurement(NamedTuple):
    """What the grip controller reads at each control period.

    Attributes
    ----------
    time_s : float
        Time of the sample (s); the controller's references are scheduled in time.
    theta1_rad : float
        Independent joint angle ``theta1`` (rad).
    theta1_rate_rad_s : float
        Its rate (rad/s).
    contact_force_n : float
        Normal contact force magnitude ``|f_e|`` (N), from a fingertip force sensor.
    slip_velocity_m_s : float
        Object slip velocity along -Z (m/s), from a slip/velocity sensor (paper ref. [11]).
    tangential_force_n : float
        Friction force of the object on the fingertip along -Z (N), the tangential axis of a
        3-axis fingertip force sensor (:mod:`bionic_reflex.conditions.sensors`).
    """

    time_s: float
    theta1_rad: float
    theta1_rate_rad_s: float
    contact_force_n: float
    slip_velocity_m_s: float = 0.0
    tangential_force_n: float = 0.0


@runtime_checkable
class Controller(Protocol):
    """Discrete-time controller with explicit state."""

    control_period_s: float

    def init(self, *args: Any, **kwargs: Any) -> Any:
        """Return the initial controller state (options, such as the initial phase, may vary)."""
        ...

    def step(self, state: Any, measurement: Measurement) -> tuple[Any, Any]:
        """Return ``(command, next_state)`` for one control period."""
        ...

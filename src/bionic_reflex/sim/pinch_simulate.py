"""Closed-loop simulation of the pinch on the built-in backend, and its recorded result."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bionic_reflex._validation import positive
from bionic_reflex.conditions.sensors import CHANNELS, SensorModel
from bionic_reflex.control.grasp import PinchController
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.pinch_kernels import N_OBJECT
from bionic_reflex.model.pinch_plant import PinchFinger, PinchPlant
from bionic_reflex.model.pinch_shapes import support_point
from bionic_reflex.sim.pinch_kernel import PINCH_ROWS, pinch_kernel
from bionic_reflex.sim.records import SensorRecord
from bionic_reflex.sim.simulate import (
    MAX_INTEGRATION_STEPS,
    MAX_RECORDED_SAMPLES,
    SimulationError,
    motor_lag_factors,
)

# RK4 is stable on the negative real axis up to h |lambda| = 2.785; the support's step keeps
# h |lambda| at 1.5, a margin for a support force up to 1.8 times the object's weight.
SUPPORT_STEP_RATE = 1.5


@dataclass(frozen=True)
class PinchOptions:
    """Numerical settings of a pinch run.

    Parameters
    ----------
    duration_s : float
        Simulated time (s).
    integration_substeps : int
        RK4 steps per control period; more while the object rests on the support, if its
        friction needs them for stability (:func:`support_substeps`).
    record_period_s : float
        Sampling period of the result (s), a whole number of control periods.
    finger_angle_rad, thumb_angle_rad : float
        Initial actuated angle of each finger (rad); the passive ones start at 0.
    """

    duration_s: float
    integration_substeps: int = 2
    record_period_s: float = 1e-3
    finger_angle_rad: float = 0.0
    thumb_angle_rad: float = 0.0

    def __post_init__(self) -> None:
        positive("duration_s", self.duration_s)
        positive("record_period_s", self.record_period_s)
        if self.integration_substeps < 1:
            raise ValueError(f"integration_substeps must be >= 1, got {self.integration_substeps}")


@dataclass(frozen=True)
class PinchResult:
    """The recorded run: one array per row of :data:`PINCH_ROWS`, sampled on one time base."""

    columns: dict[str, FloatArray]
    info: dict[str, float | int | str]

    def __getitem__(self, name: str) -> FloatArray:
        return self.columns[name]

    def write_csv(self, path: str | Path) -> None:
        """Write every column, with a header of the column names (SI units in them)."""
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(PINCH_ROWS)
            data = np.column_stack([self.columns[n] for n in PINCH_ROWS])
            writer.writerows([[f"{v:.9g}" for v in row] for row in data])


def base_gravity(finger: PinchFinger, gravity_m_s2: float) -> FloatArray:
    """World gravity ``(0, -g)`` in the finger's base frame (m/s^2)."""
    c, s = math.cos(finger.base_angle_rad), math.sin(finger.base_angle_rad)
    mir = -1.0 if finger.mirrored else 1.0
    return np.array([-s * gravity_m_s2, -mir * c * gravity_m_s2])


def initial_state(plant: PinchPlant, options: PinchOptions) -> FloatArray:
    """The state vector at rest: fingers at their initial angles, the object at its pose."""
    r1, r2 = plant.finger.n_independent, plant.thumb.n_independent
    y = np.zeros(2 * r1 + 2 * r2 + N_OBJECT + 2)
    y[0] = options.finger_angle_rad
    y[2 * r1] = options.thumb_angle_rad
    o = 2 * r1 + 2 * r2
    y[o : o + 3] = (plant.grasped.x_m, plant.grasped.y_m, plant.grasped.angle_rad)
    return y


def support_friction_rate(plant: PinchPlant) -> float:
    """The largest decay rate (1/s) of the object's sliding on its support, at the initial pose.

    The support's regularised friction ``-mu f_n tanh(v / v_eps)`` on the contact point's
    velocity ``v = v_x - omega p_y`` (``p`` the lowest point from the centre of mass) acts as a
    damper of ``mu f_n / v_eps``; with ``f_n = m g`` and ``I = m k^2`` the rolling-and-sliding
    mode decays at ``lambda = mu g (1 + |p|^2 / k^2) / v_eps``, whatever the mass (``|p|``
    bounds ``|p_y|``). 0 with no support.
    """
    sup = plant.support
    if sup is None:
        return 0.0
    phi = plant.grasped.angle_rad
    px, py = support_point(plant.grasped.shape.packed(), -math.sin(phi), -math.cos(phi))
    lever = (px * px + py * py) / plant.grasped.shape.unit_inertia_m2()
    g = plant.gravity_m_s2
    return float(sup.friction_coefficient * g * (1.0 + lever) / sup.slip_scale_m_s)


def support_substeps(plant: PinchPlant, control_period_s: float, substeps: int) -> int:
    """RK4 steps per control period while the object rests on its support (at least ``substeps``).

    The support's friction is the plant's stiffest term (about 1.5e4 1/s for the registered
    scenarios, against 1.8e3 rad/s for the pads' contacts): explicit RK4 needs ``h lambda <
    2.785`` on it, or its rolling mode, antisymmetric between the fingers, grows from round-off
    until the friction saturates and turns the object. Its step keeps ``h lambda`` at
    :data:`SUPPORT_STEP_RATE`.
    """
    needed = math.ceil(control_period_s * support_friction_rate(plant) / SUPPORT_STEP_RATE)
    return max(substeps, needed)


def _sensor_record(model: SensorModel, period: float, n_periods: int) -> SensorRecord:
    filt, line = model.memory(period)
    return SensorRecord(
        model.packed(period), model.noise(n_periods), filt, line, np.zeros((2, len(CHANNELS)))
    )


def motor_lag(plant: PinchPlant, period: float, substeps: int, on_support: int) -> FloatArray:
    """Each finger's motor decay factors over half and a whole step (2, 4).

    At ``period / substeps``, then at ``period / on_support`` (while the object is on its
    support); the single finger's discretisation (:func:`~bionic_reflex.sim.simulate.simulate`).
    """
    out = np.zeros((2, 4))
    for k, finger in enumerate((plant.finger, plant.thumb)):
        f = finger.motor_bandwidth_hz
        out[k, :2] = motor_lag_factors(f, period / substeps)
        out[k, 2:] = motor_lag_factors(f, period / on_support)
    return out


def simulate_pinch(
    plant: PinchPlant,
    controller: PinchController,
    options: PinchOptions,
    sensors: tuple[SensorModel, SensorModel] | None = None,
) -> PinchResult:
    """Run the pinch closed loop; raise :class:`SimulationError` if it diverges.

    ``sensors`` are the finger's and the thumb's (default: ideal): each measures its finger's
    actuated angle and rate, its contact's normal force and the object's slip there.
    """
    period = controller.control_period_s
    n_periods = round(options.duration_s / period)
    record_every = max(1, round(options.record_period_s / period))
    n_records = (n_periods + record_every - 1) // record_every
    on_support = support_substeps(plant, period, options.integration_substeps)
    if n_periods * on_support > MAX_INTEGRATION_STEPS:
        raise ValueError("duration_s: the run would take too many integration steps")
    if n_records > MAX_RECORDED_SAMPLES:
        raise ValueError("record_period_s: the run would record too many samples")
    g = plant.gravity_m_s2
    ctrl_f = controller.finger_control(
        0, base_gravity(plant.finger, g), plant.finger.torque_limit_n_m
    )
    ctrl_t = controller.finger_control(
        1, base_gravity(plant.thumb, g), plant.thumb.torque_limit_n_m
    )
    support, lift = plant.support_record()
    mass_t, mass_v = plant.grasped.mass_kg.arrays()
    out = np.full((len(PINCH_ROWS), n_records), np.nan)
    models = sensors or (SensorModel(), SensorModel())
    sens = [_sensor_record(m, period, n_periods) for m in models]
    status, period_reached = pinch_kernel(
        plant.finger.record(), plant.thumb.record(), plant.object_record(),
        plant.contact.packed(), support, lift, g, mass_t, mass_v, initial_state(plant, options),
        ctrl_f, ctrl_t, controller.balance.packed(), sens[0], sens[1], period,
        options.integration_substeps, on_support, n_periods, record_every, out,
        motor_lag(plant, period, options.integration_substeps, on_support),
    )  # fmt: skip
    if status != 0:
        raise SimulationError(
            f"the pinch diverged at t = {period_reached * period:.6g} s (non-finite state)"
        )
    columns = {name: out[i] for i, name in enumerate(PINCH_ROWS)}
    info: dict[str, float | int | str] = {
        "backend": "builtin",
        "control_period_s": period,
        "integration_step_s": period / options.integration_substeps,
        "support_integration_step_s": period / on_support,
        "duration_s": options.duration_s,
    }
    return PinchResult(columns, info)

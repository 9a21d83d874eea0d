"""Stability margins of the robust force loop, from its exact discrete-time linearisation.

The loop of ``impedance.law = "robust"`` in contact, after the touch, linearised at rest
(the law's lever arm is ``H(theta1e)``, the slope term ``C' theta_dot`` zero at rest, the dead zone
and the clips inactive), at the control rate ``T``:

* the plant: the reduced finger ``D' theta_dd = tau_m - b' theta_d - H f_e`` on the contact spring
  ``f_e = k_e H x + c_e H theta_d`` (``x`` the angle past the face), ``b'`` the viscous joint
  friction reflected through ``L`` (Coulomb friction and stiction are left out: they only
  dissipate), the motor's first-order lag ``tau_m' = w_m (tau' - tau_m)``, discretised exactly
  under the zero-order hold of the command;
* the sensors as :func:`~bionic_reflex.conditions.sensors.sense` applies them: each channel's
  first-order filter at the control rate, then its delay in whole periods;
* the law: ``f_f <- f_f + beta (y_f - f_f)``, ``z <- z + lambda T (r_L - f_f)``,
  ``tau' = h (r + z) - B_d y_rate`` (the reference ``r`` and ``r_L`` do not depend on the
  measurements, so they are not part of the loop).

The loop is broken at the actuator's input: ``L(z) = -C (zI - A)^-1 B``. The margins are the
classical ones at the force loop's gain crossover (the lowest frequency where ``|L| = 1``); the
contact resonance, undamped without friction, is reported by the growth rate of the slowest
closed-loop mode (``ln max|z| / T``, negative when every mode decays).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from bionic_reflex.control.base import whole_periods
from bionic_reflex.control.robust_force import RobustForceControl
from bionic_reflex.model.finger_kernels import reduced_terms_1dof
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import ScenarioConfig

__all__ = ["ForceLoop", "LoopMargins", "force_loop", "loop_matrices", "margin_table", "margins"]


@dataclass(frozen=True)
class ForceLoop:
    """The numbers of the linearised force loop (SI units; ``inf`` bandwidths: no filter)."""

    control_period_s: float
    inertia_kg_m2: float  # D'
    lever_arm_m_per_rad: float  # H
    viscous_n_m_s_per_rad: float  # b'
    stiffness_n_per_m: float
    contact_damping_n_s_per_m: float
    motor_bandwidth_hz: float
    force_delay_periods: int
    force_bandwidth_hz: float
    rate_delay_periods: int
    rate_bandwidth_hz: float
    integral_rate_per_s: float
    rate_damping_n_m_s_per_rad: float
    force_filter_hz: float


def _alpha(hz: float, dt: float) -> float:
    return 1.0 if math.isinf(hz) else -math.expm1(-2.0 * math.pi * hz * dt)


def force_loop(config: ScenarioConfig) -> ForceLoop:
    """The linearised loop of ``config`` (its robust force law, plant and sensors)."""
    built = build(config)
    law = built.controller.impedance
    if not isinstance(law, RobustForceControl):
        raise ValueError("the margins are those of impedance.law = 'robust'")
    arrays = law.model_arrays()
    theta_e = config.contact.object_angle_rad
    dp, _, _, _, jx, jy = reduced_terms_1dof(*arrays[:6], theta_e)
    h = float(jx * arrays[6][0] + jy * arrays[6][1])
    plant = built.plant
    _, _, viscous = plant.joint_friction.reduced(np.asarray(arrays[4]).ravel())
    dt = built.controller.control_period_s
    s = config.sensors
    gains = law.gains
    return ForceLoop(
        control_period_s=dt,
        inertia_kg_m2=float(dp),
        lever_arm_m_per_rad=h,
        viscous_n_m_s_per_rad=viscous,
        stiffness_n_per_m=config.contact.stiffness_n_per_m,
        contact_damping_n_s_per_m=config.contact.damping_n_s_per_m,
        motor_bandwidth_hz=plant.motor_bandwidth_hz,
        force_delay_periods=whole_periods(s.contact_force_delay_s, dt),
        force_bandwidth_hz=s.contact_force_bandwidth_hz,
        rate_delay_periods=whole_periods(s.theta1_rate_delay_s, dt),
        rate_bandwidth_hz=s.theta1_rate_bandwidth_hz,
        integral_rate_per_s=gains.integral_rate_per_s,
        rate_damping_n_m_s_per_rad=gains.rate_damping_n_m_s_per_rad,
        force_filter_hz=gains.force_filter_hz,
    )


def _plant(loop: ForceLoop) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of (x, theta_d, tau_m) under the command."""
    d, h = loop.inertia_kg_m2, loop.lever_arm_m_per_rad
    stiff = h * h * loop.stiffness_n_per_m / d
    damp = (loop.viscous_n_m_s_per_rad + h * h * loop.contact_damping_n_s_per_m) / d
    if math.isinf(loop.motor_bandwidth_hz):
        a = np.array([[0.0, 1.0, 0.0], [-stiff, -damp, 1.0 / d], [0.0, 0.0, 0.0]])
        b = np.array([0.0, 0.0, 0.0])
        direct = True
    else:
        w = 2.0 * math.pi * loop.motor_bandwidth_hz
        a = np.array([[0.0, 1.0, 0.0], [-stiff, -damp, 1.0 / d], [0.0, 0.0, -w]])
        b = np.array([0.0, 0.0, w])
        direct = False
    if direct:  # an ideal motor: the command is the torque, held over the period
        a = a[:2, :2]
        b = np.array([0.0, 1.0 / d])
    n = a.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a * loop.control_period_s
    m[:n, n] = b * loop.control_period_s
    e = scipy.linalg.expm(m)
    ad, bd = e[:n, :n], e[:n, n]
    if direct:  # pad to (x, theta_d, tau_m) with a motor state that is not used
        ad = np.pad(ad, ((0, 1), (0, 1)))
        bd = np.append(bd, 0.0)
    return ad, bd


def loop_matrices(loop: ForceLoop) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C)`` of the loop broken at the actuator: ``X+ = A X + B w``, ``tau' = C X``.

    The state: the plant (3), each channel's filter output over its last ``max(d, 1)`` periods,
    then ``f_f`` and ``z``. The closed loop is ``A + B C``.
    """
    dt = loop.control_period_s
    ad, bd = _plant(loop)
    h, k, c_e = loop.lever_arm_m_per_rad, loop.stiffness_n_per_m, loop.contact_damping_n_s_per_m
    channels = (
        (_alpha(loop.rate_bandwidth_hz, dt), loop.rate_delay_periods),
        (_alpha(loop.force_bandwidth_hz, dt), loop.force_delay_periods),
    )
    sizes = [max(d, 1) for _, d in channels]
    starts = [3, 3 + sizes[0]]
    i_ff = 3 + sum(sizes)
    n = i_ff + 2
    beta = _alpha(loop.force_filter_hz, dt)

    def step(x: np.ndarray, w: float) -> tuple[np.ndarray, float]:
        truth = (x[1], h * k * x[0] + h * c_e * x[1])  # rate, force at this sample
        measured = []
        memories = []
        for (alpha, delay), start, size, value in zip(channels, starts, sizes, truth, strict=True):
            s_now = x[start] + alpha * (value - x[start])
            line = np.concatenate([[s_now], x[start : start + size]])
            measured.append(line[delay])
            memories.append(line[:size])
        f_f = x[i_ff] + beta * (measured[1] - x[i_ff])
        z = x[i_ff + 1] - loop.integral_rate_per_s * dt * f_f
        tau = h * z - loop.rate_damping_n_m_s_per_rad * measured[0]
        plant = ad @ x[:3] + bd * w  # open loop: the plant sees only the injected w
        return np.concatenate([plant, *memories, [f_f, z]]), tau

    a = np.zeros((n, n))
    c = np.zeros(n)
    for i in range(n):
        unit = np.zeros(n)
        unit[i] = 1.0
        a[:, i], c[i] = step(unit, 0.0)
    b, _ = step(np.zeros(n), 1.0)
    # The torque is computed before it acts: tau' = C X is the command of the same period.
    return a, b, c


@dataclass(frozen=True)
class LoopMargins:
    """Margins of one loop (``inf``: none found below the Nyquist rate)."""

    stiffness_n_per_m: float
    gain_margin_db: float
    phase_margin_deg: float
    crossover_hz: float
    delay_margin_s: float
    dominant_hz: float
    dominant_damping: float
    slowest_growth_per_s: float
    poles: tuple[complex, ...]


def _response(a: np.ndarray, b: np.ndarray, c: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
    """``L(e^{j w T}) = -C (zI - A)^-1 B`` at the angular frequencies ``w`` (rad/s)."""
    eye = np.eye(a.shape[0])
    return np.array([-(c @ np.linalg.solve(np.exp(1j * x * dt) * eye - a, b)) for x in w])


def margins(loop: ForceLoop, points: int = 4000) -> LoopMargins:
    """Gain, phase and delay margins at the force loop's crossover, and the closed-loop poles."""
    dt = loop.control_period_s
    a, b, c = loop_matrices(loop)
    poles = np.linalg.eigvals(a + np.outer(b, c))
    nyquist = math.pi / dt
    w = np.logspace(math.log10(0.01 * loop.integral_rate_per_s), math.log10(nyquist), points)
    resonance = loop.lever_arm_m_per_rad * math.sqrt(loop.stiffness_n_per_m / loop.inertia_kg_m2)
    alias = abs((resonance + nyquist) % (2.0 * nyquist) - nyquist)
    w = w[w < 0.5 * alias]  # the force loop's band, below the resonance the samples see
    response = _response(a, b, c, w, dt)
    gain = np.abs(response)
    phase = np.unwrap(np.angle(response))
    # The integrator's phase starts near -90 deg: put it there.
    phase -= 2.0 * math.pi * round((phase[0] + 0.5 * math.pi) / (2.0 * math.pi))
    below = np.nonzero(gain < 1.0)[0]
    crossover = pm = delay = math.inf
    if below.size:
        i = int(below[0])
        crossover = float(w[i])
        pm = math.degrees(math.pi + phase[i])
        delay = math.radians(pm) / crossover
    past = np.nonzero(phase <= -math.pi)[0]
    gm = 20.0 * math.log10(1.0 / gain[int(past[0])]) if past.size else math.inf
    s = np.log(poles.astype(complex)) / dt
    slow = [p for p in s if abs(p.imag) < 0.5 * alias]
    dominant = max(slow, key=lambda p: p.real) if slow else s[0]
    natural = abs(dominant)
    return LoopMargins(
        stiffness_n_per_m=loop.stiffness_n_per_m,
        gain_margin_db=gm,
        phase_margin_deg=pm,
        crossover_hz=crossover / (2.0 * math.pi),
        delay_margin_s=delay,
        dominant_hz=natural / (2.0 * math.pi),
        dominant_damping=-dominant.real / natural if natural > 0.0 else 1.0,
        slowest_growth_per_s=float(math.log(max(abs(poles))) / dt),
        poles=tuple(complex(p) for p in poles),
    )


def margin_table(
    config: ScenarioConfig, stiffnesses_n_per_m: tuple[float, ...] = (1e3, 3e3, 1e4, 3e4, 1e5)
) -> list[LoopMargins]:
    """:func:`margins` of ``config``'s loop at each contact stiffness (N/m)."""
    base = force_loop(config)
    out = []
    for k in stiffnesses_n_per_m:
        loop = ForceLoop(**{**base.__dict__, "stiffness_n_per_m": float(k)})
        out.append(margins(loop))
    return out

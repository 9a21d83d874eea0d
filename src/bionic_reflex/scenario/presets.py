"""Named conditions presets: plain data, a preset is a set of ``"section.key": value`` overrides.

A preset applies to any scenario (``ScenarioConfig.with_overrides``), so "the slip reflex on my
hand" is a scenario plus a preset. ``ideal`` is the paper's world and changes nothing.
``real-hand`` is a hand as the literature describes it; docs/guide/real-hand.md cites the
source of each value and says which are assumptions.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

# Joint friction of real-hand: per joint, Coulomb 2.5 mN m, breakaway 3 mN m (x 1.2), viscous
# 0.1 mN m s/rad. Through L = (1, 5/4, 5/6) the Coulomb torque on theta1 is 7.7 mN m, 10 % of the
# 77 mN m that holds the slip-reflex's 50 g (0.49 N at H = 0.156 m/rad).
_COULOMB_N_M = 2.5e-3
_STATIC_N_M = 3.0e-3
_VISCOUS_N_M_S_PER_RAD = 1e-4
# A 12-bit absolute encoder on the joint: 2 pi / 4096 rad.
_ENCODER_STEP_RAD = 2.0 * math.pi / 4096.0

# One axis of the 3-axis fingertip force sensor (both the normal and the tangential channel):
# 20 mN RMS noise, 5 mN bias, 1 mN steps, 2 ms late, 100 Hz (docs/guide/real-hand.md).
_FORCE_AXIS: dict[str, float] = {
    "noise_rms_n": 0.02,
    "bias_n": 0.005,
    "quantisation_step_n": 1e-3,
    "delay_s": 2e-3,
    "bandwidth_hz": 100.0,
}

# The plant is integrated at 0.1 ms (10 RK4 steps a 1 ms control period), as in the paper's
# 10 kHz runs: at one step a period RK4 is at its stability limit against a 30 kN/m contact, so
# the preset changes the controller's world, not the numerics.
_REAL_HAND: dict[str, Any] = {
    "simulation.control_rate_hz": 1000.0,
    "simulation.integration_substeps": 10,
    "sensors.theta1_quantisation_step_rad": _ENCODER_STEP_RAD,
    "sensors.theta1_delay_s": 1e-3,
    "sensors.theta1_rate_noise_rms_rad_s": 0.01,
    "sensors.theta1_rate_delay_s": 1e-3,
    "sensors.theta1_rate_bandwidth_hz": 100.0,
    **{f"sensors.contact_force_{key}": value for key, value in _FORCE_AXIS.items()},
    "sensors.slip_velocity_noise_rms_m_s": 5e-4,
    "sensors.slip_velocity_quantisation_step_m_s": 1e-4,
    "sensors.slip_velocity_delay_s": 0.020,
    "sensors.slip_velocity_bandwidth_hz": 50.0,
    # The tangential axis of the same 3-axis fingertip sensor has the normal axis's figures.
    **{f"sensors.tangential_force_{key}": value for key, value in _FORCE_AXIS.items()},
    "sensors.seed": 0,
    "actuation.joint_coulomb_friction_n_m": (_COULOMB_N_M,) * 3,
    "actuation.joint_static_friction_n_m": (_STATIC_N_M,) * 3,
    "actuation.joint_viscous_friction_n_m_s_per_rad": (_VISCOUS_N_M_S_PER_RAD,) * 3,
    "actuation.motor_bandwidth_hz": 50.0,
}

# name -> (description, dotted overrides). Values are plain TOML-compatible numbers and tuples.
PRESETS: MappingProxyType[str, tuple[str, MappingProxyType[str, Any]]] = MappingProxyType(
    {
        "ideal": (
            "the paper's world: perfect, instantaneous sensors and frictionless joints",
            MappingProxyType({}),
        ),
        "real-hand": (
            "a real hand: 1 kHz control (plant integrated at 0.1 ms); 3-axis force sensor 20 mN "
            "RMS noise, 5 mN bias, 1 mN steps, 100 Hz, 2 ms late on each axis; slip seen 20 ms "
            "late, 0.5 mm/s RMS noise, 50 Hz; 12-bit joint encoder; "
            "joint friction 10 % of the holding torque, with stiction; 50 Hz motor",
            MappingProxyType(_REAL_HAND),
        ),
    }
)


def preset_names() -> list[str]:
    """The registered preset names, sorted."""
    return sorted(PRESETS)


def preset_overrides(name: str) -> dict[str, Any]:
    """The ``{"section.key": value}`` overrides of preset ``name``.

    Raises
    ------
    KeyError
        If ``name`` is not a registered preset; the message lists the known ones.
    """
    if name not in PRESETS:
        raise KeyError(f"unknown conditions preset {name!r} (known: {', '.join(preset_names())})")
    return dict(PRESETS[name][1])

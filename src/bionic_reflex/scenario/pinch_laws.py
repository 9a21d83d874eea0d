"""Each pinch finger's laws by name, tuned from that finger's own sensors.

``finger.force_law`` / ``thumb.force_law`` choose the force loop (``paper``, ``robust``) and
``finger.reflex_law`` / ``thumb.reflex_law`` the contact's reflex (``paper``, ``robust``,
``load``). What a law takes from the sensors is derived by the single finger's rules
(:mod:`bionic_reflex.control.tuning`) from the finger's own :class:`SensorModel`, each as at
least the configured value (so a larger explicit value is kept, and ideal sensors change
nothing):

* robust force law: the touch and release thresholds from the force channel's noise and bias
  (:func:`~bionic_reflex.control.tuning.contact_off_force_n`,
  :func:`~bionic_reflex.control.tuning.contact_on_force_n`);
* robust reflex: its slip dead zone from the slip channel's noise and the lag of the slip
  channel behind the force channel (:func:`~bionic_reflex.control.tuning.slip_lag_s`);
* load reflex: the load filters from the tangential and normal channels and the slip
  threshold from the slip channel (:func:`~bionic_reflex.control.load_design.load_sensing`).
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import TYPE_CHECKING, Any, TypeVar

from bionic_reflex.conditions.sensors import SensorModel
from bionic_reflex.control.impedance import ForceTrackingImpedance, ImpedanceGains
from bionic_reflex.control.load_design import LoadReflexParams, load_sensing
from bionic_reflex.control.load_reflex import ALL_REFLEX_LAWS, LoadReflex
from bionic_reflex.control.reflex import BionicReflex, ReflexParams
from bionic_reflex.control.robust_force import RobustForceControl, RobustForceGains
from bionic_reflex.control.robust_reflex import RobustReflex, RobustReflexParams
from bionic_reflex.control.tuning import ROBUST, contact_off_force_n, contact_on_force_n, slip_lag_s
from bionic_reflex.scenario.fields import ConfigError

if TYPE_CHECKING:
    from bionic_reflex.scenario.pinch_config import PinchConfig

# The centring spring of the registered pinches on the robust force loop (N/m): at a 1 mm
# sideways offset it pulls with 20 mN, one RMS of the real-hand force sensor's noise, the random
# push it must outlast. Its integral (grasp.centring_integral_fraction, at its default) holds the
# grasp's tilt. The robust loop's integrators take away the stiffness that holds the paper law's
# pinch sideways: without the spring, the box's sideways mode grows over the load steps.
CENTRING_N_PER_M = 20.0
# The laws of the registered real-hand pinches, by the suffix of their names.
REAL_HAND_LAWS: dict[str, dict[str, Any]] = {
    ROBUST: {
        "finger.force_law": ROBUST,
        "thumb.force_law": ROBUST,
        "finger.reflex_law": ROBUST,
        "thumb.reflex_law": ROBUST,
        "grasp.centring_stiffness_n_per_m": CENTRING_N_PER_M,
    },
    # The load-following reflex on the robust loop, with the single finger's 40 % margin. Its
    # friction prior is the contacts' 0.5: from the default 1.0 (half the grip the load needs)
    # the first slips at the lift drop the object on some seeds before it has learnt mu.
    "load": {
        "finger.force_law": ROBUST,
        "thumb.force_law": ROBUST,
        "finger.reflex_law": "load",
        "thumb.reflex_law": "load",
        "reflex.safety_margin": 0.4,
        "load_reflex.load_friction_estimate": 0.5,
        "grasp.centring_stiffness_n_per_m": CENTRING_N_PER_M,
    },
}

Reflex = BionicReflex | RobustReflex | LoadReflex
ForceLaw = ForceTrackingImpedance | RobustForceControl
_P = TypeVar("_P")


def section_params(cls: type[_P], section: Any, name: str, **fixed: Any) -> _P:
    """The parameter class ``cls`` built from the config section ``name`` (and ``fixed``).

    The section's keys are ``cls``'s fields (or some of them, the others ``fixed``), so its
    range checks and its own checks name ``name.key``.
    """
    values = {f.name: getattr(section, f.name) for f in fields(section)}
    try:
        return cls(**values, **fixed)
    except ValueError as exc:
        raise ConfigError(f"{name}.{exc}") from None


def finger_gains(config: PinchConfig, name: str, sensors: SensorModel) -> ImpedanceGains:
    """The ``[impedance]`` gains of finger ``name``, with its derived touch thresholds."""
    gains = section_params(ImpedanceGains, config.impedance, "impedance")
    if getattr(config, name).force_law != ROBUST:
        return gains
    force = sensors.contact_force
    off = max(gains.contact_off_force_n, contact_off_force_n(ROBUST, force.noise_rms, force.bias))
    on = max(gains.contact_on_force_n, contact_on_force_n(ROBUST, off, force.noise_rms))
    return replace(gains, contact_on_force_n=on, contact_off_force_n=off)


def finger_force_law(
    config: PinchConfig, name: str, impedance: ForceTrackingImpedance, period_s: float
) -> ForceLaw:
    """Finger ``name``'s force loop around its paper law ``impedance``."""
    if getattr(config, name).force_law == ROBUST:
        gains = section_params(RobustForceGains, config.robust_force, "robust_force")
        return RobustForceControl(impedance, gains, period_s)
    return impedance


def finger_reflex(
    config: PinchConfig, name: str, sensors: SensorModel, period_s: float, least_grip_n: float
) -> Reflex:
    """Finger ``name``'s reflex (its grasp time 0: the grasp layer holds it off before).

    ``least_grip_n`` (N): the finger's touch threshold, the load law's least demand.
    """
    law = getattr(config, name).reflex_law
    if law not in ALL_REFLEX_LAWS:
        raise ConfigError(
            f"{name}.reflex_law must be one of {', '.join(ALL_REFLEX_LAWS)}, got {law!r}"
        )
    # The reflex acts from the grasp command on: the grasp layer's grasp_time_s.
    shared = section_params(ReflexParams, config.reflex, "reflex", grasp_time_s=0.0)
    try:
        if law == ROBUST:
            own = section_params(RobustReflexParams, config.robust_reflex, "robust_reflex")
            slip, force = sensors.slip_velocity, sensors.contact_force
            lag = slip_lag_s(
                ROBUST, slip.delay_s, slip.bandwidth_hz, force.delay_s, force.bandwidth_hz
            )
            robust = replace(
                own,
                slip_noise_rms_m_s=max(own.slip_noise_rms_m_s, slip.noise_rms),
                slip_lag_s=max(own.slip_lag_s, lag),
            )
            return RobustReflex(shared, robust, period_s)
        if law == "load":
            load = section_params(LoadReflexParams, config.load_reflex, "load_reflex")
            s = sensors
            sensing = load_sensing(s.tangential_force, s.contact_force, s.slip_velocity, period_s)
            return LoadReflex(shared, load, sensing, period_s, least_grip_n)
    except ValueError as exc:
        raise ConfigError(f"{name}.reflex_law = {law!r}: {exc}") from None
    return BionicReflex(shared, period_s)


def robust_variants(registry: dict[str, PinchConfig]) -> dict[str, PinchConfig]:
    """``NAME-robust`` of each scenario: ideal sensing, the robust force loop on both fingers.

    Its integral action removes the steady force error that the paper's law leaves against a
    plant whose torques its model lacks (MuJoCo's model of the pinch: docs/guide/pinch.md). The
    centring is on (:data:`CENTRING_N_PER_M`).
    """
    laws = {
        "finger.force_law": ROBUST,
        "thumb.force_law": ROBUST,
        "grasp.centring_stiffness_n_per_m": CENTRING_N_PER_M,
    }
    return {
        f"{name}-robust": replace(
            config.with_overrides(laws),
            name=f"{name}-robust",
            description=(
                f"{name} with the robust force loop on both fingers (the paper's reflex) and a "
                f"{CENTRING_N_PER_M:g} N/m centring spring on the grasp's sideways mode."
            ),
        )
        for name, config in registry.items()
    }


def real_hand_variants(registry: dict[str, PinchConfig]) -> dict[str, PinchConfig]:
    """``NAME-real-hand-LAW`` of each scenario: under real-hand sensing, joint friction and motor.

    With the laws of :data:`REAL_HAND_LAWS` on both fingers and the centring on.
    """
    out = {}
    for name, config in registry.items():
        for suffix, laws in REAL_HAND_LAWS.items():
            variant = f"{name}-real-hand-{suffix}"
            described = replace(
                config.with_overrides(laws).with_conditions("real-hand"),
                name=variant,
                description=(
                    f"{name} under the real-hand sensors, joint friction and motor with the "
                    f"robust force loop and the {suffix} reflex on both fingers and a "
                    f"{CENTRING_N_PER_M:g} N/m centring spring on the grasp's sideways "
                    "mode (docs/guide/pinch.md)."
                ),
            )
            out[variant] = described
    return out

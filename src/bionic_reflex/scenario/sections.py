"""The scenario config's sections, derived from the parameter classes they configure.

A :class:`~bionic_reflex.scenario.config.ScenarioConfig` has one frozen section per concept
(finger, coupling, actuation, contact, object, impedance, reflex, sensor_limits, command,
simulation, the controller's own model of the finger, controller_model, and sensors). Every key
carries its unit in its name. A key that a parameter class has (``ReflexParams.slip_gain_per_s``
is ``reflex.slip_gain_per_s``) takes its default, type, range and doc from that class's field
(:mod:`.scenario.fields`); the keys no parameter class has are declared here, once. Defaults are
the paper's values.

The sections are built at import time, so a type checker cannot see their fields: it reads them
from ``sections.pyi``, which :mod:`.scenario.stubgen` writes from these classes (run
``python -m bionic_reflex.scenario.stubgen`` after changing a key; a test checks that the stub
is current).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import fields
from typing import Any

from bionic_reflex._validation import REACH, TIME, Range
from bionic_reflex.conditions.sensors import CHANNEL_SPANS, CHANNELS, SensorChannel, SensorModel
from bionic_reflex.control.grip import MeasurementLimits
from bionic_reflex.control.impedance import ImpedanceGains
from bionic_reflex.control.load_reflex import LoadReflexParams
from bionic_reflex.control.reflex import ReflexParams
from bionic_reflex.control.robust_force import RobustForceGains
from bionic_reflex.control.robust_reflex import RobustReflexParams
from bionic_reflex.control.tuning import PAPER_INTEGRATION_SUBSTEPS, RULES
from bionic_reflex.model.contact import SpringContact
from bionic_reflex.model.friction import SlippingObject
from bionic_reflex.model.joint_friction import JointFriction
from bionic_reflex.model.params import FingerParams
from bionic_reflex.model.plant import GraspPlant
from bionic_reflex.scenario.fields import Key, Section, derived, make_section, own, taken

_FLOATS = tuple[float, ...]
_MATRIX = tuple[tuple[float, ...], ...]

FingerSection = make_section(
    "FingerSection",
    "The finger's links (see :class:`bionic_reflex.FingerParams`); paper Sec. IV-A.",
    taken(FingerParams, defaults=FingerParams.paper()),
)

_COUPLING = [
    own(
        "matrix", _MATRIX, ((1.0, -0.8, 0.0), (1.0, 0.0, -1.2)), range=Range(-1e3, 1e3),
        doc="The coupling matrix A (dimensionless: it couples angles); the paper's Eq. (3).",
    ),
    own("offset_rad", _FLOATS, (0.0, 0.0), range=REACH, doc="The right-hand side c (rad)."),
    own(
        "independent_joint", int, 0, range=Range(0, 99),
        doc="The joint (0-based) whose angle is theta1, the independent coordinate.",
    ),
]  # fmt: skip
CouplingSection = make_section(
    "CouplingSection",
    "Joint coupling ``A q = c``; paper Eqs. (2)-(3).",
    _COUPLING,
    note="A q = c with q in rad; independent_joint is theta1 (0-based)",
)

_NO_FRICTION = (0.0, 0.0, 0.0)
# JointFriction's fields under their config keys (build() names its errors by them).
JOINT_FRICTION_KEYS = {
    "coulomb_n_m": "joint_coulomb_friction_n_m",
    "static_n_m": "joint_static_friction_n_m",
    "viscous_n_m_s_per_rad": "joint_viscous_friction_n_m_s_per_rad",
}
ActuationSection = make_section(
    "ActuationSection",
    "``tau = r tau_a`` (Eq. (8)); the paper gives no r: one motor on the proximal joint.",
    [
        *taken(
            GraspPlant,
            ["actuation_vector", "torque_limit_n_m"],
            defaults={"actuation_vector": (1.0, 0.0, 0.0), "torque_limit_n_m": math.inf},
        ),
        *taken(
            JointFriction,
            defaults=dict.fromkeys(JOINT_FRICTION_KEYS, _NO_FRICTION),
            keys=JOINT_FRICTION_KEYS,
        ),
        *taken(GraspPlant, ["motor_bandwidth_hz"]),
    ],
    note=(
        "tau = r tau_a; torque_limit_n_m = inf for none; joint friction per joint (Coulomb, "
        "breakaway >= Coulomb, viscous); motor_bandwidth_hz = inf for an instant motor"
    ),
)

ContactSection = make_section(
    "ContactSection",
    "The object face at ``theta1e`` and its spring (Sec. IV-B: 10 kN/m).",
    [
        own("enabled", bool, True, doc="Whether there is an object face (False: free space)."),
        own(
            "object_angle_rad", float, 0.5, range=REACH,
            doc="theta1e (rad): the fingertip meets the face at theta1 = theta1e.",
        ),
        *taken(SpringContact),
    ],
)  # fmt: skip

ObjectSection = make_section(
    "ObjectSection",
    "The object that slips under gravity (Eqs. (15)-(16)); m/mu schedule of Sec. IV-C.",
    [
        *taken(SlippingObject, ["can_slip", "gravity_m_s2"], defaults={"can_slip": False}),
        own(
            "mass_over_mu_times_s", _FLOATS, (0.0, 5.0, 10.0), range=TIME,
            doc="Switching times (s) of the m/mu schedule, from 0 s, increasing.",
        ),
        own(
            "mass_over_mu_kg", _FLOATS, (0.05, 0.07, 0.08), range=Range(1e-4, 1e3),
            doc="m = m'/mu (kg) from each switching time on; the paper: 50, 70, 80 g.",
        ),
        *taken(SlippingObject, ["lift_time_s", "lift_duration_s", "friction_coefficient"]),
        own(
            "crush_limit_n", float, 0.0, range=Range(0.0, 1e4),
            doc=(
                "A fragile object: a contact force above it (N) crushes the object (0: no stated "
                "limit; the grasp outcome then uses CRUSH_FACTOR times the largest holding "
                "force, analysis/metrics.py)."
            ),
        ),
    ],
    note=(
        "m/mu schedule: mass_over_mu_kg[i] holds from mass_over_mu_times_s[i] on; a support "
        "holds the object until lift_time_s (0: none); friction_coefficient: the fingertip's mu, "
        "which scales only the tangential force it feels; crush_limit_n: a contact force above it "
        "crushes the object (0: 3 x the largest m g)"
    ),
)  # fmt: skip

ImpedanceSection = make_section(
    "ImpedanceSection",
    "Target impedance M, B, K (Sec. IV-A) and the phase switch; units by ``gain_units``.",
    derived("impedance", [
        *taken(ImpedanceGains),
        own(
            "law", str, "paper",
            doc=(
                "The contact-phase law: 'paper' (Eqs. (10)-(14)) or 'robust' "
                "(control/robust_force.py); the keys after it are the robust law's."
            ),
        ),
        *taken(RobustForceGains),
    ], RULES),
    note=(
        "gain_units: 'contact-normal' = M kg, B N s/m, K N/m along the contact normal (default); "
        "'joint-n-mm' = kg mm^2, N mm s/rad, N mm/rad; 'joint-si' = kg m^2, N m s/rad, N m/rad; "
        "law = 'paper' | 'robust' (the keys after law are the robust law's)"
    ),
)  # fmt: skip

ReflexSection = make_section(
    "ReflexSection",
    "The bionic reflex (Sec. IV-C: alpha = 320, b = 20).",
    derived("reflex", [
        own("enabled", bool, False, doc="Whether the reflex sets the grip force."),
        # The reflex compensates the object's gravity (object.gravity_m_s2).
        *taken(ReflexParams, exclude=["gravity_m_s2"]),
        own(
            "law", str, "paper",
            doc=(
                "The reflex law: 'paper' (Eqs. (15)-(23)), 'robust' (control/robust_reflex.py) or "
                "'load' (control/load_reflex.py: the grip follows the tangential force); the "
                "load_* keys are the load law's, the other keys after it the robust law's (both "
                "share the estimate's bounds, the threshold floor, the safety margin and the "
                "grasp time, and do not use alpha, b or the filter)."
            ),
        ),
        *taken(RobustReflexParams),
        *taken(LoadReflexParams),
    ], RULES),
    note=(
        "adaptive gain alpha in 1/(N^2 s); b in 1/s; slip_threshold_m_s: the slip sensor's "
        "noise floor (0 for an ideal sensor); grasp_time_s: no grip force is demanded before it; "
        "force_ceiling_n (0: none) caps the demand at force_ceiling_n - ceiling_lead_s df/dt; "
        "law = 'paper' | 'robust' | 'load' (load_* keys: the load law's; the other keys after "
        "law: the robust law's)"
    ),
)  # fmt: skip

SensorLimitsSection = make_section(
    "SensorLimitsSection",
    "Plausible measurement ranges; a reading outside them (or NaN, inf) is a sensor fault.",
    taken(MeasurementLimits),
    note=(
        "a measurement outside these ranges (or NaN, inf) is a fault: the controller holds its "
        "last safe command and raises its fault flag"
    ),
)

CommandSection = make_section(
    "CommandSection",
    "References: the free-space set-point of theta1 and the desired force (without reflex).",
    [
        own("setpoint_times_s", _FLOATS, (0.0,), range=TIME, doc="Set-point switching times (s)."),
        own("setpoint_rad", _FLOATS, (0.5,), range=REACH, doc="theta1 set-point (rad)."),
        own("force_times_s", _FLOATS, (0.0,), range=TIME, doc="Force switching times (s)."),
        own("force_n", _FLOATS, (0.0,), range=Range(0.0, 1e3), doc="Desired contact force (N)."),
    ],
    note="piecewise-constant: value[i] holds from times_s[i] on",
)

SimulationSection = make_section(
    "SimulationSection",
    "Duration, rates and initial state.",
    derived("simulation", [
        own(
            "duration_s", float, 1.0, range=Range(0.0, 1e6, low_open=True),
            doc="Simulated time (s).",
        ),
        own(
            "control_rate_hz", float, 10_000.0, range=Range(100.0, 1e6),
            doc="Rate of the controller (Hz); the plant is integrated at the same rate.",
        ),
        own(
            "integration_substeps", int, PAPER_INTEGRATION_SUBSTEPS, range=Range(1, 10_000),
            doc="Integration steps of the plant per control period (the paper's laws: 1).",
        ),
        own(
            "record_rate_hz", float, 1_000.0, range=Range(10.0, 1e6),
            doc="Rate of the recorded samples (Hz).",
        ),
        own("initial_angle_rad", float, 0.0, range=REACH, doc="theta1 at t = 0 (rad)."),
        own(
            "settled_grasp", bool, False,
            doc="Start from the grasp settled at the first desired force (the paper's Fig. 5).",
        ),
    ], RULES),
)  # fmt: skip


def _is_plant(self: Any) -> bool:
    """True if every value is the plant's (the default)."""
    return self == type(self)()


_FINGER_KEYS = [f.name for f in fields(FingerSection)]
ControllerModelSection = make_section(
    "ControllerModelSection",
    """The finger, coupling and object angle the controller believes in (its model of the plant).

    A controller never knows the true finger. An empty list takes the plant's value (from
    ``[finger]`` and ``[coupling]``), so by default the controller's model is the plant's. The
    controller believes the object face at ``contact.object_angle_rad + object_angle_offset_rad``.
    The coupling's independent joint is the plant's.
    """,
    [
        *taken(FingerParams, _FINGER_KEYS, defaults=dict.fromkeys(_FINGER_KEYS, ())),
        *(
            dataclasses.replace(key, name=f"coupling_{key.name}", default=())
            for key in _COUPLING[:2]
        ),
        own(
            "object_angle_offset_rad", float, 0.0, range=REACH,
            doc="The controller believes the object at contact.object_angle_rad plus this (rad).",
        ),
    ],
    note=(
        "the controller's model of the finger; an empty list takes the plant's value; the "
        "controller believes the object at contact.object_angle_rad + object_angle_offset_rad"
    ),
    namespace={"is_plant": property(_is_plant)},
)  # fmt: skip


def _sensor_keys() -> list[Key]:
    """Per channel, the :class:`SensorChannel` fields under their config keys; then the seed."""
    out = []
    for channel, unit in CHANNELS:
        names = SensorChannel().config_keys(channel, unit)
        ranges = SensorChannel.ranges(CHANNEL_SPANS[channel])
        for key in taken(SensorChannel, keys=names):
            field_name = key.source[1] if key.source else key.name
            out.append(dataclasses.replace(key, range=ranges[field_name]))
    return [*out, *taken(SensorModel, ["seed"])]


SensorsSection = make_section(
    "SensorsSection",
    """What the controller measures (conditions/sensors.py); defaults are ideal sensors.

    Per channel: noise RMS, bias, quantisation step, delay (rounded to whole control periods)
    and bandwidth; one seed for all the noise.
    """,
    _sensor_keys(),
    note=(
        "measured = quantise(delayed(low-pass(true)) + bias + noise); delay rounded to whole "
        "control periods (halves up); bandwidth inf = none; one noise stream per channel from seed"
    ),
)


SECTIONS: dict[str, type[Section]] = {
    "finger": FingerSection,
    "coupling": CouplingSection,
    "actuation": ActuationSection,
    "contact": ContactSection,
    "object": ObjectSection,
    "impedance": ImpedanceSection,
    "reflex": ReflexSection,
    "sensor_limits": SensorLimitsSection,
    "command": CommandSection,
    "simulation": SimulationSection,
    "controller_model": ControllerModelSection,
    "sensors": SensorsSection,
}

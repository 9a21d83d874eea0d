"""The pinch scenario's config sections, derived from the parameter classes they configure.

A :class:`~bionic_reflex.scenario.pinch_config.PinchConfig` has one frozen section per concept:
the object, the two fingers (``[finger]`` and ``[thumb]``, one section class), the contact, the
support, the impedance, the robust force loop, the reflex (and the robust and load-following
reflexes' own keys), the grasp layer and the numerics. As for the single-finger sections
(:mod:`.scenario.sections`), a key a parameter class has takes its default, type, range and doc
from that class's field (:func:`~.scenario.fields.taken`); a key the finger's own config already
declares (the paper's links, coupling and actuation) is taken from that section; the keys of the
pinch alone are declared here, once.

The object's size keys are the fields of the shapes registered in
:data:`bionic_reflex.model.pinch_shapes.SHAPES`, so a shape registered there adds its keys here.
The type checker reads the sections from ``pinch_sections.pyi``, which
``python -m bionic_reflex.scenario.stubgen`` writes (a test checks that it is current).
"""

from __future__ import annotations

from bionic_reflex._validation import REACH, TIME, Range
from bionic_reflex.control.grasp import GraspBalance
from bionic_reflex.control.impedance import ImpedanceGains
from bionic_reflex.control.load_design import LoadReflexParams
from bionic_reflex.control.reflex import ReflexParams
from bionic_reflex.control.robust_force import RobustForceGains
from bionic_reflex.control.robust_reflex import RobustReflexParams
from bionic_reflex.model.pinch_plant import PinchContact, PinchFinger, PinchSupport
from bionic_reflex.model.pinch_shapes import SHAPES
from bionic_reflex.scenario.fields import Key, Section, make_section, own, taken
from bionic_reflex.scenario.sections import (
    JOINT_FRICTION_KEYS,
    ActuationSection,
    CouplingSection,
    FingerSection,
)
from bionic_reflex.sim.pinch_simulate import PinchOptions

_MODULE = "bionic_reflex.scenario.pinch_sections"
_FLOATS = tuple[float, ...]
# The single finger's joint friction and motor keys, per pinch finger.
FINGER_ACTUATION_KEYS = (*JOINT_FRICTION_KEYS.values(), "motor_bandwidth_hz")


def _size_keys() -> list[Key]:
    """Every registered shape's size fields, each once (in the registry's order)."""
    out: dict[str, Key] = {}
    for kind in SHAPES.values():
        for key in taken(kind.cls, list(kind.size_keys())):
            out.setdefault(key.name, key)
    return list(out.values())


PinchObjectSection = make_section(
    "PinchObjectSection",
    "The free object: its shape (model/pinch_shapes.py), its size and its mass schedule.",
    [
        own(
            "shape", str, next(iter(SHAPES)),
            doc=f"The object's outline: one of {', '.join(repr(s) for s in SHAPES)}.",
        ),
        *_size_keys(),
        own(
            "mass_times_s", _FLOATS, (0.0,), range=TIME,
            doc="Switching times (s) of the mass schedule (load steps), from 0 s, increasing.",
        ),
        own(
            "mass_kg", _FLOATS, (0.05,), range=Range(1e-4, 100.0),
            doc="The object's mass (kg) from each switching time on.",
        ),
    ],
    note=(
        f"shape = {' | '.join(repr(s) for s in SHAPES)}; only the size keys of the chosen shape "
        "are used; mass_kg[i] holds from mass_times_s[i] on"
    ),
    module=_MODULE,
)  # fmt: skip

PinchFingerSection = make_section(
    "PinchFingerSection",
    "One finger of the pinch (the paper's by default), where it is mounted and its force loop.",
    [
        *taken(FingerSection, ["link_lengths_m", "link_masses_kg"]),
        *taken(CouplingSection, ["matrix"], keys={"matrix": "coupling_matrix"}),
        *taken(ActuationSection, ["actuation_vector"]),
        *taken(PinchFinger, ["pad_radius_m"], defaults={"pad_radius_m": 0.005}),
        own(
            "design_angle_rad", float, 0.5, range=REACH,
            doc="Angle (rad) at which the pad meets the design aperture's edge.",
        ),
        own(
            "grasp_height_m", float, 0.0, range=Range(-0.1, 0.1),
            doc=(
                "Height (m) of that meeting point above the object's centre: unequal heights "
                "make a tilted grasp, whose squeeze turns the object."
            ),
        ),
        own("initial_angle_rad", float, 0.2, range=REACH, doc="The open finger's angle (rad)."),
        own(
            "max_angle_rad", float, 1.2, range=REACH,
            doc=(
                "The actuated joint's limit (rad): a finger that would touch the object only "
                "beyond it cannot close on it."
            ),
        ),
        *taken(
            PinchFinger,
            ["passive_stiffness_n_m_per_rad", "passive_damping_n_m_s_per_rad", "torque_limit_n_m"],
        ),
        *taken(ActuationSection, list(FINGER_ACTUATION_KEYS)),
        own(
            "force_law", str, "paper",
            doc="The finger's force loop: 'paper' or 'robust' (its gains in [robust_force]).",
        ),
        own(
            "reflex_law", str, "paper",
            doc=(
                "The contact's reflex: 'paper', 'robust' (its keys in [robust_reflex]) or 'load' "
                "(the grip follows the tangential force, its keys in [load_reflex]); tuned from "
                "the finger's sensors (scenario/pinch_laws.py)."
            ),
        ),
    ],
    note=(
        "the coupling has one column per joint; the base is placed so that the pad meets the "
        "design aperture's edge at design_angle_rad; joint friction per joint (Coulomb, "
        "breakaway >= Coulomb, viscous; one independent joint only); motor_bandwidth_hz = inf "
        "for an instant motor; force_law = 'paper' | 'robust'; reflex_law = 'paper' | 'robust' | "
        "'load'"
    ),
    module=_MODULE,
)  # fmt: skip

PinchContactSection = make_section(
    "PinchContactSection",
    "The fingertip-object contact, the same at both fingers.",
    taken(PinchContact),
    module=_MODULE,
)

PinchSupportSection = make_section(
    "PinchSupportSection",
    "The surface under the object until the lift; its height is the object's bottom.",
    taken(PinchSupport, exclude=["height_m"]),
    module=_MODULE,
)

PinchImpedanceSection = make_section(
    "PinchImpedanceSection",
    "Each finger's target impedance (the same gains for both).",
    taken(ImpedanceGains),
    module=_MODULE,
)

PinchRobustForceSection = make_section(
    "PinchRobustForceSection",
    "The robust force loop's gains, for a finger with force_law = 'robust'.",
    taken(RobustForceGains),
    module=_MODULE,
)

PinchReflexSection = make_section(
    "PinchReflexSection",
    "Each finger's bionic reflex; it acts from the grasp command on (grasp.grasp_time_s).",
    taken(ReflexParams, exclude=["grasp_time_s"]),
    module=_MODULE,
)

PinchRobustReflexSection = make_section(
    "PinchRobustReflexSection",
    "The robust reflex's own keys, for a finger with reflex_law = 'robust'.",
    taken(RobustReflexParams),
    note=(
        "slip_noise_rms_m_s and slip_lag_s: at least the values the finger's sensors give "
        "(0 for ideal sensors)"
    ),
    module=_MODULE,
)

PinchLoadReflexSection = make_section(
    "PinchLoadReflexSection",
    "The load-following reflex's own keys, for a finger with reflex_law = 'load'.",
    taken(LoadReflexParams),
    note="the load filters and the slip threshold come from the finger's sensors",
    module=_MODULE,
)

PinchGraspSection = make_section(
    "PinchGraspSection",
    "The grasp layer: force balance, centring, gravity compensation, grasp command.",
    taken(GraspBalance),
    module=_MODULE,
)

PinchSimulationSection = make_section(
    "PinchSimulationSection",
    "Numerics and the hand's aperture.",
    [
        own(
            "duration_s", float, 15.0, range=Range(0.0, 1e4, low_open=True),
            doc="Simulated time (s).",
        ),
        own("control_period_s", float, 1e-3, range=Range(1e-6, 0.1), doc="Controller period (s)."),
        own(
            "integration_substeps", int, PinchOptions.integration_substeps,
            range=Range(1, 10_000),
            doc=(
                "RK4 steps per control period; more while the object rests on the support, if "
                "its friction needs them for stability."
            ),
        ),
        own(
            "record_period_s", float, 1e-3, range=Range(1e-6, 10.0),
            doc="Sampling period of the result (s), a whole number of control periods.",
        ),
        own(
            "aperture_m", float, 0.0, range=Range(0.0, 0.5),
            doc="The design distance between the pads' surfaces (m); 0: the object's width.",
        ),
        own(
            "sensor_seed", int, 0, range=Range(0, 2**62),
            doc=(
                "Seed of the finger's sensor noise under non-ideal conditions; the thumb's is "
                "the next."
            ),
        ),
    ],
    module=_MODULE,
)  # fmt: skip

# Section name -> class; [finger] and [thumb] share theirs.
PINCH_SECTIONS: dict[str, type[Section]] = {
    "object": PinchObjectSection,
    "finger": PinchFingerSection,
    "thumb": PinchFingerSection,
    "contact": PinchContactSection,
    "support": PinchSupportSection,
    "impedance": PinchImpedanceSection,
    "robust_force": PinchRobustForceSection,
    "reflex": PinchReflexSection,
    "robust_reflex": PinchRobustReflexSection,
    "load_reflex": PinchLoadReflexSection,
    "grasp": PinchGraspSection,
    "simulation": PinchSimulationSection,
}

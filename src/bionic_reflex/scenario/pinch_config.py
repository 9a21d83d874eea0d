"""The pinch scenario's config: frozen sections whose keys are declared once with ``param``.

The contact, the support, the impedance gains, the reflex and the grasp layer are the parameter
classes themselves (:class:`~bionic_reflex.model.pinch_plant.PinchContact`, ...); the object,
the two fingers and the numerics have their own sections here. ``--set section.key=value``
overrides apply with :meth:`PinchConfig.with_overrides`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

from bionic_reflex._validation import Range, check_field_ranges, param
from bionic_reflex.control.grasp import GraspBalance
from bionic_reflex.control.impedance import ImpedanceGains
from bionic_reflex.control.reflex import ReflexParams
from bionic_reflex.control.robust_force import IMPEDANCE_LAWS, RobustForceGains
from bionic_reflex.model.params import PAPER_LINK_LENGTHS_M, PAPER_LINK_MASSES_KG
from bionic_reflex.model.pinch_plant import PinchContact, PinchSupport
from bionic_reflex.scenario.fields import ConfigError

ShapeName = Literal["cylinder", "box", "rounded-box", "ellipse"]
SHAPES = ("cylinder", "box", "rounded-box", "ellipse")
PAPER_COUPLING = ((1.0, -0.8, 0.0), (1.0, 0.0, -1.2))


@dataclass(frozen=True)
class PinchObjectSection:
    """The object.

    Parameters
    ----------
    shape : {"cylinder", "box", "rounded-box", "ellipse"}
    radius_m : float
        The cylinder's radius (m).
    half_width_m, half_height_m, corner_radius_m : float
        The box's half-extents and corner radius (m); a "box" has no rounding.
    semi_axis_x_m, semi_axis_y_m : float
        The ellipse's semi-axes, horizontal and vertical (m).
    mass_times_s, mass_kg : tuple of float
        The mass schedule (s, kg): load steps.
    """

    shape: ShapeName = "cylinder"
    radius_m: float = param(0.02, range=Range(1e-3, 0.2))
    half_width_m: float = param(0.02, range=Range(1e-3, 0.2))
    half_height_m: float = param(0.03, range=Range(1e-3, 0.2))
    corner_radius_m: float = param(0.005, range=Range(0.0, 0.2))
    semi_axis_x_m: float = param(0.02, range=Range(1e-3, 0.2))
    semi_axis_y_m: float = param(0.03, range=Range(1e-3, 0.2))
    mass_times_s: tuple[float, ...] = param((0.0,), range=Range(0.0, 1e6))
    mass_kg: tuple[float, ...] = param((0.05,), range=Range(1e-4, 100.0))


@dataclass(frozen=True)
class PinchFingerSection:
    """One finger (the paper's by default).

    Parameters
    ----------
    link_lengths_m, link_masses_kg : tuple of float
        The chain (m, kg).
    coupling_matrix : tuple of tuple of float
        ``A`` of ``A q = 0`` (rows, one column per joint).
    actuation_vector : tuple of float
        ``r`` (one entry per joint).
    pad_radius_m : float
        The fingertip pad's radius (m).
    design_angle_rad : float
        Angle at which the pad meets the design aperture's edge (rad).
    grasp_height_m : float
        Height of that meeting point above the object's centre (m): unequal heights make a
        tilted grasp, whose squeeze turns the object.
    initial_angle_rad : float
        The open finger's angle at the start (rad).
    max_angle_rad : float
        The actuated joint's limit (rad): a finger that would touch the object only beyond it
        cannot close on it.
    passive_stiffness_n_m_per_rad : float
        Joint spring on independent coordinates after the first (N m/rad).
    force_law : {"paper", "robust"}
        The finger's force loop: the paper's impedance law or the robust one (its gains in
        ``[robust_force]``).
    """

    link_lengths_m: tuple[float, ...] = param(PAPER_LINK_LENGTHS_M, range=Range(1e-4, 1.0))
    link_masses_kg: tuple[float, ...] = param(PAPER_LINK_MASSES_KG, range=Range(0.0, 10.0))
    coupling_matrix: tuple[tuple[float, ...], ...] = param(PAPER_COUPLING, range=Range(-1e3, 1e3))
    actuation_vector: tuple[float, ...] = param((1.0, 0.0, 0.0), range=Range(-1e3, 1e3))
    pad_radius_m: float = param(0.005, range=Range(0.0, 0.05))
    design_angle_rad: float = param(0.5, range=Range(-math.pi, math.pi))
    grasp_height_m: float = param(0.0, range=Range(-0.1, 0.1))
    initial_angle_rad: float = param(0.2, range=Range(-math.pi, math.pi))
    max_angle_rad: float = param(1.2, range=Range(-math.pi, math.pi))
    passive_stiffness_n_m_per_rad: float = param(0.05, range=Range(0.0, 1e3))
    force_law: str = "paper"


@dataclass(frozen=True)
class PinchSimulationSection:
    """Numerics and the hand's aperture.

    Parameters
    ----------
    duration_s : float
        Simulated time (s).
    control_period_s : float
        Controller period (s).
    integration_substeps : int
        RK4 steps per control period.
    record_period_s : float
        Sampling period of the result (s).
    aperture_m : float
        The design distance between the pads' surfaces (m); 0: the object's width.
    """

    duration_s: float = param(15.0, range=Range(0.0, 1e4, low_open=True))
    control_period_s: float = param(1e-3, range=Range(1e-6, 0.1))
    integration_substeps: int = param(2, range=Range(1, 10_000))
    record_period_s: float = param(1e-3, range=Range(1e-6, 10.0))
    aperture_m: float = param(0.0, range=Range(0.0, 0.5))


@dataclass(frozen=True)
class PinchConfig:
    """A complete pinch scenario."""

    name: str = "pinch"
    description: str = ""
    # "ideal", or "real-hand": each finger measures through the real-hand preset's sensors.
    conditions: str = "ideal"
    object: PinchObjectSection = field(default_factory=PinchObjectSection)
    finger: PinchFingerSection = field(default_factory=PinchFingerSection)
    thumb: PinchFingerSection = field(default_factory=PinchFingerSection)
    contact: PinchContact = field(default_factory=PinchContact)
    support: PinchSupport = field(default_factory=PinchSupport)
    impedance: ImpedanceGains = field(default_factory=ImpedanceGains)
    robust_force: RobustForceGains = field(default_factory=RobustForceGains)
    reflex: ReflexParams = field(default_factory=ReflexParams)
    grasp: GraspBalance = field(default_factory=GraspBalance)
    simulation: PinchSimulationSection = field(default_factory=PinchSimulationSection)

    def sections(self) -> dict[str, Any]:
        """Section name to section."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name not in ("name", "description", "conditions")
        }

    def with_overrides(self, overrides: dict[str, Any]) -> PinchConfig:
        """A copy with ``{"section.key": value}`` applied; :class:`ConfigError` names the key."""
        grouped: dict[str, dict[str, Any]] = {}
        for key, value in overrides.items():
            section, _, name = key.partition(".")
            if section not in self.sections() or not name:
                raise ConfigError(
                    f"{key}: unknown pinch section (one of {', '.join(self.sections())})"
                )
            known = {f.name for f in dataclasses.fields(self.sections()[section])}
            if name not in known:
                raise ConfigError(f"{key}: unknown key of [{section}]")
            grouped.setdefault(section, {})[name] = _coerce(value)
        changed = {}
        for section, values in grouped.items():
            try:
                changed[section] = replace(self.sections()[section], **values)
            except (ValueError, TypeError) as exc:
                raise ConfigError(f"{section}.{exc}") from None
        return replace(self, **changed)

    def check(self) -> None:
        """Check every section's ranges; :class:`ConfigError` names ``section.key``."""
        for section, value in self.sections().items():
            try:
                check_field_ranges(value)
            except ValueError as exc:
                raise ConfigError(f"{section}.{exc}") from None
            if section == "object" and value.shape not in SHAPES:
                raise ConfigError(f"object.shape must be one of {SHAPES}, got {value.shape!r}")
            if section in ("finger", "thumb") and value.force_law not in IMPEDANCE_LAWS:
                raise ConfigError(
                    f"{section}.force_law must be one of {IMPEDANCE_LAWS}, got {value.force_law!r}"
                )


def _coerce(value: Any) -> Any:
    """Lists from TOML or ``--set`` as tuples (nested for the coupling matrix)."""
    if isinstance(value, list):
        return tuple(_coerce(v) for v in value)
    return value

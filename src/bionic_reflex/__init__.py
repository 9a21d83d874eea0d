"""bionic-reflex: slip-reflex grip control of kinematically constrained fingers.

Implements Narkhede and Hazarika, "Bionic Reflex Control Strategy for Robotic Finger with
Kinematic Constraints": the planar finger's Euler-Lagrange model, its reduction under joint
coupling, the force-tracking impedance controller and the adaptive bionic reflex, with the
paper's scenarios, metrics and figures.

The model (:class:`FingerParams`, :class:`PlanarFinger`, :class:`CouplingConstraints`) imports
quickly; the closed-loop names below load the simulation on first use.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from bionic_reflex.constraints import CouplingConstraints, ReducedFinger
from bionic_reflex.finger import PlanarFinger
from bionic_reflex.params import FingerParams

try:
    __version__ = version("bionic-reflex")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

# Closed-loop API: name -> module, imported lazily.
_LAZY = {
    "BionicReflex": "bionic_reflex.controllers",
    "ForceTrackingImpedance": "bionic_reflex.controllers",
    "GripController": "bionic_reflex.controllers",
    "ImpedanceGains": "bionic_reflex.controllers",
    "Measurement": "bionic_reflex.controllers",
    "ReflexParams": "bionic_reflex.controllers",
    "ContactFace": "bionic_reflex.contact",
    "SpringContact": "bionic_reflex.contact",
    "SlippingObject": "bionic_reflex.friction",
    "GraspPlant": "bionic_reflex.plant",
    "Schedule": "bionic_reflex.schedule",
    "SimulationOptions": "bionic_reflex.simulate",
    "SimulationError": "bionic_reflex.simulate",
    "simulate": "bionic_reflex.simulate",
    "SimulationResult": "bionic_reflex.result",
    "ScenarioConfig": "bionic_reflex.config",
    "ConfigError": "bionic_reflex.config",
    "run_scenario": "bionic_reflex.runner",
}


def __getattr__(name: str) -> Any:
    """Import a closed-loop name on first use."""
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "CouplingConstraints",
    "FingerParams",
    "PlanarFinger",
    "ReducedFinger",
    "__version__",
    *sorted(_LAZY),
]

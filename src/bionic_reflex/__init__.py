"""bionic-reflex: slip-reflex grip control of kinematically constrained fingers.

Implements Narkhede and Hazarika, "Bionic Reflex Control Strategy for Robotic Finger with
Kinematic Constraints": the planar finger's Euler-Lagrange model, its reduction under joint
coupling, the force-tracking impedance controller and the adaptive bionic reflex, with the
paper's scenarios, metrics and figures.

Every public name is imported on first use, so ``import bionic_reflex`` itself is quick (the
command-line entry point relies on it to turn a Ctrl-C during start-up into one line).
"""

from importlib import import_module
from typing import Any

# First: configures numba's cache before any kernel is decorated (a read-only install must import).
from bionic_reflex import _numba_cache  # noqa: F401

# Public API: name -> module, imported lazily.
_LAZY = {
    "CouplingConstraints": "bionic_reflex.model.constraints",
    "ReducedFinger": "bionic_reflex.model.constraints",
    "PlanarFinger": "bionic_reflex.model.finger",
    "FingerParams": "bionic_reflex.model.params",
    "BionicReflex": "bionic_reflex.control",
    "ForceTrackingImpedance": "bionic_reflex.control",
    "GripController": "bionic_reflex.control",
    "ImpedanceGains": "bionic_reflex.control",
    "Measurement": "bionic_reflex.control",
    "ReflexParams": "bionic_reflex.control",
    "ContactFace": "bionic_reflex.model.contact",
    "SpringContact": "bionic_reflex.model.contact",
    "SlippingObject": "bionic_reflex.model.friction",
    "GraspPlant": "bionic_reflex.model.plant",
    "Schedule": "bionic_reflex.model.schedule",
    "SimulationOptions": "bionic_reflex.sim.simulate",
    "SimulationError": "bionic_reflex.sim.simulate",
    "SimulationInterrupted": "bionic_reflex.sim.simulate",
    "simulate": "bionic_reflex.sim.simulate",
    "SimulationResult": "bionic_reflex.sim.result",
    "SensorChannel": "bionic_reflex.conditions.sensors",
    "SensorModel": "bionic_reflex.conditions.sensors",
    "JointFriction": "bionic_reflex.model.joint_friction",
    "ScenarioConfig": "bionic_reflex.scenario.config",
    "ConfigError": "bionic_reflex.scenario.config",
    "run_scenario": "bionic_reflex.runner",
    "run_sweep": "bionic_reflex.runner",
    "load_spec": "bionic_reflex.study.sweep_spec",
    "run_tune": "bionic_reflex.runner",
    "load_tune_spec": "bionic_reflex.study.tune_spec",
}


def __getattr__(name: str) -> Any:
    """Import a public name on first use."""
    if name == "__version__":  # importlib.metadata is slow to import: only when asked
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("bionic-reflex")
        except PackageNotFoundError:  # running from a source tree without installation
            return "0.0.0+unknown"
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["__version__", *sorted(_LAZY)]

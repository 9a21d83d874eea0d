"""Discrete-time controllers: force-tracking impedance, bionic reflex, and their composition."""

from bionic_reflex.controllers.base import Controller, Measurement
from bionic_reflex.controllers.grip import GripCommand, GripController, GripState
from bionic_reflex.controllers.impedance import (
    GAIN_UNITS,
    ForceTrackingImpedance,
    ImpedanceGains,
    ImpedanceState,
)
from bionic_reflex.controllers.reflex import BionicReflex, ReflexParams, ReflexState

__all__ = [
    "GAIN_UNITS",
    "BionicReflex",
    "Controller",
    "ForceTrackingImpedance",
    "GripCommand",
    "GripController",
    "GripState",
    "ImpedanceGains",
    "ImpedanceState",
    "Measurement",
    "ReflexParams",
    "ReflexState",
]

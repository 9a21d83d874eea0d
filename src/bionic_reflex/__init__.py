"""bionic-reflex: slip-reflex grip control of kinematically constrained fingers.

Implements Narkhede and Hazarika, "Bionic Reflex Control Strategy for Robotic Finger with
Kinematic Constraints": the planar finger's Euler-Lagrange model, its reduction under joint
coupling, the force-tracking impedance controller and the adaptive bionic reflex.
"""

from importlib.metadata import PackageNotFoundError, version

from bionic_reflex.constraints import CouplingConstraints, ReducedFinger
from bionic_reflex.finger import PlanarFinger
from bionic_reflex.params import FingerParams

try:
    __version__ = version("bionic-reflex")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = [
    "CouplingConstraints",
    "FingerParams",
    "PlanarFinger",
    "ReducedFinger",
    "__version__",
]

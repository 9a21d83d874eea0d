"""The C export of the pinch: each finger's force loop as its own C controller.

In the pinch (:mod:`bionic_reflex.control.grasp`) each finger runs the single finger's grip
controller, built without a reflex, whose desired force the grasp layer sets every period
through a one-entry desired-force schedule. Each finger's controller is exported with
:func:`~bionic_reflex.export.c_export.export_controller`, as for the single finger, into a
directory of its own (``finger/``, ``thumb/``). The host plays the grasp layer: it keeps a
copy of each finger's ``bionic_reflex_config`` (which is ``const``), and each period writes
the finger's demand into the copy's ``fd_values[0]`` (``fd_times`` is ``{0}``), calls
``bionic_reflex_step`` with the copy and the finger's angle, rate and normal force (slip and
tangential force 0: the reflex is the grasp layer's), then adds its gravity compensation and
saturates the torque, as :func:`~bionic_reflex.control.grasp.finger_step` does. The two
fingers' step code is the same; only their configs differ.

Not exported: the grasp layer itself (the two reflexes, the balance and the gravity
compensation of :mod:`bionic_reflex.control.grasp`).
"""

from __future__ import annotations

from pathlib import Path

from bionic_reflex.control.grasp import PinchController
from bionic_reflex.export.c_export import HEADER_NAME, SOURCE_NAME, ExportedController
from bionic_reflex.export.c_export import export_controller as _export_one

# The fingers, in the order of the pinch's records; each one's subdirectory.
FINGERS = ("finger", "thumb")


def export_pinch(
    controller: PinchController, scenario: str, version: str, precision: str = "double"
) -> dict[str, ExportedController]:
    """The C99 files of each finger's controller, by finger name (:data:`FINGERS`).

    Raises
    ------
    ExportError
        As :func:`~bionic_reflex.export.c_export.export_controller`, for either finger.
    """
    exported = {}
    for name in FINGERS:
        grip = getattr(controller, name)
        if len(grip.desired_force_n.arrays()[1]) != 1:  # the grasp layer writes one entry
            raise ValueError(f"{name}: expected a one-entry desired-force schedule")
        exported[name] = _export_one(grip, f"{scenario}, {name}", version, precision)
    return exported


def pinch_targets(directory: str | Path) -> list[Path]:
    """The files :func:`write_pinch` writes into ``directory``."""
    out = Path(directory)
    return [out / name / file for name in FINGERS for file in (HEADER_NAME, SOURCE_NAME)]


def write_pinch(exported: dict[str, ExportedController], directory: str | Path) -> list[Path]:
    """Write each finger's files into ``directory/NAME/`` (created); return their paths.

    Each finger's pair appears whole or not at all
    (:meth:`~bionic_reflex.export.c_export.ExportedController.write`).
    """
    written: list[Path] = []
    for name, files in exported.items():
        sub = Path(directory) / name
        sub.mkdir(exist_ok=True)
        written.extend(files.write(sub))
    return written

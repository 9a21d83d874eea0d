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

The grasp layer itself (the two reflexes, the balance and the gravity compensation) is
exported beside them (:mod:`bionic_reflex.export.pinch_grasp`): its step gives each finger's
demand, its gravity function the torque to add. It carries the paper's reflex and the balance
without centring; with another reflex law or the centring on, the fingers' controllers are
exported alone and the export says why.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from bionic_reflex.export.c_export import HEADER_NAME, SOURCE_NAME, ExportedController
from bionic_reflex.export.c_export import export_controller as _export_one
from bionic_reflex.export.pinch_grasp import (
    GRASP_HEADER,
    GRASP_SOURCE,
    GraspNotExportableError,
    export_grasp,
)
from bionic_reflex.scenario.pinch_build import BuiltPinch
from bionic_reflex.sim.result import atomic_writer, write_file_set

# The fingers, in the order of the pinch's records; each one's subdirectory.
FINGERS = ("finger", "thumb")


@dataclass(frozen=True)
class PinchExport:
    """Each finger's controller (by name, :data:`FINGERS`) and the grasp layer's C text.

    ``grasp_header`` and ``grasp_source`` are None when the config uses a part of the grasp
    layer the C export does not carry; ``grasp_note`` then says which (naming the key).
    """

    fingers: dict[str, ExportedController]
    grasp_header: str | None
    grasp_source: str | None
    grasp_note: str | None = None


def export_pinch(
    built: BuiltPinch, scenario: str, version: str, precision: str = "double"
) -> PinchExport:
    """The C99 files of a built pinch: each finger's controller and the grasp layer.

    Raises
    ------
    ExportError
        As :func:`~bionic_reflex.export.c_export.export_controller`, for either finger.
    GraspExportError
        If the grasp layer cannot be translated. A config whose grasp layer the export does
        not carry (:func:`~bionic_reflex.export.pinch_grasp.exportable_reason`) gives the
        fingers' controllers only, with the reason in ``grasp_note``.
    """
    fingers = {}
    for name in FINGERS:
        grip = getattr(built.controller, name)
        if len(grip.desired_force_n.arrays()[1]) != 1:  # the grasp layer writes one entry
            raise ValueError(f"{name}: expected a one-entry desired-force schedule")
        fingers[name] = _export_one(grip, f"{scenario}, {name}", version, precision)
    try:
        header, source = export_grasp(built, scenario, version)
    except GraspNotExportableError as exc:  # the fingers' controllers are still exported
        return PinchExport(fingers, None, None, str(exc))
    return PinchExport(fingers, header, source)


def pinch_targets(directory: str | Path, exported: PinchExport) -> list[Path]:
    """The files :func:`write_pinch` writes into ``directory``."""
    out = Path(directory)
    fingers = [out / name / file for name in FINGERS for file in (HEADER_NAME, SOURCE_NAME)]
    if exported.grasp_header is None:
        return fingers
    return [out / GRASP_HEADER, out / GRASP_SOURCE, *fingers]


def _text(content: str) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        with atomic_writer(path) as handle:
            handle.write(content)

    return write


def write_pinch(exported: PinchExport, directory: str | Path) -> list[Path]:
    """Write the grasp layer into ``directory``, each finger's files into ``directory/NAME/``.

    The finger directories are created. Returns the paths (:func:`pinch_targets`' order). Each
    pair (the grasp layer's, each finger's) appears whole or not at all.
    """
    out = Path(directory)
    written: list[Path] = []
    if exported.grasp_header is not None and exported.grasp_source is not None:
        grasp = {GRASP_HEADER: exported.grasp_header, GRASP_SOURCE: exported.grasp_source}
        written = write_file_set(out, {name: _text(text) for name, text in grasp.items()})
    for name, files in exported.fingers.items():
        sub = out / name
        sub.mkdir(exist_ok=True)
        written.extend(files.write(sub))
    return written

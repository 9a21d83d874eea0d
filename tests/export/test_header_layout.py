"""The exported header's layout comments and sizes agree with the declared layouts.

The header is parsed as text: every ``#define BIONIC_REFLEX_STATE_*`` offset and block size,
every ``[i] NAME`` / ``[i..j] NAME`` line of a parameter array's comment, the arrays' lengths
and the number of values the source initialises each array with, against the controller's
layouts (:meth:`~bionic_reflex.control.grip.GripController.kernel_layouts`).
"""

from __future__ import annotations

import re

import pytest

from bionic_reflex.control.layout import Slot
from bionic_reflex.export.c_export import ExportError, export_controller
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import resolve

_DEFINE = re.compile(r"^#define BIONIC_REFLEX_(\w+) (\d+)\b", re.M)
_SLOT_LINE = re.compile(r"^\s*(?:/\*|\*) \[(\d+)(?:\.\.(\d+))?\] ([A-Z0-9_]+)\b")
_ARRAY_FIELD = re.compile(r"^\s*bionic_reflex_real (\w+)\[BIONIC_REFLEX_N_(\w+)\];")


def _array_comments(header: str) -> dict[str, list[tuple[int, int, str]]]:
    """``{array: [(first index, last index, NAME), ...]}`` from the params struct's comments."""
    found: dict[str, list[tuple[int, int, str]]] = {}
    pending: list[tuple[int, int, str]] = []
    for line in header.splitlines():
        slot = _SLOT_LINE.match(line)
        if slot:
            first = int(slot.group(1))
            last = int(slot.group(2)) if slot.group(2) else first
            pending.append((first, last, slot.group(3)))
            continue
        field = _ARRAY_FIELD.match(line)
        if field:
            if pending:
                found[field.group(1)] = pending
            pending = []
    return found


def _initialiser_lengths(source: str) -> dict[str, int]:
    return {
        name: len(values.split(","))
        for name, values in re.findall(r"/\* (\w+) \*/ \{([^}]*)\}", source)
    }


@pytest.mark.parametrize(
    "scenario", ["slip-reflex", "slip-reflex-real-hand-robust", "step-response"]
)
def test_header_comments_and_sizes_match_the_layouts(scenario: str) -> None:
    controller = build(resolve(scenario)).controller
    layouts = controller.kernel_layouts()
    exported = export_controller(controller, scenario, "test")
    defines = dict(_DEFINE.findall(exported.header))
    lengths = _initialiser_lengths(exported.source)

    state = layouts["state"]
    assert int(defines["N_STATE"]) == state.size == exported.n_state
    assert lengths["initial_state"] == state.size
    state_defines = {
        k[len("STATE_") :]: int(v)
        for k, v in defines.items()
        if k.startswith("STATE_") and not k.endswith("_SIZE")
    }
    assert state_defines == {slot.name.upper(): offset for offset, slot in state.entries()}
    for slot in state.slots:
        size = defines.get(f"STATE_{slot.name.upper()}_SIZE")
        assert (int(size) if size else 1) == slot.size, slot.name

    comments = _array_comments(exported.header)
    arrays = {"imp": layouts["imp"], "reflex": layouts["reflex"], "limits": layouts["limits"]}
    arrays["initial_state"] = state
    assert set(comments) == set(arrays)
    for name, layout in arrays.items():
        assert int(defines[f"N_{name.upper()}"]) == layout.size == lengths[name], name
        expected = [
            (offset, offset + slot.size - 1, slot.name.upper()) for offset, slot in layout.entries()
        ]
        assert comments[name] == expected, name
        # The comment's slots tile the array: no gap, no overlap, nothing past its end.
        covered = [i for first, last, _ in comments[name] for i in range(first, last + 1)]
        assert covered == list(range(layout.size)), name


def test_the_parser_sees_a_wrong_comment_and_export_rejects_a_wrong_layout(monkeypatch) -> None:
    controller = build(resolve("slip-reflex")).controller
    exported = export_controller(controller, "slip-reflex", "test")
    good = _array_comments(exported.header)["imp"]
    moved = exported.header.replace("* [3] F_ON", "* [4] F_ON")
    assert _array_comments(moved)["imp"] != good
    layouts = controller.kernel_layouts()
    wrong = dict(layouts, limits=layouts["limits"].extend(Slot("extra")))
    monkeypatch.setattr(type(controller), "kernel_layouts", lambda self: wrong)
    with pytest.raises(ExportError, match="'limits' holds 5 values; its layout declares 6"):
        export_controller(controller, "slip-reflex", "test")

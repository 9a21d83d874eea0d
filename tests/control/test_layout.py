"""Layouts of the packed vectors: offsets, sizes, packing by name, and the laws' declarations."""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.control import grip, robust_force, robust_reflex
from bionic_reflex.control.grip_state import GRIP_STATE, LIMITS
from bionic_reflex.control.impedance import IMPEDANCE_PARAMS, PAPER_IMPEDANCE_PARAMS
from bionic_reflex.control.layout import Layout, Slot
from bionic_reflex.control.load_reflex import LOAD_REFLEX_PARAMS, LOAD_REFLEX_STATE
from bionic_reflex.control.reflex import PAPER_REFLEX_PARAMS, REFLEX_PARAMS
from bionic_reflex.control.robust_force import ROBUST_FORCE_PARAMS
from bionic_reflex.control.robust_reflex import ROBUST_REFLEX_PARAMS
from bionic_reflex.control.robust_reflex_state import HISTORY_LENGTH


def test_offsets_and_size_follow_the_slots_end_to_end() -> None:
    layout = Layout(Slot("a"), Slot("b", size=3, unit="N"), Slot("c"))
    assert layout.offsets("a", "b", "c") == (0, 1, 4)
    assert layout.size == 5
    assert [(o, s.name) for o, s in layout.entries()] == [(0, "a"), (1, "b"), (4, "c")]


def test_extend_keeps_the_base_offsets_and_compose_concatenates() -> None:
    base = Layout(Slot("a"), Slot("b", size=2))
    more = base.extend(Slot("c"))
    assert more.offsets("a", "b", "c") == (0, 1, 3)
    both = Layout.compose(base, Layout(Slot("d", size=4)))
    assert both.offset("d") == 3 and both.size == 7


def test_pack_and_unpack_by_name_round_trip() -> None:
    layout = Layout(Slot("a"), Slot("b", size=2), Slot("c"))
    packed = layout.pack({"b": (2.0, 3.0), "c": 4.0})
    assert packed == (0.0, 2.0, 3.0, 4.0)
    assert layout.unpack(packed) == {"a": 0.0, "b": (2.0, 3.0), "c": 4.0}


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: Layout(Slot("a"), Slot("a")), "appears twice"),
        (lambda: Slot("A"), "lower-case"),
        (lambda: Slot("a", size=0), "size"),
        (lambda: Layout(Slot("a")).offset("z"), "no slot 'z'"),
        (lambda: Layout(Slot("a", size=2)).pack({"a": (1.0,)}), "holds 2 values"),
        (lambda: Layout(Slot("a")).unpack((1.0, 2.0)), "holds 1 values"),
    ],
)
def test_bad_layouts_and_values_are_rejected_by_name(call, message: str) -> None:
    with pytest.raises((ValueError, KeyError), match=message):
        call()


def test_the_laws_extend_the_paper_layouts_after_the_law_id() -> None:
    assert PAPER_IMPEDANCE_PARAMS.offset("law") == IMPEDANCE_PARAMS.size
    assert ROBUST_FORCE_PARAMS.slots[: PAPER_IMPEDANCE_PARAMS.size] == PAPER_IMPEDANCE_PARAMS.slots
    assert PAPER_REFLEX_PARAMS.offset("law") == REFLEX_PARAMS.size
    assert ROBUST_REFLEX_PARAMS.slots[: PAPER_REFLEX_PARAMS.size] == PAPER_REFLEX_PARAMS.slots
    # The kernels' constants are the layouts' offsets.
    assert robust_force._T_PRESS == ROBUST_FORCE_PARAMS.size - 1
    assert robust_reflex._FF_MAX == ROBUST_REFLEX_PARAMS.size - 1
    assert grip._X_HISTORY + HISTORY_LENGTH == grip._L_BASE
    assert grip._L_BASE + LOAD_REFLEX_STATE.size == GRIP_STATE.size == grip.N_STATE
    assert LOAD_REFLEX_PARAMS.slots[: PAPER_REFLEX_PARAMS.size] == PAPER_REFLEX_PARAMS.slots
    assert grip._ANGLE_LIM == 0 and grip._SLIP_LIM == LIMITS.size - 1


def test_the_packed_vectors_have_their_layouts_sizes() -> None:
    from bionic_reflex.scenario.build import build
    from bionic_reflex.scenario.registry import resolve

    for name in ("slip-reflex", "slip-reflex-real-hand-robust"):
        controller = build(resolve(name)).controller
        layouts = controller.kernel_layouts()
        args = dict(zip(("imp", "reflex"), controller.kernel_args()[:2], strict=True))
        args["limits"] = controller.kernel_args()[-1]
        for key, value in args.items():
            assert value.size == layouts[key].size, (name, key)
        state = controller.packed_state(controller.init(True))
        assert state.size == layouts["state"].size
        assert np.array_equal(controller.packed_state(controller.unpack_state(state)), state)

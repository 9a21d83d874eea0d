"""Named layouts of the float vectors that compiled code reads and updates.

The compiled controller keeps its state and parameters in flat float arrays (numba sees an
array index as a compile-time constant). A :class:`Layout` declares such a vector once: the name,
size, unit and meaning of each :class:`Slot`, in order. Everything else is computed from it:
the offsets the kernels use (module-level ints, ``_A_HAT = GRIP_STATE.offset("a_hat")``), the
total size, packing and unpacking by name for the Python views, and the index comments and sizes
of the exported C header. A law whose vector extends another's declares only what it adds
(:meth:`Layout.extend`), so the shared part keeps its offsets.

Pure Python: no numpy, no numba, so any layer may import it.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

_NAME = re.compile(r"[a-z][a-z0-9_]*")


@dataclass(frozen=True)
class Slot:
    """One named entry of a layout: a scalar (``size`` 1) or a block of ``size`` floats.

    Parameters
    ----------
    name : str
        Lower-case identifier, unique within the layout (also the C macro's stem).
    size : int
        Number of floats (>= 1).
    unit : str
        SI unit of the value(s), ``""`` for a pure number or a flag.
    doc : str
        What the value is, in a few words.
    """

    name: str
    size: int = 1
    unit: str = ""
    doc: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name):
            raise ValueError(f"slot name must be a lower-case identifier, got {self.name!r}")
        if not isinstance(self.size, int) or isinstance(self.size, bool) or self.size < 1:
            raise ValueError(f"slot {self.name!r}: size must be an integer >= 1, got {self.size!r}")


@dataclass(frozen=True, init=False)
class Layout:
    """An ordered set of slots laid end to end in one float vector.

    ``Layout(Slot("a"), Slot("b", 3))`` puts ``a`` at 0 and ``b`` at 1..3; its size is 4.
    """

    slots: tuple[Slot, ...]
    if TYPE_CHECKING:  # derived in __init__; not dataclass fields (no repr, eq or hash)
        _offsets: dict[str, int]
        _size: int
        _names: tuple[str, ...]
        _by_name: dict[str, Slot]
        _entries: tuple[tuple[int, Slot], ...]

    def __init__(self, *slots: Slot) -> None:
        offsets: dict[str, int] = {}
        position = 0
        for slot in slots:
            if not isinstance(slot, Slot):
                raise TypeError(f"a layout holds Slot objects, got {slot!r}")
            if slot.name in offsets:
                raise ValueError(f"slot {slot.name!r} appears twice in the layout")
            offsets[slot.name] = position
            position += slot.size
        object.__setattr__(self, "slots", tuple(slots))
        object.__setattr__(self, "_offsets", offsets)
        object.__setattr__(self, "_size", position)
        # Looked up every control period by the Python views (pack, unpack): computed once.
        object.__setattr__(self, "_names", tuple(slot.name for slot in slots))
        object.__setattr__(self, "_by_name", {slot.name: slot for slot in slots})
        object.__setattr__(self, "_entries", tuple((offsets[s.name], s) for s in slots))

    @property
    def size(self) -> int:
        """Total number of floats."""
        return self._size

    @property
    def names(self) -> tuple[str, ...]:
        """The slots' names, in order."""
        return self._names

    def offset(self, name: str) -> int:
        """Index of the first float of slot ``name``; KeyError naming the known slots."""
        try:
            return self._offsets[name]
        except KeyError:
            known = ", ".join(self.names)
            raise KeyError(f"no slot {name!r} in the layout (slots: {known})") from None

    def offsets(self, *names: str) -> tuple[int, ...]:
        """:meth:`offset` of each name, for unpacking into module constants."""
        return tuple(self.offset(name) for name in names)

    def slot(self, name: str) -> Slot:
        """The slot called ``name``."""
        self.offset(name)  # a KeyError naming the known slots
        return self._by_name[name]

    def entries(self) -> Iterator[tuple[int, Slot]]:
        """``(offset, slot)`` of each slot, in order."""
        yield from self._entries

    def extend(self, *slots: Slot | Layout) -> Layout:
        """The layout followed by ``slots`` (and the slots of any layout given)."""
        more: list[Slot] = []
        for item in slots:
            more.extend(item.slots if isinstance(item, Layout) else (item,))
        return Layout(*self.slots, *more)

    @classmethod
    def compose(cls, *layouts: Layout) -> Layout:
        """The layouts end to end; a name used twice is an error."""
        return cls(*(slot for layout in layouts for slot in layout.slots))

    def pack(self, values: Mapping[str, float | Sequence[float]]) -> tuple[float, ...]:
        """The vector with each named slot set from ``values`` and the others 0.

        A block slot takes a sequence of exactly its size. An unknown name is a KeyError.
        """
        out = [0.0] * self._size
        for name, value in values.items():
            start = self.offset(name)
            size = self._by_name[name].size
            if size == 1:  # the slot's size says which of the two types the value has
                out[start] = float(cast(float, value))
                continue
            block = [float(v) for v in cast(Sequence[float], value)]
            if len(block) != size:
                raise ValueError(f"slot {name!r} holds {size} values, got {len(block)}")
            out[start : start + size] = block
        return tuple(out)

    def unpack(self, vector: Sequence[float]) -> dict[str, float | tuple[float, ...]]:
        """Each slot's value(s) read from ``vector`` (of :attr:`size` floats), by name."""
        if len(vector) != self._size:
            raise ValueError(f"the layout holds {self._size} values, got {len(vector)}")
        # One conversion of the whole vector to Python floats (an array's own tolist, in C).
        tolist = getattr(vector, "tolist", None)
        floats = tolist() if callable(tolist) else [float(v) for v in vector]
        out: dict[str, float | tuple[float, ...]] = {}
        for start, slot in self._entries:
            if slot.size == 1:
                out[slot.name] = float(floats[start])
            else:
                out[slot.name] = tuple(map(float, floats[start : start + slot.size]))
        return out

    def describe(self, offset: int, slot: Slot) -> str:
        """``[i] NAME (unit): doc`` or ``[i..j] NAME ...`` for a block: one line of a C comment."""
        where = f"[{offset}]" if slot.size == 1 else f"[{offset}..{offset + slot.size - 1}]"
        text = f"{where} {slot.name.upper()}"
        if slot.unit:
            text += f" ({slot.unit})"
        if slot.doc:
            text += f": {slot.doc}"
        return text


# Each law's packed parameters carry the law's id after the paper's parameters, so that one
# compiled step serves every combination of laws (0: the paper's law, 1: the robust one).
LAW_ID = Slot("law", doc="the law's id: 0 paper, 1 robust")

"""The decorator of the compiled steps the simulation loop calls every control period.

The laws' and the sensors' steps (``control/``, ``conditions/``) are compiled as functions of
their own and called by the loop, not inlined into it: numba's IR-level inlining of them made
the loop's compilation take about 85 s of CPU instead of 20 s. They are compiled, as the loop
is, without numba's reference-counted runtime (``_nrt=False``): every array they get is the
caller's and they allocate nothing, and with the runtime on, each array handed to a called
step costs an atomic increment and decrement every period, which made the loop 20-55 % slower
than with the steps inlined (``benchmarks/bench_slip.py --against``: within 3 % without it).

The pinch plant's kernels (``model/pinch_*``) are compiled the same way: inlined, they made the
pinch loop's first compilation take about 70 s of CPU instead of 40 s, for no gain in its speed
(``benchmarks/bench_pinch.py``; the runs bit for bit the same).

This module is a leaf: it imports nothing of ours.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from numba import njit

if TYPE_CHECKING:
    from numba.core.decorators import _JITWrapper

# Typed loosely: ``_nrt`` is a private option numba's stubs do not list.
_STEP_OPTIONS: dict[str, Any] = {"cache": True, "_nrt": False}
step_jit: _JITWrapper = njit(**_STEP_OPTIONS)

__all__ = ["step_jit"]

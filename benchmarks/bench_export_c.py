"""Speed and stack of the exported C controller against the Python controller (issue 13).

Exports the ``slip-reflex`` controller (reflex on, in contact, adapting: every branch of the law
that runs on a hand during slip), then times, warm and in the same process:

1. the C step in a C loop (``bionic_reflex_step`` called 2 000 000 times by a small harness
   compiled with ``-O2``; the harness is not part of the export), double and float builds;
2. the compiled Python kernel ``grip_step`` in a numba loop (the same work without Python);
3. ``GripController.step`` called from Python (what a Python user pays per step);
4. ``CController.step``: the C step called from Python through ctypes.

The stack the controller needs comes from GCC's ``-fstack-usage`` on the exported file at
``-O2``, ``-Os`` and ``-O0``: where the static kernels are inlined into ``bionic_reflex_step`` it
is that frame, otherwise the sum of all frames bounds it (libm's ``sincos``/``exp`` are not
included). Run: ``.venv/bin/python benchmarks/bench_export_c.py``.
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from bionic_reflex import __version__
from bionic_reflex.control import Measurement
from bionic_reflex.control.grip import grip_step
from bionic_reflex.export.c_export import SOURCE_NAME, export_controller
from bionic_reflex.export.native import STRICT_FLAGS, CController, compile_shared
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import REGISTRY

N_C = 2_000_000
N_PY = 20_000

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <time.h>
#include "bionic_reflex_controller.h"

int main(void)
{
    bionic_reflex_state s;
    bionic_reflex_measurement m;
    bionic_reflex_command c;
    struct timespec a, b;
    volatile double sink = 0.0;
    long k, n = %(n)d;
    bionic_reflex_init(&bionic_reflex_config, &s, 1);
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (k = 0; k < n; ++k) {
        m.time_s = (bionic_reflex_real)(5.0 + 1e-4 * (double)(k %% 10000));
        m.theta1_rad = (bionic_reflex_real)(0.5003 + 1e-5 * (double)(k & 7));
        m.theta1_rate_rad_s = (bionic_reflex_real)(1e-3 * (double)(k & 3));
        m.contact_force_n = (bionic_reflex_real)(0.49 + 1e-3 * (double)(k & 15));
        m.slip_velocity_m_s = (bionic_reflex_real)(2e-3 + 1e-4 * (double)(k & 31));
        bionic_reflex_step(&bionic_reflex_config, &s, &m, &c);
        sink += c.actuator_torque_n_m;
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%%.3f\n", ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec))
           / (double)n);
    return sink == 12345.0;
}
"""


def _c_loop_ns(directory: Path, precision: str) -> float:
    (directory / "harness.c").write_text(HARNESS % {"n": N_C})
    exe = directory / f"harness_{precision}"
    define = ["-DBIONIC_REFLEX_FLOAT"] if precision == "float" else []
    subprocess.run(
        ["cc", "-std=c99", "-O2", *define, "-I", str(directory), "-o", str(exe),
         str(directory / "harness.c"), str(directory / SOURCE_NAME), "-lm"],
        check=True,
    )  # fmt: skip
    return min(float(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)
               for _ in range(3))  # fmt: skip


def _stack_bytes(directory: Path, precision: str, level: str) -> dict[str, int]:
    """Stack frame of each function (bytes) from ``-fstack-usage`` at optimisation ``level``."""
    obj = directory / f"stack_{precision}{level}.o"
    define = ["-DBIONIC_REFLEX_FLOAT"] if precision == "float" else []
    subprocess.run(
        ["cc", *STRICT_FLAGS, level, "-fstack-usage", *define, "-c", SOURCE_NAME, "-o", obj.name],
        check=True,
        cwd=directory,
    )
    usage = {}
    for line in obj.with_suffix(".su").read_text().splitlines():
        where, size, _kind = line.split("\t")
        usage[where.rsplit(":", 1)[-1]] = int(size)
    return usage


def _stack_need(directory: Path, precision: str, level: str) -> str:
    """Frame of ``bionic_reflex_step`` if the kernels are inlined, else the sum of all frames.

    The sum bounds any call chain from ``bionic_reflex_step`` (each function appears at most
    once on the stack: the kernels do not recurse).
    """
    usage = _stack_bytes(directory, precision, level)
    kernels = [f for f in usage if f.startswith("br_")]
    if not kernels:
        return f"{usage['bionic_reflex_step']} B (kernels inlined)"
    chain = usage["bionic_reflex_step"] + sum(usage[f] for f in kernels)
    return f"<= {chain} B ({len(kernels)} kernels not inlined)"


def _python_kernel_ns(controller) -> float:
    args = controller.kernel_args()
    if len(args) != 15:  # the loop below spells the kernel's arguments out
        raise SystemExit(f"grip_step now takes {len(args)} kernel arguments; update this loop")

    @njit(_nrt=False)  # as the simulation loop: no reference counting of the arrays per step
    def loop(args, state, n):
        imp, rf, use, c_l, c_m, c_c, c_i, c_b, c_o, c_p, sp_t, sp_v, fd_t, fd_v, lim = args
        sink = 0.0
        for k in range(n):
            tau, _, _ = grip_step(
                imp, rf, use, c_l, c_m, c_c, c_i, c_b, c_o, c_p, sp_t, sp_v, fd_t, fd_v, lim,
                state, 5.0 + 1e-4 * (k % 10000), 0.5003 + 1e-5 * (k & 7), 1e-3 * (k & 3),
                0.49 + 1e-3 * (k & 15), 2e-3 + 1e-4 * (k & 31),
            )  # fmt: skip
            sink += tau
        return sink

    state = controller.packed_state(controller.init(True))
    loop(args, state.copy(), 10)
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        loop(args, state.copy(), N_C)
        best = min(best, (time.perf_counter() - start) / N_C * 1e9)
    return best


def _python_step_us(controller) -> float:
    state = controller.init(True)
    meas = [
        Measurement(5.0 + 1e-4 * k, 0.5003 + 1e-5 * (k & 7), 1e-3 * (k & 3),
                    0.49 + 1e-3 * (k & 15), 2e-3 + 1e-4 * (k & 31))
        for k in range(N_PY)
    ]  # fmt: skip
    start = time.perf_counter()
    for m in meas:
        _, state = controller.step(state, m)
    return (time.perf_counter() - start) / N_PY * 1e6


def main() -> None:
    built = build(REGISTRY["slip-reflex"])
    exported = export_controller(built.controller, "slip-reflex", __version__)
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        exported.write(directory)
        rows = []
        for precision in ("double", "float"):
            rows.append(
                (f"C step in a C loop ({precision})", f"{_c_loop_ns(directory, precision):.0f} ns")
            )
            for level in ("-O2", "-Os", "-O0"):
                need = _stack_need(directory, precision, level)
                rows.append((f"stack of bionic_reflex_step ({precision}, {level})", need))
        rows.append(
            (
                "compiled Python kernel grip_step, numba loop",
                f"{_python_kernel_ns(built.controller):.0f} ns",
            )
        )
        rows.append(
            ("GripController.step from Python", f"{_python_step_us(built.controller):.2f} us")
        )
        c = CController(compile_shared(directory, "double"), exported, built.controller, "double")
        rows.append(("CController.step from Python (ctypes)", f"{_python_step_us(c):.2f} us"))
    width = max(len(r[0]) for r in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}")


if __name__ == "__main__":
    main()

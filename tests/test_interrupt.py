"""Ctrl-C stops a run cleanly: SIGINT sent to a real ``bionic-reflex run`` process.

The contract (cli.py, sim/simulate.py call_interruptibly, backends/mujoco_sim.py): while the
compiled loop or MuJoCo's loop runs, SIGINT stops the run within a control period or so; the
process exits with status 130 and one stderr line "interrupted at t = ... s; nothing written",
with no traceback and no file written. The latency itself is measured in
benchmarks/bench_interrupt.py.

No sleep decides when the signal lands: the child is the console script's ``main`` with a probe
that prints a marker once the loop has run past its first period (the compiled loop has written
its second record; MuJoCo's loop steps the controller at t > 0), and the signal is sent when the
marker is read. However loaded the machine, the signal then reaches the loop itself, a minute or
more before the run would end; the timeouts below only keep a broken run from hanging the suite.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from bionic_reflex.progress import COMPILE_NOTICE

# Long runs: slip-reflex with 2000 integration steps per control period takes about a minute;
# on MuJoCo, 100 s of simulated time takes about as long.
LONG_RUNS = {
    "builtin": ["slip-reflex", "--set", "simulation.integration_substeps=2000"],
    "mujoco": ["slip-reflex", "--backend", "mujoco", "--set", "simulation.duration_s=100"],
}
LINE = re.compile(r"^bionic-reflex: interrupted at t = ([0-9.e+-]+) s; nothing written$")
MARKER = "probe: inside the loop"
HANG_GUARD_S = 600.0  # kills a child that never reaches its loop or ignores the signal

# Run in the child: install the probe for the backend in argv[1], then the console script.
PROBE = f"""
import sys, threading, time
import numpy as np

def arrays(value, depth=0):
    if isinstance(value, np.ndarray):
        yield value
    elif isinstance(value, (tuple, list)) and depth < 4:
        for item in value:
            yield from arrays(item, depth + 1)

def builtin():
    from bionic_reflex.sim import simulate as sim
    real = sim.call_interruptibly
    rows = len(sim.RESULT_ROWS)
    time_row = sim.RESULT_ROWS.index("time_s")

    def watched(kernel, stop, *args):
        out = [a for a in arrays(args) if a.ndim == 2 and a.shape[0] == rows and a.shape[1] > 1]
        if len(out) != 1:
            raise RuntimeError("probe: the loop's output array is not among its arguments")
        done = threading.Event()

        def watch():
            while not done.is_set():
                if not np.isnan(out[0][time_row, 1]):  # the second record: t > 0 reached
                    print({MARKER!r}, flush=True)
                    return
                time.sleep(0.001)

        threading.Thread(target=watch, daemon=True).start()
        try:
            return real(kernel, stop, *args)
        finally:
            done.set()

    sim.call_interruptibly = watched

def mujoco():
    from bionic_reflex.control.grip import GripController
    real = GripController.step

    def watched(self, state, measurement):
        if measurement.time_s > 0.0 and not getattr(watched, "told", False):
            watched.told = True
            print({MARKER!r}, flush=True)
        return real(self, state, measurement)

    GripController.step = watched

{{"builtin": builtin, "mujoco": mujoco}}[sys.argv.pop(1)]()
from bionic_reflex._entry import main
sys.exit(main())
"""


def _interrupt(backend: str, out: Path) -> tuple[int, str, str]:
    """Start a long run, send SIGINT once it is inside its loop, return (status, out, err)."""
    proc = subprocess.Popen(
        [sys.executable, "-c", PROBE, backend, "run", *LONG_RUNS[backend], "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # SIGINT at its default in the child: a suite started in the background (a shell's
        # `&`) ignores it, and a child inheriting that would run on to its end.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    guard = threading.Timer(HANG_GUARD_S, proc.kill)
    guard.start()
    try:
        first = proc.stdout.readline()  # printed just before the run starts
        assert first.startswith("running slip-reflex"), first + proc.stderr.read()
        marker = proc.stdout.readline()
        assert marker.strip() == MARKER, marker + proc.stderr.read()
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate()
    finally:
        guard.cancel()
        if proc.poll() is None:  # pragma: no cover - the signal was ignored
            proc.kill()
            proc.communicate()
    return proc.returncode, first + marker + stdout, stderr


@pytest.mark.parametrize("backend", sorted(LONG_RUNS))
def test_sigint_stops_a_running_simulation(backend, tmp_path):
    """SIGINT inside the loop: exit 130, one line naming a time reached > 0 s, no traceback,
    nothing written.

    Fails if the compiled loop holds the signal until it finishes (issue 8: only SIGKILL
    stopped it), if a KeyboardInterrupt traceback is printed, or if files appear.
    """
    out = tmp_path / "out"
    status, stdout, stderr = _interrupt(backend, out)
    assert status == 130, stderr
    lines = stderr.strip().splitlines()
    # In a fresh tree the child compiles the kernels first and says so before the run.
    if lines and lines[0] == f"bionic-reflex: {COMPILE_NOTICE}":
        lines = lines[1:]
    assert len(lines) == 1, stderr
    match = LINE.match(lines[0])
    assert match, lines[0]
    assert "wrote" not in stdout
    assert not out.exists() or list(out.iterdir()) == []
    assert 0.0 < float(match.group(1)) < 100.0


STARTING = "bionic-reflex: interrupted while starting; nothing written"


def test_ctrl_c_while_the_cli_is_imported_is_one_line(monkeypatch, capsys):
    """A KeyboardInterrupt raised while the console script imports the CLI (numba, NumPy, the
    kernels: about a second) ends as one line and status 130, no traceback (issue 8's last
    gap). Deterministic: the interrupt is raised by the import itself, not timed with a signal.

    Fails if the entry point imports the CLI outside its guard.
    """
    import builtins

    from bionic_reflex import _entry

    real_import = builtins.__import__

    def interrupted(name, *args, **kwargs):
        if name == "bionic_reflex.cli":
            raise KeyboardInterrupt
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(sys.modules, "bionic_reflex.cli", raising=False)
    monkeypatch.setattr(builtins, "__import__", interrupted)
    assert _entry.main() == 130
    assert capsys.readouterr().err.strip().splitlines() == [STARTING]


def test_importing_the_package_loads_no_numba():
    """The guard covers the import of the CLI; what runs before it, ``import bionic_reflex``,
    must stay quick, with no numba or NumPy (a fresh interpreter, so nothing is cached).

    Fails if the package's ``__init__`` imports a module eagerly again.
    """
    code = (
        "import sys, bionic_reflex._entry; "
        "print(sorted(m for m in ('numba', 'numpy', 'scipy') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"

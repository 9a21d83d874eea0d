"""Progress on slow work: the compile notice sees whether a kernel's machine code is cached,
prints once, and the progress display stays quiet on quick work and reports on long work; the
MuJoCo loop calls its progress hook up to the run's duration."""

from __future__ import annotations

import importlib
import io
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from bionic_reflex import _numba_cache, progress
from bionic_reflex.progress import COMPILE_NOTICE, Progress

SRC = Path(__file__).resolve().parents[1] / "src"
KERNEL = textwrap.dedent(
    """
    from numba import njit

    @njit(cache=True)
    def twice(x):
        return 2.0 * x

    @njit(cache=True, inline="always")
    def inlined(x):
        return x
    """
)
CHECK = "import sys; sys.path.insert(0, {path!r}); import probe_kernels as k; "


def _uncached(tmp_path: Path, then: str = "") -> str:
    code = CHECK.format(path=str(tmp_path)) + (
        "from bionic_reflex._numba_cache import uncached_kernels as u; "
        f"{then}print(u('probe_kernels'))"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip().splitlines()[-1]


def test_uncached_kernels_sees_the_cache_on_disk(tmp_path) -> None:
    (tmp_path / "probe_kernels.py").write_text(KERNEL, encoding="utf-8")
    # Fresh: the kernel has no machine code; the inlined function never counts.
    assert _uncached(tmp_path) == "['probe_kernels.twice']"
    # Compiled in this process: no longer waiting to compile.
    assert _uncached(tmp_path, then="k.twice(1.0); ") == "[]"
    # A new process finds the machine code the last one cached.
    assert _uncached(tmp_path) == "[]"
    # Edited source: numba's index is stale, the kernel compiles again.
    (tmp_path / "probe_kernels.py").write_text(KERNEL + "\n# edited\n", encoding="utf-8")
    os.utime(tmp_path / "probe_kernels.py", (1e9, 1e9))
    assert _uncached(tmp_path) == "['probe_kernels.twice']"


def test_the_simulation_kernels_are_found() -> None:
    """The default prefix covers the simulation loop: without it the notice would never show."""
    import numba

    import bionic_reflex.sim.simulate as simulate

    kernels = [
        name
        for name, obj in vars(simulate).items()
        if isinstance(obj, numba.core.dispatcher.Dispatcher)
        and obj.targetoptions.get("inline", "never") == "never"
    ]
    assert kernels  # the compiled loop lives there
    assert _numba_cache.uncached_kernels.__defaults__ == ("bionic_reflex.sim.", ())


def test_compile_notice_prints_once(monkeypatch) -> None:
    module = importlib.reload(progress)  # a fresh "noticed" flag
    kernels = ["bionic_reflex.sim.simulate.k"]
    monkeypatch.setattr(module, "uncached_kernels", lambda exclude=(): kernels)
    stream = io.StringIO()
    assert module.compile_notice(stream) is True
    assert module.compile_notice(stream) is False
    assert stream.getvalue() == f"bionic-reflex: {COMPILE_NOTICE}\n"
    fresh = importlib.reload(progress)
    monkeypatch.setattr(fresh, "uncached_kernels", lambda exclude=(): [])
    assert fresh.compile_notice(io.StringIO()) is False


def test_progress_is_quiet_on_quick_work_and_reports_long_work(monkeypatch) -> None:
    quick = io.StringIO()
    with Progress("quick", 10.0, stream=quick) as p:
        for t in range(11):
            p(float(t))
    assert quick.getvalue() == ""  # finished within the 2 s delay
    monkeypatch.setattr(progress, "LINE_EVERY_S", 0.0)
    slow = io.StringIO()
    with Progress("slow", 10.0, stream=slow, delay_s=0.0) as p:
        for t in (0.0, 5.0, 10.0):
            p(t)
    lines = slow.getvalue().splitlines()
    assert lines[:3] == [
        "slow: 0% (0 of 10 s simulated)",
        "slow: 50% (5 of 10 s simulated)",
        "slow: 100% (10 of 10 s simulated)",
    ]
    assert lines[3].startswith("slow: done in ") and len(lines) == 4


def test_mujoco_loop_reports_its_progress() -> None:
    from bionic_reflex.backends.mujoco import simulate_mujoco
    from bionic_reflex.scenario.build import build
    from bionic_reflex.scenario.registry import REGISTRY

    config = REGISTRY["step-response"].with_overrides({"simulation.duration_s": 0.05})
    built = build(config)
    calls: list[tuple[float, float]] = []
    result = simulate_mujoco(
        built.plant,
        built.controller,
        built.options,
        object_angle_rad=config.contact.object_angle_rad,
        progress=lambda done, total: calls.append((done, total)),
    )
    done = [c[0] for c in calls]
    assert 100 <= len(calls) <= 201  # about 200 updates and the end
    assert done == sorted(done) and done[0] == 0.0
    assert calls[-1][0] == calls[-1][1] == calls[0][1]
    assert abs(calls[-1][1] - 0.05) < 1e-9
    assert float(result.time_s[-1]) <= calls[-1][1]


def test_a_single_finger_command_ignores_the_pinch_kernels(monkeypatch) -> None:
    """The pinch's loop is imported with the CLI but never run by a single-finger command, so
    its missing cache must not print the notice before a one-line error (or ever)."""
    import bionic_reflex.sim.pinch_kernel  # noqa: F401 - imported as the CLI imports it

    names = _numba_cache.uncached_kernels(exclude=progress.PINCH_KERNELS)
    assert not [n for n in names if n.startswith("bionic_reflex.sim.pinch_")]
    everything = _numba_cache.uncached_kernels()
    assert names == [n for n in everything if not n.startswith("bionic_reflex.sim.pinch_")]


def test_a_mistake_in_a_fresh_install_is_one_line_without_the_notice(monkeypatch, capsys, tmp_path):
    """In a fresh install (no kernel cached) a value that fails its check at build time is still
    one line: the notice comes only once the config has passed its checks; a valid run in the
    same state does print it, once."""
    from bionic_reflex import cli

    monkeypatch.setattr(progress, "_noticed", False)
    monkeypatch.setattr(progress, "uncached_kernels", lambda exclude=(): ["bionic_reflex.sim.k"])
    out = tmp_path / "out"
    # Derived at build time from the sensors, and out of its range there.
    bad = "sensors.slip_velocity_delay_s=0.2"
    status = cli.main(["run", "slip-reflex-real-hand-robust", "--set", bad, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "reflex.slip_lag_s" in err[0], err
    assert not out.exists()
    status = cli.main(["run", "step-response", "--set", "simulation.duration_s=0.01",
                       "--out", str(out)])  # fmt: skip
    assert status == 0
    assert capsys.readouterr().err.count(COMPILE_NOTICE) == 1

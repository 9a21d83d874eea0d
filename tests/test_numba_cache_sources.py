"""numba's cache keyed on the package's sources (_numba_locator.py): an edit to a callee's module
recompiles its callers, an unchanged tree (or an edit elsewhere) reuses the cache.

numba alone keys a cached kernel on its own file: the control test below shows the stale result
it gives after an edit to a callee, which the guard exists for. The runs are fresh processes on
a copy of the package with two small kernels added (a caller in sim/ inlining a callee in
model/), so that nothing is compiled but them; whether a process compiled is read from the
dispatcher's cache statistics, not from the time.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import bionic_reflex
from bionic_reflex import _numba_locator

PACKAGE_DIR = Path(bionic_reflex.__file__).resolve().parent

CALLEE = """from numba import njit


@njit(cache=True, inline="always")
def value():
    return {value}
"""
CALLER = """from numba import njit

from bionic_reflex.model._probe_callee import value


@njit(cache=True)
def caller(x):
    return value() + x
"""
PROBE = """import json
from bionic_reflex.sim._probe_caller import caller
result = caller(1.0)
print(json.dumps({"value": result, "hits": sum(caller.stats.cache_hits.values()),
                  "misses": sum(caller.stats.cache_misses.values())}))
"""


@pytest.fixture
def tree(tmp_path):
    """A copy of the package's sources with the probe kernels; returns its src directory."""
    src = tmp_path / "src"
    shutil.copytree(
        PACKAGE_DIR, src / "bionic_reflex", ignore=shutil.ignore_patterns("__pycache__")
    )
    (src / "bionic_reflex" / "model" / "_probe_callee.py").write_text(CALLEE.format(value=1.0))
    (src / "bionic_reflex" / "sim" / "_probe_caller.py").write_text(CALLER)
    return src


def _run(src: Path, locator: str | None = None) -> dict[str, float]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(src.parent / "cache"))
    if locator is not None:
        env["NUMBA_CACHE_LOCATOR_CLASSES"] = locator
    done = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def _edit_callee(src: Path, value: float) -> None:
    (src / "bionic_reflex" / "model" / "_probe_callee.py").write_text(CALLEE.format(value=value))


def test_an_edit_to_a_callee_recompiles_the_caller_and_nothing_else_does(tree):
    first = _run(tree)
    assert first == {"value": 2.0, "hits": 0, "misses": 1}
    assert _run(tree) == {"value": 2.0, "hits": 1, "misses": 0}  # loaded, not compiled
    # An edit to a module the kernel does not import leaves its cache valid.
    cli = tree / "bionic_reflex" / "cli.py"
    cli.write_text(cli.read_text() + "\n# edited\n")
    assert _run(tree) == {"value": 2.0, "hits": 1, "misses": 0}
    # An edit to the inlined callee, in another module: compiled afresh, the new value.
    _edit_callee(tree, 5.0)
    assert _run(tree) == {"value": 6.0, "hits": 0, "misses": 1}
    assert _run(tree) == {"value": 6.0, "hits": 1, "misses": 0}


def test_numba_alone_runs_the_stale_kernel_after_the_same_edit(tree):
    """The control: numba's own locator (a user's setting is kept) misses the callee's edit."""
    stock = "InTreeCacheLocator"
    assert _run(tree, stock) == {"value": 2.0, "hits": 0, "misses": 1}
    _edit_callee(tree, 5.0)
    assert _run(tree, stock) == {"value": 2.0, "hits": 1, "misses": 0}  # stale
    assert _run(tree)["value"] == 6.0  # the guard on: recompiled


def test_the_dependencies_of_the_simulation_loop():
    """The loop's digest covers what it calls or inlines, and not the layers above it."""
    kernel = PACKAGE_DIR / "sim" / "kernel.py"
    names = {p.relative_to(PACKAGE_DIR).as_posix() for p in _numba_locator.dependencies((kernel,))}
    for inlined in ("model/finger_kernels.py", "control/grip.py", "control/robust_force.py"):
        assert inlined in names
    for above in ("cli.py", "sim/simulate.py", "scenario/build.py", "export/native.py"):
        assert above not in names
    # The exported C step's module brings the export's (and the scenario layer's) files in.
    native = PACKAGE_DIR / "export" / "native.py"
    with_step = {
        p.relative_to(PACKAGE_DIR).as_posix() for p in _numba_locator.dependencies((kernel, native))
    }
    assert {"export/native.py", "export/translate.py"} <= with_step
    assert names < with_step


def test_the_locator_is_numbas_first_and_its_setting_is_not_inherited():
    from numba.core import caching

    from bionic_reflex.sim.kernel import simulate_kernel

    assert caching.CacheImpl._locator_classes[0] is _numba_locator.SourceTreeLocator
    assert isinstance(simulate_kernel._cache._impl.locator, _numba_locator.SourceTreeLocator)
    assert os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES") != _numba_locator.LOCATOR_SETTING

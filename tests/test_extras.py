"""The lean core: a command that needs a missing extra says in one line which one to install
(exit 2, nothing written), and `import bionic_reflex` and `bionic-reflex run` import none of
the extras' packages (and work with them blocked)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from bionic_reflex import cli
from bionic_reflex._extras import MissingExtraError, require
from bionic_reflex.study.sweep_spec import EXAMPLE_SPEC as SWEEP_EXAMPLE
from bionic_reflex.study.tune_spec import EXAMPLE_SPEC as TUNE_EXAMPLE

SRC = Path(__file__).resolve().parents[1] / "src"
EXTRAS_MODULES = ("mujoco", "dask", "distributed", "optuna", "pyarrow", "cmaes")
OURS_OF = {  # our modules that hold an extra's package once imported: dropped to re-import
    "mujoco": ("bionic_reflex.backends.mujoco", "bionic_reflex.backends.mujoco_model",
               "bionic_reflex.backends.mujoco_sim"),
}  # fmt: skip


def _missing(monkeypatch, module: str) -> None:
    """Make ``import module`` fail as if it were not installed (``sys.modules[name] = None``)."""
    for name in [m for m in sys.modules if m == module or m.startswith(f"{module}.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, module, None)
    for ours in OURS_OF.get(module, ()):
        monkeypatch.delitem(sys.modules, ours, raising=False)


def test_require_names_the_extra_and_the_module(monkeypatch) -> None:
    _missing(monkeypatch, "optuna")
    with pytest.raises(MissingExtraError) as info:
        require("tune", "optuna")
    assert str(info.value) == (
        "optuna is not installed; install it with: pip install 'bionic-reflex[tune]'"
    )
    assert isinstance(info.value, ImportError) and info.value.extra == "tune"
    assert require("tune", "math").sqrt(4.0) == 2.0  # an installed module comes back


def _one_line_exit_2(argv: list[str], capsys, extra: str) -> None:
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("bionic-reflex: error: ")
    assert lines[0].endswith(f"pip install 'bionic-reflex[{extra}]'")


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "step-response", "--backend", "mujoco"],
        ["compare", "step-response"],
        ["export-mjcf", "step-response", "{tmp}/finger.xml"],
    ],
    ids=["run", "compare", "export-mjcf"],
)
def test_mujoco_commands_without_mujoco(argv, tmp_path, monkeypatch, capsys) -> None:
    _missing(monkeypatch, "mujoco")
    out = tmp_path / "out"
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    if argv[0] in ("run", "compare"):
        argv += ["--out", str(out)]
    _one_line_exit_2(argv, capsys, "mujoco")
    assert not out.exists() and not (tmp_path / "finger.xml").exists()


@pytest.mark.parametrize("module", ["pyarrow", "pandas"])
def test_sweep_without_its_store(module, tmp_path, monkeypatch, capsys) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP_EXAMPLE, encoding="utf-8")
    _missing(monkeypatch, module)
    out = tmp_path / "out"
    _one_line_exit_2(["sweep", str(spec), "--out", str(out)], capsys, "sweep")
    assert not out.exists()


def test_dask_executor_without_dask(tmp_path, monkeypatch, capsys) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP_EXAMPLE, encoding="utf-8")
    _missing(monkeypatch, "distributed")
    argv = ["sweep", str(spec), "--out", str(tmp_path / "o"), "--executor", "dask"]
    _one_line_exit_2([*argv, "--scheduler", "tcp://127.0.0.1:1"], capsys, "sweep")


@pytest.mark.parametrize("module", ["optuna", "pandas"])
def test_tune_without_optuna(module, tmp_path, monkeypatch, capsys) -> None:
    spec = tmp_path / "t.toml"
    spec.write_text(TUNE_EXAMPLE, encoding="utf-8")
    _missing(monkeypatch, module)
    out = tmp_path / "out"
    _one_line_exit_2(["tune", str(spec), "--out", str(out)], capsys, "tune")
    assert not out.exists()
    # --dry-run needs no extra: it only describes the study.
    assert cli.main(["tune", str(spec), "--dry-run"]) == 0
    assert "trials x 4 runs" in capsys.readouterr().out


def test_result_to_pandas_without_pandas(monkeypatch) -> None:
    from bionic_reflex.sim.result import SimulationResult

    _missing(monkeypatch, "pandas")
    with pytest.raises(MissingExtraError, match=r"bionic-reflex\[sweep\]"):
        SimulationResult.to_pandas(None)  # type: ignore[arg-type]


# Run in a fresh interpreter: blocks the extras' packages (as if not installed), runs the
# command, and prints which of them got imported.
_PROBE = textwrap.dedent(
    """
    import importlib.abc, sys
    BLOCKED = {blocked!r}

    class Blocker(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.partition(".")[0] in BLOCKED:
                raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
            return None

    sys.meta_path.insert(0, Blocker())
    import bionic_reflex
    after_import = sorted(m for m in {watched!r} if m in sys.modules)
    from bionic_reflex.cli import main
    status = main({argv!r})
    after_run = sorted(m for m in {watched!r} if m in sys.modules)
    import json
    print("RESULT", json.dumps([status, after_import, after_run]))
    """
)


def _probe(argv: list[str], blocked: tuple[str, ...]) -> tuple[int, list, list]:
    code = _PROBE.format(blocked=blocked, watched=(*EXTRAS_MODULES, "pandas"), argv=argv)
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600
    )
    line = next(ln for ln in done.stdout.splitlines() if ln.startswith("RESULT "))
    status, after_import, after_run = json.loads(line.removeprefix("RESULT "))
    return status, after_import, after_run


def test_the_core_runs_with_every_extra_blocked_and_imports_none(tmp_path) -> None:
    blocked = (*EXTRAS_MODULES, "pandas")
    status, after_import, after_run = _probe(["run", "force-tracking", "--out", str(tmp_path)],
                                             blocked)  # fmt: skip
    assert status == 0
    assert after_import == [] and after_run == []
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "force-tracking.csv",
        "force-tracking.json",
        "force-tracking.png",
    ]


def test_import_and_run_import_no_extra_even_when_installed(tmp_path) -> None:
    status, after_import, after_run = _probe(["run", "step-response", "--out", str(tmp_path)], ())
    assert status == 0
    assert after_import == [] and after_run == []


def test_every_required_module_is_in_the_extra_it_names() -> None:
    """Each `require(extra, module)` in the package names an extra of pyproject that installs
    the module, and the core dependencies hold none of the extras' packages."""
    import ast
    import importlib.metadata
    import re
    import tomllib

    from packaging.requirements import Requirement

    root = SRC.parent
    project = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras = project["optional-dependencies"]

    def names(requirements: list[str]) -> set[str]:
        out = set()
        for text in requirements:
            req = Requirement(text)
            out.add(req.name.lower())
            out.update(req.extras)  # dask[distributed] installs distributed
        return out

    providers = importlib.metadata.packages_distributions()
    calls = []
    for path in (SRC / "bionic_reflex").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "require":
                if not all(isinstance(a, ast.Constant) for a in node.args):
                    continue  # a loop over modules (their calls are tested by command above)
                extra, module = (a.value for a in node.args)
                calls.append((extra, module))
                top = module.partition(".")[0]
                dists = {d.lower() for d in providers.get(top, [top])} | {top}
                assert dists & names(extras[extra]), (path.name, extra, module)
    assert {m.partition(".")[0] for _, m in calls} >= {"mujoco", "distributed", "pyarrow",
                                                       "pandas", "optuna"}  # fmt: skip
    core = {re.split(r"[<>=\[ ]", r, maxsplit=1)[0].lower() for r in project["dependencies"]}
    assert core == {"numpy", "scipy", "numba", "matplotlib", "tomli-w", "tqdm"}
    assert extras["all"] == ["bionic-reflex[mujoco,sweep,tune]"]
    # The test extra installs every extra the default run exercises; the docs site's tests
    # (marker `site`, run after the docs build) need the docs extra, which the test extra
    # leaves out.
    own = [Requirement(r) for r in extras["test"] if Requirement(r).name == "bionic-reflex"]
    assert own and set().union(*(r.extras for r in own)) == {"all"}

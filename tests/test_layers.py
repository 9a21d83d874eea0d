"""The package's rooms import downward only, and no module imports itself through others.

Rooms in order, the data's path: model -> control -> conditions -> sim -> scenario -> analysis ->
backends / export -> study -> plots -> the thin top layer (runner, compare, cli).
Imports inside functions count: a lazy import is still an arrow.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "bionic_reflex"

# Rank of each room; a module may import modules of its own rank or below.
RANKS = {
    "_validation": 0,
    "_numba_cache": 0,
    "_numba_locator": 0,
    "_jit": 0,
    "_extras": 0,
    "model": 1,
    "control": 2,
    "conditions": 3,
    "sim": 4,
    "scenario": 5,
    "analysis": 6,
    "backends": 7,
    "export": 7,
    "study": 8,
    "plots": 9,
}
TOP = 10  # runner, compare, cli and the package's __init__


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _rank(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:
        return TOP
    return RANKS.get(parts[1], TOP)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The package's modules that ``path`` imports (at top level or inside functions)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        else:
            continue
        found.update(name for name in names if name in modules)
    return found


def _graph() -> dict[str, set[str]]:
    paths = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    modules = set(paths)
    return {name: _imports(path, modules) - {name} for name, path in paths.items()}


GRAPH = _graph()


def test_the_graph_sees_the_rooms() -> None:
    # Guards the test itself: if the walk found nothing, the checks below would pass vacuously.
    assert "bionic_reflex.model.finger" in GRAPH
    assert "bionic_reflex.model.finger_kernels" in GRAPH["bionic_reflex.model.finger"]
    assert "bionic_reflex.sim.simulate" in GRAPH["bionic_reflex.runner"]


@pytest.mark.parametrize("module", sorted(GRAPH))
def test_imports_point_down(module: str) -> None:
    upward = sorted(m for m in GRAPH[module] if _rank(m) > _rank(module))
    assert not upward, f"{module} (rank {_rank(module)}) imports rooms above it: {upward}"


def test_no_import_cycles() -> None:
    # Package __init__ files re-export their room; an arrow into a package is an arrow to it.
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(GRAPH[node]):
            if state.get(nxt) == 1:
                cycle = [*stack[stack.index(nxt) :], nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for module in sorted(GRAPH):
        if module not in state:
            visit(module)

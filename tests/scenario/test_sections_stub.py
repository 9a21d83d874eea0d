"""The committed ``sections.pyi`` is what the stub generator writes from the built sections.

The type checker reads the sections' fields from the stub only, so a stale stub would type-check
code against keys that no longer exist (or miss new ones). The stub's text is checked against a
regeneration, and the generator against the runtime classes (read back with ``ast``).
"""

from __future__ import annotations

import ast
import dataclasses
import typing

import pytest

from bionic_reflex.scenario import stubgen
from bionic_reflex.scenario.config import SECTIONS, ControllerModelSection, ScenarioConfig


def test_the_committed_stub_is_current():
    assert stubgen.STUB.read_text() == stubgen.render(), f"stale stub: run {stubgen.COMMAND}"


def _stub_classes(text: str) -> dict[str, ast.ClassDef]:
    return {node.name: node for node in ast.parse(text).body if isinstance(node, ast.ClassDef)}


def test_the_stub_declares_every_field_of_every_section_in_order_with_its_type():
    classes = _stub_classes(stubgen.render())
    assert list(classes) == [cls.__name__ for cls in SECTIONS.values()]
    for cls in SECTIONS.values():
        hints = typing.get_type_hints(cls)
        declared = [
            (node.target.id, ast.unparse(node.annotation))
            for node in classes[cls.__name__].body
            if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
        ]
        expected = [("note", "ClassVar[str]")] + [
            (f.name, stubgen.type_text(hints[f.name])) for f in dataclasses.fields(cls)
        ]
        assert declared == expected, cls.__name__


def test_the_stub_declares_the_controller_model_property():
    node = _stub_classes(stubgen.render())["ControllerModelSection"]
    props = [f.name for f in node.body if isinstance(f, ast.FunctionDef)]
    assert props == ["is_plant"]
    assert ScenarioConfig().controller_model.is_plant is True
    assert ControllerModelSection(link_lengths_m=(0.04, 0.03, 0.02)).is_plant is False


@pytest.mark.parametrize(
    ("tp", "text"),
    [
        (float, "float"),
        (bool, "bool"),
        (tuple[float, ...], "tuple[float, ...]"),
        (tuple[tuple[int, ...], ...], "tuple[tuple[int, ...], ...]"),
        (tuple[str, float], "tuple[str, float]"),
    ],
)
def test_type_text_writes_builtin_and_tuple_types(tp, text):
    assert stubgen.type_text(tp) == text


@pytest.mark.parametrize("tp", [list[float], dict[str, int], typing.Any, ScenarioConfig])
def test_type_text_refuses_what_the_stub_cannot_import(tp):
    with pytest.raises(TypeError, match="teach type_text"):
        stubgen.type_text(tp)


def test_check_reports_a_stale_stub_and_accepts_a_current_one(tmp_path, monkeypatch, capsys):
    stub = tmp_path / "sections.pyi"
    monkeypatch.setattr(stubgen, "STUB", stub)
    stub.write_text(stubgen.render().replace("float", "int", 1))
    assert stubgen.main(["--check"]) == 1
    assert stubgen.COMMAND in capsys.readouterr().err
    assert stubgen.main([]) == 0
    assert stub.read_text() == stubgen.render()
    assert stubgen.main(["--check"]) == 0

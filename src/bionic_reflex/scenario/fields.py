"""How a config section gets its keys: from the parameter classes' fields, or declared once here.

A config key is a :class:`Key`: its name (with its unit), type, default, physical range and doc.
:func:`taken` reads keys off a parameter class's fields (:func:`bionic_reflex._validation.param`
declares their range; the class docstring's Parameters section, or the field's own ``doc``,
describes them), so a key the controller or the plant has is written once, on its class.
:func:`own` declares a key no parameter class has. :func:`make_section` builds the frozen
section dataclass from its keys, each field carrying its range, doc and source in its metadata.
This module also applies nested dicts to such dataclasses strictly (:func:`apply_data`).
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import types
import typing
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, TypeVar

import numpy as np

from bionic_reflex._validation import Range
from bionic_reflex.control.tuning import DERIVE

if TYPE_CHECKING:
    from _typeshed import DataclassInstance


class ConfigError(ValueError):
    """A scenario configuration is invalid; the message names the key and the value."""


class Section(Protocol):
    """What every section class (:func:`make_section`) has: its fields and its TOML note."""

    note: ClassVar[str]
    __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]


@dataclass(frozen=True)
class Key:
    """One config key.

    ``source`` is ``(parameter class, field name)`` for a key taken from a parameter class (the
    class validates it at construction with the same range), None for a key of the config only.
    """

    name: str
    type: Any
    default: Any
    range: Range | None = None
    doc: str = ""
    source: tuple[type, str] | None = None


def own(name: str, tp: Any, default: Any, *, range: Range | None = None, doc: str) -> Key:
    """A key that no parameter class holds, declared once here."""
    return Key(name, tp, default, range, doc)


def derived_number_type(tp: Any) -> Any:
    """``int`` or ``float`` for a derived key's type (``int | str``, ``float | str``), else None."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = set(typing.get_args(tp))
        for number in (int, float):
            if args == {number, str}:
                return number
    return None


def derived(section: str, keys: Iterable[Key], rules: Iterable[str]) -> list[Key]:
    """``keys`` with each key a rule derives made a derived key.

    ``rules`` holds ``section.key`` names. A derived key's type is ``T | str``, its default
    ``"derive"``, and its doc says so.

    The rule itself (:mod:`bionic_reflex.control.tuning`) computes its value at build time.
    """
    chosen = set(rules)
    out = []
    for key in keys:
        if f"{section}.{key.name}" in chosen:
            doc = f'{key.doc} "{DERIVE}" (default): computed from the run\'s sensors and rates.'
            key = dataclasses.replace(key, type=key.type | str, default=DERIVE, doc=doc.strip())
        out.append(key)
    return out


@functools.cache
def docstring_entries(cls: type) -> dict[str, str]:
    """Each parameter's description in the numpydoc Parameters section of ``cls``'s docstring."""
    lines = inspect.cleandoc(cls.__doc__ or "").splitlines()
    if "Parameters" not in lines:
        return {}
    out: dict[str, str] = {}
    names: list[str] = []
    for line in lines[lines.index("Parameters") + 2 :]:
        if line.startswith(" "):
            for name in names:
                out[name] = f"{out[name]} {line.strip()}".strip()
        elif " : " in line:
            names = [n.strip() for n in line.split(" : ", 1)[0].split(",")]
            out.update(dict.fromkeys(names, ""))
        elif line.strip():
            break  # a paragraph after the list, or the next section
    return out


def _plain_type(tp: Any) -> Any:
    """The config type of a parameter field's type: ``X | None`` is X, a Literal of str is str."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return _plain_type(args[0])
    if typing.get_origin(tp) is typing.Literal:
        return type(typing.get_args(tp)[0])
    return tp


def taken(
    cls: type,
    names: Iterable[str] | None = None,
    *,
    defaults: object | dict[str, Any] | None = None,
    keys: dict[str, str] | None = None,
    exclude: Iterable[str] = (),
) -> list[Key]:
    """The keys of the fields ``names`` (default: every init field but ``exclude``) of ``cls``.

    Parameters
    ----------
    cls : type
        A parameter dataclass.
    names : iterable of str, optional
        Its fields, in the section's order.
    defaults : instance of cls or dict, optional
        Where a section's default is not the field's own: an instance to read them from (e.g.
        ``FingerParams.paper()``) or ``{field: default}`` for some of them.
    keys : dict, optional
        ``{field: config key}`` where the config names the field otherwise.
    """
    hints = typing.get_type_hints(cls)
    by_name = {f.name: f for f in fields(cls) if f.init}
    skip = set(exclude)
    chosen = list(names) if names is not None else [n for n in by_name if n not in skip]
    docs = docstring_entries(cls)
    out = []
    for name in chosen:
        f = by_name[name]
        if isinstance(defaults, dict) and name in defaults:
            default = defaults[name]
        elif defaults is not None and not isinstance(defaults, dict):
            default = getattr(defaults, name)
        elif f.default is not dataclasses.MISSING:
            default = f.default
        else:  # pragma: no cover - schema bug
            raise TypeError(f"{cls.__name__}.{name} has no default for the config")
        out.append(
            Key(
                name=(keys or {}).get(name, name),
                type=_plain_type(hints[name]),
                default=default,
                range=f.metadata.get("range"),
                doc=f.metadata.get("doc") or docs.get(name, ""),
                source=(cls, name),
            )
        )
    return out


def make_section(
    name: str,
    doc: str,
    keys: Iterable[Key],
    *,
    note: str = "",
    namespace: dict[str, Any] | None = None,
    module: str = "bionic_reflex.scenario.sections",
) -> type[Any]:
    """The frozen section dataclass ``name`` with one field per key, in order.

    ``note`` is the comment :func:`~bionic_reflex.scenario.toml_io.to_toml` writes under the
    section's header (its class attribute ``note``). Each field's metadata holds its ``range``,
    ``doc`` and ``source`` (see :class:`Key`). The
    class is placed in ``module`` (default :mod:`bionic_reflex.scenario.sections`), where it is
    defined as a module attribute, so that it pickles.
    """
    spec = []
    for key in keys:
        metadata: dict[str, Any] = {"doc": key.doc, "source": key.source}
        if key.range is not None:
            metadata["range"] = key.range
        spec.append((key.name, key.type, dataclasses.field(default=key.default, metadata=metadata)))
    cls = dataclasses.make_dataclass(
        name, spec, frozen=True, namespace={"__doc__": doc, "note": note, **(namespace or {})}
    )
    cls.__module__ = module
    return cls


# --- applying data to a config, strictly ------------------------------------------------------


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is tuple:
        args = typing.get_args(tp)
        inner = _type_name(args[0])
        return f"list of {inner}"
    return {float: "number", int: "integer", bool: "boolean", str: "string"}.get(tp, str(tp))


def _coerce(value: Any, tp: Any, key: str) -> Any:
    """Check ``value`` against the annotated type ``tp`` and convert it; raise naming ``key``.

    NumPy scalars and arrays are accepted where plain numbers and lists would be.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist() if value.ndim > 0 else value.item()
    elif isinstance(value, np.generic):
        value = value.item()
    origin = typing.get_origin(tp)
    number = derived_number_type(tp)
    if number is not None:
        if value == DERIVE:
            return DERIVE
        if isinstance(value, str):
            raise ConfigError(
                f"{key} must be {'an integer' if number is int else 'a number'} or "
                f'"{DERIVE}", got {value!r}'
            )
        return _coerce(value, number, key)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key} must be a {_type_name(tp)}, got {value!r}")
        inner = typing.get_args(tp)[0]
        return tuple(_coerce(v, inner, key) for v in value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} must be an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key} must be a number, got {value!r}")
        try:
            return float(value)
        except OverflowError:
            raise ConfigError(f"{key} = {value!r} is too large for a number") from None
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, got {value!r}")
        return value
    raise ConfigError(f"{key}: unsupported type {tp!r}")  # pragma: no cover - schema bug


@functools.cache
def field_types(cls: type) -> dict[str, Any]:
    """The resolved type of each field of the config dataclass ``cls`` (cached; do not modify)."""
    return typing.get_type_hints(cls)


_D = TypeVar("_D", bound="DataclassInstance")


def nest_overrides(overrides: Mapping[str, Any], sections: Collection[str]) -> dict[str, Any]:
    """``{"section.key": value}`` and ``{"section": {key: value}}`` overrides as nested data.

    Keys without a dot stay top-level; a section given both ways is merged (the dotted keys
    after the table), ready for :func:`apply_data`.
    """
    nested: dict[str, dict[str, Any]] = {}
    top: dict[str, Any] = {}
    for key, value in overrides.items():
        if key in sections and isinstance(value, dict):
            nested.setdefault(key, {}).update(value)
        elif "." in key:
            section, sub = key.split(".", 1)
            nested.setdefault(section, {})[sub] = value
        else:
            top[key] = value
    return {**top, **nested}


def apply_data(obj: _D, data: dict[str, Any], prefix: str) -> _D:
    """Return a copy of dataclass ``obj`` with the entries of ``data`` applied, strictly."""
    hints = field_types(type(obj))
    known = {f.name for f in fields(obj)}
    changes: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}{key}"
        if key not in known:
            options = ", ".join(sorted(known))
            raise ConfigError(f"unknown key {path!r} (known here: {options})")
        tp = hints[key]
        if dataclasses.is_dataclass(tp) or (isinstance(tp, type) and dataclasses.is_dataclass(tp)):
            if not isinstance(value, dict):
                raise ConfigError(f"{path} must be a table of keys, got {value!r}")
            changes[key] = apply_data(getattr(obj, key), value, f"{path}.")
        else:
            changes[key] = _coerce(value, tp, path)
    return replace(obj, **changes)

"""Reading and writing scenario configs as TOML, and command-line overrides.

:func:`to_toml` writes a config that :func:`load_toml` (or :func:`from_dict` on the parsed
text) reads back to an equal config. Reading rejects unknown keys, wrong types and non-physical
values with a :class:`ConfigError` whose one-line message names the key and the value.
"""

from __future__ import annotations

import math
import os
import stat
import textwrap
import tomllib
from dataclasses import Field, fields
from pathlib import Path
from typing import Any

from bionic_reflex._validation import toml_loads
from bionic_reflex.scenario.fields import ConfigError
from bionic_reflex.scenario.schema import SECTIONS, ScenarioConfig, from_dict

# A scenario config is a few kilobytes; a larger file is not one.
MAX_CONFIG_BYTES = 1_000_000


def read_text_file(path: Path, max_bytes: int, what: str = "config file") -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    The file is opened without blocking and checked before it is read, so that a FIFO, a
    device (``/dev/zero``) or a directory is refused instead of hanging or filling the memory.

    Raises
    ------
    ConfigError
        If ``path`` cannot be opened, is not a regular file or is larger than ``max_bytes``;
        the message calls it ``what`` (a config file, a sweep spec, a tune spec).
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {str(path)!r}: {exc.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(f"{what} {str(path)!r} is not a regular file")
        if info.st_size > max_bytes:
            raise ConfigError(
                f"{what} {str(path)!r} has {info.st_size} bytes, more than the "
                f"{max_bytes} it may have"
            )
        chunks = []
        size = 0
        while size <= max_bytes:
            chunk = os.read(fd, max_bytes + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {str(path)!r}: {exc.strerror}") from None
    finally:
        os.close(fd)
    if size > max_bytes:  # the file grew while it was read
        raise ConfigError(f"{what} {str(path)!r} has more than {max_bytes} bytes")
    return b"".join(chunks)


def read_config_data(path: str | Path) -> dict[str, Any]:
    """The parsed TOML of a config file (at most :data:`MAX_CONFIG_BYTES`, UTF-8)."""
    p = Path(path)
    try:
        text = read_text_file(p, MAX_CONFIG_BYTES).decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"config file {str(p)!r} is not UTF-8 text") from None
    try:
        return toml_loads(text, f"config file {str(p)!r}", ConfigError)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {str(p)!r} is not valid TOML: {exc}") from None


def load_toml(
    path: str | Path, registry: dict[str, ScenarioConfig] | None = None
) -> ScenarioConfig:
    """Read a scenario from a TOML file.

    Keys the file omits take the values of the registered scenario named by its top-level
    ``base`` key, or of its ``name`` if that is registered, else the paper defaults. A top-level
    ``conditions = "PRESET"`` key applies that conditions preset to the base first; the file's
    own keys override both.
    """
    return config_from_data(read_config_data(path), registry)


def config_from_data(
    data: dict[str, Any], registry: dict[str, ScenarioConfig] | None = None
) -> ScenarioConfig:
    """A scenario from a config file's parsed TOML (see :func:`load_toml`)."""
    data = dict(data)
    registry = registry or {}
    base_name = data.pop("base", None)
    if base_name is not None:
        if not isinstance(base_name, str) or base_name not in registry:
            raise ConfigError(
                f"base = {base_name!r} is not a registered scenario (known: {', '.join(registry)})"
            )
        base = registry[base_name]
    else:
        base = registry.get(data.get("name", ""), ScenarioConfig())
    conditions = data.pop("conditions", None)
    if conditions is not None:
        if not isinstance(conditions, str):
            raise ConfigError(f"conditions must be the name of a preset, got {conditions!r}")
        base = base.with_conditions(conditions)
    return from_dict(data, base)


# --- writing -------------------------------------------------------------------------------

_TOML_ESCAPES = {
    "\\": "\\\\",
    '"': '\\"',
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def _toml_char(ch: str) -> str:
    """One character of a TOML basic string: control characters escaped (TOML 1.0, 2.4)."""
    if ch in _TOML_ESCAPES:
        return _TOML_ESCAPES[ch]
    if ord(ch) < 0x20 or ord(ch) == 0x7F:
        return f"\\u{ord(ch):04X}"
    return ch


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if math.isnan(value):
            return "nan"
        return repr(value)
    if isinstance(value, str):
        return '"' + "".join(_toml_char(ch) for ch in value) + '"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")  # pragma: no cover - schema bug


def to_toml(config: ScenarioConfig, *, key_docs: bool = False) -> str:
    """The full config as TOML text, with units in the keys; :func:`from_dict` reads it back.

    Each section carries its note. With ``key_docs`` each key is preceded by its doc and its
    physical range as comments (the fields' own, :mod:`.scenario.sections`); the values are the
    same either way. A key that reads ``"derive"`` is written so, followed by a comment with
    the number its rule gives for this config and the keys it is derived from (none if the
    config cannot be derived, e.g. a key out of range).
    """
    from bionic_reflex.scenario.derive import derived_values

    try:
        derived = derived_values(config)
    except ConfigError:
        derived = {}
    lines = [
        f"# bionic-reflex scenario {config.name!r}. Every key's unit is in its name (SI).",
        f"name = {_toml_value(config.name)}",
        f"description = {_toml_value(config.description)}",
    ]
    for section in SECTIONS:
        lines.append("")
        lines.append(f"[{section}]")
        if SECTIONS[section].note:  # the section's note, declared with its keys (sections.py)
            lines.append(f"# {SECTIONS[section].note}")
        obj = getattr(config, section)
        for f in fields(obj):
            if key_docs:
                lines.extend(_key_comment(f))
            line = f"{f.name} = {_toml_value(getattr(obj, f.name))}"
            d = derived.get(f"{section}.{f.name}")
            if d is not None:
                line += f"  # {_toml_value(d.value)}, derived from {', '.join(d.inputs)}"
            lines.append(line)
    return "\n".join(lines) + "\n"


def _key_comment(f: Field[Any]) -> list[str]:
    """A key's doc and range as comment lines of at most 100 characters."""
    text = f.metadata.get("doc", "")
    if "range" in f.metadata:
        text = f"{text} Range: {f.metadata['range'].describe()}."
    return [f"# {line}" for line in textwrap.wrap(text, 98)]


def parse_override(text: str) -> tuple[str, Any]:
    """Parse a command-line override ``section.key=value`` (the value in TOML syntax)."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like section.key=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    try:
        value = toml_loads(f"v = {raw.strip()}", f"--set {key}", ConfigError)["v"]
    except tomllib.TOMLDecodeError:
        # A bare word is taken as a string, so gain_units=joint-si works without quotes.
        value = raw.strip()
    return key, value

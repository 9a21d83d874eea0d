"""A sweep's results on disk: atomic chunks as runs finish, then one tidy table.

Layout of a sweep directory::

    DIR/sweep-spec.toml        the spec (its source text)
    DIR/.fingerprint           what identifies the sweep (spec fields and the base config)
    DIR/chunks/chunk-*.json    one finished task each: a list of run records
    DIR/sweep.parquet          the table, spec and package version in its metadata
    DIR/sweep.csv              the same table
    DIR/sweep.json             the spec, the package version, counts and the summary

A chunk is written to a temporary name and renamed, so a chunk file is always complete: a kill
at any moment leaves finished chunks and at most a stray ``*.tmp`` (ignored, then removed). The
table is built from the records sorted by run id, so it does not depend on how runs were split
into tasks or how often the sweep was resumed. Records are JSON, whose floats round-trip
exactly, so a resumed sweep's table equals an uninterrupted one bit for bit.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from bionic_reflex._extras import require
from bionic_reflex.scenario.config import ConfigError

CHUNK_DIR = "chunks"
FINGERPRINT = ".fingerprint"
SPEC_COPY = "sweep-spec.toml"
TABLE_STEM = "sweep"
METADATA_SPEC = b"bionic_reflex.sweep_spec"
METADATA_VERSION = b"bionic_reflex.version"


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (all or nothing)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)  # mkstemp makes the file private; give it open()'s mode
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class SweepStore:
    """The chunks of one sweep in ``out_dir``; refuses a directory holding another sweep.

    Parameters
    ----------
    out_dir : path
    fingerprint : str
        Identifies the sweep (:func:`~bionic_reflex.study.sweep_spec.spec_fingerprint`).
    spec_text : str
        The spec's source, copied into the directory.
    """

    def __init__(self, out_dir: str | os.PathLike[str], fingerprint: str, spec_text: str) -> None:
        self.path = Path(out_dir)
        self.fingerprint = fingerprint
        self.spec_text = spec_text
        stored = self.path / FINGERPRINT
        if stored.exists() and stored.read_text(encoding="utf-8") != fingerprint:
            raise ConfigError(
                f"--out {str(self.path)!r} holds the results of a different sweep (another spec, "
                "base config or version of the code); give another directory or delete it"
            )

    @property
    def chunk_dir(self) -> Path:
        """Where the chunks are."""
        return self.path / CHUNK_DIR

    def check_writable(self) -> None:
        """Raise ConfigError unless the directory exists or can be made, and is writable."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(dir=self.path, prefix=".write-test.")
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            raise ConfigError(
                f"--out {str(self.path)!r} is not a writable directory: {exc.strerror}"
            ) from None

    def open(self) -> None:
        """Create the directory, record the sweep and remove stray temporary files."""
        self.chunk_dir.mkdir(parents=True, exist_ok=True)
        if not (self.path / FINGERPRINT).exists():
            _atomic_write(self.path / SPEC_COPY, self.spec_text.encode("utf-8"))
            _atomic_write(self.path / FINGERPRINT, self.fingerprint.encode("utf-8"))
        for stray in self.chunk_dir.glob(".*.tmp"):
            stray.unlink(missing_ok=True)

    def records(self) -> list[dict[str, Any]]:
        """Every stored run record (unordered); empty if nothing is stored yet."""
        out: list[dict[str, Any]] = []
        if not self.chunk_dir.is_dir():
            return out
        for chunk in sorted(self.chunk_dir.glob("chunk-*.json")):
            out.extend(json.loads(chunk.read_text(encoding="utf-8")))
        return out

    def done_ids(self) -> set[int]:
        """The run ids already stored."""
        return {int(r["run_id"]) for r in self.records()}

    def write_chunk(self, records: list[dict[str, Any]]) -> Path:
        """Store one finished task's records atomically; return the chunk's path."""
        ids = [int(r["run_id"]) for r in records]
        path = self.chunk_dir / f"chunk-{min(ids):07d}-{max(ids):07d}.json"
        _atomic_write(path, json.dumps(records, allow_nan=True).encode("utf-8"))
        return path


def assemble_table(records: list[dict[str, Any]], leading: list[str]):  # -> pandas.DataFrame
    """One row per run, sorted by run id: ``leading`` columns first, then the rest in order.

    Columns appear in the order they are first met in run-id order. Missing entries (a metric a
    diverged run lacks) are NaN for numbers and ``<NA>`` for yes/no columns.
    """
    pd = require("sweep", "pandas")

    rows = sorted(records, key=lambda r: int(r["run_id"]))
    columns: dict[str, None] = dict.fromkeys(leading)
    for row in rows:
        columns.update(dict.fromkeys(row))
    data: dict[str, Any] = {}
    for name in columns:
        values = [row.get(name) for row in rows]
        present = [v for v in values if v is not None]
        if present and all(isinstance(v, bool) for v in present):
            data[name] = pd.array(values, dtype="boolean")
        elif present and len(present) == len(values) and all(type(v) is int for v in present):
            data[name] = np.array(values, dtype=np.int64)
        elif present and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in present
        ):
            data[name] = np.array([math.nan if v is None else v for v in values], dtype=float)
        else:
            data[name] = pd.array(["" if v is None else str(v) for v in values], dtype=object)
    return pd.DataFrame(data)


def write_table(table, out_dir: Path, spec_text: str, version: str, extra: dict) -> list[Path]:
    """Write ``sweep.parquet``, ``sweep.csv`` and ``sweep.json`` atomically; return the paths."""
    import io

    pa = require("sweep", "pyarrow")
    pq = require("sweep", "pyarrow.parquet")

    arrow = pa.Table.from_pandas(table, preserve_index=False)
    meta = dict(arrow.schema.metadata or {})
    meta[METADATA_SPEC] = spec_text.encode("utf-8")
    meta[METADATA_VERSION] = version.encode("utf-8")
    arrow = arrow.replace_schema_metadata(meta)
    sink = io.BytesIO()
    pq.write_table(arrow, sink)
    parquet = out_dir / f"{TABLE_STEM}.parquet"
    _atomic_write(parquet, sink.getvalue())
    csv = out_dir / f"{TABLE_STEM}.csv"
    _atomic_write(csv, table.to_csv(index=False).encode("utf-8"))
    info = {"package_version": version, "sweep_spec": spec_text, **extra}
    sidecar = out_dir / f"{TABLE_STEM}.json"
    _atomic_write(sidecar, (json.dumps(info, indent=2, allow_nan=True) + "\n").encode("utf-8"))
    return [parquet, csv, sidecar]


def read_table(path: str | os.PathLike[str]):  # -> pandas.DataFrame
    """Read a sweep table (``sweep.parquet``) back."""
    pd = require("sweep", "pandas")

    return pd.read_parquet(path)


__all__ = ["SweepStore", "assemble_table", "read_table", "write_table"]

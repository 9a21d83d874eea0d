"""A sweep's results on disk: one SQLite database that cannot mix or lose runs, then the table.

Layout of a sweep directory::

    DIR/sweep.db               the store: the sweep's fingerprint and one row per finished run
    DIR/sweep-spec.toml        the spec (its source text)
    DIR/sweep.parquet          the table, spec and package version in its metadata
    DIR/sweep.csv              the same table
    DIR/sweep.json             the spec, the package version, counts and the summary
    DIR/.sweep.lock            held (flock) by the one process writing the sweep

One process at a time writes a sweep directory: a second invocation on it refuses at once
(:class:`~bionic_reflex.scenario.config.ConfigError`, one line) instead of running the runs
again. A run's row is keyed by its run id and written in a transaction (``BEGIN IMMEDIATE``,
``INSERT OR IGNORE``), so a kill at any moment loses at most the tasks not yet committed, and no
run is ever stored twice. The fingerprint (what decides the results) lives in the same
database; every stored row is checked against the sweep's run list before it is used, and a row
of another run, a record that is not JSON or does not match its run, or a file that is not a
database, is named and refused, never merged. The table is built from the rows sorted by run
id, so it does not depend on how runs were split into tasks or how often the sweep was resumed;
records are JSON, whose floats round-trip exactly, so a resumed sweep's table equals an
uninterrupted one bit for bit. The table files are written to a temporary file, synced and
renamed into place.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import sqlite3
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bionic_reflex._extras import require
from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.sim.result import OutputError, check_replaceable

DB_FILE = "sweep.db"
LOCK_FILE = ".sweep.lock"
SPEC_COPY = "sweep-spec.toml"
TABLE_STEM = "sweep"
TABLE_FILES = tuple(f"{TABLE_STEM}.{ext}" for ext in ("parquet", "csv", "json"))
LEGACY = (".fingerprint", "chunks")  # the layout of earlier versions: JSON chunk files
METADATA_SPEC = b"bionic_reflex.sweep_spec"
METADATA_VERSION = b"bionic_reflex.version"
BUSY_TIMEOUT_S = 30.0
_SCHEMA = (
    "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS runs (run_id INTEGER PRIMARY KEY, record TEXT NOT NULL)",
)


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (all or nothing)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".part")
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


def _name_max(directory: Path) -> int:
    try:
        return os.pathconf(directory, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _canonical(value: Any) -> Any:
    """A value as its JSON round trip gives it back (tuples become lists)."""
    return json.loads(json.dumps(value, allow_nan=True))


class SweepStore:
    """The stored runs of one sweep in ``out_dir``; refuses a directory holding another sweep.

    Parameters
    ----------
    out_dir : path
    fingerprint : str
        What decides the results (:func:`~bionic_reflex.study.grid.spec_fingerprint`).
    spec_text : str
        The spec's source, copied into the directory.
    """

    def __init__(self, out_dir: str | os.PathLike[str], fingerprint: str, spec_text: str) -> None:
        self.path = Path(out_dir)
        self.fingerprint = fingerprint
        self.spec_text = spec_text
        self._db: sqlite3.Connection | None = None
        self._lock: int | None = None

    @property
    def _conn(self) -> sqlite3.Connection:
        """The open database; only called between :meth:`open` and :meth:`close`."""
        if self._db is None:
            raise RuntimeError(f"{str(self.db_path)!r}: the sweep store is not open")
        return self._db

    @property
    def db_path(self) -> Path:
        """The database file."""
        return self.path / DB_FILE

    def targets(self) -> list[Path]:
        """Every file the store writes."""
        names = (DB_FILE, f"{DB_FILE}-journal", LOCK_FILE, SPEC_COPY, *TABLE_FILES)
        return [self.path / n for n in names]

    def check_writable(self, extra: Sequence[str] = ()) -> None:
        """ConfigError (one line) unless every file of the sweep can be written, before any run.

        The directory must exist or be made and take new files; every target (the store's and
        the ``extra`` names, figures say) must be a new path or a regular file it may replace,
        and its name must fit the filesystem.
        """
        where = f"--out {str(self.path)!r}"
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(dir=self.path, prefix=".tmp-")
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            reason = OutputError.from_os_error(self.path, exc).reason
            raise ConfigError(f"{where} is not a writable directory: {reason}") from None
        name_max = _name_max(self.path)
        for target in [*self.targets(), *(self.path / n for n in extra)]:
            if len(os.fsencode(target.name)) > name_max:
                raise ConfigError(f"{where}: file name too long: {target.name[:40]}...")
            try:
                check_replaceable(target)
            except OutputError as exc:
                raise ConfigError(f"{where}: {exc}") from None
            if target.exists() and not os.access(target, os.R_OK | os.W_OK):
                raise ConfigError(f"{where}: cannot write {str(target)!r}: permission denied")

    def open(self, runs: Sequence[Any]) -> None:
        """Take the directory (one writer at a time), open the database and check every row.

        Parameters
        ----------
        runs : sequence of SweepRun
            The sweep's runs: every stored row must be one of them, with its values.

        Raises
        ------
        ConfigError
            Another process writes the directory; it holds another sweep, an earlier layout or
            a file that is not a sweep database; or a stored row is foreign or corrupt.
        """
        self._take_lock()
        try:
            self._open_db()
            self._check_rows(runs)
        except BaseException:
            self.close()
            raise

    def _take_lock(self) -> None:
        fd = os.open(self.path / LOCK_FILE, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ConfigError(
                f"--out {str(self.path)!r} is being written by another sweep right now; wait "
                "for it to finish (then rerun to reuse its runs) or give another directory"
            ) from None
        self._lock = fd

    def _open_db(self) -> None:
        legacy = [n for n in LEGACY if (self.path / n).exists()]
        if legacy and not self.db_path.exists():
            raise ConfigError(
                f"--out {str(self.path)!r} holds a sweep of an earlier version of the code "
                f"({legacy[0]}); give another directory or delete it"
            )
        try:
            db = sqlite3.connect(self.db_path, timeout=BUSY_TIMEOUT_S, isolation_level=None)
            self._db = db
            db.execute("BEGIN IMMEDIATE")
            for statement in _SCHEMA:
                db.execute(statement)
            row = db.execute("SELECT value FROM meta WHERE key = 'fingerprint'").fetchone()
            if row is None:
                db.execute(
                    "INSERT INTO meta VALUES ('fingerprint', ?), ('spec', ?)",
                    (self.fingerprint, self.spec_text),
                )
            db.execute("COMMIT")
        except sqlite3.DatabaseError as exc:
            raise self._error(exc) from None
        if row is not None and row[0] != self.fingerprint:
            raise ConfigError(
                f"--out {str(self.path)!r} holds the results of a different sweep (another spec, "
                "base config or version of the code); give another directory or delete it"
            )
        if row is None or not (self.path / SPEC_COPY).exists():
            _atomic_write(self.path / SPEC_COPY, self.spec_text.encode("utf-8"))

    def _error(self, exc: sqlite3.Error) -> Exception:
        """A database error as one line: a full disk is the machine's, the rest the file's."""
        text = str(exc)
        if "full" in text:
            return OutputError(self.db_path, "the disk is full", errno.ENOSPC)
        if isinstance(exc, sqlite3.OperationalError) and "locked" in text:
            return ConfigError(f"{str(self.db_path)!r} is locked by another process: {text}")
        return ConfigError(
            f"{str(self.db_path)!r} is not a sound sweep database ({text}); delete the "
            "directory or give another one"
        )

    def _check_rows(self, runs: Sequence[Any]) -> None:
        by_id = {run.run_id: run for run in runs}
        for run_id, text in self._rows():
            where = f"{str(self.db_path)!r}: stored run {run_id!r}"
            run = by_id.get(run_id)
            if run is None:
                raise ConfigError(f"{where} is no run of this sweep ({len(runs)} runs); refused")
            try:
                record = json.loads(text)
            except (TypeError, ValueError):
                raise ConfigError(f"{where} is not a JSON record (corrupt); refused") from None
            if (
                not isinstance(record, dict)
                or record.get("run_id") != run_id
                or record.get("replicate") != run.replicate
                or any(record.get(k) != _canonical(v) for k, v in run.values.items())
            ):
                raise ConfigError(f"{where} does not match the run's values (corrupt); refused")

    def _rows(self) -> list[tuple[Any, Any]]:
        try:
            return self._conn.execute("SELECT run_id, record FROM runs ORDER BY run_id").fetchall()
        except sqlite3.DatabaseError as exc:
            raise self._error(exc) from None

    def records(self) -> list[dict[str, Any]]:
        """Every stored run record, by run id."""
        return [json.loads(text) for _, text in self._rows()]

    def done_ids(self) -> set[int]:
        """The run ids already stored."""
        return {int(run_id) for run_id, _ in self._rows()}

    def n_stored(self) -> int:
        """How many runs are stored (0 if the database is not open or cannot be read)."""
        try:
            return len(self._rows()) if self._db is not None else 0
        except ConfigError:
            return 0

    def write_chunk(self, records: list[dict[str, Any]]) -> None:
        """Store one finished task's records in one transaction (a run already stored stays)."""
        rows = [(int(r["run_id"]), json.dumps(r, allow_nan=True)) for r in records]
        db = self._conn
        try:
            db.execute("BEGIN IMMEDIATE")
            db.executemany("INSERT OR IGNORE INTO runs VALUES (?, ?)", rows)
            db.execute("COMMIT")
        except sqlite3.DatabaseError as exc:
            if db.in_transaction:
                with contextlib.suppress(sqlite3.Error):  # the first error is the one to report
                    db.execute("ROLLBACK")
            raise self._error(exc) from None

    def close(self) -> None:
        """Close the database and let another process take the directory."""
        if self._db is not None:
            self._db.close()
            self._db = None
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    def __enter__(self) -> SweepStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def assemble_table(records: list[dict[str, Any]], leading: list[str]) -> Any:  # pandas.DataFrame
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


def write_table(
    table: Any, out_dir: Path, spec_text: str, version: str, extra: dict[str, Any]
) -> list[Path]:
    """Write ``sweep.parquet``, ``sweep.csv`` and ``sweep.json`` atomically; return the paths.

    ``table`` is the pandas DataFrame of :func:`assemble_table` (typed ``Any``: pandas ships no
    annotations).
    """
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


def read_table(path: str | os.PathLike[str]) -> Any:  # pandas.DataFrame
    """Read a sweep table (``sweep.parquet``) back."""
    pd = require("sweep", "pandas")

    return pd.read_parquet(path)


__all__ = ["SweepStore", "assemble_table", "read_table", "write_table"]

"""The result of a simulation: named arrays with units, convertible to a table and to files."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from bionic_reflex._extras import require

# Column name -> unit. The names carry their SI unit; this table is for labels and docs.
COLUMNS: dict[str, str] = {
    "time_s": "s",
    "theta1_rad": "rad",
    "theta1_desired_rad": "rad",
    "theta1_rate_rad_s": "rad/s",
    "contact_force_n": "N",
    "desired_force_n": "N",
    "slip_velocity_m_s": "m/s",
    "slip_distance_m": "m",
    "m_over_mu_kg": "kg",
    "m_over_mu_estimate_kg": "kg",
    "actuator_torque_n_m": "N m",
    "in_contact": "1",
    "theta1_rad_measured": "rad",
    "theta1_rate_rad_s_measured": "rad/s",
    "contact_force_n_measured": "N",
    "slip_velocity_m_s_measured": "m/s",
    "tangential_force_n": "N",
    "tangential_force_n_measured": "N",
}
# The measured channels: true column -> the column of what the controller measured.
MEASURED: dict[str, str] = {
    "theta1_rad": "theta1_rad_measured",
    "theta1_rate_rad_s": "theta1_rate_rad_s_measured",
    "contact_force_n": "contact_force_n_measured",
    "slip_velocity_m_s": "slip_velocity_m_s_measured",
    "tangential_force_n": "tangential_force_n_measured",
}


@dataclass(frozen=True)
class SimulationResult:
    """Time series of one run, sampled at the record rate.

    Each column in :data:`COLUMNS` is an attribute of the same length. ``theta1_desired_rad`` is
    the free-space set-point; ``in_contact`` is the impedance phase (1: contact, K = 0);
    ``m_over_mu_estimate_kg`` is NaN when the reflex is off. The ``*_measured`` columns are
    what the controller read from its sensors at the same instants (equal to the true values
    with ideal sensors; see :mod:`bionic_reflex.conditions.sensors`). ``tangential_force_n``
    is the friction force the object exerts on the fingertip along -Z (N), what a 3-axis
    fingertip sensor's tangential axis reads.

    Attributes
    ----------
    info : dict
        What produced the run (backend, rates), for the JSON record.
    """

    time_s: np.ndarray
    theta1_rad: np.ndarray
    theta1_desired_rad: np.ndarray
    theta1_rate_rad_s: np.ndarray
    contact_force_n: np.ndarray
    desired_force_n: np.ndarray
    slip_velocity_m_s: np.ndarray
    slip_distance_m: np.ndarray
    m_over_mu_kg: np.ndarray
    m_over_mu_estimate_kg: np.ndarray
    actuator_torque_n_m: np.ndarray
    in_contact: np.ndarray
    theta1_rad_measured: np.ndarray
    theta1_rate_rad_s_measured: np.ndarray
    contact_force_n_measured: np.ndarray
    slip_velocity_m_s_measured: np.ndarray
    tangential_force_n: np.ndarray
    tangential_force_n_measured: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def units(self) -> dict[str, str]:
        """Column name -> unit."""
        return dict(COLUMNS)

    def columns(self) -> dict[str, np.ndarray]:
        """Column name -> array, in the CSV order."""
        return {name: getattr(self, name) for name in COLUMNS}

    def __len__(self) -> int:
        return int(self.time_s.shape[0])

    def to_pandas(self) -> Any:  # a pandas.DataFrame (imported lazily: pandas is slow to import)
        """The run as a :class:`pandas.DataFrame`, one column per quantity (SI)."""
        pd = require("sweep", "pandas")

        return pd.DataFrame(self.columns())

    def at(self, t_s: float) -> dict[str, float]:
        """The last recorded sample at or before ``t_s``, as a dict."""
        k = int(np.searchsorted(self.time_s, t_s, side="right") - 1)
        k = min(max(k, 0), len(self) - 1)
        return {name: float(arr[k]) for name, arr in self.columns().items()}

    def write_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the columns to ``path`` as CSV (atomically: a partial file never appears)."""
        names = list(COLUMNS)
        data = np.column_stack([self.columns()[n].astype(float) for n in names])
        with atomic_writer(path) as handle:
            handle.write(",".join(names) + "\n")
            np.savetxt(handle, data, delimiter=",", fmt="%.9g")


def blank_fixed_object(rows: np.ndarray, names: tuple[str, ...], can_slip: bool) -> None:
    """Set the m/mu column of recorded ``rows`` to NaN when the object cannot slip.

    A fixed object has no m/mu that matters; a schedule left in its config must not appear in the
    results as if it did.
    """
    if not can_slip:
        rows[names.index("m_over_mu_kg")] = np.nan


# Write errors that the target is to blame for (exit status 2); any other is a machine fault.
TARGET_ERRNOS = frozenset(
    getattr(errno, name)
    for name in (
        "EACCES", "EPERM", "EROFS", "EISDIR", "ENOTDIR", "ENOENT", "ENAMETOOLONG", "EEXIST",
        "ELOOP", "EINVAL", "ENXIO", "ETXTBSY", "EXDEV", "ENOTEMPTY", "EBUSY",
    )
    if hasattr(errno, name)
)  # fmt: skip

_REASONS: dict[int | None, str] = {
    errno.ENAMETOOLONG: "file name too long",
    errno.EISDIR: "it is a directory",
    errno.ENOTDIR: "a parent of it is not a directory",
    errno.ENOENT: "the directory does not exist or its filesystem takes no new files",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EROFS: "read-only file system",
    errno.ENOSPC: "no space left on device",
    errno.EIO: "input/output error",
}


class OutputError(OSError):
    """A result file could not be written; the message names the path and the reason.

    Attributes
    ----------
    path : pathlib.Path
        The file (or directory) that could not be written.
    reason : str
        Why, in a few words.
    target_error : bool
        True if the target is to blame (a directory in the way, a name too long, no
        permission: the user can pick another path), False for a fault of the machine (disk
        full, I/O error).
    """

    def __init__(self, path: str | os.PathLike[str], reason: str, code: int | None = None):
        super().__init__(code, f"cannot write {str(path)!r}: {reason}")
        self.path = Path(path)
        self.reason = reason
        self.target_error = code is None or code in TARGET_ERRNOS

    def __str__(self) -> str:
        return str(self.strerror)

    @classmethod
    def from_os_error(cls, path: str | os.PathLike[str], exc: OSError) -> OutputError:
        """Wrap ``exc`` raised while writing ``path``."""
        if isinstance(exc, OutputError):
            return exc
        reason = _REASONS.get(exc.errno, exc.strerror or str(exc))
        return cls(path, reason, exc.errno)


def check_replaceable(path: str | os.PathLike[str]) -> None:
    """Raise :class:`OutputError` unless ``path`` is absent or a regular file (not a symlink).

    A result never replaces a directory, a device, a FIFO, a socket or a symbolic link.
    """
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError.from_os_error(path, exc) from None
    if stat.S_ISREG(mode):
        return
    kinds = (
        (stat.S_ISDIR, "it is a directory"),
        (stat.S_ISLNK, "it is a symbolic link"),
        (stat.S_ISFIFO, "it is a FIFO"),
        (stat.S_ISCHR, "it is a character device"),
        (stat.S_ISBLK, "it is a block device"),
        (stat.S_ISSOCK, "it is a socket"),
    )
    kind = next((text for test, text in kinds if test(mode)), "it is not a regular file")
    raise OutputError(path, f"{kind}; only a regular file or a new path is replaced")


class atomic_writer:  # noqa: N801 - used as a context manager, like open()
    """Open a temporary file beside ``path`` and move it into place on success only.

    Only a regular file or a new path is replaced (:func:`check_replaceable`); every OSError
    becomes an :class:`OutputError` naming ``path``.
    """

    def __init__(self, path: str | os.PathLike[str], mode: str = "w") -> None:
        self.path = Path(path)
        self.mode = mode

    def __enter__(self) -> IO[Any]:
        check_replaceable(self.path)
        try:
            # A short prefix: the temporary name must fit wherever the final name fits.
            fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=".tmp-", suffix=".part")
        except OSError as exc:
            raise OutputError.from_os_error(self.path, exc) from None
        self._tmp = tmp
        try:
            # mkstemp makes the file private (0600); give it the mode open() would (umask applied).
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            encoding = None if "b" in self.mode else "utf-8"
            self._handle = os.fdopen(fd, self.mode, encoding=encoding)
        except BaseException:
            os.close(fd)
            os.unlink(tmp)
            raise
        return self._handle

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self._handle.close()
            if exc_type is None:
                check_replaceable(self.path)
                os.replace(self._tmp, self.path)
        except OSError as error:
            if exc_type is None:
                raise OutputError.from_os_error(self.path, error) from None
        finally:
            if os.path.lexists(self._tmp):  # failed, or replace refused
                os.unlink(self._tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError.from_os_error(self.path, exc) from None


def write_file_set(
    directory: str | os.PathLike[str],
    writers: dict[str, Callable[[Path], None]],
    stale: tuple[str, ...] = (),
) -> list[Path]:
    """Write a set of files into ``directory`` that appear together or not at all.

    Each ``writers[name](path)`` writes its file into a private staging directory inside
    ``directory``. Only when all succeeded are they moved into place; files of an earlier set
    under the same names are moved aside first and put back if any move fails or the process is
    interrupted, so that a set of one run never stands beside files of another.

    Parameters
    ----------
    directory : path-like
        Where the files go (it must exist).
    writers : dict of str to callable
        File name -> function that writes that file at the path it is given.
    stale : tuple of str, optional
        Names of optional members of the set that this one does not write (for example a figure
        only some runs make). A file of an earlier set under such a name is removed with the
        commit, and put back with the others if the commit fails.

    Returns
    -------
    list of pathlib.Path
        The files written, in the order of ``writers``.

    Raises
    ------
    OutputError
        Naming the file that could not be written (or the directory, if nothing could be).
    """
    out = Path(directory)
    targets = [out / name for name in writers]
    leftovers = [out / name for name in stale if name not in writers]
    for target in (*targets, *leftovers):
        check_replaceable(target)
    try:
        staging = Path(tempfile.mkdtemp(dir=out, prefix=".staging-"))
    except OSError as exc:
        raise OutputError.from_os_error(out, exc) from None
    try:
        for target, write in zip(targets, writers.values(), strict=True):
            try:
                write(staging / target.name)
            except OutputError as exc:
                raise OutputError(target, exc.reason, exc.errno) from None
            except OSError as exc:
                raise OutputError.from_os_error(target, exc) from None
        _commit(staging, targets, leftovers)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return targets


def _commit(staging: Path, targets: list[Path], leftovers: list[Path]) -> None:
    """Move ``staging/NAME`` to each target; on any failure, restore the earlier files.

    Leftovers of an earlier set are moved into ``staging`` too, and go with it.
    """
    aside: list[tuple[Path, Path]] = []
    placed: list[Path] = []
    current = targets[0]
    try:
        for current in leftovers:
            if os.path.lexists(current):
                check_replaceable(current)
                old = staging / f".old-{len(aside)}"
                os.replace(current, old)
                aside.append((old, current))
        for current in targets:
            check_replaceable(current)
            if os.path.lexists(current):
                old = staging / f".old-{len(aside)}"
                os.replace(current, old)
                aside.append((old, current))
            os.replace(staging / current.name, current)
            placed.append(current)
    except BaseException as exc:
        for path in placed:
            with contextlib.suppress(OSError):
                os.unlink(path)
        for old, path in aside:
            with contextlib.suppress(OSError):
                os.replace(old, path)
        if isinstance(exc, OSError):
            raise OutputError.from_os_error(current, exc) from None
        raise


def write_json(path: str | os.PathLike[str], payload: dict[str, Any]) -> None:
    """Write ``payload`` as indented JSON, atomically; non-finite floats become null."""

    def clean(obj: Any) -> Any:
        if isinstance(obj, dict):
            return {str(k): clean(v) for k, v in obj.items()}
        if isinstance(obj, (list, tuple)):
            return [clean(v) for v in obj]
        if isinstance(obj, (np.floating, float)):
            return float(obj) if np.isfinite(obj) else None
        if isinstance(obj, np.integer):
            return int(obj)
        if isinstance(obj, np.bool_):
            return bool(obj)
        return obj

    with atomic_writer(path) as handle:
        json.dump(clean(payload), handle, indent=2, allow_nan=False)
        handle.write("\n")

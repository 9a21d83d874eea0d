"""Where a tuning study lives: the storage URL, opening the study, and trials that outlive a kill.

Several ``tune`` processes may share one study (SQLite on one machine, PostgreSQL across
machines). Each records a heartbeat for the trial it runs (every :data:`HEARTBEAT_INTERVAL_S`);
a running trial whose heartbeat is older than :data:`GRACE_PERIOD_S` belongs to a process that
died, and the next process to look marks it failed (Optuna's ``fail_stale_trials``, reported by
:func:`_report_stale`). Nobody marks a live process's trial.

A failed trial counts as evaluated (toward the sampler's seed, see :mod:`.tune`) only if its
evaluation failed (user attribute :data:`EVALUATED`); a trial failed because its process died or
was interrupted does not, so its draw is made again.

PostgreSQL: the driver is psycopg 3 (``pip install 'bionic-reflex[tune]'``); a plain
``postgresql://`` URL is read as ``postgresql+psycopg://``, since SQLAlchemy would pick psycopg2.
"""

from __future__ import annotations

import errno
import os
import re
import sys
import threading
import warnings
from pathlib import Path
from typing import Any, Literal

from bionic_reflex.scenario.config import ConfigError
from bionic_reflex.study.sweep import package_version
from bionic_reflex.study.tune_spec import TuneSpec

STUDY_FILE = "study.db"
STUDY_NAME = "bionic-reflex-tune"
EVALUATED = "evaluated"  # user attribute of a failed trial whose evaluation itself failed
HEARTBEAT_INTERVAL_S = 10  # integers: Optuna's RDBStorage takes whole seconds
# Longer than SQLite's lock wait (30 s), so a process waiting for the lock is not taken as dead.
GRACE_PERIOD_S = 60
POSTGRES_DRIVER = "postgresql+psycopg"


def storage_url(out_dir: str | os.PathLike[str], storage: str | None) -> str:
    """The storage URL: ``storage`` if given, else SQLite ``study.db`` in ``out_dir``.

    ``postgresql://`` is rewritten to ``postgresql+psycopg://`` (psycopg 3, the driver the
    ``tune`` extra installs); a URL naming a driver (``postgresql+psycopg2://``) is kept.
    """
    if storage is not None:
        if not isinstance(storage, str) or "://" not in storage:
            raise ConfigError(
                f"--storage must be a database URL such as sqlite:///study.db or "
                f"postgresql://user@host/db, got {storage!r}"
            )
        if storage.startswith("postgresql://"):
            return POSTGRES_DRIVER + storage[len("postgresql") :]
        return storage
    from sqlalchemy.engine import URL

    # --out is a path, never part of a URL: "?", "#" and "%" in it are quoted, not parsed.
    return URL.create(
        "sqlite", database=str(Path(out_dir).resolve() / STUDY_FILE)
    ).render_as_string()


def check_study_file(path: Path) -> None:
    """ConfigError (one line) if ``path`` exists but is not a sound SQLite database."""
    import sqlite3

    if not path.exists():
        return
    try:
        with sqlite3.connect(path, timeout=30) as db:
            verdict = db.execute("PRAGMA quick_check").fetchone()[0]
    except sqlite3.Error as exc:
        verdict = str(exc)
    if verdict != "ok":
        raise ConfigError(
            f"{str(path)!r} is not a sound study database ({verdict.splitlines()[0]}); delete it "
            "or give another --out"
        )


def storage_failure(exc: BaseException, url: str) -> Exception:
    """A storage error during a study as one line: a full disk (exit 1) or a corrupt store."""
    from bionic_reflex.sim.result import OutputError

    chain: list[str] = []
    cause: BaseException | None = exc
    while cause is not None:
        chain.append(str(cause))
        cause = cause.__cause__ or cause.__context__
    text = " ".join(chain)
    if "full" in text or "No space" in text:
        return OutputError(redact(url), "the disk is full", errno.ENOSPC)
    reason = next((line for c in chain for line in c.splitlines() if line.strip()), "")
    return ConfigError(f"the study storage {redact(url)!r} failed: {reason}")


def _report_stale(study: Any, trial: Any) -> None:
    """Heartbeat-stale callback: say that a dead process's trial was marked failed."""
    print(
        f"tune: trial {trial.number} had no heartbeat for {GRACE_PERIOD_S} s (its process "
        "stopped); marked failed, its draw is made again",
        file=sys.stderr,
    )


def open_study(spec: TuneSpec, url: str) -> Any:
    """Create or load the study at ``url``; ConfigError (one line) if it cannot be reached."""
    import optuna
    import sqlalchemy.exc

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    direction: Literal["minimize", "maximize"] = (
        "maximize" if spec.objective.direction == "maximize" else "minimize"
    )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            storage = optuna.storages.RDBStorage(
                url,
                engine_kwargs=_engine_kwargs(url),
                heartbeat_interval=HEARTBEAT_INTERVAL_S,
                grace_period=GRACE_PERIOD_S,
                heartbeat_stale_trial_callback=_report_stale,
            )
        study = optuna.create_study(
            storage=storage, study_name=STUDY_NAME, direction=direction, load_if_exists=True
        )
    except (sqlalchemy.exc.SQLAlchemyError, ImportError, ValueError, OSError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, ImportError) and url.startswith("postgresql"):
            reason += " (pip install 'bionic-reflex[tune]' installs psycopg)"
        raise ConfigError(f"cannot open the study storage {redact(url)!r}: {reason}") from None
    fingerprint = _fingerprint(spec)
    stored = study.user_attrs.get("spec_fingerprint")
    if stored is None:
        study.set_user_attr("spec_fingerprint", fingerprint)
        study.set_user_attr("spec", spec.text)
        study.set_user_attr("version", package_version())
    elif stored != fingerprint:
        raise ConfigError(
            f"the study in {redact(url)!r} was made by another spec or another version of the "
            "code; use another --out or --storage"
        )
    return study


def _engine_kwargs(url: str) -> dict[str, Any]:
    if url.startswith("sqlite"):
        return {"connect_args": {"timeout": 30}}
    return {"connect_args": {"connect_timeout": 5}} if url.startswith("postgresql") else {}


def redact(url: str) -> str:
    """The URL without a password."""
    return re.sub(r"://([^:/@]+):[^@]*@", r"://\1:***@", url)


def _fingerprint(spec: TuneSpec) -> str:
    from bionic_reflex.study.sweep_spec import spec_fingerprint

    return (
        spec_fingerprint(spec.sweep)
        + f"\nparams={spec.params!r}\nobjective={spec.objective!r}"
        + f"\nconstraints={spec.constraints!r}\nsampler={spec.sampler!r}"
    )


def fail_stale(study: Any) -> None:
    """Mark failed the running trials of processes that died (no heartbeat for the grace period)."""
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)


def ask(study: Any) -> Any:
    """``study.ask()`` without Optuna's warning that heartbeats are meant for ``optimize``."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Heartbeat of storage")
        return study.ask()


def draws(study: Any) -> tuple[int, int, int]:
    """``(completed, evaluated, running)`` trials.

    Evaluated counts the completed ones and those whose evaluation failed; running, the trials
    other processes run now (and those of a process that died less than the grace period ago).
    """
    import optuna

    state = optuna.trial.TrialState
    trials = study.get_trials(deepcopy=False)
    done = sum(t.state == state.COMPLETE for t in trials)
    failed = sum(t.state == state.FAIL and t.user_attrs.get(EVALUATED, False) for t in trials)
    running = sum(t.state == state.RUNNING for t in trials)
    return done, done + failed, running


class Heartbeat:
    """While a trial runs: record its heartbeat every :data:`HEARTBEAT_INTERVAL_S` (a thread)."""

    def __init__(self, study: Any, trial: Any) -> None:
        self._storage, self._trial_id = study._storage, trial._trial_id
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name="tune-heartbeat", daemon=True)

    def _beat(self) -> None:
        while not self._stop.wait(HEARTBEAT_INTERVAL_S):
            try:
                self._storage.record_heartbeat(self._trial_id)
            except Exception:  # a database hiccup: the next beat retries; the grace is long
                pass

    def __enter__(self) -> Heartbeat:
        self._storage.record_heartbeat(self._trial_id)  # the first beat before the trial runs
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


__all__ = [
    "EVALUATED",
    "GRACE_PERIOD_S",
    "HEARTBEAT_INTERVAL_S",
    "STUDY_FILE",
    "STUDY_NAME",
    "Heartbeat",
    "ask",
    "draws",
    "fail_stale",
    "open_study",
    "redact",
    "storage_url",
]

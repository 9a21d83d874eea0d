"""Shared tuning studies: two ``tune`` processes on one SQLite study, and a real PostgreSQL.

The PostgreSQL server is started by the test on a free loopback port (initdb and pg_ctl of the
Debian package ``postgresql``, as the user ``postgres`` when the tests run as root). On CI
(``CI=true``) missing binaries fail the test; elsewhere they skip it.
"""

from __future__ import annotations

import glob
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import optuna
import pytest

from bionic_reflex import cli
from bionic_reflex.study.tune_storage import POSTGRES_DRIVER, STUDY_NAME, storage_url

# One worker runs this module (pyproject: --dist loadgroup), whose module fixtures are made
# once; among the slowest, so it is queued first (tests/conftest.py).
pytestmark = [pytest.mark.xdist_group("tune_storage"), pytest.mark.slow]

# The slip scenario with many integration steps per control period: trials of a few seconds
# (two runs each). The shared budget is six trials, so that the first process cannot finish
# it before the second has started (a process takes a few seconds to start).
SPEC = """
base = "slip-reflex"
seed = 3
n_trials = {n}
[set]
"simulation.integration_substeps" = {substeps}
[random]
n_samples = 2
"contact.stiffness_n_per_m" = {{ loguniform = [2000.0, 6000.0] }}
[params]
"reflex.slip_gain_per_s" = {{ low = 5.0, high = 80.0, log = true }}
[objective]
metric = "slip_per_event_m"
statistic = "p95"
"""


def _states(url: str) -> dict[str, int]:
    """Trials per state ({} while the first process has made the database but not the study)."""
    try:
        study = optuna.load_study(study_name=STUDY_NAME, storage=url)
    except KeyError:
        return {}
    out: dict[str, int] = {}
    for t in study.get_trials(deepcopy=False):
        out[t.state.name] = out.get(t.state.name, 0) + 1
    return out


def _tune(spec: Path, out: Path, url: str) -> subprocess.Popen:
    argv = [sys.executable, "-m", "bionic_reflex.cli", "tune", str(spec), "--out", str(out)]
    argv += ["--storage", url, "--workers", "1", "--quiet", "--no-figures"]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_two_tune_processes_share_one_sqlite_study(tmp_path) -> None:
    """The second starts while the first runs a trial; both finish, together the budget.

    Fails where a starting process marks the other's running trial stale (the first then died
    with UpdateFinishedTrialError).
    """
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(n=6, substeps=25), encoding="utf-8")
    url = f"sqlite:///{tmp_path / 'shared.db'}"
    first = _tune(spec, tmp_path / "a", url)
    procs = [first]
    try:
        deadline = time.monotonic() + 300.0
        # Once the first runs a trial.
        while not (tmp_path / "shared.db").exists() or not (_states(url).get("RUNNING")):
            assert first.poll() is None, first.stderr.read()
            assert time.monotonic() < deadline, "the first process ran no trial"
            time.sleep(0.2)
        procs.append(_tune(spec, tmp_path / "b", url))
        results = [p.communicate(timeout=600) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.communicate()
    for p, (_, stderr) in zip(procs, results, strict=True):
        assert p.returncode == 0, stderr
        assert "Traceback" not in stderr
    ran = [int(stdout.split("ran ")[1].split()[0]) for stdout, _ in results]
    states = _states(url)
    assert states.get("FAIL", 0) == 0 and states.get("RUNNING", 0) == 0, states
    # Each stops once the study holds 6: the other may be finishing one trial more.
    assert 6 <= states["COMPLETE"] <= 7 and sum(ran) == states["COMPLETE"], (ran, states)
    assert all(n >= 1 for n in ran), ran
    study = optuna.load_study(study_name=STUDY_NAME, storage=url)
    draws = [t.params["reflex.slip_gain_per_s"] for t in study.trials]
    assert len(set(draws)) == len(draws), "two processes drew the same parameters"


def test_a_plain_postgresql_url_names_psycopg_3() -> None:
    assert storage_url(".", "postgresql://u:p@h:5/db") == f"{POSTGRES_DRIVER}://u:p@h:5/db"
    kept = "postgresql+psycopg2://u@h/db"
    assert storage_url(".", kept) == kept
    assert storage_url(".", "sqlite:///x.db") == "sqlite:///x.db"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def postgres():
    """A PostgreSQL server on loopback, trust auth, user ``tune``; yields its base URL."""
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb")) or [shutil.which("initdb")]
    if not found[-1]:
        message = "PostgreSQL binaries missing (apt-get install postgresql)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    bindir = Path(found[-1]).parent
    root = Path(tempfile.mkdtemp(prefix="bionic-pg-"))
    as_user: list[str] = []
    if os.geteuid() == 0:  # postgres refuses to run as root
        as_user = ["runuser", "-u", "postgres", "--"]
        shutil.chown(root, "postgres")
    data, port = root / "data", _free_port()

    def run(*argv: str) -> None:
        subprocess.run([*as_user, *argv], check=True, capture_output=True, timeout=120)

    run(str(bindir / "initdb"), "-D", str(data), "-U", "tune", "--auth=trust", "-E", "UTF8")
    options = f"-p {port} -k {root} -c listen_addresses=127.0.0.1"
    run(str(bindir / "pg_ctl"), "-D", str(data), "-o", options, "-l", str(root / "log"), "-w",
        "start")  # fmt: skip
    try:
        yield f"postgresql://tune@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run(
            [*as_user, str(bindir / "pg_ctl"), "-D", str(data), "-m", "immediate", "stop"],
            capture_output=True,
            timeout=120,
        )
        shutil.rmtree(root, ignore_errors=True)


def test_tune_on_a_real_postgresql_server(postgres, tmp_path, capsys) -> None:
    """The documented recipe, ``--storage postgresql://...``: fails where SQLAlchemy picks a
    driver that is not installed (psycopg2)."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(n=2, substeps=1), encoding="utf-8")
    argv = ["tune", str(spec), "--out", str(tmp_path / "o"), "--storage", postgres]
    argv += ["--workers", "1", "--quiet", "--no-figures"]
    assert cli.main(argv) == 0, capsys.readouterr().err
    assert "ran 2 trials now" in capsys.readouterr().out
    states = _states(storage_url(".", postgres))
    assert states == {"COMPLETE": 2}
    # Resumed from the server: nothing more to run.
    assert cli.main(argv) == 0
    assert "ran 0 trials now" in capsys.readouterr().out


def test_an_unreachable_postgresql_server_is_one_line(tmp_path, capsys) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(n=2, substeps=1), encoding="utf-8")
    url = f"postgresql://tune:secret@127.0.0.1:{_free_port()}/postgres"
    argv = ["tune", str(spec), "--out", str(tmp_path / "o"), "--storage", url]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot open the study storage" in err[0], err
    assert "secret" not in err[0] and "No module named" not in err[0]
    assert not (tmp_path / "o").exists()

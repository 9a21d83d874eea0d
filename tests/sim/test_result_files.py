"""Writing results: whole sets or nothing, and every write error as one line naming the path.

The contract (sim/result.py write_file_set, atomic_writer; cli.py exit statuses): the files of
one run appear together or not at all, and a failed or interrupted rerun leaves the earlier set
as it was; only a regular file or a new path is replaced; an OSError becomes an OutputError
naming the path, classed as the target's fault (exit 2) or the machine's (exit 1).
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest

from bionic_reflex import cli
from bionic_reflex.sim import result as result_module
from bionic_reflex.sim.result import OutputError, atomic_writer, write_file_set


def _writer(text: str):
    def write(path: Path) -> None:
        with atomic_writer(path) as handle:
            handle.write(text)

    return write


def _failing(exc: BaseException):
    def write(path: Path) -> None:
        raise exc

    return write


def _listing(directory: Path) -> dict[str, str]:
    return {p.name: p.read_text() for p in sorted(directory.iterdir())}


def test_a_set_appears_whole(tmp_path):
    """Three writers, three files, no staging directory left behind."""
    paths = write_file_set(tmp_path, {n: _writer(n) for n in ("a.csv", "a.png", "a.json")})
    assert [p.name for p in paths] == ["a.csv", "a.png", "a.json"]
    assert _listing(tmp_path) == {"a.csv": "a.csv", "a.json": "a.json", "a.png": "a.png"}


@pytest.mark.parametrize(
    "failure",
    [OSError(errno.ENOSPC, "No space left on device"), KeyboardInterrupt(), RuntimeError("x")],
    ids=["disk-full", "ctrl-c", "bug"],
)
def test_a_failed_rerun_leaves_the_earlier_set_untouched(tmp_path, failure):
    """A rerun whose last file fails (disk full, Ctrl-C while plotting, a bug) leaves the old
    set exactly as it was: never a new CSV beside an old JSON.

    Fails if files are moved into place one by one as they are written.
    """
    write_file_set(tmp_path, {"a.csv": _writer("old"), "a.json": _writer("old")})
    with pytest.raises((OutputError, KeyboardInterrupt, RuntimeError)):
        write_file_set(tmp_path, {"a.csv": _writer("new"), "a.json": _failing(failure)})
    assert _listing(tmp_path) == {"a.csv": "old", "a.json": "old"}


def test_an_optional_member_of_an_earlier_set_does_not_survive_a_rerun(tmp_path):
    """A run with noisy sensors writes ``NAME-measured.png``; an ideal rerun under the same name
    writes no such figure, and the old one must go with the old set (found in review: it stayed
    beside the new CSV). If the rerun fails, it comes back with the others.
    """
    old = {n: _writer("old") for n in ("a.csv", "a.json", "a-measured.png")}
    write_file_set(tmp_path, old)
    with pytest.raises(OutputError):
        write_file_set(
            tmp_path,
            {"a.csv": _writer("new"), "a.json": _failing(OSError(errno.EIO, "I/O error"))},
            stale=("a-measured.png",),
        )
    assert _listing(tmp_path) == {"a-measured.png": "old", "a.csv": "old", "a.json": "old"}
    write_file_set(
        tmp_path, {"a.csv": _writer("new"), "a.json": _writer("new")}, stale=("a-measured.png",)
    )
    assert _listing(tmp_path) == {"a.csv": "new", "a.json": "new"}


def test_cli_an_ideal_rerun_removes_the_measured_figure_of_a_noisy_run(tmp_path, capsys):
    """The same check through ``run``: a noisy run, then an ideal one under the same name."""
    out = tmp_path / "out"
    short = ["--set", "simulation.duration_s=0.2", "--set", "name=r", "--out", str(out)]
    assert cli.main(["run", "slip-reflex", "--conditions", "real-hand", *short]) == 0
    assert (out / "r-measured.png").exists()
    assert cli.main(["run", "slip-reflex", *short]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["r.csv", "r.json", "r.png"]


def test_a_failed_move_rolls_back_the_files_already_moved(tmp_path, monkeypatch):
    """If moving the second file into place fails, the first new file is taken back and the old
    ones restored (the commit is all or nothing, not only the writing).
    """
    write_file_set(tmp_path, {"a.csv": _writer("old"), "a.json": _writer("old")})
    real_replace = os.replace

    def replace(src, dst):
        if Path(dst).name == "a.json" and "staging" in str(src):
            raise OSError(errno.EIO, "Input/output error")
        real_replace(src, dst)

    monkeypatch.setattr(result_module.os, "replace", replace)
    with pytest.raises(OutputError) as info:
        write_file_set(tmp_path, {"a.csv": _writer("new"), "a.json": _writer("new")})
    monkeypatch.undo()
    assert "a.json" in str(info.value) and not info.value.target_error
    assert _listing(tmp_path) == {"a.csv": "old", "a.json": "old"}


def test_full_disk_is_a_machine_fault_naming_the_file(tmp_path, monkeypatch):
    """A write that raises ENOSPC becomes one OutputError naming the final path (not the
    staging path), classed as a fault of the machine.
    """

    def full(self, text):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OutputError) as info:
        write_file_set(tmp_path, {"r.csv": lambda p: _write_with(p, full)})
    assert str(info.value) == f"cannot write {str(tmp_path / 'r.csv')!r}: no space left on device"
    assert info.value.target_error is False
    assert list(tmp_path.iterdir()) == []


def _write_with(path: Path, write) -> None:
    with atomic_writer(path) as handle:
        write(handle, "x")


@pytest.mark.parametrize("kind", ["directory", "symlink", "fifo"])
def test_only_regular_files_or_new_paths_are_replaced(tmp_path, kind):
    """A directory, symbolic link or FIFO at the target is refused, left as it was, and the
    error is the target's fault (exit 2).
    """
    target = tmp_path / "finger.xml"
    if kind == "directory":
        target.mkdir()
    elif kind == "symlink":
        (tmp_path / "elsewhere").write_text("keep")
        target.symlink_to(tmp_path / "elsewhere")
    else:
        os.mkfifo(target)
    with pytest.raises(OutputError) as info, atomic_writer(target) as handle:
        handle.write("<mujoco/>")
    assert info.value.target_error
    assert kind.replace("symlink", "symbolic link").replace("fifo", "FIFO") in str(info.value)
    assert (target.is_symlink() or target.is_dir()) if kind != "fifo" else target.is_fifo()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["finger.xml", *(["elsewhere"] if kind == "symlink" else [])]
    )


def test_a_name_too_long_is_the_targets_fault(tmp_path):
    """ENAMETOOLONG is raised by the filesystem; it is reported as the target's fault."""
    with pytest.raises(OutputError) as info, atomic_writer(tmp_path / ("a" * 300 + ".xml")) as h:
        h.write("x")
    assert info.value.target_error and "file name too long" in str(info.value)


# --------------------------------------------------------------------------------------------
# Through the command line
# --------------------------------------------------------------------------------------------

STEP = ["--set", "simulation.duration_s=0.05"]


def test_cli_disk_full_exits_1_with_one_line_and_keeps_the_old_set(tmp_path, monkeypatch, capsys):
    """`run` on a full disk: exit 1 (a fault of the machine), one line naming the file and the
    reason, and the result set of the previous run intact.
    """
    out = tmp_path / "out"
    assert cli.main(["run", "step-response", *STEP, "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()

    def full(path, payload):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("bionic_reflex.runner.write_json", full)
    status = cli.main(["run", "step-response", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1
    assert len(err) == 1 and "step-response.json" in err[0] and "no space left" in err[0]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_cli_directory_in_the_way_is_refused_before_running(tmp_path, monkeypatch, capsys):
    """An --out that holds a directory named step-response.csv: exit 2, one line naming it,
    before any simulation runs.
    """
    out = tmp_path / "out"
    (out / "step-response.csv").mkdir(parents=True)

    def no_run(*args, **kwargs):  # pragma: no cover - would be the bug
        raise AssertionError("the run started although its target is a directory")

    monkeypatch.setattr(cli, "run_scenario", no_run)
    status = cli.main(["run", "step-response", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "step-response.csv" in err[0] and "directory" in err[0]


def test_cli_interrupt_while_plotting_writes_nothing(tmp_path, monkeypatch, capsys):
    """Ctrl-C while the figure is drawn: exit 130, one line "interrupted; nothing written", no
    CSV without its PNG and JSON, and the earlier set left as it was.
    """
    out = tmp_path / "out"
    assert cli.main(["run", "step-response", *STEP, "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("bionic_reflex.plots.paper.scenario_figure", interrupted)
    status = cli.main(["run", "step-response", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 130
    assert err == ["bionic-reflex: interrupted; nothing written"]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert json.loads(before["step-response.json"])["scenario"] == "step-response"


@pytest.mark.parametrize("kind", ["fifo", "symlink", "char-device"])
def test_cli_export_mjcf_never_replaces_a_special_file(kind, tmp_path, capsys):
    """`export-mjcf` to a FIFO, a symbolic link or a device: exit 2, one line, the target left
    as it was (issue 8: the system's /dev/full was replaced by a regular file).
    """
    if kind == "char-device":
        target = Path("/dev/null")
        if not target.is_char_device():  # pragma: no cover - exotic platform
            pytest.skip("no /dev/null")
    else:
        target = tmp_path / "finger.xml"
        if kind == "fifo":
            os.mkfifo(target)
        else:
            target.symlink_to(tmp_path / "elsewhere.xml")
    status = cli.main(["export-mjcf", "slip-reflex", str(target)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "FILE" in err[0] and str(target) in err[0]
    assert target.is_char_device() if kind == "char-device" else True
    assert target.is_fifo() if kind == "fifo" else True
    assert target.is_symlink() if kind == "symlink" else True
    assert not (tmp_path / "elsewhere.xml").exists()


def test_cli_compare_checks_its_four_targets_before_running(tmp_path, monkeypatch, capsys):
    """`compare` with a directory in the way of its difference figure: exit 2, one line naming
    it, before either backend runs.
    """
    out = tmp_path / "out"
    (out / "step-response-compare-diff.png").mkdir(parents=True)

    def no_run(*args, **kwargs):  # pragma: no cover - would be the bug
        raise AssertionError("compare ran although a target is a directory")

    monkeypatch.setattr("bionic_reflex.compare.compare_backends", no_run)
    status = cli.main(["compare", "step-response", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "step-response-compare-diff.png" in err[0]


def test_cli_export_c_writes_header_and_source_together_or_not_at_all(tmp_path, capsys):
    """`export-c` with a FIFO where the source goes: exit 2, one line naming it, and no header
    written without its source (writing into the FIFO would also have blocked).
    """
    out = tmp_path / "c"
    out.mkdir()
    os.mkfifo(out / "bionic_reflex_controller.c")
    status = cli.main(["export-c", "step-response", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "bionic_reflex_controller.c" in err[0] and "FIFO" in err[0]
    assert sorted(p.name for p in out.iterdir()) == ["bionic_reflex_controller.c"]

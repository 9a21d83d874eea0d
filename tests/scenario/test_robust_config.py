"""The laws by name in the config: defaults, TOML round trip, bad input.

The paper's law stays the default of every paper scenario; ``impedance.law`` and
``reflex.law`` select the robust ones; a bad name or value exits 2 with one line naming the key.
"""

from __future__ import annotations

import pytest

from bionic_reflex import cli
from bionic_reflex.control.robust_force import RobustForceControl
from bionic_reflex.control.robust_reflex import RobustReflex
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.config import from_dict, to_toml
from bionic_reflex.scenario.registry import PAPER_SCENARIOS, REGISTRY


def _main(argv: list[str]) -> int:
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def test_paper_scenarios_keep_the_papers_laws_and_robust_ones_select_theirs():
    """Every paper scenario (and its real-hand twin) builds the paper's laws; the -robust
    scenarios build the robust ones, and their configs survive a TOML round trip."""
    import tomllib

    for name in (*PAPER_SCENARIOS, "force-tracking-real-hand", "slip-reflex-real-hand"):
        config = REGISTRY[name]
        assert config.impedance.law == "paper" and config.reflex.law == "paper"
        controller = build(config).controller
        assert not isinstance(controller.impedance, RobustForceControl)
        assert not isinstance(controller.reflex, RobustReflex)
    for name in ("force-tracking-real-hand-robust", "slip-reflex-real-hand-robust"):
        config = REGISTRY[name]
        controller = build(config).controller
        assert isinstance(controller.impedance, RobustForceControl)
        assert isinstance(controller.reflex, RobustReflex) == config.reflex.enabled
        assert from_dict(tomllib.loads(to_toml(config))) == config


@pytest.mark.parametrize(
    ("override", "needles"),
    [
        ("impedance.law=pid", ["impedance.law", "pid", "robust"]),
        ("reflex.law=neural", ["reflex.law", "neural", "robust"]),
        ("impedance.integral_rate_per_s=-5", ["impedance.integral_rate_per_s", "-5"]),
        ("reflex.detection_sigmas=0", ["reflex.detection_sigmas", "0"]),
        ("reflex.slip_lag_s=0.2", ["reflex.slip_lag_s", "64"]),
    ],
)
def test_bad_law_input_exits_2_with_one_line(override, needles, tmp_path, capsys):
    """Exit status 2, one stderr line naming the key and the value, nothing written."""
    out = tmp_path / "out"
    status = _main(["run", "slip-reflex-real-hand-robust", "--set", override, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and "Traceback" not in err[0]
    for needle in needles:
        assert needle in err[0], err[0]
    assert not out.exists()

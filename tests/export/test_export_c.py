"""The C99 export of the grip controller, built by the system compiler and checked against Python.

Each test regenerates the C from the current Python kernels, so a change to the law in Python is
checked in C at once. Tiers: the code builds with ``-std=c99 -Wall -Wextra -Werror -pedantic`` in
both precisions and needs nothing but libm; the parameters are the config's, bit for bit; in
closed loop on the built-in plant (every registered scenario) and on MuJoCo, the C commands equal
the Python controller's (1e-12 relative in double, 1e-4 of the peak in float) and the float build
still meets the scenario's claims; random measurement sequences with NaN and inf give the same
commands and fault flags in C as in Python; bad input to ``export-c`` exits 2 with one line.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from bionic_reflex import cli
from bionic_reflex.analysis.metrics import scenario_metrics
from bionic_reflex.control import Measurement
from bionic_reflex.export.c_export import (
    HEADER_NAME,
    SOURCE_NAME,
    ExportError,
    export_controller,
)
from bionic_reflex.export.native import STRICT_FLAGS, CController, compile_shared, replay_python
from bionic_reflex.export.translate import TranslationError, Translator
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import REGISTRY, resolve
from bionic_reflex.sim.simulate import simulate

# One worker runs this module (pyproject: --dist loadgroup), whose module fixtures are made
# once; among the slowest, so it is queued first (tests/conftest.py).
pytestmark = [
    pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler"),
    pytest.mark.xdist_group("export_c"),
    pytest.mark.slow,
]

LIBM = {"cos", "sin", "sincos", "exp", "sqrt", "fabs", "cosf", "sinf", "sincosf", "expf", "sqrtf"}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Per scenario: (built, export, {precision: CController}), generated and compiled afresh."""
    out = {}
    for name, config in REGISTRY.items():
        built = build(config)
        exp = export_controller(built.controller, name, "test")
        directory = tmp_path_factory.mktemp(name)
        exp.write(directory)
        libs = {p: compile_shared(directory, p) for p in ("double", "float")}
        controllers = {p: CController(lib, exp, built.controller, p) for p, lib in libs.items()}
        out[name] = (built, exp, controllers, directory)
    return out


def test_compiles_strictly_and_needs_only_libm(exported):
    """Both builds compile warning-free under the strict flags; only libm symbols are imported.

    Fails if the generated code is not clean C99, or calls malloc, printf or any libc function
    beyond math.h.
    """
    for _, _, controllers, directory in exported.values():
        source = (directory / SOURCE_NAME).read_text()
        includes = [line for line in source.splitlines() if line.startswith("#include")]
        assert includes == ["#include <math.h>", f'#include "{HEADER_NAME}"']
        assert "#include" not in (directory / HEADER_NAME).read_text()
        assert "malloc" not in source
        if shutil.which("nm") is None:
            continue
        for precision, c in controllers.items():
            lib = directory / f"libbionic_reflex_{precision}.so"
            listing = subprocess.run(
                ["nm", "-D", "--undefined-only", str(lib)], capture_output=True, text=True
            ).stdout
            strong = {
                line.split()[-1].split("@")[0]
                for line in listing.splitlines()
                if line.split() and line.split()[0] == "U"
            }
            assert strong <= LIBM, strong
            assert c.lib is not None


def test_docs_firmware_snippet_compiles(exported, tmp_path):
    """The C export guide's firmware loop compiles strictly against a generated header (both).

    Fails if docs/guide/c-export.md shows names the export does not provide.
    """
    page = Path(__file__).resolve().parents[2] / "docs" / "guide" / "c-export.md"
    snippet = page.read_text().split("```c\n", 1)[1].split("```", 1)[0]
    (tmp_path / "firmware.c").write_text(snippet)
    directory = exported["slip-reflex"][3]
    for define in ([], ["-DBIONIC_REFLEX_FLOAT"]):
        done = subprocess.run(
            ["cc", *STRICT_FLAGS, *define, "-I", str(directory), "-c", "firmware.c"],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )
        assert done.returncode == 0, done.stderr


def test_parameters_are_the_configs_bit_for_bit(exported):
    """The library's bionic_reflex_config equals the Python kernel arguments exactly (double).

    Fails if a value is rounded on the way (e.g. written with %g instead of %.17g).
    """
    for built, exp, controllers, _ in exported.values():
        c = controllers["double"]
        args = built.controller.kernel_args()
        for field, value in zip(exp.params, args, strict=False):
            got = getattr(c.params, field.name)
            if isinstance(value, np.ndarray):
                assert np.array_equal(np.array(got[:]), value)
            else:
                assert got == value
        assert np.array_equal(
            c.init_packed(False), built.controller.packed_state(built.controller.init(False))
        )
        assert np.array_equal(
            c.init_packed(True), built.controller.packed_state(built.controller.init(True))
        )


def test_export_from_a_toml_config_with_overrides(tmp_path, capsys):
    """A TOML config (partial, on a base scenario) plus --set exports its own parameters."""
    config = tmp_path / "hand.toml"
    config.write_text('base = "slip-reflex"\nname = "hand-1khz"\n')
    out = tmp_path / "fw"
    argv = ["export-c", str(config), str(out), "--set", "simulation.control_rate_hz=1000"]
    assert cli.main(argv) == 0
    header = (out / HEADER_NAME).read_text()
    assert '"hand-1khz"' in header
    assert "#define BIONIC_REFLEX_CONTROL_PERIOD_S 0.001\n" in header
    assert "wrote" in capsys.readouterr().out


def test_regeneration_is_deterministic_and_cli_writes_the_same(exported, tmp_path, capsys):
    """export-c writes exactly what export_controller generates; twice gives the same text."""
    built, _, _, _ = exported["slip-reflex"]
    assert cli.main(["export-c", "slip-reflex", str(tmp_path)]) == 0
    from bionic_reflex import __version__

    again = export_controller(built.controller, "slip-reflex", __version__)
    assert (tmp_path / HEADER_NAME).read_text() == again.header
    assert (tmp_path / SOURCE_NAME).read_text() == again.source
    assert "DO NOT EDIT" in again.header and "DO NOT EDIT" in again.source
    capsys.readouterr()


@pytest.mark.parametrize("name", list(REGISTRY))
def test_closed_loop_double_equals_python(exported, name):
    """The double C controller inside the same compiled loop gives the Python run to 1e-12.

    Fails if any operation of the law differs between the numba kernels and the generated C
    (order of operations, a constant, a branch).
    """
    built, _, controllers, _ = exported[name]
    ref = simulate(built.plant, built.controller, built.options)
    got = simulate(
        built.plant, built.controller, built.options, controllers["double"].compiled_step()
    )
    for column in ("actuator_torque_n_m", "desired_force_n", "theta1_desired_rad", "theta1_rad"):
        a, b = getattr(ref, column), getattr(got, column)
        assert np.all(np.abs(b - a) <= 1e-12 * np.abs(a)), column
    assert np.array_equal(ref.in_contact, got.in_contact)


@pytest.mark.parametrize("name", list(REGISTRY))
def test_closed_loop_float_agrees_and_meets_the_claims(exported, name):
    """The float build: commands within 1e-4 of their peak, and the scenario's claims hold.

    Claims (as in test_paper_figures.py): Fig. 3 overshoot <= 2 %, settling within 10 % of the
    double run; Figs. 4-5 steady force within 1 %, 2 % settling within 300 ms; Figs. 6-7 slip
    arrested within 300 ms, estimate within 3 % before the next step. Held (creep below
    1 um/s) only in double: in float the estimate's update falls below float's resolution about
    2e-4 % short of m/mu, so under the paper's zero margin the object creeps at 1.4e-5 to
    1.8e-5 m/s after each event (bounded here; a 0.1 % margin makes it stick, README). The claims
    are the paper's: the real-hand scenarios (the paper's law under the real-hand conditions,
    which it fails by design) and the fragile objects (a softer contact, where float's creep
    reaches 2.2e-5 m/s) are held to the command agreement only.
    """
    built, _, controllers, _ = exported[name]
    ref = simulate(built.plant, built.controller, built.options)
    got = simulate(
        built.plant, built.controller, built.options, controllers["float"].compiled_step()
    )
    if name.endswith("-robust"):
        _robust_float_agrees_and_meets_the_targets(built, controllers, ref)
        return
    if "-real-hand-load" in name:
        _load_float_agrees_and_holds(built, controllers, ref)
        return
    # The demand m_hat (g + b v) carries float's slip-velocity error times m b: a faster reflex
    # than the paper's b = 20 widens the band in proportion (fragile-object-ceiling, b = 150:
    # 4.6e-4 N where float's slip velocity is 4e-5 m/s off, with or without the ceiling).
    widen = (
        max(1.0, built.config.reflex.slip_gain_per_s / 20.0) if built.config.reflex.enabled else 1.0
    )
    for column in ("actuator_torque_n_m", "desired_force_n"):
        a, b = getattr(ref, column), getattr(got, column)
        peak = np.max(np.abs(a))
        assert np.max(np.abs(b - a)) <= 1e-4 * widen * peak, column
    if name.endswith("-real-hand") or name.startswith("fragile-object"):
        return
    m = scenario_metrics(built.config, got)
    m_ref = scenario_metrics(built.config, ref)
    if "step" in m:
        assert m["step"]["overshoot_pct"] <= 2.0
        assert m["step"]["settling_time_2pct_s"] == pytest.approx(
            m_ref["step"]["settling_time_2pct_s"], rel=0.1
        )
    if "force" in m:
        for step in m["force"]["force_steps"]:
            assert abs(step["steady_state_error_pct"]) <= 1.0
            assert 0.0 < step["settling_time_2pct_s"] <= 0.3
    if "reflex" in m:
        for step in m["reflex"]["load_steps"]:
            assert 0.0 < step["slip_arrest_time_s"] <= 0.3
            assert step["arrested"]
            assert 0.0 <= step["creep_rate_m_s"] <= 2e-5
            assert abs(step["estimate_error_pct"]) <= 3.0


def _load_float_agrees_and_holds(built, controllers, ref):
    """The load-following law in float: open loop on the double run's measurements (with the
    tangential force) within 1e-2 of the double build's peak (its fixed-gain filters and the
    friction learnt at slip onsets carry float's rounding over the 15 s run), and the float
    closed loop under the
    scenario's sensors holds every load step within 1 mm (as the robust laws, its decisions at
    slip onsets make a closed-loop comparison sample by sample meaningless)."""
    from bionic_reflex.analysis import real_hand_claims as claims

    meas = np.column_stack(
        [ref.time_s, ref.theta1_rad, ref.theta1_rate_rad_s, ref.contact_force_n,
         ref.slip_velocity_m_s, ref.tangential_force_n]
    )  # fmt: skip
    in_contact = built.options.initial_in_contact
    double, _, _ = controllers["double"].replay(meas, in_contact)
    single, _, _ = controllers["float"].replay(meas, in_contact)
    assert np.array_equal(double[:, 0], ref.actuator_torque_n_m)
    for j in (0, 1):
        peak = np.max(np.abs(double[:, j]))
        error = np.max(np.abs(single[:, j] - double[:, j]))
        assert error <= 1e-2 * peak, (j, error / peak)
    got = simulate(
        built.plant, built.controller, built.options, controllers["float"].compiled_step(),
        sensors=built.sensors,
    )  # fmt: skip
    slips = claims.slip_distance_claim(built.config, got).measured
    assert all(0.0 <= z <= 1.0e-3 for z in slips), slips


def _robust_float_agrees_and_meets_the_targets(built, controllers, ref):
    """The robust laws (docs/robust-laws.md) in float: open loop within 1e-3 of the double
    build, closed loop meeting issue 11's targets.

    Their closed loop is event-driven (dead zones, slip windows, touch thresholds) in a plant
    that sticks and slips, so one sample's different decision changes the trajectory: the
    float build is compared on the double run's measurements instead. Its integrators
    accumulate float's rounding (about 3 mN of integral over 10 s, 6e-4 of the peak torque),
    hence 1e-3 rather than 1e-4.
    """
    from bionic_reflex.analysis import real_hand_claims as claims

    meas = np.column_stack(
        [ref.time_s, ref.theta1_rad, ref.theta1_rate_rad_s, ref.contact_force_n,
         ref.slip_velocity_m_s]
    )  # fmt: skip
    in_contact = built.options.initial_in_contact
    double, _, _ = controllers["double"].replay(meas, in_contact)
    single, _, _ = controllers["float"].replay(meas, in_contact)
    assert np.array_equal(double[:, 0], ref.actuator_torque_n_m)
    for j in (0, 1):
        peak = np.max(np.abs(double[:, j]))
        assert np.max(np.abs(single[:, j] - double[:, j])) <= 1e-3 * peak
    # The targets hold under the scenario's own sensors (the slip reflex is tuned to them).
    got = simulate(
        built.plant,
        built.controller,
        built.options,
        controllers["float"].compiled_step(),
        sensors=built.sensors,
    )
    config = built.config
    if config.reflex.enabled:
        # Float's rounding changes the closed loop as a different noise seed would: the double
        # build's arrest over seeds 0-59 spans 39-72 ms (the 60 ms target missed in 3 of 120
        # events), so the float run is held to that spread, and the slip channel's 23 ms lag
        # below it.
        arrest = claims.slip_arrest_claim(config, got)
        assert all(0.023 <= t <= 0.075 for t in arrest.measured), arrest
        checks = (claims.estimate_after_event_claim,)
    else:
        checks = (claims.force_settling_claim, claims.force_rest_error_claim)
    for check in checks:
        assert check(config, got).met, check(config, got)


def test_mujoco_driven_by_the_c_controller(exported):
    """MuJoCo (force-tracking, 1.5 s: approach, touch, 2 N) under the C controller = Python's.

    Fails if the C controller does not fit the Controller protocol the backends use, or differs
    from the Python controller on another plant.
    """
    pytest.importorskip("mujoco")
    from bionic_reflex.backends.mujoco import simulate_mujoco

    built, _, controllers, _ = exported["force-tracking"]
    config = resolve("force-tracking", **{"simulation.duration_s": 1.5})
    options = build(config).options
    angle = config.contact.object_angle_rad
    ref = simulate_mujoco(built.plant, built.controller, options, object_angle_rad=angle)
    got = simulate_mujoco(built.plant, controllers["double"], options, object_angle_rad=angle)
    for column in ("actuator_torque_n_m", "desired_force_n", "contact_force_n"):
        a, b = getattr(ref, column), getattr(got, column)
        assert np.all(np.abs(b - a) <= 1e-12 * np.abs(a)), column
    assert np.max(got.contact_force_n) > 1.5  # the run did reach the 2 N grip


def _reading(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.one_of(st.floats(lo, hi), st.sampled_from([math.nan, math.inf, -math.inf]))


@settings(max_examples=40, deadline=None)
@given(
    name=st.sampled_from(list(REGISTRY)),
    in_contact=st.booleans(),
    rows=st.lists(
        st.tuples(
            _reading(-4.0, 4.0),
            _reading(-1.5e3, 1.5e3),
            _reading(-2.0, 20.0),
            _reading(-0.5, 12.0),
        ),
        min_size=1,
        max_size=60,
    ),
)
def test_fuzz_same_commands_and_faults_in_c_and_python(exported, name, in_contact, rows):
    """Random measurement sequences with NaN/inf: C (double) = Python, command and fault flag.

    Fails if the C fault check or the held command differ from Python's, or a NaN leaks out.
    """
    built, _, controllers, _ = exported[name]
    meas = np.array([(1e-4 * k, *row) for k, row in enumerate(rows)], dtype=float)
    py_cmd, py_fault, py_state = replay_python(built.controller, meas, in_contact)
    c_cmd, c_fault, c_state = controllers["double"].replay(meas, in_contact)
    assert np.all(np.isfinite(c_cmd))
    assert np.array_equal(c_fault, py_fault)
    assert np.all(np.abs(c_cmd - py_cmd) <= 1e-12 * np.abs(py_cmd))
    assert np.array_equal(c_state, py_state)


def _near_a_limit(rows) -> bool:
    """True if a finite reading lies within float rounding (1e-6 relative) of a limit."""
    limits = ((0, math.pi), (1, 1e3), (2, -1.0), (2, 1e3), (3, 10.0))
    for row in rows:
        for index, limit in limits:
            value = row[index]
            if math.isfinite(value) and abs(abs(value) - abs(limit)) <= 1e-6 * abs(limit):
                return True
    return False


@settings(max_examples=40, deadline=None)
@given(
    name=st.sampled_from(list(REGISTRY)),
    rows=st.lists(
        st.tuples(
            _reading(-4.0, 4.0),
            _reading(-1.5e3, 1.5e3),
            _reading(-2.0, 20.0),
            _reading(-0.5, 12.0),
        ),
        min_size=1,
        max_size=60,
    ),
)
def test_fuzz_float_build_same_faults_and_commands_within_1e_4(exported, name, rows):
    """The float build on random sequences: same fault flags, commands within 1e-4 of the peak.

    Readings within float rounding of a limit are left out: there float and double may
    legitimately disagree on which side of the limit a reading lies. The peak is floored at
    0.01 of each command's unit (N m, N, rad): a command that is the small difference of large
    terms (4.9e-5 N m from terms of order 0.1 N m) carries float's rounding of the terms,
    about 6e-8 x 0.1, whatever its own size (found at theta1 = 1 rad, all else 0).
    """
    assume(not _near_a_limit(rows))
    built, _, controllers, _ = exported[name]
    meas = np.array([(1e-4 * k, *row) for k, row in enumerate(rows)], dtype=float)
    py_cmd, py_fault, _ = replay_python(built.controller, meas, True)
    c_cmd, c_fault, _ = controllers["float"].replay(meas, True)
    assert np.all(np.isfinite(c_cmd))
    assert np.array_equal(c_fault, py_fault)
    for j in range(3):
        peak = max(float(np.max(np.abs(py_cmd[:, j]))), 0.01)
        assert np.max(np.abs(c_cmd[:, j] - py_cmd[:, j])) <= 1e-4 * peak


def test_c_controller_protocol_step_matches_python(exported):
    """CController.step (ctypes) returns the Python controller's command and state."""
    built, _, controllers, _ = exported["slip-reflex"]
    c = controllers["double"]
    state_py = built.controller.init(True)
    state_c = c.init(True)
    assert state_c == state_py
    for m in (Measurement(5.0, 0.5, 0.0, 0.49, 0.003), Measurement(5.0001, math.nan, 0, 0, 0)):
        cmd_py, state_py = built.controller.step(state_py, m)
        cmd_c, state_c = c.step(state_c, m)
        assert cmd_c == cmd_py
        assert state_c == state_py
    assert c.fault(state_c)


# --- the translator ------------------------------------------------------------------------


def _uses_a_list(x):
    values = [x, x]
    return values[0]


def _uses_power(x):
    return x**2


@pytest.mark.parametrize("func", [_uses_a_list, _uses_power])
def test_translator_refuses_code_outside_the_subset(func):
    """A construct outside the subset is refused with its function and line, not mistranslated."""
    with pytest.raises(TranslationError, match=rf"{func.__name__} \(line \d+\)"):
        Translator().add(func, {"x": "real"})


# --- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["slip-reflex", "{bad_dir}"], "DIR"),
        (["slip-reflex", "{out}", "--precision", "half"], "unknown precision 'half'"),
        (
            [
                "slip-reflex",
                "{out}",
                "--precision",
                "float",
                "--set",
                # Within its physical range (study/config.py RANGES), but below float's normals.
                "reflex.slip_threshold_m_s=1e-40",
            ],
            "params.reflex[5] (V_TH)",
        ),
        (["no-such-scenario", "{out}"], "neither a registered scenario"),
        (["{missing}.toml", "{out}"], "cannot read config file"),
    ],
    ids=["unwritable-dir", "unknown-precision", "not-exportable-float", "unknown", "no-file"],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, args, needle):
    """Each bad input: exit status 2, one line naming the problem, no file written."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    subs = {
        "bad_dir": str(blocker / "sub"),
        "out": str(tmp_path / "out"),
        "missing": str(tmp_path / "missing"),
    }
    argv = ["export-c", *(a.format(**subs) for a in args)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert needle in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_export_error_names_the_precision():
    with pytest.raises(ExportError, match="unknown precision"):
        export_controller(build(REGISTRY["slip-reflex"]).controller, "x", "0", "quad")


def test_the_settled_touch_in_c_gives_the_python_steps(tmp_path):
    """The settled touch (``impedance.touch_press_ramp_s > 0``) runs in C as in Python.

    The registered scenarios leave it off, so their closed loops never take its branch. A
    grasp from the open finger onto a stiff face, with the hold, the press ramp and the touch
    in the first second, gives the Python commands to 1e-12 in double.
    """
    config = REGISTRY["grasp-and-lift"].with_conditions("real-hand").with_overrides(
        {
            "impedance.law": "robust",
            "reflex.law": "load",
            "reflex.load_preload_n": 0.5,
            "contact.stiffness_n_per_m": 9e4,
            "impedance.touch_press_ramp_s": 0.05,
            "simulation.duration_s": 1.2,
        }
    )
    built = build(config)
    exp = export_controller(built.controller, "settled-touch", "test")
    exp.write(tmp_path)
    controller = CController(compile_shared(tmp_path, "double"), exp, built.controller, "double")
    ref = simulate(built.plant, built.controller, built.options)
    got = simulate(built.plant, built.controller, built.options, controller.compiled_step())
    for column in ("actuator_torque_n_m", "desired_force_n", "contact_force_n"):
        a, b = getattr(ref, column), getattr(got, column)
        assert np.all(np.abs(b - a) <= 1e-12 * np.abs(a)), column
    # The run took the branch: the grip rose to the preload without an impact.
    assert 0.45 <= float(np.max(ref.contact_force_n[ref.time_s < 1.0])) <= 0.6

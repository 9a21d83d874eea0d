"""The scenario figures show their claims: zooms on the transients, marks, readable curves.

Each figure is built from a short real run (a second or two of the registered scenario with its
schedule moved earlier) and inspected through matplotlib's objects.
"""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from bionic_reflex.analysis.metrics import scenario_metrics
from bionic_reflex.plots.paper import law_comparison_figure, scenario_figure
from bionic_reflex.plots.zoom import ZOOM_MARK
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.registry import REGISTRY, resolve

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("scenario_figures")

SLIP = resolve(
    "slip-reflex",
    **{"simulation.duration_s": 1.2, "object.mass_over_mu_times_s": (0.0, 0.3, 0.75)},
)
FORCE = resolve(
    "force-tracking",
    **{"simulation.duration_s": 1.4, "command.force_times_s": (0.0, 0.2, 0.8)},
)
GRASP = resolve(
    "grasp-and-lift",
    **{
        "simulation.duration_s": 1.6,
        "object.lift_time_s": 0.6,
        "object.mass_over_mu_times_s": (0.0, 0.9, 1.3),
    },
)


@pytest.fixture(scope="module")
def runs():
    out = {c.name: (c, run_scenario(c).result) for c in (SLIP, FORCE, GRASP)}
    yield out
    plt.close("all")


def _zooms(fig):
    """The zoom panels: axes whose x-range is narrower than the run's."""
    return [ax for ax in fig.axes if ax.get_xlim()[1] - ax.get_xlim()[0] < 0.9]


def _mark_times(ax) -> list[float]:
    return sorted(float(line.get_xdata()[0]) for line in ax.get_lines() if line.get_gid() == "mark")


def test_each_slip_event_has_a_zoom_that_brackets_the_slip_and_its_arrest(runs) -> None:
    config, result = runs["slip-reflex"]
    fig = scenario_figure(config, [result])
    events = scenario_metrics(config, result)["reflex"]["load_steps"]
    assert len(events) == 2
    zooms = _zooms(fig)
    assert len(zooms) == 3 * len(events)  # a zoom per row and event
    for event in events:
        t0, arrest = event["time_s"], event["slip_arrest_time_s"]
        assert 0.05 < arrest < 0.4  # it slipped and was caught (README: about 150 ms)
        mine = [ax for ax in zooms if ax.get_xlim()[0] < t0 < ax.get_xlim()[1]]
        assert len(mine) == 3
        lo, hi = mine[0].get_xlim()
        assert lo < t0 and t0 + arrest < hi  # the step and the arrest both show
        assert hi - lo < 3.0 * arrest  # and fill the panel: not a sliver
    # The windows are shaded on the whole-run panels.
    main = [ax for ax in fig.axes if ax not in zooms]
    assert all(any(p.get_gid() == ZOOM_MARK for p in ax.patches) for ax in main)


def test_load_steps_are_marked_at_the_schedules_times_on_every_whole_run_panel(runs) -> None:
    config, result = runs["slip-reflex"]
    fig = scenario_figure(config, [result])
    main = [ax for ax in fig.axes if ax not in _zooms(fig)]
    assert len(main) == 3
    for ax in main:
        assert _mark_times(ax) == pytest.approx([0.3, 0.75], abs=1e-12)
    labels = [t.get_text() for t in main[0].texts if t.get_gid() == "mark-label"]
    assert labels == [" m/mu 70 g", " m/mu 80 g"]


def test_the_estimate_is_drawn_over_a_thinner_dashed_truth(runs) -> None:
    config, result = runs["slip-reflex"]
    fig = scenario_figure(config, [result])
    for ax in fig.axes:
        lines = {line.get_label(): line for line in ax.get_lines()}
        truth = lines.get("true m/mu")
        if truth is None:
            continue
        estimate = lines["estimate (builtin)"]
        assert estimate.get_zorder() > truth.get_zorder()
        assert estimate.get_linewidth() > truth.get_linewidth()
        assert truth.get_linestyle() == "--" and estimate.get_linestyle() == "-"
        assert estimate.get_color() != truth.get_color()


def test_a_modified_paper_scenario_is_titled_by_its_changes_and_the_registered_one_by_figure(
    runs,
) -> None:
    config, result = runs["slip-reflex"]
    title = scenario_figure(config, [result])._suptitle.get_text()
    assert title.startswith("slip-reflex — ideal, paper's laws (changed: ")
    assert "Fig" not in title
    registered = scenario_figure(REGISTRY["slip-reflex"], [result])._suptitle.get_text()
    assert registered == "Figs. 6-7: slip-reflex — ideal, paper's laws"


def test_each_force_step_has_a_zoom_that_brackets_the_step_and_its_settling(runs) -> None:
    config, result = runs["force-tracking"]
    fig = scenario_figure(config, [result])
    steps = [s for s in scenario_metrics(config, result)["force"]["force_steps"] if s["time_s"]]
    assert [s["time_s"] for s in steps] == [0.2, 0.8]
    zooms = _zooms(fig)
    assert len(zooms) == 2 * len(steps)
    for step in steps:
        t0, settle = step["time_s"], step["settling_time_2pct_s"]
        assert 0.02 < settle < 0.5
        mine = [ax for ax in zooms if ax.get_xlim()[0] < t0 < ax.get_xlim()[1]]
        assert len(mine) == 2
        lo, hi = mine[0].get_xlim()
        assert lo < t0 and t0 + settle < hi < t0 + 3.0 * settle
        done = [ln for ln in mine[0].get_lines() if ln.get_gid() == "done"]
        assert len(done) == 1 and done[0].get_xdata()[0] == pytest.approx(t0 + settle, abs=1e-12)
    main = [ax for ax in fig.axes if ax not in zooms]
    assert all(_mark_times(ax) == pytest.approx([0.2, 0.8], abs=1e-12) for ax in main)


def test_grasp_and_lift_puts_angle_and_force_on_panels_of_their_own_and_zooms_on_the_lift(
    runs,
) -> None:
    config, result = runs["grasp-and-lift"]
    fig = scenario_figure(config, [result])
    by_label = {ax.get_ylabel(): ax for ax in fig.axes[:2]}
    angle, force = by_label["theta1 (rad)"], by_label["contact force (N)"]
    # No twin axes: the two panels do not overlap on the page.
    assert not angle.get_position().overlaps(force.get_position())
    acq_end = angle.get_xlim()[1]
    for ax, data in (
        (angle, result.theta1_rad[result.time_s <= acq_end]),
        (force, result.contact_force_n[result.time_s <= acq_end]),
    ):
        lo, hi = ax.get_ylim()
        span = float(data.max() - data.min())
        assert lo <= data.min() and hi >= data.max()
        assert hi - lo < 1.3 * span  # scaled to its own data, not a shared 0-0.5
    acquisition = scenario_metrics(config, result)["acquisition"]
    settle = acquisition["grip_settling_time_2pct_s"]
    assert 0.05 < settle < 0.3  # README: 118 ms
    # The acquisition panels end after the grip settles and before the lift.
    assert config.reflex.grasp_time_s + settle < acq_end < config.object.lift_time_s
    lifts = [ax for ax in _zooms(fig) if ax.get_xlim()[0] < 0.6 < ax.get_xlim()[1]]
    assert len(lifts) == 3
    assert all(ax.get_xlim()[1] - ax.get_xlim()[0] < 0.3 for ax in lifts)
    assert _mark_times(fig.axes[2]) == pytest.approx([0.2, 0.6, 0.9, 1.3], abs=1e-12)


def test_law_comparison_marks_the_steps_and_keeps_the_estimate_on_top(runs) -> None:
    _, slip = runs["slip-reflex"]
    _, force = runs["force-tracking"]
    fig = law_comparison_figure([("a", force, slip), ("b", force, slip)], title="laws")
    assert fig._suptitle.get_text() == "laws"
    axes = np.array(fig.axes).reshape(4, 2)
    dt = float(slip.time_s[1] - slip.time_s[0])
    for j in range(2):
        assert _mark_times(axes[0, j]) == pytest.approx([0.2, 0.8], abs=dt)
        for i in (1, 2, 3):
            assert _mark_times(axes[i, j]) == pytest.approx([0.3, 0.75], abs=dt)
        lines = {line.get_label(): line for line in axes[3, j].get_lines()}
        assert lines["estimate"].get_zorder() > lines["true m/mu"].get_zorder()


def test_a_fragile_objects_crush_limit_is_drawn_on_every_grip_force_panel(runs) -> None:
    config, result = runs["slip-reflex"]
    fragile = config.with_overrides({"object.crush_limit_n": 0.75})
    fig = scenario_figure(fragile, [result])
    grip = [
        ax
        for ax in fig.axes
        if ax.get_lines() and "contact f_e (builtin)" in {ln.get_label() for ln in ax.get_lines()}
    ]
    assert len(grip) == 3  # the whole run and the two events
    for ax in grip:
        limits = [ln for ln in ax.get_lines() if ln.get_gid() == "crush-limit"]
        assert len(limits) == 1 and limits[0].get_ydata()[0] == 0.75
        lo, hi = ax.get_ylim()
        assert lo < 0.75 < hi
    assert not any(
        ln.get_gid() == "crush-limit"
        for ax in scenario_figure(config, [result]).axes
        for ln in ax.get_lines()
    )


def test_the_callers_axes_get_the_whole_run_and_marks_read_from_the_result(runs) -> None:
    from bionic_reflex.plots.paper import slip_reflex_figure

    _, result = runs["slip-reflex"]
    fig, axes = plt.subplots(3, 1)
    assert slip_reflex_figure([result], axes=list(axes)) is fig
    assert len(fig.axes) == 3  # no zoom panels added to someone else's figure
    dt = float(result.time_s[1] - result.time_s[0])
    for ax in axes:
        assert _mark_times(ax) == pytest.approx([0.3, 0.75], abs=dt)
    with pytest.raises(ValueError, match="3 Axes"):
        slip_reflex_figure([result], axes=list(axes[:2]))


def test_an_overlay_of_two_runs_that_agree_shows_both(runs) -> None:
    config, result = runs["slip-reflex"]
    fig = scenario_figure(config, [result, result])
    velocity = fig.axes[0]
    first, second = [ln for ln in velocity.get_lines() if ln.get_gid() != "mark"]
    assert np.array_equal(first.get_ydata(), second.get_ydata())
    assert second.get_zorder() > first.get_zorder()  # the dashed second run on top
    assert first.get_linestyle() == "-" and second.get_linestyle() == "--"
    assert second.get_linewidth() < first.get_linewidth()
    assert first.get_color() != second.get_color()


def test_the_difference_figure_marks_the_load_steps(runs) -> None:
    from bionic_reflex.plots.paper import difference_figure

    _, result = runs["slip-reflex"]
    fig = difference_figure(result, result)
    dt = float(result.time_s[1] - result.time_s[0])
    for ax in fig.axes:
        assert _mark_times(ax) == pytest.approx([0.3, 0.75], abs=dt)
        data = [ln for ln in ax.get_lines() if ln.get_gid() != "mark"]
        assert len(data) == 1 and not np.any(data[0].get_ydata())  # a run minus itself is 0

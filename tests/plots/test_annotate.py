"""Labels, titles and event marks of the figures (plots/annotate.py)."""

from dataclasses import replace

import pytest

from bionic_reflex.plots.annotate import (
    conditions_name,
    is_paper_run,
    law_name,
    metric_label,
    scenario_title,
    schedule_marks,
)
from bionic_reflex.scenario.registry import PAPER_SCENARIOS, REGISTRY, resolve


@pytest.mark.parametrize(
    ("key", "label", "factor"),
    [
        ("mean_slip_per_event_m", "mean slip per event (mm)", 1e3),
        ("worst_arrest_time_s", "worst arrest time (ms)", 1e3),
        ("worst_force_settling_s", "worst force settling (ms)", 1e3),
        ("peak_slip_velocity_m_s", "peak slip velocity (mm/s)", 1e3),
        ("max(peak_force_n)", "max peak force (N)", 1.0),
        ("p95(slip_per_event_m)", "p95 slip per event (mm)", 1e3),
        ("max(grip_overshoot_pct)", "max grip overshoot (%)", 1.0),
        ("max(force_over_holding)", "max force over holding", 1.0),
        ("held_fraction", "held fraction (share of runs)", 1.0),
        ("contact.stiffness_n_per_m", "contact stiffness (kN/m)", 1e-3),
        ("object.mass_over_mu_kg[1]", "object mass over mu [1] (g)", 1e3),
        ("sensors.slip_velocity_noise_rms_m_s", "sensors slip velocity noise rms (mm/s)", 1e3),
        ("simulation.control_rate_hz", "simulation control rate (Hz)", 1.0),
        ("reflex.slip_gain_per_s", "reflex slip gain (1/s)", 1.0),
        ("sensors.theta1_rate_noise_rms_rad_s", "sensors theta1 rate noise rms (rad/s)", 1.0),
        ("actuation.torque_limit_n_m", "actuation torque limit (mN m)", 1e3),
        ("object.mass_kg", "object mass (g)", 1e3),
        ("command.setpoint_rad", "command setpoint (rad)", 1.0),
        (
            "metrics.reflex.load_steps.0.peak_force_over_holding",
            "reflex load steps 0 peak force over holding",
            1.0,
        ),
    ],
)
def test_metric_label_gives_the_unit_once_and_its_factor(key, label, factor) -> None:
    got, f = metric_label(key)
    assert got == label
    assert f == pytest.approx(factor, rel=1e-15)
    assert got.count("(") <= 1  # the unit once, never "(m) (mm)"


def test_the_paper_runs_are_exactly_the_registered_paper_scenarios() -> None:
    for name in PAPER_SCENARIOS:
        assert is_paper_run(REGISTRY[name])
        # How a run is recorded does not change what it shows.
        assert is_paper_run(resolve(name, **{"simulation.record_rate_hz": 500.0}))
        assert not is_paper_run(REGISTRY[name].with_conditions("real-hand"))
    assert not is_paper_run(REGISTRY["slip-reflex-real-hand"])
    assert not is_paper_run(REGISTRY["grasp-and-lift"])  # ours, not the paper's
    assert not is_paper_run(resolve("slip-reflex", **{"reflex.law": "robust"}))
    assert not is_paper_run(resolve("force-tracking", **{"contact.stiffness_n_per_m": 3e3}))
    # A copy of a paper scenario under another name is not registered as the paper's.
    assert not is_paper_run(replace(REGISTRY["slip-reflex"], name="my-slip"))


def test_titles_name_scenario_conditions_and_law_and_cite_only_the_papers_runs() -> None:
    assert scenario_title(REGISTRY["slip-reflex"]) == "Figs. 6-7: slip-reflex — ideal, paper's laws"
    assert scenario_title(REGISTRY["step-response"]).startswith("Fig. 3: step-response — ideal")
    robust = scenario_title(REGISTRY["slip-reflex-real-hand-robust"])
    assert robust == "slip-reflex-real-hand-robust — real-hand, robust laws"
    # `run force-tracking --conditions real-hand` keeps the name but is no longer Fig. 4.
    real = scenario_title(REGISTRY["force-tracking"].with_conditions("real-hand"))
    assert real == "force-tracking — real-hand, paper's law"
    changed = scenario_title(resolve("force-tracking", **{"contact.stiffness_n_per_m": 3e3}))
    assert changed == "force-tracking — ideal, paper's law (changed: contact.stiffness_n_per_m)"
    for name, config in REGISTRY.items():
        assert ("Fig" in scenario_title(config)) == (name in PAPER_SCENARIOS), name


def test_conditions_and_laws_are_read_from_the_config() -> None:
    assert conditions_name(REGISTRY["slip-reflex"]) == "ideal"
    assert conditions_name(REGISTRY["slip-reflex-real-hand-robust"]) == "real-hand"
    noisy = resolve("slip-reflex", **{"sensors.slip_velocity_noise_rms_m_s": 1e-4})
    assert conditions_name(noisy) == "custom"
    # The control rate alone is a simulation setting, not a condition.
    assert conditions_name(resolve("slip-reflex", **{"simulation.control_rate_hz": 1e3})) == "ideal"
    assert law_name(REGISTRY["force-tracking-real-hand-robust"]) == "robust law"
    mixed = resolve("slip-reflex", **{"reflex.law": "robust"})
    assert law_name(mixed) == "paper's force loop, robust reflex"


def test_schedule_marks_are_the_configs_load_and_force_steps_within_the_run() -> None:
    slip = schedule_marks(REGISTRY["slip-reflex"])
    assert slip == [(5.0, "m/mu 70 g"), (10.0, "m/mu 80 g")]
    grasp = schedule_marks(REGISTRY["grasp-and-lift"])
    assert [t for t, _ in grasp] == [0.2, 1.0, 5.0, 10.0]
    assert [label for _, label in grasp[:2]] == ["grasp", "lift"]
    force = schedule_marks(REGISTRY["force-tracking"])
    assert force == [(1.0, "f_d 2 N"), (6.0, "f_d 5 N")]
    short = resolve("slip-reflex", **{"simulation.duration_s": 7.0})
    assert [t for t, _ in schedule_marks(short)] == [5.0]  # the 10 s step is after the end
    assert schedule_marks(REGISTRY["step-response"]) == []

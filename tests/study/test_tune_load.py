"""``tune`` tunes the load-following reflex: its design keys are config keys like any other."""

from __future__ import annotations

import math

from bionic_reflex.scenario.config import load_toml
from bionic_reflex.scenario.registry import REGISTRY
from bionic_reflex.study.executors import LocalExecutor
from bionic_reflex.study.tune import run_tune
from bionic_reflex.study.tune_spec import parse_tune_spec

SPEC = """
base = "slip-reflex-real-hand-load"
seed = 2
n_trials = 3
[set]
"simulation.duration_s" = 0.8
"object.mass_over_mu_times_s" = [0.0, 0.3]
"object.mass_over_mu_kg" = [0.05, 0.1]
[params]
"reflex.load_tracking_hz" = { low = 10.0, high = 60.0, log = true }
"reflex.load_slip_boost_limit" = { low = 0.0, high = 0.5 }
[objective]
metric = "slip_per_event_m"
statistic = "mean"
"""


def test_tune_searches_the_load_laws_keys_and_writes_a_runnable_config(tmp_path) -> None:
    spec = parse_tune_spec(SPEC)
    out = run_tune(spec, tmp_path, executor=LocalExecutor(1), progress=False, base_trial=False)
    assert len(out.study.trials) == 3
    best = out.best_params
    assert best is not None
    assert 10.0 <= best["reflex.load_tracking_hz"] <= 60.0
    assert 0.0 <= best["reflex.load_slip_boost_limit"] <= 0.5
    # A +100 % step slips: the objective measured something, and not a dropped object.
    assert 0.0 < out.best_value < 0.01 and math.isfinite(out.best_value)
    tuned = load_toml(tmp_path / "best.toml", REGISTRY)
    assert tuned.reflex.law == "load"
    assert tuned.reflex.load_tracking_hz == best["reflex.load_tracking_hz"]

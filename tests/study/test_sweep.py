"""The sweep engine: records, status, headline metrics, batches, and executors that agree."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from bionic_reflex.analysis.metrics import HELD_SLIDE_M
from bionic_reflex.study.executors import DaskExecutor, LocalExecutor
from bionic_reflex.study.sweep import (
    flatten_metrics,
    headline_metrics,
    make_batches,
    run_status,
    run_sweep,
)
from bionic_reflex.study.sweep_spec import SweepRun, parse_spec
from bionic_reflex.study.sweep_store import METADATA_SPEC, METADATA_VERSION

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = pytest.mark.xdist_group("sweep")

# 2 x 3 x 2 = 12 short runs; desired_inertia = 1e-4 diverges at once (0.2 ms).
SPEC = """
base = "step-response"
seed = 2
batch_runs = 3
[set]
"simulation.duration_s" = 0.2
[grid]
"impedance.desired_inertia" = [1.0, 1e-4]
"impedance.desired_damping" = [150.0, 190.0, 250.0]
[random]
n_samples = 2
"finger.link_masses_kg[0]" = { uniform = [0.006, 0.008] }
"""


def test_flatten_keeps_every_leaf_and_turns_none_into_nan() -> None:
    flat = flatten_metrics(
        {"a": {"x_s": 1, "held_at_end": np.bool_(True)}, "steps": [{"t_s": None}, {"t_s": 2.5}]}
    )
    assert flat["a.x_s"] == 1 and isinstance(flat["a.held_at_end"], bool)
    assert math.isnan(flat["steps.0.t_s"]) and flat["steps.1.t_s"] == 2.5
    assert list(flat) == ["a.x_s", "a.held_at_end", "steps.0.t_s", "steps.1.t_s"]


def test_status_and_headlines_from_whatever_metrics_exist() -> None:
    held = {"reflex.load_steps.0.held": True, "reflex.initial_interval.held_at_end": True}
    assert run_status(held) == ("held", "")
    creeping = {"reflex.load_steps.1.arrested": True, "reflex.load_steps.1.held": False}
    assert run_status({**held, **creeping}) == (
        "dropped",
        "reflex.load_steps.1: creeping after the arrest",
    )
    falling = {"reflex.load_steps.1.arrested": False, "reflex.load_steps.1.held": False}
    assert run_status({**held, **falling})[1] == "reflex.load_steps.1: not arrested"
    assert run_status({**held, "x.held_at_end": False})[1] == "x: not held"
    assert run_status({"step.overshoot_pct": 0.0}) == ("ok", "")
    # A grasp outcome decides where there is one (issue 9's held / dropped / crushed).
    assert run_status({**held, "grasp.outcome": "crushed"}) == ("crushed", "crushed")
    both = {**held, **falling, "grasp.outcome": "dropped, crushed"}
    assert run_status(both) == ("dropped", "reflex.load_steps.1: not arrested; crushed")
    assert run_status({**held, "grasp.outcome": "held"}) == ("held", "")
    creeps = {**held, **creeping, "grasp.outcome": "creeping"}
    assert run_status(creeps) == ("creeping", "reflex.load_steps.1: creeping after the arrest")
    far = {**held, "grasp.outcome": "dropped", "grasp.slip_distance_total_m": 0.1234}
    assert run_status(far) == ("dropped", "slid 123 mm in all")
    # A slide past the held threshold, not dropped, is a failure of its own; a crush outranks it.
    slid = {**held, "grasp.outcome": "slid", "grasp.slip_distance_total_m": 0.025}
    assert run_status(slid) == ("slid", "slid 25 mm in all")
    assert run_status({**slid, "grasp.outcome": "slid, crushed"})[0] == "crushed"
    flat = {
        "reflex.load_steps.0.slip_arrest_time_s": 0.2,
        "reflex.load_steps.1.slip_arrest_time_s": math.nan,  # None (nothing slipped) -> NaN
        "reflex.load_steps.0.slip_distance_m": 0.004,
        "reflex.load_steps.1.slip_distance_m": 0.002,
    }
    assert headline_metrics(flat) == {"worst_arrest_time_s": 0.2, "mean_slip_per_event_m": 0.003}
    # A failure is the worst value, never dropped from the headline: a step that slipped and
    # was never arrested, or a force step that never settled, counts as inf.
    never = {**flat, "reflex.load_steps.1.arrested": False}
    assert headline_metrics(never)["worst_arrest_time_s"] == math.inf
    settling = {
        "force.force_steps.0.settling_time_2pct_s": math.nan,
        "force.force_steps.1.settling_time_2pct_s": 0.05,
    }
    assert headline_metrics(settling) == {"worst_force_settling_s": math.inf}
    assert headline_metrics({"step.overshoot_pct": 1.0}) == {}


def test_batches_last_about_a_second_and_cover_every_run_once() -> None:
    runs = [SweepRun(i, {}, 0, {}) for i in range(100)]
    batches = make_batches(runs, [0.3] * 100, n_workers=2, batch_runs=None)
    assert [r.run_id for b in batches for r in b] == list(range(100))
    assert all(len(b) == 4 for b in batches[:-1])  # 4 x 0.3 s >= 1 s > 3 x 0.3 s
    # A sweep shorter than one task per worker is split between the workers.
    assert len(make_batches(runs[:4], [0.1] * 4, n_workers=2, batch_runs=None)) == 2
    assert [len(b) for b in make_batches(runs[:7], [1.0] * 7, 2, batch_runs=3)] == [3, 3, 1]


def _thread_settings() -> tuple[str, int, int]:
    import os

    import numba

    return os.environ["NUMBA_NUM_THREADS"], numba.config.NUMBA_NUM_THREADS, os.getpid()


def test_pool_workers_run_numba_on_one_thread() -> None:
    results = dict(LocalExecutor(2).map_unordered(_thread_settings, [(), (), (), ()]))
    assert sorted(results) == [0, 1, 2, 3]
    assert {(env, cfg) for env, cfg, _ in results.values()} == {("1", 1)}


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("serial")
    return run_sweep(parse_spec(SPEC), out, executor=LocalExecutor(1), progress=False), out


def test_table_has_one_row_per_run_with_status_and_metadata(serial) -> None:
    outcome, out = serial
    table = outcome.table
    assert list(table["run_id"]) == list(range(12))
    assert list(table.columns[:6]) == [
        "run_id",
        "replicate",
        "impedance.desired_inertia",
        "impedance.desired_damping",
        "finger.link_masses_kg[0]",
        "status",
    ]
    diverged = table["impedance.desired_inertia"] == 1e-4
    assert set(table.loc[diverged, "status"]) == {"diverged"}
    assert table.loc[diverged, "message"].str.contains("diverged at t = ").all()
    assert set(table.loc[~diverged, "status"]) == {"ok"}
    settling = table["metrics.step.settling_time_2pct_s"]
    assert settling[diverged].isna().all()
    assert ((settling[~diverged] > 0.02) & (settling[~diverged] < 0.15)).all()
    import pyarrow.parquet as pq

    meta = pq.read_schema(out / "sweep.parquet").metadata
    assert meta[METADATA_SPEC].decode() == SPEC
    assert meta[METADATA_VERSION]
    pd.testing.assert_frame_equal(pd.read_parquet(out / "sweep.parquet"), table)
    from_csv = pd.read_csv(out / "sweep.csv", keep_default_na=False, na_values=[""])
    np.testing.assert_array_equal(
        from_csv["metrics.step.overshoot_pct"], table["metrics.step.overshoot_pct"]
    )
    assert outcome.summary[0] == "12 runs: 6 ok, 6 diverged"


def test_rerun_into_the_same_directory_runs_nothing(serial) -> None:
    outcome, out = serial
    again = run_sweep(parse_spec(SPEC), out, executor=LocalExecutor(1), progress=False)
    assert (again.n_run_now, again.n_reused) == (0, 12)
    pd.testing.assert_frame_equal(again.table, outcome.table)


def test_a_sweep_made_by_other_code_is_not_resumed(serial, monkeypatch) -> None:
    """Resuming into a directory whose chunks another version of the code wrote would mix two
    programs' numbers in one table (review finding): the code's digest is in the fingerprint,
    and the store refuses the directory.
    """
    from bionic_reflex.scenario.config import ConfigError
    from bionic_reflex.study import grid

    _, out = serial
    monkeypatch.setattr(grid, "code_digest", lambda: "0" * 64)
    with pytest.raises(ConfigError, match="version of the code"):
        run_sweep(parse_spec(SPEC), out, executor=LocalExecutor(1), progress=False)


def test_process_pool_and_dask_cluster_give_the_same_table(serial, tmp_path) -> None:
    from distributed import LocalCluster

    outcome, out = serial
    pool = run_sweep(parse_spec(SPEC), tmp_path / "pool", executor=LocalExecutor(2), progress=False)
    pd.testing.assert_frame_equal(pool.table, outcome.table)
    with LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        executor = DaskExecutor(cluster.scheduler_address)
        try:
            dask = run_sweep(parse_spec(SPEC), tmp_path / "dask", executor=executor, progress=False)
        finally:
            executor.close()
    pd.testing.assert_frame_equal(dask.table, outcome.table)
    parquet = (tmp_path / "dask" / "sweep.parquet").read_bytes()
    assert parquet == (out / "sweep.parquet").read_bytes()


SLIP = """
base = "slip-reflex"
[set]
"simulation.duration_s" = 7.0  # the creep rate is measured over the last 0.5 s
"simulation.control_rate_hz" = 2000.0
[grid]
"reflex.adaptive_gain_per_n2_s" = [1e-3, 320.0]
"reflex.slip_gain_per_s" = [10.0, 20.0]
[replicates]
n = 2
key = "simulation.integration_substeps"
first_seed = 1
"""


def test_a_reflex_too_slow_to_hold_is_dropped_and_figures_are_drawn(tmp_path) -> None:
    from bionic_reflex.plots.sweep import write_sweep_figures

    spec = parse_spec(SLIP)
    outcome = run_sweep(spec, tmp_path, executor=LocalExecutor(1), progress=False)
    table = outcome.table
    slow = table["reflex.adaptive_gain_per_n2_s"] == 1e-3
    assert set(table.loc[slow, "status"]) == {"dropped"}
    assert set(table.loc[slow, "message"]) == {"reflex.load_steps.0: not arrested"}
    assert list(table["simulation.integration_substeps"]) == [1, 2] * 4
    # Arrested: one event of the paper's step (50 g -> 70 g) slips millimetres at 2 kHz
    # (README); held up to the held threshold, "slid" beyond it.
    arrested = table.loc[~slow]
    held = arrested["mean_slip_per_event_m"]
    assert ((held > 5e-3) & (held < 40e-3)).all()
    expected = np.where(held > HELD_SLIDE_M, "slid", "held")
    assert list(arrested["status"]) == list(expected)
    assert (table.loc[slow, "mean_slip_per_event_m"] > 0.05).all()
    failed = (table["status"] != "held").mean()
    rate = f"failure rate (creeping, slid, dropped, crushed or diverged): {failed:.1%}"
    assert rate in outcome.summary
    paths = write_sweep_figures(table, spec, tmp_path)
    names = sorted(p.name for p in paths)
    assert len(names) == 3 + 2  # 3 heatmaps (2 headlines + held fraction), 2 ECDFs (replicates)
    assert all(p.stat().st_size > 10_000 for p in paths)
    assert any(n.startswith("heatmap-held-fraction--") for n in names)


def test_noise_replicates_differ_and_repeat_exactly(tmp_path) -> None:
    text = """
base = "slip-reflex"
seed = 3
[set]
"simulation.duration_s" = 7.0
"simulation.control_rate_hz" = 2000.0
"sensors.slip_velocity_noise_rms_m_s" = 1e-4
[replicates]
n = 2
"""
    first = run_sweep(parse_spec(text), tmp_path / "a", executor=LocalExecutor(1), progress=False)
    again = run_sweep(parse_spec(text), tmp_path / "b", executor=LocalExecutor(1), progress=False)
    table = first.table
    assert list(table["sensors.seed"]) == [3, 4]
    slip = table["metrics.reflex.load_steps.0.slip_distance_m"]
    assert slip[0] != slip[1]  # another noise stream, another run
    pd.testing.assert_frame_equal(again.table, table)  # the same seeds, the same numbers

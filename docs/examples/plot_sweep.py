"""
A small sweep: control rate against the slip gain
==================================================

A sweep runs one scenario over grid axes, random axes and noise replicates and stores one
table row per run. This one is small (six runs, one worker, a few seconds): the paper's
slip-reflex run cut to its first load step (50 to 70 g at 5 s), over three control rates and
two slip gains ``b``. The same spec as a file runs with ``bionic-reflex sweep SPEC.toml``; the
findings' maps are larger specs of the same kind (``docs/sweeps/``).
"""

# %%
# The spec
# --------
# A spec is TOML with the dotted keys of ``--set``. ``parse_spec`` reads it from a string;
# ``load_spec`` from a file (``bionic-reflex sweep --example`` prints a commented one).
import tempfile

import matplotlib.pyplot as plt

from bionic_reflex.plots.sweep import heatmap_figure
from bionic_reflex.study.executors import LocalExecutor
from bionic_reflex.study.sweep import run_sweep
from bionic_reflex.study.sweep_spec import parse_spec

spec = parse_spec(
    """
base = "slip-reflex"
seed = 1
[set]
"simulation.duration_s" = 7.0
"object.mass_over_mu_times_s" = [0.0, 5.0]
"object.mass_over_mu_kg" = [0.05, 0.07]
[grid]
"simulation.control_rate_hz" = [2000.0, 5000.0, 10000.0]
"reflex.slip_gain_per_s" = [10.0, 30.0]
"""
)
print(spec.n_runs, "runs")

# %%
# Run it
# ------
# ``LocalExecutor(1)`` runs in this process; ``LocalExecutor()`` uses every core. The
# directory keeps finished runs in its SQLite store, ``sweep.db``: running the same spec into
# it again runs only the missing ones.
with tempfile.TemporaryDirectory() as out:
    outcome = run_sweep(spec, out, executor=LocalExecutor(1), progress=False)
table = outcome.table
print("\n".join(outcome.summary))

# %%
# The table has a row per run: the swept keys, a status, the headline metrics and every metric
# flattened as ``metrics.<path>``.
columns = [
    "simulation.control_rate_hz",
    "reflex.slip_gain_per_s",
    "status",
    "worst_arrest_time_s",
    "mean_slip_per_event_m",
]
print(table[columns].to_string(index=False))

# %%
# A map of the slip per event: it falls with ``b`` and with the control rate.
fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
heatmap_figure(
    table, "simulation.control_rate_hz", "reflex.slip_gain_per_s", "mean_slip_per_event_m", ax=ax
)

"""
The controller as C, driven from Python
=======================================

``bionic-reflex export-c`` writes the whole grip controller (the two-phase impedance law, the
reflex and the sensor-fault check) as a C99 ``init``/``step`` pair over fixed-size structs,
generated from the same compiled Python kernels the simulation runs. Here the export is done
from Python, built with the system C compiler (``cc``) in both precisions, and replayed on the
measurements of a simulated run next to the Python controller.

The reflex differentiates the slip velocity over the control period it was exported for, so
the export and the hand must run at the same rate: this one is built for 1 kHz.
"""

# %%
# A run to replay
# ---------------
# The paper's slip-reflex scenario at 1 kHz, cut to its first load step and recorded at every
# control period, so that each recorded sample is one measurement the controller read.
import shutil
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import bionic_reflex
from bionic_reflex.export.c_export import export_controller
from bionic_reflex.export.native import CController, compile_shared, replay_python
from bionic_reflex.scenario.build import build
from bionic_reflex.scenario.registry import resolve

config = resolve(
    "slip-reflex",
    simulation={"control_rate_hz": 1000.0, "record_rate_hz": 1000.0, "duration_s": 7.0},
    object={"mass_over_mu_times_s": [0.0, 5.0], "mass_over_mu_kg": [0.05, 0.07]},
)
built = build(config)
df = built.simulate().to_pandas()
columns = [
    "time_s",
    "theta1_rad_measured",
    "theta1_rate_rad_s_measured",
    "contact_force_n_measured",
    "slip_velocity_m_s_measured",
]
measurements = df[columns].to_numpy()
print(measurements.shape, "measurements")

# %%
# Export and compile
# ------------------
# ``export_controller`` returns the header and source; ``compile_shared`` builds them with
# ``-std=c99 -Wall -Wextra -Werror -pedantic`` as a shared library, and ``CController`` loads it
# with ctypes.
work = Path(tempfile.mkdtemp(prefix="bionic-reflex-export-"))  # removed at the end
exported = export_controller(built.controller, config.name, bionic_reflex.__version__)
header, source = exported.write(work)
print(header.name, source.name, f"state: {exported.n_state} reals")
print("\n".join(exported.header.splitlines()[:12]))

libraries = {p: compile_shared(work, precision=p) for p in ("double", "float")}
c_double = CController(libraries["double"], exported, built.controller, "double")
c_float = CController(libraries["float"], exported, built.controller, "float")

# %%
# Replay the measurements
# -----------------------
# Both controllers start from the settled grasp (in contact) and step through the same
# measurements; column 0 of the commands is the actuator torque (N m).
python_commands, _, _ = replay_python(built.controller, measurements, in_contact=True)
double_commands, double_faults, _ = c_double.replay(measurements, in_contact=True)
float_commands, _, _ = c_float.replay(measurements, in_contact=True)

tau_py = python_commands[:, 0]
peak = np.max(np.abs(tau_py))
print(
    f"double C vs Python: max |difference| {np.max(np.abs(double_commands[:, 0] - tau_py)):.3g} N m"
)
float_error = np.max(np.abs(float_commands[:, 0] - tau_py)) / peak
print(f"float C vs Python: max |difference| / peak {float_error:.3g}")
print("faults raised:", int(double_faults.sum()))

# %%
# The commands around the load step at 5 s, and what float's rounding changes:
t = measurements[:, 0]
window = (t > 4.95) & (t < 5.4)
fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
top.plot(t[window], tau_py[window] * 1e3, label="Python")
top.plot(t[window], double_commands[window, 0] * 1e3, "--", label="C, double")
top.set_ylabel("actuator torque (mN m)")
top.legend()
bottom.plot(t[window], (double_commands[window, 0] - tau_py[window]) * 1e3, label="double - Python")
bottom.plot(t[window], (float_commands[window, 0] - tau_py[window]) * 1e3, label="float - Python")
bottom.set_ylabel("difference (mN m)")
bottom.set_xlabel("time (s)")
bottom.legend()
fig.suptitle("The exported C controller against Python, replaying one run")
fig.tight_layout()

# The build directory was only for this example (the loaded libraries stay usable):
shutil.rmtree(work)

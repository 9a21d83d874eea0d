"""
From the paper's finger to the reflex on your own finger
=========================================================

This tutorial walks from the model to the closed loop. It builds the paper's three-link
finger, reduces it under the paper's joint coupling, then describes a finger of its own (four
links, another coupling), checks its reduced model and runs the paper's bionic reflex on it
through the same load steps as the paper's Figs. 6-7.

Every quantity is SI and its unit is in its name (``link_lengths_m``, ``slip_velocity_m_s``).
"""

# %%
# The paper's finger and its coupling
# -----------------------------------
# :class:`~bionic_reflex.FingerParams` holds the links (40, 30, 20 mm; uniform rods by default)
# and :class:`~bionic_reflex.PlanarFinger` computes the Euler-Lagrange terms in closed form.
# The coupling ``A q = 0`` of the paper's Eqs. (2)-(3) leaves one independent joint, theta1;
# its null-space basis ``L`` is derived from ``A`` (the paper's printed Eq. (5) is a misprint,
# see the guide's "Interpretations of the paper").
import matplotlib.pyplot as plt
import numpy as np

from bionic_reflex import CouplingConstraints, FingerParams, PlanarFinger

finger = PlanarFinger(FingerParams.paper())
coupling = CouplingConstraints.paper()
reduced = coupling.reduce(finger)
print("L =", np.round(reduced.basis[:, 0], 4))  # q = L theta1
print("A L =", coupling.matrix @ reduced.basis[:, 0])  # zero: L spans the null space of A
print("D'(0.5 rad) =", reduced.inertia([0.5]), "kg m^2")  # L^T D L

# %%
# The model takes batches too: the mass matrix of 1000 postures at once.
q = np.random.default_rng(0).uniform(0.0, 1.0, size=(1000, 3))
print(finger.mass_matrix(q).shape)

# %%
# A finger of your own
# --------------------
# Four links (45, 30, 22, 15 mm) and a coupling that curls the distal joints less than the
# paper's: ``q2 = 1.1 q1``, ``q3 = 0.7 q1`` and ``q4 = 0.5 q1``. Three constraints on four
# joints leave theta1 independent.
lengths_m = [0.045, 0.030, 0.022, 0.015]
masses_kg = [0.008, 0.005, 0.0035, 0.002]
mine = PlanarFinger(FingerParams(link_lengths_m=lengths_m, link_masses_kg=masses_kg))
my_coupling = CouplingConstraints(
    matrix=[[1.1, -1.0, 0.0, 0.0], [0.7, 0.0, -1.0, 0.0], [0.5, 0.0, 0.0, -1.0]]
)
my_reduced = my_coupling.reduce(mine)
print("L =", np.round(my_reduced.basis[:, 0], 4))

# %%
# Where the fingertip goes as theta1 closes, for both fingers:
theta = np.linspace(0.0, 1.2, 60)
fig, ax = plt.subplots(figsize=(5, 4))
for name, red in (("paper, 3 links", reduced), ("mine, 4 links", my_reduced)):
    tips = np.array([red.fingertip_position([t]) for t in theta])
    ax.plot(tips[:, 0] * 1e3, tips[:, 1] * 1e3, label=name)
ax.set_xlabel("x (mm)")
ax.set_ylabel("y (mm)")
ax.set_aspect("equal")
ax.legend()
ax.set_title("Fingertip path, theta1 from 0 to 1.2 rad")

# %%
# The reflex on your finger
# -------------------------
# A scenario is data: take the registered ``slip-reflex`` (Figs. 6-7) and override its
# ``[finger]``, ``[coupling]`` and ``[actuation]`` keys for the four-link finger, with the
# same dotted keys as ``bionic-reflex run --set``. The controller uses the same model unless
# ``[controller_model]`` says otherwise.
from bionic_reflex.runner import run_scenario

overrides = {
    "finger.link_lengths_m": lengths_m,
    "finger.link_masses_kg": masses_kg,
    # uniform rods, as FingerParams assumes by default
    "finger.com_distances_m": [length / 2.0 for length in lengths_m],
    "finger.link_inertias_kg_m2": [
        m * length**2 / 12.0 for m, length in zip(masses_kg, lengths_m, strict=True)
    ],
    "coupling.matrix": [[1.1, -1.0, 0.0, 0.0], [0.7, 0.0, -1.0, 0.0], [0.5, 0.0, 0.0, -1.0]],
    "coupling.offset_rad": [0.0, 0.0, 0.0],
    "actuation.actuation_vector": [1.0, 0.0, 0.0, 0.0],
    "actuation.joint_coulomb_friction_n_m": [0.0] * 4,
    "actuation.joint_static_friction_n_m": [0.0] * 4,
    "actuation.joint_viscous_friction_n_m_s_per_rad": [0.0] * 4,
}
run = run_scenario("slip-reflex", **overrides)
for event in run.metrics["reflex"]["load_steps"]:
    print(
        f"load step at {event['time_s']:.0f} s to {event['m_over_mu_kg'] * 1e3:.0f} g: "
        f"arrested in {event['slip_arrest_time_s'] * 1e3:.0f} ms after "
        f"{event['slip_distance_m'] * 1e3:.2f} mm, held: {event['held']}"
    )

# %%
# The run's columns are SI (``time_s``, ``slip_velocity_m_s``, ...), as a pandas table:
df = run.result.to_pandas()
fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
top.plot(df["time_s"], df["slip_velocity_m_s"] * 1e3)
top.set_ylabel("slip velocity (mm/s)")
bottom.plot(df["time_s"], df["m_over_mu_kg"] * 1e3, label="m/mu")
bottom.plot(df["time_s"], df["m_over_mu_estimate_kg"] * 1e3, "--", label="estimate m_hat")
bottom.set_ylabel("m/mu (g)")
bottom.set_xlabel("time (s)")
bottom.legend()
fig.suptitle("The paper's reflex on a four-link finger")
fig.tight_layout()

"""The centring of the pinch's sideways mode against a tilted grasp (control/grasp.py).

A held object that moves sideways by ``x`` tilts the contact normals (the pads' paths rise past
the design angle), and the weight carried by friction then needs a normal-force difference
``f_f - f_t = -g x`` at rest. The balance integral of that difference alone cancels the
centring spring and the offset runs away; the centring's integral on the offset holds it.
The oracle is the linearised mode (docs/guide/pinch.md): a mass ``M`` pushed by the two
demands (force loops that track) and by the tilt ``g x``, whose characteristic polynomial is
``M s^3 + k_b M s^2 + (k_x - g) s + (lambda_x k_x - k_b g)``.
"""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.analysis.pinch_metrics import pinch_metrics
from bionic_reflex.control.grasp import GraspBalance, grasp_demands
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch

DT = 1e-3
# The sideways mode of the registered pinch after the first load step: 70 g and the pads.
MASS_KG = 0.08
# A tilt five times what 80 g on MuJoCo's 2.7 kN/m contact gives (0.2 N/m): a quick runaway.
TILT_N_PER_M = 1.0


def _mode(grasp: GraspBalance, seconds: float, x0_m: float = 1e-6) -> np.ndarray:
    """The offset (m) of the linearised mode under the compiled grasp layer, every period.

    From ``x0_m`` at rest; small enough that ``|u|`` stays below the grip (1 N), unclipped.
    """
    packed = grasp.packed()
    balance = np.zeros(1)
    x, v = x0_m, 0.0
    f_f = f_t = 1.0
    out = np.empty(round(seconds / DT))
    for k in range(out.size):
        # The force loops track: each contact presses with last period's demand.
        f_f, f_t = grasp_demands(packed, balance, 1.0, DT, 1.0, 1.0, f_f, f_t, x)
        v += DT * (f_f - f_t + TILT_N_PER_M * x) / MASS_KG
        x += DT * v
        out[k] = x
    return out


def _slow_root(grasp: GraspBalance) -> float:
    k_b, k_x = grasp.balance_gain_per_s, grasp.centring_stiffness_n_per_m
    lam = grasp.centring_integral_fraction * k_b
    roots = np.roots([MASS_KG, k_b * MASS_KG, k_x - TILT_N_PER_M, lam * k_x - k_b * TILT_N_PER_M])
    real = roots[np.abs(roots.imag) < 1e-9].real
    return float(real[np.argmin(np.abs(real))])


def _rate(x: np.ndarray, start_s: float, end_s: float) -> float:
    a, b = round(start_s / DT), round(end_s / DT)
    return float(np.log(abs(x[b]) / abs(x[a])) / (end_s - start_s))


def test_the_balance_integral_alone_lets_a_tilted_grasp_run_away() -> None:
    grasp = GraspBalance(grasp_time_s=0.0, centring_stiffness_n_per_m=20.0,
                         centring_integral_fraction=0.0)  # fmt: skip
    x = _mode(grasp, 10.0)
    root = _slow_root(grasp)
    # The runaway at k_b g / (k_x - g) (about 1/s), whatever the spring's 20 N/m.
    assert root == pytest.approx(20.0 * TILT_N_PER_M / 19.0, rel=0.1)
    assert _rate(x, 4.0, 9.0) == pytest.approx(root, rel=0.05)
    assert 1e3 < abs(x[-1]) / 1e-6 < 1e5


def test_the_centrings_integral_holds_the_tilted_grasp() -> None:
    grasp = GraspBalance(grasp_time_s=0.0, centring_stiffness_n_per_m=20.0)
    x = _mode(grasp, 6.0)
    root = _slow_root(grasp)
    assert -3.0 < root < -0.5
    assert _rate(x, 2.0, 5.0) == pytest.approx(root, rel=0.05)
    assert np.max(np.abs(x)) < 1.5e-6


def test_the_centrings_integral_adds_its_rate_times_the_offset() -> None:
    grasp = GraspBalance(
        balance_gain_per_s=20.0,
        grasp_time_s=0.0,
        centring_stiffness_n_per_m=20.0,
        centring_integral_fraction=0.1,
    )
    balance = np.zeros(1)
    for _ in range(10):
        grasp_demands(grasp.packed(), balance, 1.0, DT, 0.6, 0.6, 0.6, 0.6, 2e-3)
    # lambda_x = 0.1 * 20 = 2 1/s on k_x dx = 40 mN, over 10 ms; equal forces add nothing.
    assert balance[0] == pytest.approx(10 * DT * 2.0 * 20.0 * 2e-3)


@pytest.mark.parametrize("fraction", [1.0, 1.5, -0.1])
def test_a_fraction_outside_0_to_1_is_refused_naming_it(fraction: float) -> None:
    with pytest.raises(ValueError, match="centring_integral_fraction"):
        GraspBalance(centring_integral_fraction=fraction)


def _soft_lift(fraction: float) -> tuple[float, float, bool]:
    """The load-law real-hand lift on a 2.7 kN/m contact (MuJoCo's) to 13 s, seed 0.

    Its largest sideways offset after the lift (m), the band ``2 tau_s / (H k_x)`` (m) the
    joints' breakaway allows (both fingers stuck, the pair moves only once the centring's push
    exceeds two breakaway forces), and whether the object is still held.
    """
    config = PINCH_REGISTRY["pinch-lift-real-hand-load"].with_overrides(
        {"contact.stiffness_n_per_m": 2700.0, "simulation.duration_s": 13.0,
         "grasp.centring_integral_fraction": fraction}
    )  # fmt: skip
    built = build_pinch(config)
    r = built.simulate()
    lever = built.controller.finger.impedance.lever_arm_m_per_rad
    finger = built.plant.finger
    breakaway = finger.joint_friction.reduced(finger.coupling.basis[:, 0])[1]
    band = 2.0 * breakaway / (lever * config.grasp.centring_stiffness_n_per_m)
    after = r["time_s"] > config.support.lift_time_s
    held = bool(np.min(r["object_y_m"][after]) > -1e-3)
    return float(np.max(np.abs(r["object_x_m"][after]))), band, held


def test_the_load_law_pinch_holds_on_a_soft_contact_with_joint_friction() -> None:
    # Without the centring's integral the lift drifted out sideways (dropped at 14 s); with it
    # the offset stays inside the joints' band.
    offset, band, held = _soft_lift(GraspBalance().centring_integral_fraction)
    assert 5e-3 < band < 7e-3  # 9.25 mN m of breakaway, H = 0.156 m/rad, k_x = 20 N/m
    assert held and 0.0 < offset < band
    drift, _, _ = _soft_lift(0.0)
    assert drift > 2.0 * band


@pytest.mark.parametrize("name", sorted(PINCH_REGISTRY))
def test_every_registered_pinch_holds_its_whole_run(name: str) -> None:
    # The whole registered schedule (15 s, both load steps). pinch-box-load-steps-robust, without
    # the centring, ran away sideways over the steps (offset +4 mm at 8 s, -27 mm at 13 s)
    # and diverged at 13.4 s: the robust loop's integrators leave the sideways mode no
    # stiffness.
    run = build_pinch(PINCH_REGISTRY[name]).simulate()
    x = np.asarray(run["object_x_m"])
    assert pinch_metrics(run, 1.0)["outcome"] == "held"
    assert np.max(np.abs(x)) < 5e-3, np.max(np.abs(x))

"""The pinch under real-hand sensing: each finger's laws by name, the centring, held-out seeds."""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex.analysis.pinch_metrics import pinch_metrics
from bionic_reflex.analysis.seeds import EVALUATION_SEEDS, TUNING_SEEDS
from bionic_reflex.control.grasp import GraspBalance, grasp_demands
from bionic_reflex.control.grasp_reflex import contact_reflex
from bionic_reflex.control.grip_state import N_STATE
from bionic_reflex.control.reflex import BionicReflex, ReflexParams, reflex_step
from bionic_reflex.control.robust_reflex import RobustReflex
from bionic_reflex.scenario.fields import ConfigError
from bionic_reflex.scenario.pinch_build import PINCH_REGISTRY, build_pinch

G = 9.81
# The real-hand preset's force axis: 20 mN RMS noise, 5 mN bias; its slip channel 0.5 mm/s.
FORCE_NOISE_N, FORCE_BIAS_N, SLIP_NOISE_M_S = 0.02, 0.005, 5e-4
# Seeds no tuning used, apart from the ones the laws were tuned on.
HELD_OUT = (EVALUATION_SEEDS[0], EVALUATION_SEEDS[7], EVALUATION_SEEDS[19])
assert not set(HELD_OUT) & set(TUNING_SEEDS)


def _need_n(name: str) -> float:
    """The squeeze per contact that holds the final load at the contacts' friction (N)."""
    config = PINCH_REGISTRY[name]
    return config.object.mass_kg[-1] * G / (2.0 * config.contact.friction_coefficient)


def _run(name: str, seed: int, **overrides: float) -> tuple[dict[str, object], object]:
    config = PINCH_REGISTRY[name].with_overrides({"simulation.sensor_seed": seed, **overrides})
    result = build_pinch(config).simulate()
    return pinch_metrics(result, config.support.lift_time_s), result


def test_the_paper_reflex_through_the_dispatch_is_the_paper_step() -> None:
    reflex = BionicReflex(ReflexParams(), 1e-3)
    packed = np.append(reflex.packed(), 0.0)
    rstate = np.array([-1.0 / 0.05, 0.0, 0.0, 0.0, 0.0])
    a_hat, v_prev, u_f, f_f, primed = -1.0 / 0.05, 0.0, 0.0, 0.0, False
    for k in range(50):
        v, f = 1e-3 * np.sin(0.3 * k), 0.5 + 0.01 * k
        demand = contact_reflex(packed, rstate, np.zeros(N_STATE), v, f, 0.0)
        f_d, a_hat, v_prev, u_f, f_f, primed = reflex_step(
            packed, a_hat, v_prev, u_f, f_f, primed, v, f
        )
        assert demand == f_d
    assert rstate[0] == a_hat


def test_the_robust_reflex_ignores_slip_noise_below_its_dead_zone() -> None:
    # The paper's reflex raises its estimate on every noisy sample; the robust one, with its
    # dead zone at 5 sigma of the slip noise, holds the initial estimate's demand.
    params = ReflexParams(initial_estimate_kg=0.05)
    config = PINCH_REGISTRY["pinch-lift-real-hand-robust"]
    built = build_pinch(config)
    reflex = built.controller.finger_reflex
    assert isinstance(reflex, RobustReflex)
    assert reflex.robust.slip_noise_rms_m_s == SLIP_NOISE_M_S
    fc = built.controller.finger_control(0, np.zeros(2))
    rng = np.random.default_rng(1)
    demands = [
        contact_reflex(fc.reflex, fc.rstate, fc.xstate, v, 0.6, 0.0)
        for v in rng.normal(0.0, SLIP_NOISE_M_S, 500)
    ]
    hold = (1.0 + config.reflex.safety_margin) * params.initial_estimate_kg * G
    assert demands[-1] == pytest.approx(hold, rel=1e-9)


def test_the_touch_thresholds_are_derived_from_each_fingers_force_noise() -> None:
    built = build_pinch(PINCH_REGISTRY["pinch-lift-real-hand-robust"])
    gains = built.controller.thumb.impedance.paper.gains  # type: ignore[union-attr]
    off = FORCE_BIAS_N + 2.5 * FORCE_NOISE_N
    assert gains.contact_off_force_n == pytest.approx(off)
    assert gains.contact_on_force_n == pytest.approx(off + 2.5 * FORCE_NOISE_N)
    # Ideal sensors leave the declared thresholds.
    ideal = build_pinch(PINCH_REGISTRY["pinch-lift-robust"]).controller.thumb.impedance
    assert ideal.paper.gains.contact_on_force_n == 0.02  # type: ignore[union-attr]


def test_an_unknown_reflex_law_names_the_key() -> None:
    with pytest.raises(ConfigError, match=r"thumb\.reflex_law"):
        build_pinch(PINCH_REGISTRY["pinch-lift"].with_overrides({"thumb.reflex_law": "fast"}))


def test_the_centring_pushes_the_object_back_towards_the_middle() -> None:
    grasp = GraspBalance(balance_gain_per_s=0.0, grasp_time_s=0.0, centring_stiffness_n_per_m=20.0)
    # The object 2 mm towards the thumb: the thumb presses 40 mN harder, the finger less.
    f_f, f_t = grasp_demands(grasp.packed(), np.zeros(1), 1.0, 1e-3, 0.6, 0.6, 0.6, 0.6, 2e-3)
    assert f_t - f_f == pytest.approx(20.0 * 2e-3)
    assert 0.5 * (f_f + f_t) == pytest.approx(0.6)


def test_without_the_centring_the_grasp_drifts_sideways() -> None:
    # Force loops alone leave the object's sideways motion with both fingers without stiffness:
    # under the noisy force readings the pair wanders off (30 mm to 1.2 m by 4 s on seeds
    # 1000, 1007, 1019); the centring holds it within 3 mm.
    seed = HELD_OUT[0]
    name = "pinch-lift-real-hand-robust"
    _, free = _run(name, seed, **{"grasp.centring_stiffness_n_per_m": 0.0,
                                  "simulation.duration_s": 4.0})  # fmt: skip
    _, held = _run(name, seed, **{"simulation.duration_s": 4.0})
    assert np.max(np.abs(free["object_x_m"])) > 2e-2  # type: ignore[index]
    assert np.max(np.abs(held["object_x_m"])) < 4e-3  # type: ignore[index]


@pytest.mark.parametrize("seed", HELD_OUT)
def test_the_robust_pinch_holds_the_load_steps_on_held_out_seeds(seed: int) -> None:
    name = "pinch-lift-real-hand-robust"
    m, _ = _run(name, seed)
    assert m["outcome"] == "held"
    assert 0.0 < float(m["object_drop_m"]) < 1.5e-3  # type: ignore[arg-type]
    # The final squeeze holds the 80 g (at least what it needs) with the 20 % margin at most.
    assert 1.0 < float(m["internal_force_final_n"]) / _need_n(name) < 1.25  # type: ignore[arg-type]


def test_the_robust_pinch_holds_the_box_on_a_held_out_seed() -> None:
    name = "pinch-box-load-steps-real-hand-robust"
    m, _ = _run(name, HELD_OUT[1])
    assert m["outcome"] == "held"
    assert 0.0 < float(m["object_drop_m"]) < 1.5e-3  # type: ignore[arg-type]
    assert 1.0 < float(m["internal_force_final_n"]) / _need_n(name) < 1.25  # type: ignore[arg-type]


def test_the_load_following_pinch_holds_on_a_held_out_seed() -> None:
    name = "pinch-lift-real-hand-load"
    m, _ = _run(name, HELD_OUT[2])
    assert m["outcome"] == "held"
    assert 0.0 < float(m["object_drop_m"]) < 1.5e-3  # type: ignore[arg-type]
    # The 40 % margin over the measured load, within the load filter's error.
    assert 1.2 < float(m["internal_force_final_n"]) / _need_n(name) < 1.7  # type: ignore[arg-type]


def test_the_touchs_transient_shear_does_not_end_the_load_laws_preload() -> None:
    # Seed 1001 on a 2.7 kN/m contact without joint friction: the touch's shear passed the
    # load law's detection level on both contacts (12 ms on the finger), the preload ended and
    # both grips followed the unloaded contacts down to 0.01 N by the lift, which dropped the
    # object. The preload now waits for the load to last the filter's settling time.
    name = "pinch-lift-real-hand-load"
    frictionless = {
        f"{finger}.{key}": [0.0, 0.0, 0.0]
        for finger in ("finger", "thumb")
        for key in (
            "joint_coulomb_friction_n_m",
            "joint_static_friction_n_m",
            "joint_viscous_friction_n_m_s_per_rad",
        )
    }
    config = PINCH_REGISTRY[name].with_overrides(
        {"simulation.sensor_seed": 1001, "simulation.duration_s": 2.0,
         "contact.stiffness_n_per_m": 2700.0, **frictionless}
    )  # fmt: skip
    assert config.reflex.estimate_min_kg < config.reflex.initial_estimate_kg  # no floor
    r = build_pinch(config).simulate()
    m = pinch_metrics(r, config.support.lift_time_s)
    lift = config.support.lift_time_s
    before = (r["time_s"] > 0.5) & (r["time_s"] < lift)
    preload = 1.4 * config.reflex.initial_estimate_kg * G  # (1 + margin) m0 g
    assert m["outcome"] == "held"
    assert 0.0 < float(m["object_drop_m"]) < 1.0e-3  # type: ignore[arg-type]
    for finger in ("finger", "thumb"):
        assert np.min(r[f"{finger}_desired_force_n"][before]) > 0.95 * preload
        # After the lift the preload has ended: the estimate is the measured load's.
        estimate = r[f"{finger}_estimate_kg"][-1]
        assert estimate != config.reflex.initial_estimate_kg
        assert estimate == pytest.approx(0.05, rel=0.2)

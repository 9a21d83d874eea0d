"""The loading phase of a lift (``object.lift_duration_s``): the grasp's share of the weight
ramps 0 -> 1 from ``object.lift_time_s``, the support carrying the rest.

Oracles: the object's motion under the ramp is integrated by hand (no grip: ``v = g (t - t0)^2
/ (2 D)`` during the ramp; a constant grip ``f``: slipping from ``r = f / (m g)`` on, bounded by
the grip's extremes), and the fingertip's shear is ``mu r m g`` while the object sticks. A
duration of 0 is the step lift, and the CLI refuses a bad duration with one line.
"""

from __future__ import annotations

import numpy as np
import pytest

from bionic_reflex import cli
from bionic_reflex.model.friction import carried_share
from bionic_reflex.runner import run_scenario

G = 9.81
PERIOD = 1e-4  # force-tracking's control period (s)


def test_the_carried_share_ramps_from_the_lift_and_is_a_step_without_a_duration():
    assert carried_share(0.9, 1.0, 0.2) == 0.0
    assert carried_share(1.05, 1.0, 0.2) == pytest.approx(0.25, abs=1e-12)
    assert carried_share(1.25, 1.0, 0.2) == 1.0
    assert carried_share(7.0, 1.0, 0.2) == 1.0
    assert carried_share(1.0, 1.0, 0.0) == 1.0  # the step lift (called once the object hangs)


def test_without_a_grip_the_object_falls_under_the_ramping_weight():
    """No grip: a = g r(t), so v = g (t - t0)^2 / (2 D) and z = g (t - t0)^3 / (6 D) during the
    ramp, then free fall from v = g D / 2. A step lift would give v = g (t - t0) instead."""
    t0, d = 0.1, 0.1
    run = run_scenario(
        "force-tracking",
        object={"can_slip": True, "lift_time_s": t0, "lift_duration_s": d},
        command={"force_times_s": [0.0], "force_n": [0.0]},
        simulation={"duration_s": 0.3},
    )
    res = run.result
    assert np.all(res.contact_force_n == 0.0)
    mid = res.at(t0 + 0.05)
    tau = mid["time_s"] - t0
    assert mid["slip_velocity_m_s"] == pytest.approx(G * tau**2 / (2 * d), rel=1e-3)
    assert mid["slip_distance_m"] == pytest.approx(G * tau**3 / (6 * d), rel=1e-2)
    end = res.at(0.3)
    after = end["time_s"] - t0 - d
    assert end["slip_velocity_m_s"] == pytest.approx(G * d / 2 + G * after, rel=1e-3)
    assert end["slip_velocity_m_s"] < 0.8 * G * (end["time_s"] - t0)  # not the step lift's


def test_under_a_constant_grip_the_object_slips_once_the_carried_weight_exceeds_it():
    """A grip f of about 2 N on m = 0.4 kg (m g = 3.9 N): the object sticks until r m g = f,
    at t_s = t0 + D f / (m g), then v = g (t - t_s)^2 / (2 D). The grip is bounded by its
    extremes over the ramp, which bound v on both sides."""
    t0, d, m = 2.0, 0.5, 0.4
    run = run_scenario(
        "force-tracking",
        object={
            "can_slip": True, "lift_time_s": t0, "lift_duration_s": d,
            "mass_over_mu_times_s": [0.0], "mass_over_mu_kg": [m],
        },
        command={"force_times_s": [0.0, 0.5], "force_n": [0.0, 2.0]},
        simulation={"duration_s": t0 + d},
    )  # fmt: skip
    res = run.result
    ramp = (res.time_s >= t0) & (res.time_s <= t0 + d)
    f_lo, f_hi = res.contact_force_n[ramp].min(), res.contact_force_n[ramp].max()
    assert 1.9 < f_lo <= f_hi < 2.1
    starts = (t0 + d * f_lo / (m * G), t0 + d * f_hi / (m * G))
    assert np.all(res.slip_velocity_m_s[res.time_s < starts[0] - PERIOD] == 0.0)
    assert res.at(starts[1] + 0.01)["slip_velocity_m_s"] > 0.0
    end = res.at(t0 + d)
    tau = end["time_s"] - np.array(starts)
    v_hi, v_lo = G * tau**2 / (2 * d)
    assert v_lo * 0.99 <= end["slip_velocity_m_s"] <= v_hi * 1.01
    assert v_hi < 1.2 * v_lo  # the bounds are tight enough to mean something


@pytest.mark.parametrize("duration", [0.0, 0.3])
def test_the_shear_reading_is_the_carried_weight_while_the_object_sticks(duration):
    """mu r m g on the tangential channel (ideal sensors): 0 on the support, rising linearly
    over the loading phase, mu m g after it; a step at the lift without one."""
    t0, m, mu = 2.0, 0.05, 0.8
    run = run_scenario(
        "force-tracking",
        object={
            "can_slip": True, "lift_time_s": t0, "lift_duration_s": duration,
            "mass_over_mu_times_s": [0.0], "mass_over_mu_kg": [m], "friction_coefficient": mu,
        },
        command={"force_times_s": [0.0, 0.5], "force_n": [0.0, 2.0]},
        simulation={"duration_s": 3.0},
    )  # fmt: skip
    res = run.result
    assert np.all(res.slip_velocity_m_s == 0.0)  # 2 N of grip hold 0.49 N
    t = res.time_s
    share = np.clip((t - t0) / duration, 0.0, 1.0) if duration > 0 else (t >= t0) * 1.0
    expected = np.where(t >= t0, mu * share * m * G, 0.0)
    np.testing.assert_allclose(res.tangential_force_n, expected, rtol=1e-12, atol=1e-15)
    half = res.at(t0 + 0.15)["tangential_force_n"]
    assert half == pytest.approx(mu * m * G * (0.5 if duration else 1.0), rel=1e-9)


@pytest.mark.parametrize("value", ["-0.1", "nan", "fast"])
def test_a_bad_lift_duration_exits_2_naming_the_key_and_writes_nothing(tmp_path, capsys, value):
    out = tmp_path / "out"
    argv = ["run", "grasp-and-lift", "--set", f"object.lift_duration_s={value}", "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "lift_duration_s" in err
    assert not out.exists()

"""The load law's preload ends on a sustained load, not on the touch's transient shear.

The compiled step is driven directly with a synthetic measurement (no noise, a steady normal
force, no slip), so the filtered load is exact and the preload's end can be timed to the
period. The oracle for the time is the filter's settling time ``4 / (zeta omega)``, zeta =
1/sqrt 2 and omega = 2 pi load_tracking_hz, computed here from the key, not from the law.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bionic_reflex.conditions.sensors import SensorChannel
from bionic_reflex.control import load_reflex as law
from bionic_reflex.control.load_design import LoadReflexParams, load_sensing
from bionic_reflex.control.reflex import ReflexParams

DT = 1e-3
G = 9.81
TRACKING_HZ = 30.0
# The real-hand preset's force channel (20 mN RMS, 2 ms, 100 Hz) and a heavy preload (0.5 kg
# at mu 1: 4.9 N), so that the light loads below end it only by the detection level.
FORCE = SensorChannel(noise_rms=0.02, delay_s=2e-3, bandwidth_hz=100.0)
SLIP = SensorChannel(noise_rms=5e-4, delay_s=0.02, bandwidth_hz=50.0)
SETTLING_S = 4.0 / ((1.0 / math.sqrt(2.0)) * 2.0 * math.pi * TRACKING_HZ)


def _law() -> law.LoadReflex:
    return law.LoadReflex(
        ReflexParams(initial_estimate_kg=0.5, safety_margin=0.4),
        LoadReflexParams(load_tracking_hz=TRACKING_HZ),
        load_sensing(FORCE, FORCE, SLIP, DT),
        DT,
    )


def _drive(shear: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Demand (N), filtered load (N) and loaded flag per period; and the detection level (N)."""
    reflex = _law()
    params = reflex.packed()
    state = np.zeros(law.LOAD_REFLEX_STATE.size + 1)
    demand, load, loaded = (np.zeros(shear.size) for _ in range(3))
    xt, flag = law.LOAD_REFLEX_STATE.offsets("l_xt", "l_loaded")
    for k, y in enumerate(shear):
        demand[k], _ = law.load_reflex_step(params, state, 1, 0.0, 2.0, float(y))
        load[k], loaded[k] = state[1 + xt], state[1 + flag]
    return demand, load, loaded > 0.5, float(params[law.LOAD_REFLEX_PARAMS.offset("l_detect")])


def _longest_run(above: np.ndarray) -> int:
    best = run = 0
    for a in above:
        run = run + 1 if a else 0
        best = max(best, run)
    return best


def test_the_sustain_time_is_the_filters_settling_time() -> None:
    packed = _law().packed()
    assert packed[law.LOAD_REFLEX_PARAMS.offset("l_tload")] == pytest.approx(SETTLING_S)
    assert 0.029 < SETTLING_S < 0.031  # 30 ms at 30 Hz


def test_a_transient_at_the_touch_does_not_end_the_preload() -> None:
    _, _, _, detect = _drive(np.zeros(2))
    shear = np.zeros(400)
    shear[100:110] = 3.0 * detect  # a 10 ms shear at the touch, then nothing
    demand, load, loaded, _ = _drive(shear)
    run = _longest_run(load > detect)
    # The filtered load passes the detection level (the old rule ended the preload at once),
    # but for less than the settling time: the grip holds the preload throughout.
    assert 5 <= run < SETTLING_S / DT
    assert not loaded.any()
    preload = 1.4 * 0.5 * G
    np.testing.assert_allclose(demand[1:], preload, rtol=1e-9)


def test_a_sustained_load_ends_the_preload_after_the_settling_time() -> None:
    _, _, _, detect = _drive(np.zeros(2))
    shear = np.zeros(1500)
    shear[100:] = 3.0 * detect  # a light object's load, far below the 4.9 N of the preload
    demand, load, loaded, _ = _drive(shear)
    first = int(np.argmax(load > detect))
    end = int(np.argmax(loaded))
    assert loaded[-1] and np.all(load[first:] > detect)
    # Ended once the load has lasted the settling time, to the period.
    assert abs((end - first + 1) * DT - SETTLING_S) <= DT
    # The grip held the preload until then, and then comes down to the load's.
    preload = 1.4 * 0.5 * G
    np.testing.assert_allclose(demand[1:end], preload, rtol=1e-9)
    assert demand[-1] == pytest.approx(1.4 * 3.0 * detect, rel=0.05)


def test_a_load_above_the_preload_is_followed_at_once() -> None:
    shear = np.zeros(200)
    shear[50:] = 8.0  # more than the 4.9 N of the preload: no waiting for the settling time
    demand, load, loaded, _ = _drive(shear)
    first = int(np.argmax(load > 0.5 * G))  # the filtered load passes the preload's
    end = int(np.argmax(loaded))
    assert first + 5 < end  # the grip rose before the preload ended
    assert demand[first + 5] > 1.4 * 0.5 * G

"""Metrics of a run: pure functions of a :class:`~bionic_reflex.sim.result.SimulationResult`.

Every metric's unit is in its key. Times are measured from the event that starts them (a step
of the set-point, of the desired force, or of m/mu).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bionic_reflex.model.schedule import Schedule
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.sim.result import SimulationResult

SLIP_ARRESTED_M_S = 1e-3  # "slip arrested": v back below 1 mm/s
# "Held": the object creeps slower than 1 um/s over the last CREEP_WINDOW_S before the next step.
# At that rate it slides 0.06 mm a minute, 3.6 mm an hour: a grasp that stays put for the length
# of a task. It is 1/1000 of the arrest threshold, so arrested-but-creeping is not called held:
# the old dead band's creep (1.2e-5 to 3.2e-5 m/s) and a 1 % low estimate (0.7 mm/s) are not.
# A sticking object reads exactly 0 on the built-in model; MuJoCo's noslip solver leaves a creep
# far below it (docs/guide/mujoco.md).
HELD_CREEP_RATE_M_S = 1e-6
CREEP_WINDOW_S = 0.5  # the creep rate is measured over this last stretch before the next step
# Grasp outcome limits: crushed when the grip force, or the force m_hat g the reflex
# would hold with, exceeds CRUSH_FACTOR times the largest holding force m g of the run.
CRUSH_FACTOR = 3.0
# Dropped: the object slid more than DROP_DISTANCE_M in all, or still slips at the end. It is the
# half-height of the MuJoCo backend's object: beyond it the fingertip has left the object (the
# built-in model's object has no end). The one definition of "dropped": the grasp outcome, the
# sweeps' status and the real-hand claims all use it.
DROP_DISTANCE_M = 0.1
# Slid: not dropped, but the object slid more than HELD_SLIDE_M in all. 20 mm is about the
# length of a fingertip's pad: an object that slid that far is no longer where the grasp put it,
# whatever the reflex did afterwards, so it is not called held. The paper's own reflex slides
# 10 mm over its two load steps (slip-reflex, Fig. 7) and is held.
HELD_SLIDE_M = 0.02


def _settling_time(t: np.ndarray, y: np.ndarray, target: float, band: float) -> float:
    """Time from ``t[0]`` after which ``|y - target| <= band`` holds to the end (s), else NaN."""
    outside = np.nonzero(np.abs(y - target) > band)[0]
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last + 1 >= y.size:
        return float("nan")
    return float(t[last + 1] - t[0])


def step_metrics(result: SimulationResult, band_fraction: float = 0.02) -> dict[str, float]:
    """Rise time (10-90 %), settling time (``band_fraction`` band) and overshoot of theta1.

    The step is from the initial angle to the last set-point value.
    """
    t = result.time_s
    y = result.theta1_rad
    y0 = float(y[0])
    target = float(result.theta1_desired_rad[-1])
    delta = target - y0
    if delta == 0.0:
        raise ValueError("step_metrics: the set-point equals the initial angle, no step to measure")
    frac = (y - y0) / delta
    t10 = t[np.argmax(frac >= 0.1)] if np.any(frac >= 0.1) else np.nan
    t90 = t[np.argmax(frac >= 0.9)] if np.any(frac >= 0.9) else np.nan
    return {
        "step_size_rad": delta,
        "rise_time_10_90_s": float(t90 - t10),
        "settling_time_2pct_s": _settling_time(t, y, target, band_fraction * abs(delta)),
        "overshoot_pct": float(max(0.0, (np.max(frac) - 1.0) * 100.0)),
        "final_error_rad": float(target - y[-1]),
    }


def force_metrics(
    result: SimulationResult, force: Schedule, band_fraction: float = 0.02, tail_s: float = 0.5
) -> dict[str, Any]:
    """Per step of the desired force: settling, overshoot and steady-state error.

    * ``settling_time_2pct_s``: until ``|f_e - f_d|`` stays within ``band_fraction`` of the
      target; ``settling_time_2pct_of_step_s``: within ``band_fraction`` of the step size;
    * ``steady_state_error_pct`` (signed mean), ``steady_state_error_rms_pct`` and
      ``steady_state_error_max_abs_pct`` of ``f_e - f_d`` over the last ``tail_s`` seconds before
      the next step (or the end), relative to the target: the mean alone hides oscillation;
    * ``min_contact_force_n``: the least contact force over the contact phase once the grip is
      established (from the first time ``f_e`` enters the ``band_fraction`` band of the first
      target, to the end), so not over the free-space approach; 0 means the finger lost the
      object. None if the grip was never established.
    """
    t = result.time_s
    f = result.contact_force_n
    end = float(t[-1]) + 1e-12
    steps = []
    starts = ([0.0] if float(force(0.0)) > 0.0 else []) + [s for s in force.step_times_s if s < end]
    edges = [*starts, end]
    first_target = None
    for i, t0 in enumerate(edges[:-1]):
        t1 = min(edges[i + 1], end)
        window = (t >= t0) & (t < t1)
        target = float(force(t0))
        before = float(force(t0 - 1e-9)) if t0 > 0.0 else 0.0
        if target <= 0.0 or not np.any(window):
            continue
        if first_target is None:
            first_target = (t0, target)
        tw = t[window]
        fw = f[window]
        tail = tw >= max(t0, tw[-1] - tail_s)
        step = target - before
        peak = float(np.max(fw)) if step > 0 else float(np.min(fw))
        error = (fw[tail] - target) / target * 100.0
        steps.append(
            {
                "time_s": t0,
                "target_n": target,
                "step_n": step,
                "settling_time_2pct_s": _settling_time(tw, fw, target, band_fraction * target),
                "settling_time_2pct_of_step_s": (
                    _settling_time(tw, fw, target, band_fraction * abs(step)) if step else 0.0
                ),
                "overshoot_pct": float(max(0.0, (peak - target) / step * 100.0)) if step else 0.0,
                "steady_state_error_pct": float(np.mean(error)),
                "steady_state_error_rms_pct": float(np.sqrt(np.mean(error * error))),
                "steady_state_error_max_abs_pct": float(np.max(np.abs(error))),
            }
        )
    min_force = None
    if first_target is not None:
        t0, target = first_target
        reached = np.nonzero((t >= t0) & (f >= (1.0 - band_fraction) * target))[0]
        if reached.size:
            grip = t >= t[reached[0]]  # every sample after: a lost contact must show as 0
            min_force = float(np.min(f[grip]))
    return {"force_steps": steps, "min_contact_force_n": min_force}


def _slip_interval(
    t: np.ndarray,
    v: np.ndarray,
    z: np.ndarray,
    t0: float,
    t1: float,
    creep_window_s: float,
    held_creep_rate_m_s: float,
) -> dict[str, Any]:
    """Slip, arrest and creep of the object between ``t0`` and ``t1`` (samples ``t0 <= t < t1``).

    The arrest time is None if the object never slipped faster than :data:`SLIP_ARRESTED_M_S`
    (and also if it never came back below it); ``arrested`` tells the two apart.
    """
    window = (t >= t0) & (t < t1)
    tw, vw, zw = t[window], v[window], z[window]
    fast = np.nonzero(vw >= SLIP_ARRESTED_M_S)[0]
    slipped = bool(fast.size)
    arrested = not slipped or fast[-1] + 1 < tw.size
    if not slipped:
        arrest_time, to_arrest, creep = None, 0.0, float(zw[-1] - zw[0])
    elif arrested:
        k = fast[-1] + 1
        arrest_time = float(tw[k] - t0)
        to_arrest, creep = float(zw[k] - zw[0]), float(zw[-1] - zw[k])
    else:
        arrest_time, to_arrest, creep = None, float(zw[-1] - zw[0]), None
    # The creep is measured after the arrest: with load steps less than creep_window_s apart
    # the window would otherwise take in the slip itself and call every event "not held".
    start = tw[-1] - creep_window_s
    if slipped and arrested:
        start = max(start, float(tw[fast[-1] + 1]))
    tail = tw >= start
    span = float(tw[tail][-1] - tw[tail][0])
    rate = float(zw[tail][-1] - zw[tail][0]) / span if span > 0.0 else float(vw[-1])
    return {
        "slipped": slipped,
        "arrested": bool(arrested),
        "slip_arrest_time_s": arrest_time,
        "slip_distance_m": float(zw[-1] - zw[0]),
        "slip_distance_to_arrest_m": to_arrest,
        "creep_distance_m": creep,
        "creep_rate_m_s": rate,
        "held": bool(arrested and rate < held_creep_rate_m_s),
        "peak_slip_velocity_m_s": float(np.max(vw)),
    }


def reflex_metrics(
    result: SimulationResult,
    mass_over_mu: Schedule,
    gravity_m_s2: float,
    rise_fraction: float = 0.01,
    lift_time_s: float = 0.0,
    creep_window_s: float = CREEP_WINDOW_S,
    held_creep_rate_m_s: float = HELD_CREEP_RATE_M_S,
) -> dict[str, Any]:
    """Per load step (change of m/mu): latency, slip arrest, slip and creep, peak force, estimate.

    * ``latency_s``: from the load step to the first rise of the contact force by
      ``rise_fraction`` of its pre-step value (None if it never rises);
    * ``slip_arrest_time_s``: from the load step until the slip velocity stays below 1 mm/s;
      None if it never slipped that fast (``slipped`` is False) or never came back below
      (``arrested`` is False);
    * ``slip_distance_to_arrest_m`` and ``creep_distance_m``: slid until the arrest and after it,
      to the next step; ``slip_distance_m`` is their sum;
    * ``creep_rate_m_s``: mean slip velocity over the last ``creep_window_s`` before the next
      step, or from the arrest if that is later; ``held``: arrested and creeping slower than
      ``held_creep_rate_m_s``;
    * ``peak_force_over_holding``: peak contact force over the least force that holds, ``m g``;
    * ``estimate_error_pct``: ``(m_hat - m)/m`` at the last sample before the next step.

    ``initial_interval`` covers the time before the first load step; with a support
    (``lift_time_s > 0``) ``lift`` covers the time from the lift to the first load step.
    """
    t = result.time_s
    f = result.contact_force_n
    v = result.slip_velocity_m_s
    z = result.slip_distance_m
    m_hat = result.m_over_mu_estimate_kg
    end = float(t[-1]) + 1e-12
    # Load steps after the end of the run are not measured.
    steps = [s for s in mass_over_mu.step_times_s if s < end]
    edges = [0.0, *steps, end]
    events = []
    out: dict[str, Any] = {}
    for i in range(len(edges) - 1):
        t0, t1 = edges[i], edges[i + 1]
        window = (t >= t0) & (t < t1)
        if not np.any(window) or (i > 0 and not np.any(t < t0)):
            continue
        m_true = float(mass_over_mu(t0))
        last = np.nonzero(window)[0][-1]
        entry: dict[str, Any] = {"time_s": t0, "m_over_mu_kg": m_true}
        entry.update(_slip_interval(t, v, z, t0, t1, creep_window_s, held_creep_rate_m_s))
        entry["estimate_error_pct"] = float((m_hat[last] - m_true) / m_true * 100.0)
        if i == 0:
            out["initial_interval"] = entry
            if 0.0 < lift_time_s < t1:
                lift = {"time_s": lift_time_s, "m_over_mu_kg": m_true}
                lift.update(
                    _slip_interval(t, v, z, lift_time_s, t1, creep_window_s, held_creep_rate_m_s)
                )
                lift["estimate_error_pct"] = entry["estimate_error_pct"]
                out["lift"] = lift
            continue
        tw, fw = t[window], f[window]
        f_pre = float(f[np.nonzero(t < t0)[0][-1]])
        rise = np.nonzero(fw > f_pre * (1.0 + rise_fraction))[0]
        entry["latency_s"] = float(tw[rise[0]] - t0) if rise.size else None
        entry["peak_force_over_holding"] = float(np.max(fw) / (m_true * gravity_m_s2))
        events.append(entry)
    out["load_steps"] = events
    return out


def acquisition_metrics(
    result: SimulationResult, grasp_time_s: float, band_fraction: float = 0.02
) -> dict[str, Any]:
    """The grasp from the open finger: approach, touch and the grip force's build-up.

    * ``approach_settling_time_2pct_s``: from the start until theta1 stays within
      ``band_fraction`` of its step to the set-point (before the grasp command);
    * ``touch_time_s``: first sample with a contact force (None if the finger never touches);
    * ``grip_force_target_n``: the force demanded just after the grasp command;
    * ``grip_settling_time_2pct_s``: from the grasp command until ``f_e`` stays within
      ``band_fraction`` of it (to the end of the run's first demand);
    * ``grip_overshoot_pct``: peak force over the target before the demand first changes.
    """
    t = result.time_s
    f = result.contact_force_n
    fd = result.desired_force_n
    y = result.theta1_rad
    before = t < grasp_time_s
    out: dict[str, Any] = {"grasp_time_s": grasp_time_s}
    target_angle = float(result.theta1_desired_rad[0])
    step = target_angle - float(y[0])
    if np.any(before) and step != 0.0:
        out["approach_settling_time_2pct_s"] = _settling_time(
            t[before], y[before], target_angle, band_fraction * abs(step)
        )
    else:
        out["approach_settling_time_2pct_s"] = None
    touch = np.nonzero(f > 0.0)[0]
    out["touch_time_s"] = float(t[touch[0]]) if touch.size else None
    after = np.nonzero(t >= grasp_time_s)[0]
    if after.size == 0:
        for key in ("grip_force_target_n", "grip_settling_time_2pct_s", "grip_overshoot_pct"):
            out[key] = None
        return out
    k0 = after[0]
    target = float(fd[k0])
    changed = np.nonzero(fd[k0:] != target)[0]
    k1 = k0 + (int(changed[0]) if changed.size else fd.size - k0)
    tw, fw = t[k0:k1], f[k0:k1]
    settle = _settling_time(tw, fw, target, band_fraction * target) if target > 0.0 else None
    out["grip_force_target_n"] = target
    out["grip_settling_time_2pct_s"] = settle
    out["grip_overshoot_pct"] = (
        float(max(0.0, (np.max(fw) - target) / target * 100.0)) if target > 0.0 else None
    )
    return out


def grasp_outcome(
    result: SimulationResult,
    mass_over_mu: Schedule,
    gravity_m_s2: float,
    crush_limit_n: float = 0.0,
) -> dict[str, Any]:
    """Whether the reflex held, let slide, dropped or crushed the object, with the limits used.

    * ``dropped``: the object slid more than :data:`DROP_DISTANCE_M` in all, or still slips
      (v >= 1 mm/s) at the end;
    * ``slid``: not dropped, but the object slid more than :data:`HELD_SLIDE_M` in all;
    * ``crushed``: the grip force, or ``m_hat g``, exceeded :data:`CRUSH_FACTOR` times the
      largest holding force ``m g`` of the run at some sample; for a fragile object with a
      stated ``crush_limit_n > 0`` (N), the contact force exceeded that limit;
    * ``outcome``: ``"dropped"`` or ``"slid"`` (or neither), then ``"crushed"``, joined by
      ``", "`` (``"slid, crushed"``), else ``"held"``;
      :func:`scenario_metrics` turns a ``"held"`` into ``"creeping"`` when an interval of the
      reflex metrics is not held (never arrested, or creeping faster than
      :data:`HELD_CREEP_RATE_M_S` after the arrest), so that "held" means one thing everywhere.
    """
    holding = float(np.max(mass_over_mu.values)) * gravity_m_s2
    m_hat = result.m_over_mu_estimate_kg
    peak_force = float(np.max(result.contact_force_n))
    peak_estimate = float(np.nanmax(m_hat)) * gravity_m_s2 if np.any(np.isfinite(m_hat)) else 0.0
    slid = float(result.slip_distance_m[-1] - result.slip_distance_m[0])
    dropped = slid > DROP_DISTANCE_M or float(result.slip_velocity_m_s[-1]) >= SLIP_ARRESTED_M_S
    if crush_limit_n > 0.0:
        limit = crush_limit_n
        crushed = peak_force > limit
    else:
        limit = CRUSH_FACTOR * holding
        crushed = max(peak_force, peak_estimate) > limit
    slid_past = not dropped and slid > HELD_SLIDE_M
    flags = (("dropped", dropped), ("slid", slid_past), ("crushed", crushed))
    outcome = ", ".join(n for n, flag in flags if flag)
    return {
        "outcome": outcome or "held",
        "slip_distance_total_m": slid,
        "peak_contact_force_n": peak_force,
        "m_over_mu_estimate_end_kg": float(m_hat[-1]),
        "crush_limit_n": limit,
        "drop_distance_m": DROP_DISTANCE_M,
        "held_slide_m": HELD_SLIDE_M,
    }


def scenario_metrics(config: ScenarioConfig, result: SimulationResult) -> dict[str, Any]:
    """The metrics that apply to a scenario: step, force tracking, grasp and/or reflex."""
    out: dict[str, Any] = {}
    if not config.contact.enabled and result.theta1_desired_rad[-1] != result.theta1_rad[0]:
        out["step"] = step_metrics(result)
    force = Schedule(config.command.force_times_s, config.command.force_n, "force_n")
    if not config.reflex.enabled and any(v > 0 for v in force.values) and config.contact.enabled:
        out["force"] = force_metrics(result, force)
    if config.reflex.enabled and config.contact.enabled and not config.simulation.settled_grasp:
        out["acquisition"] = acquisition_metrics(result, config.reflex.grasp_time_s)
    if config.reflex.enabled and config.object.can_slip:
        mass = Schedule(config.object.mass_over_mu_times_s, config.object.mass_over_mu_kg)
        out["reflex"] = reflex_metrics(
            result, mass, config.object.gravity_m_s2, lift_time_s=config.object.lift_time_s
        )
        out["grasp"] = grasp_outcome(
            result, mass, config.object.gravity_m_s2, config.object.crush_limit_n
        )
        if out["grasp"]["outcome"] == "held" and not all_intervals_held(out["reflex"]):
            out["grasp"]["outcome"] = "creeping"
    return out


def all_intervals_held(reflex: dict[str, Any]) -> bool:
    """Whether every interval of :func:`reflex_metrics` says ``held``.

    The intervals: before the first load step, from the lift, after each load step; held means
    arrested, and creeping slower than :data:`HELD_CREEP_RATE_M_S`.
    """
    intervals = [reflex[k] for k in ("initial_interval", "lift") if k in reflex]
    intervals += list(reflex.get("load_steps", []))
    return all(bool(entry.get("held", True)) for entry in intervals)


def metric_rows(metrics: dict[str, Any]) -> list[tuple[str, str]]:
    """Flatten metrics into (name, value) rows for a printed table."""
    rows: list[tuple[str, str]] = []

    def fmt(v: Any) -> str:
        if v is None:
            return ""  # not applicable (e.g. no arrest time when nothing slipped)
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    def walk(prefix: str, obj: Any) -> None:
        if isinstance(obj, dict):
            for k, v in obj.items():
                walk(f"{prefix}.{k}" if prefix else k, v)
        elif isinstance(obj, list):
            for i, v in enumerate(obj):
                walk(f"{prefix}[{i}]", v)
        else:
            rows.append((prefix, fmt(obj)))

    walk("", metrics)
    return rows

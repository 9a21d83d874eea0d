"""A sweep run's record: its metrics flattened, its status and its headline metrics.

A row holds the run's id, its replicate, the swept values (columns named by their keys), a
``status`` and ``message``, the headline metrics and every metric of
:func:`~bionic_reflex.analysis.metrics.scenario_metrics`, flattened (``metrics.`` + the dotted path,
list positions as numbers, e.g. ``metrics.reflex.load_steps.0.slip_arrest_time_s``; the unit is
the name's suffix). Status:

* ``diverged``: the simulation stopped (``message`` says when and what); no metrics;
* ``held`` / ``creeping`` / ``slid`` / ``dropped`` / ``crushed``: a run whose metrics report
  whether the object was held: the grasp outcome if there is one (``creeping``: not dropped,
  but an interval was never arrested or crept after its arrest; ``slid``: not dropped, but it
  slid farther than the held threshold in all), else every yes/no metric named ``held*`` (see
  :func:`run_status`); the ``message`` names the intervals not held (not arrested, or creeping
  after the arrest) and says "crushed";
* ``ok``: a run without such metrics (a step or force-tracking scenario).

Headline metrics, looked up by name so that new or missing metrics do not break a sweep:
``worst_arrest_time_s`` (largest slip-arrest time over the load steps that slipped; ``inf`` if
one was never arrested), ``mean_slip_per_event_m`` (mean slip distance per load step) and
``worst_force_settling_s`` (largest 2 % settling time over the force steps; ``inf`` if one never
settled); for a pinch, ``worst_contact_slip_m`` (the larger of its two contacts' slips) and
``object_rotation_max_rad``. A pinch's metrics are under ``pinch.`` (``metrics.pinch.outcome``
decides its status: ``held`` or ``dropped``). The held fraction of a set of runs is the share of
status ``held``.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

STATUSES = ("ok", "held", "creeping", "slid", "dropped", "crushed", "diverged")
FAILED = ("creeping", "slid", "dropped", "crushed", "diverged")
# Headline metric -> (pattern of the flattened metric keys it summarises, reduction).
HEADLINES: dict[str, tuple[re.Pattern[str], str]] = {
    "worst_arrest_time_s": (re.compile(r"^reflex\.load_steps\.\d+\.slip_arrest_time_s$"), "max"),
    "mean_slip_per_event_m": (re.compile(r"^reflex\.load_steps\.\d+\.slip_distance_m$"), "mean"),
    "worst_force_settling_s": (
        re.compile(r"^force\.force_steps\.\d+\.settling_time_2pct_s$"),
        "max",
    ),
    # A pinch's (analysis/pinch_metrics.py): the larger slip of its two contacts, the rotation.
    "worst_contact_slip_m": (re.compile(r"^pinch\.(finger|thumb)_slip_m$"), "max"),
    "object_rotation_max_rad": (re.compile(r"^pinch\.object_rotation_max_rad$"), "max"),
}
HELD_FRACTION = "held_fraction"


def flatten_metrics(metrics: Any, prefix: str = "") -> dict[str, Any]:
    """Nested metrics as ``{"a.b.0.c": value}``; None becomes NaN, numpy scalars plain numbers."""
    out: dict[str, Any] = {}
    if isinstance(metrics, dict):
        for key, value in metrics.items():
            out.update(flatten_metrics(value, f"{prefix}{key}."))
    elif isinstance(metrics, (list, tuple)):
        for i, value in enumerate(metrics):
            out.update(flatten_metrics(value, f"{prefix}{i}."))
    else:
        key = prefix[:-1]
        if metrics is None:
            out[key] = math.nan
        elif isinstance(metrics, (bool, np.bool_)):
            out[key] = bool(metrics)
        elif isinstance(metrics, (int, np.integer)):
            out[key] = int(metrics)
        elif isinstance(metrics, (float, np.floating)):
            out[key] = float(metrics)
        else:
            out[key] = str(metrics)
    return out


def run_status(flat: dict[str, Any]) -> tuple[str, str]:
    """``(status, message)`` of a run that finished, from whatever its metrics report.

    * A grasp outcome (a text metric named ``*.outcome``: ``held``, ``creeping``, ``slid``,
      ``dropped``, ``crushed`` or two of them joined by a comma) decides: ``dropped`` if it says
      so, else ``crushed``, else ``slid``, else ``creeping``, else ``held``;
    * without one, the yes/no metrics named ``held*`` decide: ``held`` if all say yes, else
      ``dropped``;
    * without either, ``ok``.

    The message names the intervals not held and, where an ``arrested`` metric beside says so,
    whether the slip was never arrested or the object crept after the arrest; and it says
    "crushed" when the outcome does.
    """
    held = {
        k: v
        for k, v in flat.items()
        if k.rsplit(".", 1)[-1].startswith("held") and isinstance(v, bool)
    }
    outcomes = [v for k, v in flat.items() if k.endswith(".outcome") and isinstance(v, str)]
    reasons = []
    for key in (k for k, v in held.items() if not v):
        where = key.rsplit(".", 1)[0] if "." in key else key
        arrested = flat.get(f"{where}.arrested")
        why_if: dict[object, str] = {False: "not arrested", True: "creeping after the arrest"}
        why = why_if.get(arrested, "not held")
        reasons.append(f"{where}: {why}")
    if outcomes:
        words = {w.strip() for o in outcomes for w in o.split(",")}
        slid = [v for k, v in flat.items() if k.endswith(".slip_distance_total_m")]
        moved = words & {"dropped", "slid"}
        if moved and not reasons and slid and isinstance(slid[0], (int, float)):
            reasons.append(f"slid {slid[0] * 1e3:.0f} mm in all")
        if "crushed" in words:
            reasons.append("crushed")
        order = ("dropped", "crushed", "slid", "creeping")
        status = next((w for w in order if w in words), "held")
        return status, "; ".join(reasons) if status != "held" else ""
    if not held:
        return "ok", ""
    return ("dropped", "; ".join(reasons)) if reasons else ("held", "")


def headline_metrics(flat: dict[str, Any]) -> dict[str, float]:
    """The headline metrics a run's flattened metrics support (absent ones are left out).

    A failure is the worst value, never left out: a load step that slipped and was never
    arrested, or a force step that never settled, counts as ``inf``. A load step that did not
    slip has no arrest time and does not count for the worst arrest time.
    """
    out: dict[str, float] = {}
    for name, (pattern, how) in HEADLINES.items():
        values = []
        for key, value in flat.items():
            if not pattern.match(key) or isinstance(value, bool):
                continue
            if not isinstance(value, (int, float)):
                continue
            value = float(value)
            if math.isnan(value):
                where = key.rsplit(".", 1)[0]
                failed = (
                    flat.get(f"{where}.arrested") is False
                    if name == "worst_arrest_time_s"
                    else name == "worst_force_settling_s"
                )
                if not failed:
                    continue
                value = math.inf
            values.append(value)
        if values:
            out[name] = max(values) if how == "max" else float(np.mean(values))
    return out


__all__ = [
    "FAILED",
    "HEADLINES",
    "HELD_FRACTION",
    "STATUSES",
    "flatten_metrics",
    "headline_metrics",
    "run_status",
]

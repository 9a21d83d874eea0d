"""What ``bionic-reflex run`` prints: a few headline figures per scenario, by the paper's claims.

:func:`headlines` picks, from a run's metrics, the figures a reader looks at first: settling,
overshoot and steady error of a force step, slip, arrest time and latency of a load step, peak
force and outcome of a grasp. Where the scenario is one of the paper's (:mod:`.analysis.claims`),
each figure a claim bounds gets the claim's range and whether the run meets it. Every metric is
in the JSON file and in :func:`detail_rows` (``run --verbose``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from bionic_reflex.analysis.claims import CLAIMS, Bound, check_claims
from bionic_reflex.analysis.metrics import metric_rows
from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.sim.result import SimulationResult

# Display unit of a metric's SI suffix: (suffix, unit shown, factor).
_UNITS = (("_m_s", "mm/s", 1e3), ("_s", "ms", 1e3), ("_m", "mm", 1e3), ("_n", "N", 1.0))
NO_SLIP = "no slip"
NOT_APPLICABLE = "n/a"


@dataclass(frozen=True)
class Headline:
    """One row of the table: a figure, its value as shown and the claim on it (or "")."""

    label: str
    value: str
    claim: str = ""


def _unit(key: str) -> tuple[str, float]:
    if key.endswith("_pct"):
        return "%", 1.0
    for suffix, unit, factor in _UNITS:
        if key.endswith(suffix):
            return unit, factor
    return "", 1.0


def _number(x: float, unit: str) -> str:
    text = f"{x:.4g}" if abs(x) >= 1e-3 or x == 0.0 else f"{x:.2e}"
    return f"{text} {unit}".rstrip()


def format_value(key: str, value: Any) -> str:
    """A metric's value in its display unit (ms, mm, mm/s, N, %); "n/a" for None."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return NOT_APPLICABLE
    if isinstance(value, bool):
        return "yes" if value else "no"
    if not isinstance(value, (int, float)):
        return str(value)
    unit, factor = _unit(key)
    return _number(float(value) * factor, unit)


def format_claim(figure: str, key: str, bound: Bound) -> str:
    """``"Fig. 6: 154-158 ms ok"``: the claim's range in the metric's display unit, and a mark."""
    unit, factor = _unit(key)
    low, high = bound.low * factor, bound.high * factor
    if low <= 0.0 <= high:  # a limit: the claim is "near zero" (a bound on a size)
        span = f"<= {_number(high, unit)}"
    else:
        span = f"{low:.4g}-{_number(high, unit)}"
    return f"{figure}: {span} {'ok' if bound.holds else 'MISSED'}"


def _claims(config: ScenarioConfig, result: SimulationResult) -> dict[str, tuple[str, Bound]]:
    """The paper's bounds on this run, by quantity name (none for a scenario the paper lacks)."""
    if config.name not in CLAIMS:
        return {}
    try:
        checks = check_claims(config.name, result)
    except (ValueError, KeyError, IndexError):  # changed past what the claim measures (no step)
        return {}
    return {b.quantity: (c.figure, b) for c in checks for b in c.bounds}


def _slip_value(entry: dict[str, Any], key: str) -> str:
    """A load step's slip figure; "no slip" when the object never slipped, "not arrested"."""
    if not entry.get("slipped", True):
        return NO_SLIP
    if not entry.get("arrested", True):
        if key == "slip_arrest_time_s":
            return "not arrested"
        return f"{format_value('slip_distance_m', entry.get('slip_distance_m'))} (not arrested)"
    return format_value(key, entry.get(key))


def headlines(
    config: ScenarioConfig, metrics: dict[str, Any], result: SimulationResult
) -> list[Headline]:
    """The headline figures of a run and, for the paper's scenarios, the claim beside each."""
    claims = _claims(config, result)
    rows: list[Headline] = []

    def add(label: str, key: str, value: str, quantity: str | None = None) -> None:
        claim = ""
        if quantity is not None and quantity in claims:
            claim = format_claim(claims[quantity][0], key, claims[quantity][1])
        rows.append(Headline(label, value, claim))

    if "step" in metrics:
        m = metrics["step"]
        for label, key in (
            ("settling time (2 %)", "settling_time_2pct_s"),
            ("rise time (10-90 %)", "rise_time_10_90_s"),
            ("overshoot", "overshoot_pct"),
        ):
            add(label, key, format_value(key, m[key]), key)
    for step in metrics.get("force", {}).get("force_steps", []):
        name = f"{step['target_n']:g}N"
        for label, key in (
            ("settling time (2 %)", "settling_time_2pct_s"),
            ("overshoot", "overshoot_pct"),
            ("steady error (RMS)", "steady_state_error_rms_pct"),
        ):
            add(
                f"{step['target_n']:g} N step: {label}",
                key,
                format_value(key, step[key]),
                f"{name}.{key}",
            )
    if "acquisition" in metrics:
        m = metrics["acquisition"]
        for label, key in (
            ("grip settling (2 %)", "grip_settling_time_2pct_s"),
            ("grip overshoot", "grip_overshoot_pct"),
        ):
            add(label, key, format_value(key, m.get(key)))
    reflex = metrics.get("reflex", {})
    intervals = [("lift", reflex["lift"])] if "lift" in reflex else []
    if reflex.get("initial_interval", {}).get("slipped"):
        intervals.insert(0, ("before the first load step", reflex["initial_interval"]))
    intervals += [(f"load at {e['time_s']:g} s", e) for e in reflex.get("load_steps", [])]
    for where, entry in intervals:
        name = f"{entry['time_s']:g}s"
        add(
            f"{where}: slip",
            "slip_distance_to_arrest_m",
            _slip_value(entry, "slip_distance_to_arrest_m"),
            f"{name}.slip_distance_to_arrest_m",
        )
        add(
            f"{where}: arrest time",
            "slip_arrest_time_s",
            _slip_value(entry, "slip_arrest_time_s"),
            f"{name}.slip_arrest_time_s",
        )
        if "latency_s" in entry:
            add(
                f"{where}: reflex latency",
                "latency_s",
                format_value("latency_s", entry["latency_s"]),
                f"{name}.latency_s",
            )

    if "grasp" in metrics:
        m = metrics["grasp"]
        limit = m.get("crush_limit_n") or 0.0
        peak = format_value("peak_contact_force_n", m["peak_contact_force_n"])
        add("peak contact force" + (f" (crush limit {limit:.4g} N)" if limit else ""), "", peak)
        outcome = str(m["outcome"])
        if "slid" in outcome:  # say how far, against the held threshold
            outcome += (
                f" ({m['slip_distance_total_m'] * 1e3:.3g} mm in all, held up to "
                f"{m['held_slide_m'] * 1e3:.3g} mm)"
            )
        add("outcome", "", outcome)
    return rows


def headline_table(title: str, rows: list[Headline]) -> list[str]:
    """The lines of the table: title, a header, one line per headline."""
    if not rows:
        return [title, "  (no headline figures for this scenario: see --verbose or the JSON)"]
    width = max(len(r.label) for r in rows)
    vwidth = max(len(r.value) for r in rows)
    has_claims = any(r.claim for r in rows)
    head = f"  {'figure':<{width}}  {'value':<{vwidth}}" + ("  paper's claim" if has_claims else "")
    lines = [title, head.rstrip()]
    for r in rows:
        lines.append(f"  {r.label:<{width}}  {r.value:<{vwidth}}  {r.claim}".rstrip())
    return lines


def detail_rows(metrics: dict[str, Any]) -> list[tuple[str, str]]:
    """Every metric as ``(name, value)``, for ``--verbose``; "n/a (no slip)" where none slipped.

    An interval in which nothing slipped has no arrest (``arrested`` and the arrest time do not
    apply) and says so, instead of "arrested yes".
    """
    rows = metric_rows(metrics)
    values = dict(rows)
    out = []
    for key, value in rows:
        prefix, _, leaf = key.rpartition(".")
        if leaf in ("arrested", "slip_arrest_time_s") and values.get(f"{prefix}.slipped") == "no":
            value = f"{NOT_APPLICABLE} ({NO_SLIP})"
        elif value == "":
            value = NOT_APPLICABLE
        out.append((key, value))
    return out


__all__ = ["Headline", "detail_rows", "format_claim", "format_value", "headline_table", "headlines"]

"""What a figure says about its run: axis labels from metric keys, titles, and event marks.

* :func:`metric_label` turns a key with a unit suffix (``mean_slip_per_event_m``) into a label
  that gives the unit once (``"mean slip per event (mm)"``) and the factor to display it in.
* :func:`scenario_title` names the scenario, the conditions and the law; :func:`is_paper_run`
  decides when a title may cite the paper's figure number.
* :func:`schedule_marks` and :func:`mark_events` put the load and force steps on the time axes.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from bionic_reflex.scenario.config import ScenarioConfig
from bionic_reflex.scenario.presets import PRESETS
from bionic_reflex.scenario.registry import PAPER_SCENARIOS, REGISTRY

# Unit suffix of a key -> (display factor, display unit); longest suffixes are tried first, so
# ``_m_s`` wins over ``_s`` and ``_n_per_m`` over ``_m``.
UNIT_SUFFIXES: dict[str, tuple[float, str]] = {
    "_n_per_m": (1e-3, "kN/m"),
    "_per_n2_s": (1.0, "1/(N² s)"),
    "_rad_s": (1.0, "rad/s"),
    "_per_s": (1.0, "1/s"),
    "_n_m": (1e3, "mN m"),
    "_m_s": (1e3, "mm/s"),
    "_pct": (1.0, "%"),
    "_rad": (1.0, "rad"),
    "_kg": (1e3, "g"),
    "_hz": (1.0, "Hz"),
    "_n": (1.0, "N"),
    "_m": (1e3, "mm"),
    "_s": (1e3, "ms"),
}
# Dimensionless keys that need no suffix lookup (a share of runs, a ratio).
_PLAIN = {"held_fraction": "held fraction (share of runs)"}
_WRAPPED = re.compile(r"^(?P<stat>[a-z0-9.]+)\((?P<inner>[^()]+)\)$")  # "p95(slip_per_event_m)"
_INDEX = re.compile(r"\[(\d+)\]$")  # "object.mass_over_mu_kg[1]"

# The paper's figure numbers of its own scenarios.
PAPER_FIGURES = {
    "step-response": "Fig. 3",
    "force-tracking": "Figs. 4-5",
    "slip-reflex": "Figs. 6-7",
}
# Keys that change how a run is recorded or described, not what it computes or shows.
_IRRELEVANT = frozenset({"name", "description", "simulation.record_rate_hz"})


def metric_label(key: str) -> tuple[str, float]:
    """``(label, factor)`` of a metric or config key: multiply values by ``factor`` to show them.

    ``"mean_slip_per_event_m"`` -> ``("mean slip per event (mm)", 1000.0)``;
    ``"max(peak_force_n)"`` -> ``("max peak force (N)", 1.0)``; ``"contact.stiffness_n_per_m"``
    -> ``("contact stiffness (kN/m)", 0.001)``; a key without a known suffix keeps factor 1 and
    gets no unit.
    """
    wrapped = _WRAPPED.match(key)
    if wrapped:
        label, factor = metric_label(wrapped["inner"])
        return f"{wrapped['stat']} {label}", factor
    if key in _PLAIN:
        return _PLAIN[key], 1.0
    index = _INDEX.search(key)
    stem = key[: index.start()] if index else key
    section, _, name = stem.rpartition(".")
    factor, unit = 1.0, ""
    for suffix, (f, u) in sorted(UNIT_SUFFIXES.items(), key=lambda item: -len(item[0])):
        if name.endswith(suffix) and len(name) > len(suffix):
            name, factor, unit = name[: -len(suffix)], f, u
            break
    # A flattened metric column ("metrics.reflex.load_steps.0.x") reads without its prefix.
    section = section.removeprefix("metrics.").removeprefix("metrics")
    words = " ".join(
        p for p in (section.replace(".", " ").replace("_", " "), name.replace("_", " ")) if p
    )
    if index:
        words += f" [{index.group(1)}]"
    return (f"{words} ({unit})" if unit else words), factor


def _value(config: ScenarioConfig, key: str) -> Any:
    section, name = key.split(".", 1)
    return getattr(getattr(config, section), name)


def conditions_name(config: ScenarioConfig) -> str:
    """The conditions preset the config is under: ``"real-hand"``, ``"ideal"`` or ``"custom"``.

    A preset matches when every key it sets has its value in ``config``; ``ideal`` when the
    sensors and actuation keys any preset sets are at their defaults (the control rate may
    differ: it is a simulation setting, not a condition).
    """
    default = ScenarioConfig()
    keys: set[str] = set()
    for name, (_, overrides) in PRESETS.items():
        keys.update(overrides)
        if overrides and all(_value(config, k) == v for k, v in overrides.items()):
            return name
    physical = [k for k in keys if not k.startswith("simulation.")]
    if all(_value(config, k) == _value(default, k) for k in physical):
        return "ideal"
    return "custom"


def law_name(config: ScenarioConfig) -> str:
    """``"paper's law"``, ``"robust laws"``, or each part's law when they differ."""
    force = config.impedance.law
    if not config.reflex.enabled:
        return f"{_law_word(force)} law"
    reflex = config.reflex.law
    if force == reflex:
        return f"{_law_word(force)} laws"
    return f"{_law_word(force)} force loop, {_law_word(reflex)} reflex"


def _law_word(law: str) -> str:
    return "paper's" if law == "paper" else law


def _flat(obj: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            out.update(_flat(value, f"{key}."))
        else:
            out[key] = value
    return out


def changed_keys(config: ScenarioConfig) -> list[str]:
    """The keys in which ``config`` differs from the registered scenario of its name.

    Empty for an unregistered name; name, description and the record rate are not counted.
    """
    registered = REGISTRY.get(config.name)
    if registered is None:
        return []
    mine, theirs = _flat(config), _flat(registered)
    return [k for k in mine if k not in _IRRELEVANT and mine[k] != theirs[k]]


def is_paper_run(config: ScenarioConfig) -> bool:
    """Whether a run reproduces one of the paper's figures, so its title may cite the figure.

    True when the config has the name of one of the paper's scenarios
    (:data:`~bionic_reflex.scenario.registry.PAPER_SCENARIOS`) and equals the registered one in
    every key that changes the run: so under ideal conditions and with the paper's laws.
    """
    return config.name in PAPER_SCENARIOS and not changed_keys(config)


def scenario_title(config: ScenarioConfig) -> str:
    """``"slip-reflex — real-hand, robust laws"``; a paper run adds its figure number.

    A registered scenario run with changed keys that neither the conditions preset nor the laws
    named in the title explain names them (up to two, then a count).
    """
    conditions = conditions_name(config)
    title = f"{config.name} — {conditions}, {law_name(config)}"
    if is_paper_run(config):
        return f"{PAPER_FIGURES[config.name]}: {title}"
    explained = set(PRESETS[conditions][1]) if conditions in PRESETS else set()
    explained |= {"impedance.law", "reflex.law"}
    changed = [k for k in changed_keys(config) if k not in explained]
    if changed:
        more = f" and {len(changed) - 2} more" if len(changed) > 2 else ""
        title += f" (changed: {', '.join(changed[:2])}{more})"
    return title


def schedule_marks(config: ScenarioConfig) -> list[tuple[float, str]]:
    """``(time, label)`` of each change of the load or the force demand within the run.

    The load (m/mu) schedule for an object that can slip, the force command's steps otherwise,
    and the grasp command and the lift of a grasp from the open finger.
    """
    end = config.simulation.duration_s
    marks: list[tuple[float, str]] = []
    if config.reflex.enabled and config.object.can_slip:
        if not config.simulation.settled_grasp and config.contact.enabled:
            marks.append((config.reflex.grasp_time_s, "grasp"))
            if config.object.lift_time_s > 0.0:
                marks.append((config.object.lift_time_s, "lift"))
        obj = config.object
        for t, m in zip(obj.mass_over_mu_times_s[1:], obj.mass_over_mu_kg[1:], strict=True):
            marks.append((t, f"m/mu {m * 1e3:.3g} g"))
    elif config.contact.enabled:
        cmd = config.command
        for t, f in zip(cmd.force_times_s[1:], cmd.force_n[1:], strict=True):
            marks.append((t, f"f_d {f:.3g} N"))
    return sorted((t, label) for t, label in marks if 0.0 < t < end)


def steps_in(
    time_s: np.ndarray, values: np.ndarray, unit: str, factor: float
) -> list[tuple[float, str]]:
    """``(time, label)`` of each change of a recorded piecewise-constant signal (no config)."""
    k = np.nonzero(np.diff(values) != 0.0)[0] + 1
    return [(float(time_s[i]), f"{values[i] * factor:.3g} {unit}") for i in k]


def mark_events(
    axes: Iterable[Axes], marks: Sequence[tuple[float, str]], labelled: Iterable[Axes] = ()
) -> None:
    """A vertical line at each mark on every axes; its label on the ``labelled`` ones.

    Marks outside an axes' current x-range are not drawn on it (they would widen a zoom).
    """
    labelled = set(labelled)
    for ax in axes:
        lo, hi = ax.get_xlim()
        last, level = -np.inf, 0
        for t, label in sorted(marks):
            if not lo <= t <= hi:
                continue
            ax.axvline(t, color="tab:purple", linestyle="-.", linewidth=0.9, zorder=1.5, gid="mark")
            if ax not in labelled:
                continue
            # Labels of marks closer than a tenth of the axis step down, so they do not overlap.
            level = level + 1 if t - last < 0.1 * (hi - lo) else 0
            last = t
            ax.text(
                t,
                0.98 - 0.11 * (level % 3),
                f" {label}",
                transform=ax.get_xaxis_transform(),
                ha="left",
                va="top",
                fontsize=7,
                color="tab:purple",
                gid="mark-label",
            )
        ax.set_xlim(lo, hi)


__all__ = [
    "PAPER_FIGURES",
    "UNIT_SUFFIXES",
    "changed_keys",
    "conditions_name",
    "is_paper_run",
    "law_name",
    "mark_events",
    "metric_label",
    "scenario_title",
    "schedule_marks",
    "steps_in",
]

"""Findings computed when the docs build: the tables cannot go stale.

Each table is written as Markdown into ``docs/findings/_generated/`` (ignored by git) before
Sphinx reads the pages, and the findings pages include it. A table is rewritten only when its
text changes, so an unchanged table does not make Sphinx reread its page.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

OUT = Path(__file__).resolve().parent.parent / "findings" / "_generated"

# Control rates of the control-rate table; the plant is integrated at 0.1 ms whatever the rate
# (0.05 ms at 20 kHz), so the table shows the controller's sampling, not the integrator's error.
RATES_HZ = (1000.0, 2000.0, 5000.0, 10000.0, 20000.0)


def _write(name: str, text: str) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / name
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def degradation_markdown() -> str:
    """The degradation table of the paper's law under real-hand conditions."""
    from bionic_reflex.analysis.degradation import degradation_table

    return degradation_table() + "\n"


def control_rate_markdown() -> str:
    """Force settling and slip arrest of the paper's law at five control rates."""
    from bionic_reflex.analysis.degradation import degradation_row

    rows: list[dict[str, Any]] = []
    for rate in RATES_HZ:
        substeps = max(1, round(10000.0 / rate))
        rows.append(
            degradation_row(
                {"simulation.control_rate_hz": rate, "simulation.integration_substeps": substeps}
            )
        )
    head = "| control rate | " + " | ".join(f"{r / 1000:g} kHz" for r in RATES_HZ) + " |"
    rule = "| --- |" + " --- |" * len(RATES_HZ)
    settle = (
        "| force settling (2 N, 2 %) | "
        + " | ".join(f"{r['force_settling_2n_s'] * 1e3:.0f} ms" for r in rows)
        + " |"
    )
    slip = (
        "| slip arrest, distance (70 g) | "
        + " | ".join(
            f"{r['slip_arrest_70g_s'] * 1e3:.0f} ms, {r['slip_per_event_m'][0] * 1e3:.3g} mm"
            for r in rows
        )
        + " |"
    )
    held = "| outcome | " + " | ".join(r["outcome"] for r in rows) + " |"
    return "\n".join([head, rule, settle, slip, held]) + "\n"


def generate(app: Any) -> None:
    """Write every generated table (Sphinx ``builder-inited``)."""
    _write("degradation.md", degradation_markdown())
    _write("control-rate.md", control_rate_markdown())


def setup(app: Any) -> dict[str, Any]:
    """Register the generator with Sphinx."""
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "version": "1"}

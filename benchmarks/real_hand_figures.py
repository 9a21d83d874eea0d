"""The README's real-hand figures: ``slip-reflex-real-hand`` (measured against true, and the
run) and the paper's law beside the robust laws (whole runs, and the +40 % load step).

Writes into ``docs/figures`` (or the directory given)::

    .venv/bin/python benchmarks/real_hand_figures.py [DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from bionic_reflex.plots.paper import (
    law_comparison_figure,
    measured_figure,
    save_figure,
    scenario_figure,
)
from bionic_reflex.runner import run_scenario
from bionic_reflex.scenario.registry import resolve


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/figures")
    out.mkdir(parents=True, exist_ok=True)
    runs = {
        name: run_scenario(resolve(name)).result
        for name in (
            "force-tracking-real-hand",
            "slip-reflex-real-hand",
            "force-tracking-real-hand-robust",
            "slip-reflex-real-hand-robust",
        )
    }
    slip = runs["slip-reflex-real-hand"]
    measured = measured_figure(slip, (4.95, 5.35))
    save_figure(measured, str(out / "slip-reflex-real-hand-measured.png"))
    save_figure(
        scenario_figure(resolve("slip-reflex-real-hand"), [slip]),
        str(out / "slip-reflex-real-hand.png"),
    )
    columns = [
        ("paper's law", runs["force-tracking-real-hand"], slip),
        (
            "robust law",
            runs["force-tracking-real-hand-robust"],
            runs["slip-reflex-real-hand-robust"],
        ),
    ]
    title = "force-tracking and slip-reflex — real-hand, paper's law and robust laws"
    save_figure(law_comparison_figure(columns, title=title), str(out / "real-hand-laws.png"))
    save_figure(
        law_comparison_figure(columns, window_s=(4.95, 5.35), title=f"{title}, the +40 % step"),
        str(out / "real-hand-laws-event.png"),
    )


if __name__ == "__main__":
    main()

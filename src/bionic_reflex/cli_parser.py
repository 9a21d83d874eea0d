"""The command line's parser: its commands, their options and their help.

:func:`parser` builds it; :mod:`bionic_reflex.cli` runs what it parses. Every usage mistake is
one line on stderr and exit status :data:`EXIT_USAGE`, as every other user error is.
"""

from __future__ import annotations

import argparse
from typing import NoReturn

from bionic_reflex import __version__
from bionic_reflex.cli_study import add_parsers
from bionic_reflex.scenario.presets import preset_names

EXIT_USAGE = 2
__all__ = ["EXIT_USAGE", "add_config_options", "parser"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, status 2, like every other user error
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def parser() -> argparse.ArgumentParser:
    """The ``bionic-reflex`` parser, with every command's subparser."""
    p = _Parser(
        prog="bionic-reflex",
        description=(
            "Slip-reflex grip control of kinematically constrained fingers (Narkhede and "
            "Hazarika): simulate the paper's scenarios and write CSV, PNG and JSON results."
        ),
    )
    p.add_argument("--version", action="version", version=f"bionic-reflex {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    sub.add_parser("list", help="list the registered scenarios and conditions presets")

    show = sub.add_parser("show-config", help="print a scenario's full config as TOML")
    show.add_argument("name", metavar="NAME", nargs="?", help="a registered scenario")
    add_config_options(show)

    model = sub.add_parser("model", help="print the reduced model of a scenario's finger")
    model.add_argument(
        "name", metavar="NAME", nargs="?", help="a registered scenario (default: slip-reflex)"
    )
    add_config_options(model)

    run = sub.add_parser(
        "run", help="run scenarios; write NAME.csv, .png, .json and print headline figures"
    )
    run.add_argument(
        "names", metavar="NAME", nargs="*", help="scenarios to run (default: the paper's)"
    )
    run.add_argument(
        "--out", default="results", metavar="DIR", help="output directory (default: %(default)s)"
    )
    run.add_argument(
        "--backend",
        default="builtin",
        choices=("builtin", "mujoco"),
        help="the built-in reduced model, or MuJoCo's full finger (needs the mujoco extra) "
        "(default: %(default)s)",
    )
    run.add_argument(
        "--verbose", action="store_true", help="print every metric, not only the headline ones"
    )
    add_config_options(run)

    compare = sub.add_parser("compare", help="run both backends; write a table and an overlay")
    compare.add_argument("name", metavar="NAME", nargs="?", help="a registered scenario")
    compare.add_argument(
        "--out", default="results", metavar="DIR", help="output directory (default: %(default)s)"
    )
    add_config_options(compare)

    export = sub.add_parser("export-mjcf", help="write a scenario's MuJoCo model (MJCF)")
    export.add_argument("name", metavar="SCENARIO", nargs="?", help="a registered scenario")
    export.add_argument("file", metavar="FILE", help="the MJCF file to write")
    add_config_options(export)

    add_parsers(sub)
    return p


def add_config_options(p: argparse.ArgumentParser) -> None:
    """Add ``--config``, ``--set`` and ``--conditions`` to a command's parser ``p``."""
    p.add_argument(
        "--config",
        metavar="FILE",
        help="TOML scenario file; keys it omits come from its base scenario (default: none)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one key, e.g. --set contact.stiffness_n_per_m=3000 (repeatable; "
        "default: none)",
    )
    p.add_argument(
        "--conditions",
        metavar="PRESET",
        help=f"apply a conditions preset before --set ({', '.join(preset_names())}; "
        "default: the scenario's own)",
    )

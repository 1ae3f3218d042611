"""The `lola-sim` command: argument parsing (args) and the subcommands (commands). Top layer.

:func:`main` is the console script's entry point (``lola-sim = "lola_sim.cli:main"``). This file imports
nothing but the standard library, so that the program handles SIGINT and SIGTERM before the command line's
modules import (docs/DESIGN_NOTES.md, "Signals at start-up").
"""

from __future__ import annotations

from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """:func:`lola_sim.cli.commands.main` (see there); ``argv`` ``None`` (the program): the signal handler
    is installed first, shielded, so that a signal while the command line imports gets its one line and
    exit 130 (:func:`lola_sim.simulation.interrupts.start_up`)."""
    if argv is None:
        import lola_sim.simulation.interrupts as interrupts  # the standard library only

        interrupts.start_up()
    from lola_sim.cli.commands import main as command_line

    return command_line(argv)

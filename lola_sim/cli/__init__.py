"""The `lola-sim` command: argument parsing (args) and the subcommands (commands). Top layer.

:func:`main` is the console script's entry point (``lola-sim = "lola_sim.cli:main"``). This file imports
nothing but the standard library, so that the program handles SIGINT and SIGTERM before the command line's
modules import (docs/DESIGN_NOTES.md, "Signals at start-up").
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

#: Commands that have written and closed every file of theirs when they return (the result JSON, the
#: recording: its stream is flushed and disconnected) and start no other process: the program ends them
#: without the interpreter's teardown (:func:`main`).
QUICK_EXIT = ("run", "demo", "scenarios")


def main(argv: Sequence[str] | None = None) -> int:
    """:func:`lola_sim.cli.commands.main` (see there); ``argv`` ``None`` (the program): the signal handler
    is installed first, shielded, so that a signal while the command line imports gets its one line and
    exit 130 (:func:`lola_sim.simulation.interrupts.start_up`).

    The program ends a :data:`QUICK_EXIT` command with ``os._exit`` once its output is flushed: freeing a
    walk's modules and objects one by one (MuJoCo's and Pinocchio's models, 400 modules) took 0.12-0.19 s,
    a tenth of a whole ``lola-sim run``, and writes nothing.
    """
    if argv is None:
        import lola_sim.simulation.interrupts as interrupts  # the standard library only

        interrupts.start_up()
    from lola_sim.cli.commands import main as command_line

    code = command_line(argv)
    if argv is None and sys.argv[1:2] and sys.argv[1] in QUICK_EXIT:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):  # a closed pipe or stream: nothing more can reach it
                pass
        os._exit(code)
    return code

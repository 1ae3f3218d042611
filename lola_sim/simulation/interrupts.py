"""SIGINT, SIGTERM and SIGHUP as a clean stop: the first one stops the walk, none cuts the writing of its
files short.

:func:`install` (the command line calls it first) makes SIGTERM and SIGHUP (the terminal closed, an ssh
session lost; it used to kill the process with no result) behave as Ctrl-C: the signal raises
:class:`KeyboardInterrupt` where the program is, and :func:`lola_sim.simulation.runner.run` turns that into
the outcome ``interrupted``. Inside :func:`shielded` (the simulation's result and recording close, the result
file's write) a signal raises nothing: it is counted (:func:`received`) and the block runs to its end, so a
second Ctrl-C, or a SIGTERM after a Ctrl-C, still leaves a valid result file and recording. Outside the main
thread (where Python delivers no signals) both are no-ops.

The ``lola-sim`` console script's :func:`lola_sim.cli.main` calls :func:`start_up` before the command line
imports its modules: a signal while they import is counted, and :func:`end_start_up` (the command line's
first step) raises it once the program can answer it in one line.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

#: The signals handled: Ctrl-C, the polite kill (``kill PID``, a service manager's stop) and the hang-up (the
#: terminal or ssh session closed: Python's default ended the process with no result and exit -1).
SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

_state: dict[str, Any] = {"shield": 0, "received": [], "installed": False, "start_up": False}


def _handler(signum: int, frame: object) -> None:
    _state["received"].append(signal.Signals(signum).name)
    if _state["shield"] == 0:
        raise KeyboardInterrupt(signal.Signals(signum).name)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def install() -> None:
    """Handle SIGINT and SIGTERM with :class:`KeyboardInterrupt` (outside :func:`shielded`) for the rest of
    the process (idempotent; main thread only)."""
    if _main_thread() and not _state["installed"]:
        for s in SIGNALS:
            signal.signal(s, _handler)
        _state["installed"] = True


def start_up() -> None:
    """:func:`install`, shielded until :func:`end_start_up`: for a program's first line, so that a signal
    while its modules import is counted instead of raising a ``KeyboardInterrupt`` with a traceback."""
    if _main_thread() and not _state["installed"]:
        _state["shield"] += 1  # before the handler: no moment where a signal raises at module level
        _state["start_up"] = True
        install()


def end_start_up() -> None:
    """End :func:`start_up`'s shield (no-op without it).

    Raises:
        KeyboardInterrupt: a signal arrived while the program started (its name as the argument).
    """
    if _state["start_up"]:
        _state["start_up"] = False
        _state["shield"] -= 1
        if _state["received"]:
            raise KeyboardInterrupt(_state["received"][0])


def interruption_in(exc: BaseException) -> KeyboardInterrupt | None:
    """The :class:`KeyboardInterrupt` that is ``exc`` or caused it (an extension module whose import a
    signal interrupted raises ``ImportError("initialization failed")`` from it), or ``None``."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None


def hold() -> None:
    """From now on, ignore SIGINT and SIGTERM (the command line's last step, once its exit status is
    decided): a signal while the interpreter exits can then neither print a traceback nor replace the exit
    status (Python restores the default handlers at exit, except where a signal is ignored)."""
    _state["shield"] += 1
    if _main_thread():
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)


def received() -> tuple[str, ...]:
    """The names of the signals the handler saw in this process, in order."""
    return tuple(_state["received"])


@contextlib.contextmanager
def shielded() -> Iterator[None]:
    """A block that SIGINT and SIGTERM do not interrupt: they are counted and the block runs to its end.

    Where :func:`install` was not called (the Python API), the block installs the counting handler for its
    duration and restores the caller's handlers after it; the caller sees a signal received meanwhile with
    :func:`interrupted_since` (``run`` makes its outcome ``interrupted``).
    """
    if not _main_thread():
        yield
        return
    previous = None if _state["installed"] else {s: signal.signal(s, _handler) for s in SIGNALS}
    _state["shield"] += 1
    try:
        yield
    finally:
        _state["shield"] -= 1
        if previous is not None:
            for s, handler in previous.items():
                signal.signal(s, handler)


def interrupted_since(count: int) -> bool:
    """Whether a signal arrived after the first ``count`` of :func:`received`."""
    return len(_state["received"]) > count


def stop_if_interrupted(outcome: str) -> None:
    """For a study that walks runs in its own process, one after another (findings): a run whose outcome is
    ``interrupted`` stops the study too, instead of reading its cut-short recording as a finished run.

    Raises:
        KeyboardInterrupt: ``outcome`` is ``interrupted`` (the last signal's name as the argument).
    """
    if outcome == "interrupted":
        raise KeyboardInterrupt(*(received()[-1:] or ("SIGINT",)))

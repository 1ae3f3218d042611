"""Argument value types (argparse ``type=``) shared by ``lola-sim`` and the studies' own entry points
(``python -m lola_sim.studies.speed_map`` and ``push_map``), each rejecting a bad value with what is
allowed; the options every study shares (--jobs, --backend, --address, --shard)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

#: The type an argparse ``type`` of :func:`bounded` gives (a number, or a name checked against a list).
_Value = TypeVar("_Value", int, float, str)


def bounded(
    convert: Callable[[str], _Value], ok: Callable[[_Value], bool], allowed: str
) -> Callable[[str], _Value]:
    """An argparse ``type``: ``convert`` the text, and reject what is not ``ok`` ("expected <allowed>")."""

    def parse(text: str) -> _Value:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {allowed}, got '{text}'") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"expected {allowed}, got {value}")
        return value

    return parse


positive_int = bounded(int, lambda v: v >= 1, "a positive integer")
seed = bounded(int, lambda v: v >= 0, "an integer >= 0")
positive_float = bounded(float, lambda v: 0.0 < v < math.inf, "a positive finite number")


def int_in(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer in [lo, hi] (the range the configuration it feeds allows, so that
    the error names the option, not the configuration's field)."""
    return bounded(int, lambda v: lo <= v <= hi, f"an integer in [{lo}, {hi}]")


def float_in(lo: float, hi: float) -> Callable[[str], float]:
    """An argparse ``type``: a number in [lo, hi] (NaN and inf are not)."""
    return bounded(float, lambda v: lo <= v <= hi, f"a number in [{lo:g}, {hi:g}]")


def output_file(text: str) -> Path:
    """An argparse ``type`` for a file to write: a path, refused when empty (``Path("")`` is ``.``) or
    ending in ``/`` (a folder's name: ``Path`` would drop the slash and the file be written under the
    folder's name)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a file name, got an empty path '{text}'")
    if text.endswith("/"):
        raise argparse.ArgumentTypeError(f"expected a file name, got the folder name '{text}'")
    return Path(text)


def output_dir(text: str) -> Path:
    """An argparse ``type`` for a folder to write into, refused when empty: ``Path("")`` is ``.``, and an
    unset shell variable (``--out "$DIR"``) wrote the outputs into the working folder."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a folder, got an empty path '{text}'")
    return Path(text)


def _shard(text: str) -> str:
    """``K/N`` of ``--shard`` (1 <= K <= N), kept as text."""
    k, sep, n = text.partition("/")
    if not (sep and k.isdigit() and n.isdigit() and 1 <= int(k) <= int(n)):
        raise argparse.ArgumentTypeError(f"expected K/N with integers 1 <= K <= N (e.g. 2/3), got '{text}'")
    return text


def add_study_options(p: argparse.ArgumentParser, jobs_default: str) -> None:
    """``--jobs``, ``--backend``, ``--address``, ``--shard`` and ``--rerun`` of a study (bench, speed-map,
    push-map); check them after parsing with :func:`check_study_options`."""
    p.add_argument(
        "--jobs",
        metavar="N",
        type=positive_int,
        help=f"worker processes, or CPUs of a local Ray instance (default: {jobs_default})",
    )
    p.add_argument(
        "--backend",
        choices=("pool", "ray"),
        default="pool",
        help="pool: processes on this machine (default); ray: a Ray cluster or a local Ray instance",
    )
    p.add_argument(
        "--address",
        metavar="HOST:PORT",
        help="with --backend ray: the head of a running cluster (default: start a local instance)",
    )
    p.add_argument(
        "--shard",
        metavar="K/N",
        type=_shard,
        help="only every N-th task from the K-th on (one machine's part; join the parts with lola-sim merge)",
    )
    p.add_argument(
        "--rerun",
        action="store_true",
        help="run every task again, also those whose rows the output folder holds (fresh timings)",
    )


def check_study_options(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """``--address`` only with ``--backend ray`` (argparse's error: exit 2)."""
    if args.address is not None and args.backend != "ray":
        p.error("argument --address: expected --backend ray with it")

"""Argument value types (argparse ``type=``) shared by ``lola-sim`` and the studies' own entry points
(``python -m lola_sim.studies.speed_map`` and ``push_map``), each rejecting a bad value with what is
allowed."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def bounded(
    convert: Callable[[str], float], ok: Callable[[float], bool], allowed: str
) -> Callable[[str], float]:
    """An argparse ``type``: ``convert`` the text, and reject what is not ``ok`` ("expected <allowed>")."""

    def parse(text: str) -> float:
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
positive_float = bounded(float, lambda v: v > 0.0, "a positive number")

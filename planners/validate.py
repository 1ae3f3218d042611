"""Checks of a configuration dataclass where it is made: each field's type, finiteness and range.

A config's ``__post_init__`` calls :func:`check_fields`; a bad value raises :class:`ConfigError` naming the
config, the field and what is allowed, so a wrong type (``None`` or text for a gain, a float for a count, a
dict for a nested config) never reaches the code that uses it. Ranges bound what a value may cost (sample
steps, counts), so that no setting can exhaust memory or run for hours.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import types
import typing
from collections.abc import Mapping

from .errors import ConfigError

#: (low, high) of a field, inclusive; ``None``: unbounded on that side.
Range = tuple[float | None, float | None]


@functools.cache
def _hints(config_type: typing.Hashable) -> dict[str, object]:
    return typing.get_type_hints(config_type)


def _optional(hint: object) -> tuple[object, bool]:
    """(the type without ``None``, whether ``None`` is allowed) of a hint such as ``float | None``."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        return (args[0] if len(args) == 1 else hint), len(args) < len(typing.get_args(hint))
    return hint, False


def _allowed(kind: str, bounds: Range) -> str:
    low, high = bounds
    if low is None and high is None:
        return kind
    if high is None:
        return f"{kind} >= {low:g}"
    if low is None:
        return f"{kind} <= {high:g}"
    return f"{kind} in [{low:g}, {high:g}]"


def check_number(
    config: str, name: str, value: object, kind: type, bounds: Range = (None, None), optional: bool = False
) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a finite ``kind`` (``int`` or ``float``; a float field
    takes an int too, never a bool) within ``bounds``, or ``None`` when ``optional``."""
    if value is None and optional:
        return
    words = "an integer" if kind is int else "a finite number"
    allowed = _allowed(words, bounds) + (" or None" if optional else "")
    ok_type = not isinstance(value, bool) and isinstance(
        value, numbers.Integral if kind is int else numbers.Real
    )
    if not ok_type:
        raise ConfigError(config, name, f"got {value!r}", allowed)
    number = typing.cast(float, value)  # an Integral or Real that is no bool (checked above)
    if not math.isfinite(number):
        raise ConfigError(config, name, f"got {value!r}", allowed)
    low, high = bounds
    if (low is not None and number < low) or (high is not None and number > high):
        raise ConfigError(config, name, f"got {value!r}", allowed)


def check_fields(obj: typing.Any, ranges: Mapping[str, Range] | None = None, name: str | None = None) -> None:
    """Check every field of the dataclass instance ``obj`` against its annotation.

    bool fields take a bool; int fields a finite integer; float fields a finite real number; a field typed
    as a dataclass or another class an instance of it; ``tuple[float, ...]`` of fixed length that many
    finite numbers; ``X | None`` also ``None``. Fields named in ``ranges`` must also lie in their
    (inclusive) range. Other annotations (mappings, callables) are left to the config.

    Raises:
        ConfigError: the first field that does not pass, with the config's name (``name`` or the class
            name), the field, the value and what is allowed.
    """
    config = name or type(obj).__name__
    ranges = ranges or {}
    hints = _hints(typing.cast(typing.Hashable, type(obj)))
    for f in dataclasses.fields(obj):
        value, (hint, optional) = getattr(obj, f.name), _optional(hints[f.name])
        bounds = ranges.get(f.name, (None, None))
        if hint is bool:
            if not isinstance(value, bool) and not (optional and value is None):
                raise ConfigError(config, f.name, f"got {value!r}", "true or false")
        elif hint in (int, float):
            check_number(config, f.name, value, hint, bounds, optional)
        elif typing.get_origin(hint) is tuple and all(a is float for a in typing.get_args(hint)):
            n = len(typing.get_args(hint))
            if not isinstance(value, tuple | list) or len(value) != n:
                raise ConfigError(config, f.name, f"got {value!r}", f"{n} finite numbers")
            for i, item in enumerate(value):
                check_number(config, f"{f.name}[{i}]", item, float, bounds)
        elif isinstance(hint, type) and not (optional and value is None) and not isinstance(value, hint):
            allowed = f"a {hint.__name__}" + (" or None" if optional else "")
            raise ConfigError(config, f.name, f"got {value!r}", allowed)


def check_signs(
    obj: object, name: str, positive: tuple[str, ...] = (), non_negative: tuple[str, ...] = ()
) -> None:
    """Raise :class:`ConfigError` (config ``name``, the field, ``got <value>``, ``a number > 0`` or ``>= 0``)
    for the first field of ``positive`` that is not > 0, then of ``non_negative`` that is not >= 0."""
    for fields_, test, allowed in ((positive, lambda v: v > 0.0, "a number > 0"),
                                   (non_negative, lambda v: v >= 0.0, "a number >= 0")):  # fmt: skip
        for field in fields_:
            value = getattr(obj, field)
            if not test(value):
                raise ConfigError(name, field, f"got {value}", allowed)

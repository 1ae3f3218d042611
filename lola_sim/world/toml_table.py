"""Typed, range-checked reads from one TOML table that name the file and the field path in every error."""

from __future__ import annotations

import difflib
import math
from typing import Any

from planners.errors import ScenarioError

#: Marks a field without a default: it must be present.
REQUIRED: Any = object()


def _kind(value: object) -> str:
    """The TOML type name of a parsed value, for error messages."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return f"the number {value!r}"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _interval(lo: float, hi: float, unit: str) -> str:
    unit = f" {unit}" if unit else ""
    if math.isinf(hi):
        return f"a number >= {lo:g}{unit}"
    if math.isinf(lo):
        return f"a number <= {hi:g}{unit}"
    return f"a number in [{lo:g}, {hi:g}]{unit}"


class Table:
    """One TOML table being read; remembers the keys read so that :meth:`close` can reject typos."""

    def __init__(self, file: str, path: str, data: dict[str, Any]):
        self.file, self.path, self.data = file, path, data
        self._known: set[str] = set()

    def field(self, key: str) -> str:
        """The dotted path of ``key`` in the file, e.g. ``walk.steps[3].length``."""
        if not self.path:
            return key
        return f"{self.path}{key}" if key.startswith("[") else f"{self.path}.{key}"

    def error(self, key: str, problem: str, allowed: str | None = None) -> ScenarioError:
        """A :class:`ScenarioError` for ``key`` of this table (returned, for the caller to raise)."""
        return ScenarioError(self.file, self.field(key), problem, allowed)

    def has(self, key: str) -> bool:
        return key in self.data

    def _get(self, key: str, default: Any, allowed: str) -> tuple[Any, bool]:
        self._known.add(key)
        if key in self.data:
            return self.data[key], True
        if default is REQUIRED:
            near = difflib.get_close_matches(key, [k for k in self.data if isinstance(k, str)], n=1)
            hint = f" (found '{near[0]}': a typo?)" if near else ""
            raise self.error(key, f"missing field{hint}", allowed)
        return default, False

    def number(
        self,
        key: str,
        default: Any = REQUIRED,
        *,
        lo: float = -math.inf,
        hi: float = math.inf,
        unit: str = "",
        positive: bool = False,
    ) -> float:
        """A finite number in [lo, hi] (``positive``: also > 0); TOML integers are accepted."""
        allowed = _interval(lo, hi, unit) + (" and > 0" if positive and lo <= 0.0 else "")
        value, given = self._get(key, default, allowed)
        if not given:
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(key, f"expected a number, got {_kind(value)}", allowed)
        if not math.isfinite(value):
            raise self.error(key, f"{value!r} is not finite", allowed)
        if not lo <= value <= hi or (positive and value <= 0.0):
            raise self.error(key, f"{value:g}{' ' + unit if unit else ''} is out of range", allowed)
        return float(value)

    def integer(self, key: str, default: Any = REQUIRED, *, lo: int, hi: int) -> int:
        """An integer in [lo, hi]."""
        allowed = f"an integer in [{lo}, {hi}]"
        value, given = self._get(key, default, allowed)
        if not given:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {_kind(value)}", allowed)
        if not lo <= value <= hi:
            raise self.error(key, f"{value} is out of range", allowed)
        return value

    def string(self, key: str, default: Any = REQUIRED, *, choices: tuple[str, ...] = ()) -> str:
        """A non-empty string (one of ``choices`` when given)."""
        allowed = "one of " + ", ".join(repr(c) for c in choices) if choices else "a non-empty string"
        value, given = self._get(key, default, allowed)
        if not given:
            return value
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"expected a non-empty string, got {_kind(value)}", allowed)
        if choices and value not in choices:
            raise self.error(key, f"{value!r} is not allowed", allowed)
        return value

    def boolean(self, key: str, default: Any = REQUIRED) -> bool:
        value, given = self._get(key, default, "true or false")
        if given and not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {_kind(value)}", "true or false")
        return value

    def pair(
        self,
        key: str,
        default: Any = REQUIRED,
        *,
        lo: float = -math.inf,
        hi: float = math.inf,
        unit: str = "",
        positive: bool = False,
    ) -> tuple[float, float]:
        """An array of two numbers, each checked like :meth:`number`."""
        allowed = (
            "an array of two numbers, each " + _interval(lo, hi, unit) + (" and > 0" if positive else "")
        )
        value, given = self._get(key, default, allowed)
        if not given:
            return value
        if not isinstance(value, list) or len(value) != 2:
            raise self.error(key, f"expected an array of two numbers, got {_kind(value)}", allowed)
        items = Table(self.file, self.field(key), {f"[{i}]": v for i, v in enumerate(value)})
        first, second = (items.number(f"[{i}]", lo=lo, hi=hi, unit=unit, positive=positive) for i in range(2))
        return first, second

    def table(self, key: str, *, required: bool = False) -> Table:
        """A sub-table (an empty one when absent and not ``required``)."""
        value, given = self._get(key, REQUIRED if required else {}, "a table")
        if given and not isinstance(value, dict):
            raise self.error(key, f"expected a table, got {_kind(value)}", "a table")
        return Table(self.file, self.field(key), value)

    def tables(self, key: str, *, required: bool = False) -> list[Table]:
        """An array of tables (``[[key]]`` or ``key = [{...}, ...]``), each with its indexed path."""
        allowed = "an array of tables (at least one)" if required else "an array of tables"
        value, given = self._get(key, REQUIRED if required else [], allowed)
        if given and (not isinstance(value, list) or not all(isinstance(v, dict) for v in value)):
            raise self.error(key, f"expected an array of tables, got {_kind(value)}", allowed)
        if required and not value:
            raise self.error(key, "is empty", allowed)
        return [Table(self.file, f"{self.field(key)}[{i}]", v) for i, v in enumerate(value)]

    def close(self) -> None:
        """Reject keys that no read asked for (typos), suggesting the nearest known key.

        Raises:
            ScenarioError: an unknown key, naming it and the keys this table allows.
        """
        for key in sorted(set(self.data) - self._known):
            near = difflib.get_close_matches(key, sorted(self._known), n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise self.error(key, f"unknown key{hint}", ", ".join(sorted(self._known)) or "no keys")

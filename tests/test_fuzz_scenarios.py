"""Scenario files mutated field by field (the loader half of the session-9 fuzz driver, docs/DESIGN_NOTES.md
"Inputs fuzzed (session 9)"): every field of every shipped scenario gets each of ~20 bad or odd values in
turn (wrong types, NaN, inf, zero, negative, huge, deleted, seeded random scalings, unknown keys); the loader
must either load the file or raise a LolaSimError naming the file and a field, never anything else."""

from __future__ import annotations

import copy
import json
import math
import random
import tomllib

import pytest

from lola_sim.world.scenario import SCENARIO_DIR, load_scenario
from planners.errors import LolaSimError

SEED = 20261225
DELETE = object()


def _toml(value) -> str:
    """``value`` as TOML (inline tables and arrays, so that a whole file is one ``key = value`` a line)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{ " + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + " }"


def _fields(node, path=()):
    """(path, value) of every table, array and value below the top."""
    if path:
        yield path, node
    children = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in children:
        yield from _fields(child, (*path, key))


def _mutations(value, rng: random.Random):
    out = ["text", True, [1, 2], {"a": 1}, DELETE]
    if isinstance(value, int | float) and not isinstance(value, bool):
        out += [math.nan, math.inf, -math.inf, 0, 0.0, -value if value else -1.0, 1e9, 1e300, 1e-300, 2**62,
                value * rng.uniform(-3, 3), value + rng.uniform(-0.5, 0.5)]  # fmt: skip
    elif isinstance(value, str):
        out += ["", "   ", "ünïcødé ☃", "x" * 5000, "a\nb"]
    elif isinstance(value, list):
        out += [[], value[:1], value * 3]
    elif isinstance(value, dict):
        out += [{}, {**value, "bogus_key": 1}]
    return out


def _cases():
    rng = random.Random(SEED)
    for file in sorted(SCENARIO_DIR.glob("**/*.toml")):
        base = tomllib.loads(file.read_text(encoding="utf-8"))
        for path, value in list(_fields(base)):
            for mutation in _mutations(value, rng):
                data = copy.deepcopy(base)
                parent = data
                for key in path[:-1]:
                    parent = parent[key]
                if mutation is DELETE:
                    del parent[path[-1]]
                else:
                    parent[path[-1]] = mutation
                text = "".join(f"{json.dumps(k)} = {_toml(v)}\n" for k, v in data.items())
                yield f"{file.stem}:{'.'.join(map(str, path))}={mutation!r:.20}", text


@pytest.mark.slow
def test_every_mutated_field_loads_or_is_refused_naming_the_file_and_a_field(tmp_path):
    """About 5500 files, 25 s CPU: the typed reads, ranges and foothold checks stop every bad value."""
    path = tmp_path / "mutated.toml"
    loaded = refused = 0
    for name, text in _cases():
        path.write_text(text, encoding="utf-8")
        try:
            load_scenario(path)
            loaded += 1
        except LolaSimError as exc:
            assert str(path) in str(exc) and "field '" in str(exc), f"{name}: {exc}"
            refused += 1
        except Exception as exc:  # the point: nothing but a LolaSimError comes out
            pytest.fail(f"{name}: {type(exc).__name__}: {exc}")
    assert refused > 4000 and loaded > 300, (loaded, refused)  # the mutations reach the checks, not only TOML

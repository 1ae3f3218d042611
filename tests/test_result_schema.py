"""schemas/result.schema.json describes the result JSON: real results validate, broken ones do not, and the
schema names every RunResult field with its unit and says which numbers are timings."""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path

import jsonschema
import pytest

from lola_sim.result import SCHEMA, TIMING_EXTRA, TIMING_FIELDS, RunResult
from lola_sim.studies.sweep import error_result, walk_point

ROOT = Path(__file__).resolve().parents[1]
SCHEMA_FILE = ROOT / "schemas" / "result.schema.json"
BENCH_RUNS = sorted((ROOT / "docs" / "bench" / "runs").glob("*__*.json"))


@pytest.fixture(scope="module")
def validator() -> jsonschema.protocols.Validator:
    schema = json.loads(SCHEMA_FILE.read_text())
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)  # the file is a valid JSON Schema itself
    return cls(schema)


def test_the_schema_is_the_one_the_results_name(validator):
    assert validator.schema["$id"] == SCHEMA == validator.schema["properties"]["schema"]["const"]


def test_the_schema_lists_exactly_the_result_fields():
    """Every field; those without a default (and extra, versions) required: a field added later with a
    default (wall_clock_bounded) is optional, so older result files still validate."""
    schema = json.loads(SCHEMA_FILE.read_text())
    fields = {"schema"} | {f.name for f in dataclasses.fields(RunResult)}
    no_default = {f.name for f in dataclasses.fields(RunResult) if f.default is dataclasses.MISSING}
    assert set(schema["properties"]) == fields and schema["additionalProperties"] is False
    assert {"schema"} | no_default <= set(schema["required"]) <= fields


def _numbers(node: dict, path: str = ""):
    """(path, subschema) of every number in the schema."""
    types = node.get("type", [])
    if "number" in (types if isinstance(types, list) else [types]):
        yield path, node
    for key in ("properties",):
        for name, sub in node.get(key, {}).items():
            yield from _numbers(sub, f"{path}.{name}")
    for key in ("items", "additionalProperties"):
        if isinstance(node.get(key), dict):
            yield from _numbers(node[key], f"{path}[{key}]")


def test_every_number_has_a_unit_and_the_timings_are_marked():
    schema = json.loads(SCHEMA_FILE.read_text())
    numbers = dict(_numbers(schema))
    assert len(numbers) > 30
    assert not [p for p, s in numbers.items() if "x-unit" not in s]
    timings = {p for p, s in numbers.items() if s.get("x-timing")}
    marked = (".wall_time", ".real_time_factor", ".planning_time.median", ".controller_tick_time.max",
              ".extra.recording_close_time", ".extra.torso_height_cycles[items].optimize_time")  # fmt: skip
    for path in marked:
        assert path in timings, path
    for path in (".sim_time", ".joint_velocity_cost", ".final_position_error", ".fall_time"):
        assert path not in timings, path
    top = {name for name, sub in schema["properties"].items() if sub.get("x-timing")}
    assert top == set(TIMING_FIELDS)  # the fields without_timings drops (lola_sim.result)
    extra = schema["properties"]["extra"]["properties"]
    assert {k for k in TIMING_EXTRA if k != "bench"} == {k for k, v in extra.items() if v.get("x-timing")}
    assert numbers[".joint_limit_margin[additionalProperties]"]["x-unit"] == "rad"
    assert numbers[".com_tracking_error.rms"]["x-unit"] == "m"


def test_the_committed_bench_results_validate(validator):
    assert len(BENCH_RUNS) >= 36, "docs/bench/runs holds the bench's result files"
    for path in BENCH_RUNS:
        errors = [e.message for e in validator.iter_errors(json.loads(path.read_text()))]
        assert not errors, (path.name, errors[:3])


def test_an_error_row_validates(validator, tmp_path):
    row = error_result(walk_point("flat_walk", "on"), "Traceback ...")
    row.to_json(tmp_path / "e.json")
    validator.validate(json.loads((tmp_path / "e.json").read_text()))


@pytest.mark.parametrize(
    ("change", "complaint"),
    [
        (lambda d: d.pop("sim_time"), "'sim_time' is a required property"),
        (lambda d: d.update(outcome="tripped"), "'tripped' is not one of"),
        (lambda d: d.update(wall_time="fast"), "'fast' is not of type 'number', 'null'"),
        (lambda d: d["planning_time"].update(mean=0.1), "Additional properties are not allowed"),
        (lambda d: d.update(final_position=[1.0, 2.0, 3.0]), "is too long"),
        (lambda d: d.update(schema="lola-sim/result/2"), "'lola-sim/result/1' was expected"),
        (lambda d: d["config"].update(n_steps=0), "0 is less than the minimum of 1"),
    ],
    ids=["missing field", "unknown outcome", "text for a time", "unknown stat", "3-D point", "other schema",
         "zero horizon"],
)  # fmt: skip
def test_a_broken_result_does_not_validate(validator, change, complaint):
    data = copy.deepcopy(json.loads(BENCH_RUNS[0].read_text()))
    change(data)
    messages = [e.message for e in validator.iter_errors(data)]
    assert any(complaint in m for m in messages), messages


@pytest.mark.slow
def test_a_fresh_recorded_run_validates(validator, tmp_path):
    from lola_sim.cli import commands as cli

    json_path = tmp_path / "r.json"
    status = cli.main(["run", "platform_12_5", "--steps", "3", "--json", str(json_path), "--record",
                       str(tmp_path / "r.rrd"), "--sensor-noise", "moderate"])  # fmt: skip
    assert status in (0, 1)
    validator.validate(json.loads(json_path.read_text()))

"""RunResult: JSON round trip (NaN/inf safe), schema and field checks, the Markdown summary."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lola_sim.result import OUTCOMES, SCHEMA, Outcome, RunResult, package_versions, to_jsonable
from planners.errors import ConfigError, ReadError


def make_result(**overrides) -> RunResult:
    fields = dict(
        scenario="flat_walk",
        method="on",
        outcome="fell",
        message="torso below 0.5 m",
        fall_time=3.25,
        sim_time=3.25,
        wall_time=0.5,
        real_time_factor=6.5,
        planning_time={"median": 0.012, "max": 0.031, "cycles": [0.01, 0.012, 0.031]},
        torso_optimization_time={"median": 0.004, "max": 0.009, "cycles": [0.003, 0.004, 0.009]},
        controller_tick_time={"median": 4e-5, "max": 2e-4},
        joint_limit_margin={"left_knee": np.float64(0.2), "right_ankle_pitch": -0.01, "head_pan": math.inf},
        time_at_limit={"left_knee": 0.0, "right_ankle_pitch": 0.12},
        joint_velocity_cost=np.float32(12.5),
        com_tracking_error={"rms": 0.004, "max": math.nan},
        zmp_tracking_error={"rms": 0.01, "max": 0.03},
        final_position=np.array([1.2, 0.01]),
        planned_final_position=[3.15, 0.0],
        final_position_error=math.nan,
        config={"scenario": {"name": "flat_walk", "path": "scenarios/flat_walk.toml"}, "n_steps": 2},
        extra={"z_min": np.array([0.9, math.nan, -math.inf])},
    )
    fields.update(overrides)
    return RunResult(**fields)


def test_json_writes_null_for_nan_and_inf_and_is_strict_json(tmp_path):
    path = tmp_path / "out" / "result.json"
    make_result().to_json(path)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert data["schema"] == SCHEMA
    assert data["final_position_error"] is None
    assert data["joint_limit_margin"]["head_pan"] is None
    assert data["com_tracking_error"]["max"] is None
    assert data["extra"]["z_min"] == [0.9, None, None]
    assert data["final_position"] == [1.2, 0.01]
    assert not (tmp_path / "out" / "result.json.tmp").exists()


def test_json_round_trip_keeps_every_field(tmp_path):
    path = tmp_path / "r.json"
    original = make_result()
    original.to_json(path)
    back = RunResult.from_json(path)
    assert back.scenario == "flat_walk" and back.outcome == "fell" and back.fall_time == 3.25
    assert math.isnan(back.final_position_error)
    assert back.joint_velocity_cost == pytest.approx(12.5)
    assert back.planning_time == original.planning_time
    assert back.versions == original.versions
    back.to_json(tmp_path / "again.json")
    assert json.loads((tmp_path / "again.json").read_text()) == json.loads(path.read_text())


def test_versions_and_configuration_are_in_the_file(tmp_path):
    path = tmp_path / "r.json"
    make_result().to_json(path)
    data = json.loads(path.read_text())
    assert data["versions"]["numpy"] == np.__version__
    assert data["versions"]["mujoco"] and data["versions"]["rerun-sdk"].startswith("0.41")
    assert data["versions"]["python"] == package_versions()["python"]
    assert data["config"]["scenario"]["path"] == "scenarios/flat_walk.toml"


def test_fall_time_none_survives_the_round_trip(tmp_path):
    path = tmp_path / "r.json"
    make_result(outcome="completed", fall_time=None).to_json(path)
    assert RunResult.from_json(path).fall_time is None


def test_unknown_outcome_is_rejected():
    with pytest.raises(
        ConfigError, match="RunResult: 'outcome': got 'stumbled' \\(allowed: completed, fell, "
    ):
        make_result(outcome="stumbled")


def test_the_outcome_is_an_outcome_whose_value_is_the_files_string(tmp_path):
    result = make_result(outcome="plan_failed")
    assert result.outcome is Outcome.PLAN_FAILED and result.outcome == "plan_failed"
    assert f"{result.outcome}" == "plan_failed" and not result.completed
    result.to_json(tmp_path / "r.json")
    assert json.loads((tmp_path / "r.json").read_text())["outcome"] == "plan_failed"
    assert RunResult.from_json(tmp_path / "r.json").outcome is Outcome.PLAN_FAILED
    assert make_result(outcome=Outcome.COMPLETED).completed
    assert OUTCOMES == ("completed", "fell", "plan_failed", "interrupted", "error")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("schema"), "schema"),
        (lambda d: d.pop("sim_time"), "missing: \\['sim_time'\\]"),
        (lambda d: d.update(colour=1), "unknown: \\['colour'\\]"),
    ],
)
def test_from_json_rejects_files_that_are_not_results(tmp_path, edit, message):
    path = tmp_path / "r.json"
    make_result().to_json(path)
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    with pytest.raises(ReadError, match=message):
        RunResult.from_json(path)


def test_from_json_rejects_broken_json(tmp_path):
    path = tmp_path / "r.json"
    path.write_text("{ not json")
    with pytest.raises(ReadError, match="not a readable result file"):
        RunResult.from_json(path)


def test_summary_is_a_markdown_table_with_the_headline_numbers():
    text = make_result().summary()
    lines = text.splitlines()
    assert lines[0] == "| quantity | value |" and lines[1] == "| --- | --- |"
    assert all(line.startswith("| ") and line.endswith(" |") and line.count(" | ") == 1 for line in lines[2:])
    assert "| outcome | fell at t = 3.250 s |" in lines
    assert "| planning cycle median / max | 12.00 ms / 31.00 ms |" in lines
    assert "| smallest joint-limit margin, legs | -0.6 deg (right_ankle_pitch) |" in lines
    assert "| smallest joint-limit margin, all joints | -0.6 deg (right_ankle_pitch) |" in lines
    assert "| CoM tracking error rms / max | n/a |" in lines
    assert "| final position error | n/a |" in lines
    assert "| real-time factor | 6.5 x |" in lines


def test_to_jsonable_converts_numpy_and_nested_containers():
    out = to_jsonable({"a": (np.int64(3), np.array([[1.0, np.inf]])), 2: {"b": np.bool_(True)}})
    assert out == {"a": [3, [[1.0, None]]], "2": {"b": True}}
    json.dumps(out, allow_nan=False)


def test_summary_gives_the_legs_smallest_margin_apart_from_an_arm_nearer_its_limit():
    result = make_result()
    result.joint_limit_margin["left_shoulder_roll"] = -0.02
    lines = result.summary().splitlines()
    assert "| smallest joint-limit margin, legs | -0.6 deg (right_ankle_pitch) |" in lines
    assert "| smallest joint-limit margin, all joints | -1.1 deg (left_shoulder_roll) |" in lines


def test_package_versions_are_the_installed_distributions():
    """The versions read off the dist-info files are importlib.metadata's, for every package a result
    names; an unknown distribution has none."""
    from importlib import metadata

    from lola_sim.versions import PACKAGES, distribution_version

    versions = package_versions()
    for name in PACKAGES:
        try:
            expected = metadata.version(name)
        except metadata.PackageNotFoundError:
            expected = None
        assert versions[name] == expected, name
    assert distribution_version("no-such-distribution-lola-sim") is None


def test_fall_signs_read_back_malformed_are_na_not_a_traceback():
    from lola_sim.result import fall_text

    assert fall_text({"com_off_plan": {"t": "soon"}}) == "n/a"  # a number expected
    assert fall_text({"com_off_plan": {"t": 1.0}}) == "n/a"  # no step
    assert fall_text({"joints_at_limit": [3]}) == "n/a"
    where = {"step": 1, "steps": 5, "kind": "level", "phase": "double support"}
    assert fall_text({"com_off_plan": None, "at_fall": where}) == (
        "the CoM on its plan until the fall; fell in step 1 of 5 (level, double support)"
    )

"""run(): a short closed-loop walk, its result and recording; the outcomes fell, plan_failed, interrupted."""

from __future__ import annotations

import dataclasses
import gc
import json
import math
import threading
from pathlib import Path

import jsonschema
import mujoco
import numpy as np
import pytest

import lola_sim.simulation.runner as runner_module
from lola_sim.control.compiled.loop import CompiledClosedLoop
from lola_sim.control.python_tick import ClosedLoop, FallDetection, stand_at
from lola_sim.result import RunResult, without_timings
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.world.scenario import load_scenario
from lola_sim.world.scene import build_scene
from planners.errors import ConfigError, PlanningError, UnknownMethod
from planners.generator import PatternGenerator
from planners.pattern import StepCommand

FINAL_POSITION_TOLERANCE = 0.05
"""Distance [m] of the feet midpoint at the end from the planned one."""


@pytest.fixture(scope="module")
def flat_walk():
    return load_scenario("flat_walk")


@pytest.fixture(scope="module")
def short_walk(flat_walk, tmp_path_factory):
    """flat_walk's first three steps, walked in closed loop with a recording."""
    path = tmp_path_factory.mktemp("run") / "short.rrd"
    return run(RunConfig(flat_walk, max_steps=3, record_path=path)), path


def test_three_steps_of_flat_walk_are_walked_to_the_planned_end(short_walk):
    result, _ = short_walk
    assert result.outcome == "completed", result.message
    assert result.fall_time is None
    assert result.planned_final_position == pytest.approx([0.75, 0.0], abs=1e-9)
    assert result.final_position_error < FINAL_POSITION_TOLERANCE
    assert result.sim_time > 4.0


def test_result_holds_the_timings_margins_and_errors(short_walk, robot):
    result, _ = short_walk
    # first pattern plus one cycle per executed step (three steps and the closing one)
    assert len(result.planning_time["cycles"]) >= 4
    assert 0.0 < result.planning_time["median"] <= result.planning_time["max"]
    assert 0.0 < result.controller_tick_time["median"] <= result.controller_tick_time["max"]
    assert result.real_time_factor > 0.0
    assert set(result.joint_limit_margin) == set(robot.joint_names)
    assert all(m > 0.0 for m in result.joint_limit_margin.values())  # no joint beyond a hardware limit
    assert result.joint_velocity_cost > 0.0
    assert 0.0 < result.com_tracking_error["rms"] <= result.com_tracking_error["max"] < 0.05
    assert result.extra["ticks"] == round(result.sim_time * 1000)
    sections = result.extra["tick_sections"]
    assert result.config["tick"] == "compiled"  # the default
    assert set(sections) == set(CompiledClosedLoop.SECTIONS)
    assert all(0.0 < s["median"] <= s["p99"] <= s["max"] for s in sections.values())
    assert result.config["max_steps"] == 3


def test_result_survives_a_json_round_trip(short_walk, tmp_path):
    result, _ = short_walk
    result.to_json(tmp_path / "result.json")
    again = RunResult.from_json(tmp_path / "result.json")
    assert again.outcome == result.outcome
    assert again.final_position_error == pytest.approx(result.final_position_error)


def test_the_recording_is_written(short_walk):
    _, path = short_walk
    assert path.is_file() and path.stat().st_size > 10_000


def test_a_fall_is_an_outcome_with_its_reason(flat_walk):
    # An upper body that must stay 1.2 m up (it stands at 1.03 m) counts as fallen at once.
    result = run(RunConfig(flat_walk, max_steps=1, fall=FallDetection(min_upper_body_height=1.2)))
    assert result.outcome == "fell"
    assert "upper body" in result.message and "1.2 m" in result.message
    assert result.fall_time == pytest.approx(0.001)
    # What went wrong first: nothing yet, at the first step's double support.
    fall = result.extra["fall"]
    assert fall["com_off_plan"] is None and fall["joints_at_limit"] == []
    assert fall["at_fall"]["step"] == 0 and fall["at_fall"]["phase"] == "double support"
    assert (
        "| first signs of the fall | the CoM on its plan until the fall; fell in step 0 of"
        in result.summary()
    )


def test_a_walk_that_completes_has_no_fall_signs(short_walk):
    result, _ = short_walk
    assert "fall" not in result.extra and "first signs" not in result.summary()


@pytest.mark.slow
def test_the_fall_signs_of_a_real_fall_say_when_the_com_left_its_plan_and_in_which_step(tmp_path):
    """``constant`` falls on platform_12_5 (bench: at 7.92 s): the CoM leaves its plan before the fall, in a
    step of the walk, and the leg joints at a limit are listed in time order."""
    result = run(RunConfig(load_scenario("platform_12_5"), "constant"))
    assert result.outcome == "fell"
    fall = result.extra["fall"]
    off = fall["com_off_plan"]
    assert off is not None and 0.0 < off["t"] < result.fall_time
    assert off["error"] > fall["com_off_plan_threshold"] and off["error_at_fall"] > off["error"]
    assert 0 <= off["step"] <= fall["at_fall"]["step"] < fall["at_fall"]["steps"]
    times = [sign["t"] for sign in fall["joints_at_limit"]]
    assert times == sorted(times) and all(t <= result.fall_time for t in times)
    result.to_json(tmp_path / "result.json")  # the file validates (tests/test_result_schema.py's schema)
    schema = json.loads((Path(__file__).resolve().parents[1] / "schemas" / "result.schema.json").read_text())
    jsonschema.validate(json.loads((tmp_path / "result.json").read_text()), schema)
    assert RunResult.from_json(tmp_path / "result.json").extra["fall"]["at_fall"] == fall["at_fall"]


def test_a_robot_geom_on_the_floor_is_a_fall(robot):
    scene = build_scene()
    loop = ClosedLoop(scene, robot)
    qpos, _ = stand_at(scene.model, robot, (0.0, 0.0, 0.0), 0.0)
    qpos[2] = 0.2  # the upper body's collision box in the floor
    loop.data.qpos[:] = qpos
    mujoco.mj_forward(scene.model, loop.data)
    assert "touched the ground" in loop.fallen()


def test_an_unplannable_step_is_plan_failed(flat_walk):
    scenario = dataclasses.replace(flat_walk, steps=(StepCommand(length=1.5),))
    result = run(RunConfig(scenario))
    assert result.outcome == "plan_failed"
    assert "first planning cycle" in result.message
    assert result.sim_time == 0.0


LOOP_CLASSES = {"compiled": CompiledClosedLoop, "python": ClosedLoop}


@pytest.mark.parametrize("tick", ["compiled", "python"])
def test_ctrl_c_is_interrupted_and_still_records(flat_walk, tmp_path, monkeypatch, tick):
    ticks = {"n": 0}
    loop_class = LOOP_CLASSES[tick]
    original = loop_class.advance

    def advance_then_interrupt(self, n, log):
        left = 299 - ticks["n"]
        if left <= 0:
            raise KeyboardInterrupt
        ran, why = original(self, min(n, left), log)
        ticks["n"] += ran
        return ran, why

    monkeypatch.setattr(loop_class, "advance", advance_then_interrupt)
    path = tmp_path / "interrupted.rrd"
    result = run(RunConfig(flat_walk, max_steps=1, record_path=path, tick=tick))
    assert result.outcome == "interrupted"
    assert result.sim_time == pytest.approx(0.299)
    assert result.extra["ticks"] == 299
    assert path.is_file() and path.stat().st_size > 1000


def test_max_sim_time_stops_the_run(flat_walk):
    result = run(RunConfig(flat_walk, max_sim_time=0.25))
    assert result.outcome == "completed"
    assert result.sim_time == pytest.approx(0.25)
    assert math.isfinite(result.final_position_error)


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [("n_steps", 0, ConfigError), ("max_steps", 0, ConfigError), ("max_sim_time", -1.0, ConfigError),
     ("torso_height", "tallest", UnknownMethod), ("tick", "cython", ConfigError)],
)  # fmt: skip
def test_bad_configuration_raises(flat_walk, field, value, error):
    with pytest.raises(error):
        RunConfig(flat_walk, **{field: value})


def test_the_start_pose_is_the_stand_keyframe_at_the_scenario_start(robot, scene_model):
    qpos, feet = stand_at(scene_model, robot, (1.0, -2.0, 0.5), 0.1)
    mid = 0.5 * (feet["left"].position + feet["right"].position)
    np.testing.assert_allclose(mid, [1.0, -2.0, 0.1], atol=1e-3)
    assert feet["left"].yaw == feet["right"].yaw == 0.5
    key = scene_model.key("stand").qpos
    np.testing.assert_allclose(qpos[7:], key[7:])


@pytest.mark.parametrize("tick", ["compiled", "python"])
def test_an_unexpected_exception_mid_walk_is_the_outcome_error_with_result_and_recording(
    flat_walk, tmp_path, monkeypatch, tick
):
    loop_class = LOOP_CLASSES[tick]
    original = loop_class.advance
    calls = []

    def failing_advance(self, n, log):
        calls.append(None)
        if len(calls) == 20:
            raise ValueError("non-finite task error (injected)")
        return original(self, min(n, 50), log)  # at most 50 ticks a call: the 20th call comes mid-walk

    monkeypatch.setattr(loop_class, "advance", failing_advance)
    path = tmp_path / "run.rrd"
    result = run(RunConfig(scenario=flat_walk, max_steps=1, record_path=path, tick=tick))
    assert result.outcome == "error"
    assert "ValueError" in result.message and "injected" in result.message
    assert "failing_advance" in result.extra["traceback"]
    assert path.stat().st_size > 0


def test_every_planned_series_of_a_recorded_tick_comes_from_the_sample_the_controller_tracked(
    flat_walk, tmp_path, monkeypatch
):
    """The controller of the tick logged at ``data.time`` = t tracked the sample of its state time t - dt
    (sensors lag one tick, module sensors); the planned torso height is read from that sample too."""
    from lola_sim.control.controller import WalkingController
    from lola_sim.recording.recorder import Recorder

    events = []
    set_reference, log_tick = WalkingController.set_reference, Recorder.log_tick

    def spy_reference(self, reference):
        events.append(("reference", reference))
        set_reference(self, reference)

    def spy_tick(self, t, **values):
        events.append(("tick", t, values))
        log_tick(self, t, **values)

    monkeypatch.setattr(WalkingController, "set_reference", spy_reference)
    monkeypatch.setattr(Recorder, "log_tick", spy_tick)
    # 'off' (no torso-height optimization) lets the planned torso height vary from sample to sample.
    # the Python loop calls log_tick per sample; the compiled loop's bulk path is compared with it in
    # tests/test_compiled_loop.py
    run(
        RunConfig(
            flat_walk, torso_height="off", max_sim_time=1.5, record_path=tmp_path / "r.rrd", tick="python"
        )
    )
    ref, checked, varying = None, 0, 0
    for event in events:
        if event[0] == "reference":
            ref = event[1]
            continue
        _, t, values = event
        k = ref.index(t - ref.dt)
        np.testing.assert_array_equal(values["com_planned"], ref.com[k])
        assert values["torso_height_planned"] == ref.torso_point[k][2]
        checked += 1
        varying += ref.torso_point[ref.index(t)][2] != ref.torso_point[k][2]
    assert checked > 100
    assert varying > 10  # the sample one tick later gives another height: the check can fail


def test_a_run_leaves_the_objects_a_caller_froze_frozen(flat_walk):
    sentinel = [["frozen by the caller"]]  # gc.get_objects() lists tracked objects outside the frozen set
    gc.freeze()
    try:
        assert gc.get_freeze_count() > 0
        assert not any(o is sentinel for o in gc.get_objects())
        result = run(RunConfig(flat_walk, max_sim_time=0.01))
        assert result.outcome == "completed", result.message
        assert gc.get_freeze_count() > 0  # the old code's gc.unfreeze() emptied it
        assert not any(o is sentinel for o in gc.get_objects())
    finally:
        gc.unfreeze()
    assert any(o is sentinel for o in gc.get_objects())


def test_torso_options_given_as_text_are_kept_as_the_values_the_method_parsed(flat_walk):
    config = RunConfig(flat_walk, "off", torso_options={"w_floor": "1e4", "max_candidates": "3"})
    assert dict(config.torso_options) == {"w_floor": 1e4, "max_candidates": 3}
    assert config.resolved()["torso_options"] == {"w_floor": 1e4, "max_candidates": 3}


def _in_line(monkeypatch) -> None:
    """Plan every cycle in the loop's thread when it is due (what runs did before the planning thread)."""
    monkeypatch.setattr(runner_module._Run, "_ahead", lambda self, planning, pattern: None)


def test_cycles_planned_alongside_the_walk_give_the_run_planned_in_line(flat_walk, monkeypatch):
    threads = []
    original = PatternGenerator.next_pattern

    def next_pattern(self, previous):
        threads.append(threading.current_thread().name)
        return original(self, previous)

    monkeypatch.setattr(PatternGenerator, "next_pattern", next_pattern)
    alongside = run(RunConfig(flat_walk, max_steps=4))
    assert threads and all(name.startswith("lola-sim-planning") for name in threads)
    threads.clear()
    _in_line(monkeypatch)
    in_line = run(RunConfig(flat_walk, max_steps=4))
    assert threads and all(name == threading.main_thread().name for name in threads)
    assert alongside.outcome == in_line.outcome == "completed"
    assert without_timings(alongside.to_dict()) == without_timings(in_line.to_dict())


def test_a_cycle_planned_ahead_that_fails_ends_the_run_when_it_was_due(flat_walk, monkeypatch):
    original = PatternGenerator.next_pattern

    def failing_third(self, previous):  # a planning error in the third cycle (walking parameters pass)
        if previous.t_start > 1.0 and not hasattr(self, "_failed"):
            self._failed = True
            raise PlanningError("injected planning error")
        return original(self, previous)

    monkeypatch.setattr(PatternGenerator, "next_pattern", failing_third)
    alongside = run(RunConfig(flat_walk, max_steps=5))
    _in_line(monkeypatch)
    in_line = run(RunConfig(flat_walk, max_steps=5))
    assert alongside.outcome == in_line.outcome == "plan_failed"
    assert alongside.message.startswith("planning cycle at t=") and "injected" in alongside.message
    assert alongside.message == in_line.message
    assert alongside.sim_time == in_line.sim_time > 1.0


def test_the_reference_sampled_to_the_next_cycle_gives_the_run_sampled_to_the_window_end(
    flat_walk, monkeypatch
):
    """A pattern is sampled for the ticks only to REFERENCE_MARGIN ticks past its t_replan (the last one to
    its end): no tick reads beyond, so the run equals the one with every pattern sampled to its end."""
    lengths = []
    original = runner_module.sample_pattern

    def sample_pattern(pattern, t_from, dt=0.001, t_to=None, **kwargs):
        samples = original(pattern, t_from, dt, t_to, **kwargs)
        lengths.append((pattern.t_replan, samples.t_last, pattern.t_end))
        return samples

    monkeypatch.setattr(runner_module, "sample_pattern", sample_pattern)
    short = run(RunConfig(flat_walk, max_steps=4))
    *cycles, (last_replan, last_sample, last_end) = lengths
    margin = runner_module.REFERENCE_MARGIN * 1e-3
    assert cycles and all(
        abs(t_last - min(t_end, t_replan + margin)) < 1e-9 for t_replan, t_last, t_end in cycles
    )
    assert any(t_last < t_end - 0.1 for _, t_last, t_end in cycles)  # the window's later step is left out
    assert last_replan == float("inf") and abs(last_sample - last_end) < 1e-3
    monkeypatch.setattr(runner_module, "REFERENCE_MARGIN", 10**6)  # every pattern to its end, as before
    whole = run(RunConfig(flat_walk, max_steps=4))
    assert short.outcome == whole.outcome == "completed"
    assert without_timings(short.to_dict()) == without_timings(whole.to_dict())

"""Closed-loop walking in MuJoCo: the shipped scenarios are walked without falling to the planned end."""

from __future__ import annotations

import numpy as np
import pytest

from lola_sim.control.python_tick import ClosedLoop, stand_at
from lola_sim.control.reference import sample_pattern
from lola_sim.control.sensors import SensorNoise
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.world.disturbance import push
from lola_sim.world.scenario import load_scenario
from lola_sim.world.scene import build_scene
from planners.generator import PatternGenerator, PlannerConfig

FINAL_POSITION_TOLERANCE = 0.05
"""Distance [m] of the feet midpoint at the end from the planned one."""
ESTIMATE_TOLERANCE = 0.01
"""Largest error [m] of the estimated CoM and base height against MuJoCo while walking."""


def test_estimated_com_and_base_height_follow_ground_truth_while_walking(robot):
    scenario = load_scenario("flat_walk")
    scene = build_scene(scenario.terrain)
    loop = ClosedLoop(scene, robot)
    qpos, feet = stand_at(scene.model, robot, scenario.start, 0.0)
    generator = PatternGenerator(robot, scenario.terrain, scenario.steps[:2], feet, scenario.first_swing,
                                 PlannerConfig(torso_height="constant"))  # fmt: skip
    pattern = generator.first_pattern()
    loop.reset(qpos, feet, sample_pattern(pattern, 0.0))
    com_err = base_err = 0.0
    single_support = 0
    for _ in range(round(generator.t_final * 1000)):
        if loop.time >= pattern.t_replan - 5e-4:
            pattern = generator.next_pattern(pattern)
            loop.controller.set_reference(sample_pattern(pattern, loop.time))
        previous_com, previous_base_z = loop.ground_truth_com(), float(loop.data.qpos[2])
        loop.step()  # the sensors read after mj_step describe the state before it (1 ms delay)
        assert loop.fallen() is None
        com_err = max(com_err, float(np.linalg.norm(loop.state.com - previous_com)))
        base_err = max(base_err, abs(float(loop.state.base_position[2]) - previous_base_z))
        single_support += sum(loop.state.contact.values()) == 1
    assert single_support > 500  # two steps of single support were checked
    assert com_err < ESTIMATE_TOLERANCE
    assert base_err < ESTIMATE_TOLERANCE


def _walk(name: str, **options):
    result = run(RunConfig(load_scenario(name), **options))
    assert result.outcome == "completed", result.message
    assert result.final_position_error < FINAL_POSITION_TOLERANCE
    return result


@pytest.mark.slow
def test_flat_walk_is_walked_to_its_end():
    result = _walk("flat_walk")
    assert result.planned_final_position[0] > 3.0  # ten 0.3 m steps after a 0.15 m one
    assert len(result.planning_time["cycles"]) >= 12


@pytest.mark.slow
@pytest.mark.parametrize("name", ["turn", "side_step"])
def test_turns_and_side_steps_are_walked_to_their_end(name):
    _walk(name)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["platform_10", "platform_12_5", "step_up_7_5", "podium", "stairs", "fast_walk"]
)
def test_platforms_stairs_and_fast_walking_are_walked_with_the_optimized_torso_height(name):
    # With the constant torso height these patterns ask for stretched knees (the paper's point); the
    # optimized height ("on") keeps them reachable.
    _walk(name, torso_height="on")


@pytest.mark.slow
def test_stepping_stones_at_mixed_heights_are_walked_with_the_optimized_torso_height():
    # 5, 15 and 10 cm stones and a 20 cm post beside the path: swings over boxes higher than both footholds.
    _walk("stepping_stones", torso_height="on")


@pytest.mark.slow
def test_stepping_stones_are_walked_with_moderate_sensor_noise():
    result = _walk("stepping_stones", torso_height="on", sensor_noise=SensorNoise.moderate(seed=0))
    assert result.config["sensor_noise"]["tilt_std"] > 0.0


@pytest.mark.slow
def test_the_fast_walk_is_walked_to_its_end_with_moderate_sensor_noise():
    # The deceleration after the 0.5 m steps is the controller's hardest part (docs/DESIGN_NOTES.md).
    result = _walk("fast_walk", torso_height="on", sensor_noise=SensorNoise.moderate(seed=1))
    assert result.config["sensor_noise"]["tilt_std"] > 0.0


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["forward", "backward", "left"])
def test_the_flat_walk_survives_a_push_of_10_newton_seconds_mid_walk(direction):
    # 100 N for 0.1 s on the upper body at t = 3 s (0.17 m/s for 60 kg); 200 N falls backward and sideways
    # (docs/DESIGN_NOTES.md, examples/push_recovery.py).
    _walk("flat_walk", torso_height="on", on_tick=push(100.0, direction, at=3.0, duration=0.1))

"""Closed loop in MuJoCo on the stairs scenarios of issue 11: what the paper's method `on` walks of them.

CI-sized: the climbs stop when both feet are on the top (``max_sim_time``), the part that `on` walks with
ideal and with moderate sensor noise. Of the whole walks, up and down, `on` completes stairs_15 (toe-first
landings and the trailing heel rising before touch-down, planners/swing.py); it still falls stepping down
18 cm stairs and on the 20 cm platform (docs/DESIGN_NOTES.md, "Stairs (issue 11)", measures why).
"""

from __future__ import annotations

import numpy as np
import pytest

from lola_sim.control.sensors import SensorNoise
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.world.scenario import load_scenario, planned_steps
from planners.robot import describe_robot

LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_roll", "ankle_pitch", "toe")


def _end_of_climb(name: str) -> tuple[float, float]:
    """(end [s] of the step that reaches the highest foothold the second time, that height [m])."""
    steps = planned_steps(load_scenario(name), describe_robot())
    top = max(float(s.target.position[2]) for s in steps)
    on_top = [s for s in steps if abs(float(s.target.position[2]) - top) < 1e-9]
    return on_top[1].t_end, top


@pytest.mark.slow
@pytest.mark.parametrize("noise", [None, "moderate"])
@pytest.mark.parametrize("name", ["stairs_15", "stairs_18", "platform_20"])
def test_on_walks_the_stairs_and_the_20cm_platform_up_within_the_hardware_limits(name, noise):
    t_end, top = _end_of_climb(name)
    sensor_noise = SensorNoise.moderate(seed=1) if noise else SensorNoise()
    config = RunConfig(load_scenario(name), "on", max_sim_time=t_end, sensor_noise=sensor_noise)
    result = run(config)
    assert result.outcome == "completed", result.message
    assert result.sim_time == pytest.approx(t_end, abs=2e-3)
    legs = {k: v for k, v in result.joint_limit_margin.items() if k.split("_", 1)[1] in LEG_JOINTS}
    assert len(legs) == 14 and min(legs.values()) > 0.0, legs
    # The feet midpoint ends on the highest box: the robot went up, it did not stop short of it.
    box = max(config.scenario.terrain.boxes, key=lambda b: b.height)
    assert box.height == pytest.approx(top)
    assert result.final_position[0] > box.center_xy[0] - 0.5 * box.size_xy[0]
    assert np.isfinite(result.torso_optimization_time["max"])


@pytest.mark.slow
@pytest.mark.parametrize("noise", [None, "moderate"])
def test_on_walks_stairs_15_up_and_down_within_the_hardware_limits(noise):
    sensor_noise = SensorNoise.moderate(seed=1) if noise else SensorNoise()
    config = RunConfig(load_scenario("stairs_15"), "on", sensor_noise=sensor_noise)
    result = run(config)
    assert result.outcome == "completed", result.message
    legs = {k: v for k, v in result.joint_limit_margin.items() if k.split("_", 1)[1] in LEG_JOINTS}
    assert len(legs) == 14 and min(legs.values()) > 0.0, legs
    # Down on the ground past the staircase, where the plan ends.
    last_box = max(config.scenario.terrain.boxes, key=lambda b: b.center_xy[0] + 0.5 * b.size_xy[0])
    assert result.final_position[0] > last_box.center_xy[0] + 0.5 * last_box.size_xy[0]
    assert result.final_position_error < 0.05, result.final_position_error

"""Closed loop in MuJoCo on the stairs scenarios of issue 11: what the paper's method `on` walks of them.

The climbs stop when both feet are on the top (``max_sim_time``); the whole walks, up and down, of the
three shipped scenarios and of a staircase none was tuned on (0.28 m treads with an overhang, 0.8 s steps)
complete with ideal and with moderate sensor noise. Stepping down 18 cm and 20 cm needed the controller
IK's knee floor (the knee trap) and the 2 m/s^2 bound on z_b_ddot (the hop after a 20 cm step up):
docs/DESIGN_NOTES.md, "Stairs: the knee trap, the hop, the CoP region on the toe".
"""

from __future__ import annotations

import numpy as np
import pytest

from lola_sim.control.sensors import SensorNoise
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.studies.variations import descent_text, platform_text, staircase_text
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


#: A staircase of none of the shipped files: 3 x 12 cm over 0.28 m treads (shorter than the sole plus the
#: loader's margins: the heel reaches 2 cm over the nosing going up, the toe going down), 0.8 s steps, one
#: step per tread. Sole points 6 cm past the nosing going up, 8 cm past the riser going down.
STAIRS_12_28 = """
description = "3 x 12 cm stairs, 0.28 m treads, 0.8 s steps"
[[terrain.stairs]]
name = "stairs"
start = 1.32
n = 3
rise = 0.12
run = 0.28
top = 0.56
down = true
overhang = 0.02
[walk]
step_time = 0.8
[[walk.steps]]
length = 0.15
[[walk.steps]]
repeat = 3
length = 0.3
[[walk.steps]]
length = 0.33
[[walk.steps]]
repeat = 3
length = 0.28
[[walk.steps]]
length = 0.30
[[walk.steps]]
repeat = 2
length = 0.28
[[walk.steps]]
repeat = 2
length = 0.3
"""


def _scenario(name: str, tmp_path):
    texts = {"stairs_12_28": STAIRS_12_28, "platform_20_40": platform_text(0.20, 0.40, 0.9)}
    if name not in texts:
        return load_scenario(name)
    path = tmp_path / f"{name}.toml"
    path.write_text(texts[name])
    return load_scenario(path)


@pytest.mark.slow
@pytest.mark.parametrize("noise", [None, "moderate"])
@pytest.mark.parametrize("name", ["stairs_15", "stairs_18", "platform_20", "stairs_12_28"])
def test_on_walks_the_stairs_and_the_20cm_platform_up_and_down_within_the_hardware_limits(
    name, noise, tmp_path
):
    sensor_noise = SensorNoise.moderate(seed=1) if noise else SensorNoise()
    config = RunConfig(_scenario(name, tmp_path), "on", sensor_noise=sensor_noise)
    result = run(config)
    assert result.outcome == "completed", result.message
    legs = {k: v for k, v in result.joint_limit_margin.items() if k.split("_", 1)[1] in LEG_JOINTS}
    assert len(legs) == 14 and min(legs.values()) > 0.0, legs
    # Down on the ground past the staircase, where the plan ends.
    last_box = max(config.scenario.terrain.boxes, key=lambda b: b.center_xy[0] + 0.5 * b.size_xy[0])
    assert result.final_position[0] > last_box.center_xy[0] + 0.5 * last_box.size_xy[0]
    assert result.final_position_error < 0.05, result.final_position_error


@pytest.mark.slow
@pytest.mark.parametrize("seed", [None, 2])
def test_on_steps_down_20cm_with_0_40m_steps_within_the_ankle_limits_and_lands_softly(tmp_path, seed):
    """The platform variation whose trailing ankle went 0.4 deg past its stop (0.20 m, 0.40 m steps, 0.9 s):
    the deep-drop heel-off (planners/swing.py, ``deep_drop``) keeps it inside; the landing weight before that
    touch-down (planners/torso/on.py, ``w_z_max_landing``) lowers the torso so that the landing leg is not
    stretched: CoM error max 51 mm without it (ideal sensors), and with moderate noise (seed 2) a fall in the
    closing steps (DESIGN_NOTES, "Stairs: the landing of a 20 cm step down")."""
    noise = SensorNoise() if seed is None else SensorNoise.moderate(seed=seed)
    result = run(RunConfig(_scenario("platform_20_40", tmp_path), "on", sensor_noise=noise))
    assert result.outcome == "completed", result.message
    legs = {k: v for k, v in result.joint_limit_margin.items() if k.split("_", 1)[1] in LEG_JOINTS}
    assert len(legs) == 14 and min(legs.values()) > np.deg2rad(0.5), {
        k: np.rad2deg(v) for k, v in legs.items()
    }
    assert result.com_tracking_error["max"] < 0.03, result.com_tracking_error


#: The stairs people build (docs/DESIGN_NOTES.md, "Stairs as built"): 5 x 17.5 cm over 0.26 m treads (the
#: heel 2 cm over each nosing going up, the toe going down) at 0.8 s, and a 2.8 m storey, 16 x 17.5 cm over
#: 0.28 m treads, up onto its landing and down from it at 1.0 s.
AS_BUILT = {
    "stairs_5x175_26_800": lambda: staircase_text(0.175, 5, 0.26, 0.8),
    "storey_up_1000": lambda: staircase_text(0.175, 16, 0.28, 1.0, descend=False),
    "storey_down_1000": lambda: descent_text(0.175, 16, 0.28, 1.0),
}


@pytest.mark.slow
@pytest.mark.parametrize("noise", [None, "moderate"])
@pytest.mark.parametrize("name", sorted(AS_BUILT))
def test_on_walks_short_treads_and_a_whole_storey_within_the_hardware_limits(name, noise, tmp_path):
    path = tmp_path / f"{name}.toml"
    path.write_text(AS_BUILT[name]())
    scenario = load_scenario(path)
    sensor_noise = SensorNoise.moderate(seed=0) if noise else SensorNoise()
    result = run(RunConfig(scenario, "on", sensor_noise=sensor_noise))
    assert result.outcome == "completed", result.message
    legs = {k: v for k, v in result.joint_limit_margin.items() if k.split("_", 1)[1] in LEG_JOINTS}
    assert len(legs) == 14 and min(legs.values()) > 0.0, legs
    end = scenario.terrain.height_at(*result.final_position[:2])
    assert end == pytest.approx(2.8 if name.startswith("storey_up") else 0.0)
    assert result.final_position_error < 0.05, result.final_position_error

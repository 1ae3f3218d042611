"""Held at ``stand`` by its position servos the robot stands still, and its foot sensors weigh it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lola_sim.world.model import build_joint_table
from lola_sim.world.scene import build_scene
from planners.robot import SIDES

STAND_TIME = 5.0  # [s]
MAX_HEIGHT_CHANGE = 0.02  # [m]
FORCE_SUM_TOLERANCE = 0.02  # relative


@pytest.fixture(scope="module")
def standing(scene_model, pin_model):
    """Run the flat scene for STAND_TIME from ``stand`` with ctrl = the stand joint angles."""
    model = scene_model
    table = build_joint_table(model, pin_model)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    data.ctrl[table.mj_actuator] = model.key("stand").qpos[table.mj_qpos]
    mujoco.mj_forward(model, data)
    base = model.body("upper_body").id
    z0 = data.xpos[base, 2]
    heights = []
    for _ in range(round(STAND_TIME / model.opt.timestep)):
        mujoco.mj_step(model, data)
        heights.append(data.xpos[base, 2])
    return model, data, z0, np.array(heights)


def _mass_above_foot_sensors(model: mujoco.MjModel) -> float:
    """The force sensor at a sole site carries everything except its own body's subtree (foot + toe)."""
    below = sum(model.body_subtreemass[model.site_bodyid[model.site(f"{s}_sole").id]] for s in SIDES)
    return float(model.body_mass.sum() - below)


def test_flat_scene_built_with_dm_control_compiles_with_keyframes():
    scene = build_scene()
    assert scene.model.nkey == 2
    assert scene.model.key("stand").qpos.shape == (31,)
    assert scene.terrain_geoms == ()


def test_robot_stands_for_5_s_with_upper_body_height_within_2_cm(standing):
    _, data, z0, heights = standing
    assert heights.size == 5000
    assert data.time == pytest.approx(STAND_TIME)
    assert np.abs(heights - z0).max() < MAX_HEIGHT_CHANGE
    # Standing, not sliding or toppling slowly: at rest at the end.
    assert np.abs(data.qvel).max() < 1e-2


def test_standing_raises_no_mujoco_warning(standing):
    _, data, _, _ = standing
    counts = {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(len(data.warning))}
    assert all(n == 0 for n in counts.values()), counts


def test_foot_sensors_each_hold_a_foot_plate_and_toe_of_half_a_kilogram(scene_model):
    for side in SIDES:
        body = scene_model.site_bodyid[scene_model.site(f"{side}_sole").id]
        assert scene_model.body(body).name == f"{side}_foot"
        assert scene_model.body_subtreemass[body] == pytest.approx(0.5)


def test_vertical_foot_sensor_forces_add_up_to_the_weight_they_carry(standing):
    model, data, _, _ = standing
    g = -model.opt.gravity[2]
    weight = _mass_above_foot_sensors(model) * g
    fz = []
    for side in SIDES:
        force_site = data.sensor(f"{side}_foot_force").data
        rotation = data.site(f"{side}_sole").xmat.reshape(3, 3)
        fz.append((rotation @ force_site)[2])
    # MuJoCo's force sensor reports the force of the ankle link on the foot: downward while standing.
    assert all(f < 0.0 for f in fz)
    assert -sum(fz) == pytest.approx(weight, rel=FORCE_SUM_TOLERANCE)
    # The check as stated: the raw readings add up to the whole robot's m*g within 2 % (the 1 kg
    # hanging below the two sensors is 1.7 % of it).
    total_weight = mujoco.mj_getTotalmass(model) * g
    assert -sum(fz) == pytest.approx(total_weight, rel=FORCE_SUM_TOLERANCE)
    # Both feet carry a share (symmetric stance).
    assert min(fz) / max(fz) == pytest.approx(1.0, rel=0.2)

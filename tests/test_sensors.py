"""The sensor reader against MuJoCo's ground truth: encoders, IMU, and the sign of the foot wrenches."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lola_sim.control.sensors import SensorNoise, SensorReader
from lola_sim.world.model import build_joint_table
from planners.errors import ConfigError
from planners.robot import SIDES

GRAVITY = 9.81


@pytest.fixture(scope="module")
def joints(scene_model, pin_model):
    return build_joint_table(scene_model, pin_model)


@pytest.fixture(scope="module")
def standing(scene_model):
    """The robot after 0.5 s of standing at the ``stand`` keyframe (actuators hold the keyframe)."""
    data = mujoco.MjData(scene_model)
    mujoco.mj_resetDataKeyframe(scene_model, data, scene_model.key("stand").id)
    for _ in range(500):
        mujoco.mj_step(scene_model, data)
    mujoco.mj_forward(scene_model, data)
    return data


def _moving(scene_model, rng):
    data = mujoco.MjData(scene_model)
    mujoco.mj_resetDataKeyframe(scene_model, data, scene_model.key("stand").id)
    data.ctrl[:] += rng.normal(0.0, 0.05, scene_model.nu)
    for _ in range(50):
        mujoco.mj_step(scene_model, data)
    mujoco.mj_forward(
        scene_model, data
    )  # sensors of the current state (mj_step evaluates them before integrating)
    return data


def test_encoders_match_joint_positions_and_velocities(scene_model, joints):
    data = _moving(scene_model, np.random.default_rng(0))
    frame = SensorReader(scene_model, joints).read(data)
    assert np.abs(frame.q_dot).max() > 1e-3  # the robot really moves
    np.testing.assert_allclose(frame.q, data.qpos[joints.mj_qpos], atol=1e-12)
    np.testing.assert_allclose(frame.q_dot, data.qvel[joints.mj_dof], atol=1e-12)
    assert frame.t == pytest.approx(data.time)


def test_imu_matches_the_imu_site_orientation_and_angular_velocity(scene_model, joints):
    data = _moving(scene_model, np.random.default_rng(1))
    frame = SensorReader(scene_model, joints).read(data)
    site = data.site("imu")
    np.testing.assert_allclose(frame.imu_rotation, site.xmat.reshape(3, 3), atol=1e-9)
    velocity = np.zeros(6)  # (angular, linear) in the site's local frame
    mujoco.mj_objectVelocity(scene_model, data, mujoco.mjtObj.mjOBJ_SITE, site.id, velocity, 1)
    assert np.abs(velocity[:3]).max() > 1e-3
    np.testing.assert_allclose(frame.imu_gyro, velocity[:3], atol=1e-9)


def _contact_wrench_on_foot(model, data, side):
    """Sum of the contact forces on the foot and toe geoms [N] and their torque about the sole site [N m],
    both in the sole frame (ground truth)."""
    foot_geoms = {model.geom(f"{side}_foot_collision").id, model.geom(f"{side}_toe_collision").id}
    site = data.site(f"{side}_sole")
    rot, origin = site.xmat.reshape(3, 3), site.xpos
    force, torque, n = np.zeros(3), np.zeros(3), 0
    for i in range(data.ncon):
        contact = data.contact[i]
        if contact.geom1 not in foot_geoms and contact.geom2 not in foot_geoms:
            continue
        local = np.zeros(6)
        mujoco.mj_contactForce(model, data, i, local)
        frame = contact.frame.reshape(3, 3)  # rows: contact normal and tangents, world
        f_world = frame.T @ local[:3]
        if contact.geom1 in foot_geoms:  # the force acts on geom2; the foot is geom1 -> flip
            f_world = -f_world
        force += f_world
        torque += np.cross(contact.pos - origin, f_world)
        n += 1
    return rot.T @ force, rot.T @ torque, n


@pytest.mark.parametrize("side", SIDES)
def test_foot_wrench_is_the_ground_reaction_up_to_the_foot_weight(scene_model, joints, standing, side):
    """Statics of the foot (and toe) below the sensor: measured ground reaction = contact wrench + weight."""
    frame = SensorReader(scene_model, joints).read(standing)
    f_contact, t_contact, n = _contact_wrench_on_foot(scene_model, standing, side)
    assert n > 0
    foot = scene_model.body(f"{side}_foot").id
    mass = scene_model.body_subtreemass[foot]
    site = standing.site(f"{side}_sole")
    rot = site.xmat.reshape(3, 3)
    weight = rot.T @ np.array([0.0, 0.0, -mass * GRAVITY])
    lever = rot.T @ (standing.subtree_com[foot] - site.xpos)
    assert frame.foot_force[side][2] == pytest.approx(289.0, abs=5.0)  # ground pushes up: positive
    np.testing.assert_allclose(frame.foot_force[side], f_contact + weight, atol=0.5)
    np.testing.assert_allclose(frame.foot_torque[side], t_contact + np.cross(lever, weight), atol=0.05)


def test_noise_is_reproducible_and_off_by_default(scene_model, joints, standing):
    ideal = SensorReader(scene_model, joints).read(standing)
    noise = SensorNoise(encoder_std=1e-3, gyro_std=1e-2, gyro_bias=(0.01, 0.0, 0.0), force_std=2.0, seed=3)
    a = SensorReader(scene_model, joints, noise).read(standing)
    b = SensorReader(scene_model, joints, noise).read(standing)
    np.testing.assert_array_equal(a.q, b.q)
    assert 1e-4 < np.abs(a.q - ideal.q).max() < 1e-2
    assert np.abs(a.foot_force["left"] - ideal.foot_force["left"]).max() > 0.1
    assert a.imu_gyro[0] - ideal.imu_gyro[0] == pytest.approx(0.01, abs=0.05)
    np.testing.assert_allclose(a.imu_rotation, ideal.imu_rotation)  # no tilt noise configured


def test_negative_noise_is_rejected():
    with pytest.raises(ConfigError, match="encoder_std"):
        SensorNoise(encoder_std=-1.0)


def test_the_moderate_preset_is_noisy_in_every_channel_and_seeded():
    noise = SensorNoise.moderate(seed=4)
    assert not noise.is_ideal and noise.seed == 4
    stds = (noise.encoder_std, noise.encoder_velocity_std, noise.gyro_std, noise.accel_std, noise.tilt_std)
    assert min(*stds, noise.force_std, noise.torque_std) > 0.0


def test_every_frame_field_is_exactly_its_named_sensor_reading(scene_model, joints):
    data = _moving(scene_model, np.random.default_rng(3))
    frame = SensorReader(scene_model, joints).read(data)
    wxyz = data.sensor("imu_orientation").data
    np.testing.assert_array_equal(frame.imu_quaternion, wxyz[[1, 2, 3, 0]])  # Pinocchio order (x, y, z, w)
    np.testing.assert_array_equal(frame.imu_gyro, data.sensor("imu_gyro").data)
    np.testing.assert_array_equal(frame.imu_accel, data.sensor("imu_accel").data)
    checked = 0
    for side in SIDES:
        np.testing.assert_array_equal(frame.foot_force[side], -data.sensor(f"{side}_foot_force").data)
        np.testing.assert_array_equal(frame.foot_torque[side], -data.sensor(f"{side}_foot_torque").data)
        checked += 1
    assert checked == len(SIDES) == 2
    assert np.abs(frame.imu_gyro).max() > 0.0 and np.abs(frame.foot_force[SIDES[0]]).max() > 1.0


def test_named_levels_give_the_ideal_and_the_moderate_noise_and_reject_others():
    assert SensorNoise.named("ideal", seed=2) == SensorNoise(seed=2)
    assert SensorNoise.named("moderate", seed=2) == SensorNoise.moderate(seed=2)
    with pytest.raises(ConfigError, match="'loud'"):
        SensorNoise.named("loud")


def test_a_negative_or_fractional_seed_is_a_config_error():
    for seed in (-1, 1.5):
        with pytest.raises(ConfigError, match="'seed'"):
            SensorNoise(seed=seed)

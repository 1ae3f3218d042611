"""RobotKinematics: named frames, q <-> joint angles, forward kinematics and Jacobians (vs MuJoCo and FD)."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from lola_sim.world.model import build_joint_table
from planners.errors import ConfigError, ModelError
from planners.frames import pinocchio_q_to_mujoco, rot_x, rot_z
from planners.kinematics import RobotKinematics
from planners.robot import SIDES


@pytest.fixture(scope="module")
def kin(robot) -> RobotKinematics:
    return RobotKinematics(robot)


def _random_configuration(kin: RobotKinematics, rng: np.random.Generator, scale: float = 0.3) -> np.ndarray:
    q = pin.integrate(kin.model, kin.robot.stand_configuration, rng.normal(size=kin.nv) * scale)
    lo, hi = kin.robot.hardware_limits.lower, kin.robot.hardware_limits.upper
    return kin.with_joint_angles(q, np.clip(kin.joint_angles(q), lo, hi))


def test_joint_indices_agree_with_the_project_joint_table(kin, scene_model, pin_model):
    table = build_joint_table(scene_model, pin_model)
    for k, name in enumerate(kin.robot.joint_names):
        assert kin.joint_q_index[k] == table[name].pin_q
        assert kin.joint_v_index[k] == table[name].pin_v
    assert len(kin.joint_q_index) == len(table) == 24


def test_configuration_round_trips_base_pose_and_joint_angles_far_from_origin(kin):
    rng = np.random.default_rng(0)
    angles = rng.uniform(kin.robot.hardware_limits.lower, kin.robot.hardware_limits.upper)
    # 5 m away: the free flyer must not be clamped to Pinocchio's +-1.01 "limits" (TOOLCHAIN_NOTES).
    position, rotation = np.array([5.0, -3.0, 1.2]), rot_z(2.0) @ rot_x(0.3)
    q = kin.configuration(position, rotation, angles)
    p_back, r_back = kin.base_pose(q)
    np.testing.assert_allclose(p_back, position, atol=1e-12)
    np.testing.assert_allclose(r_back, rotation, atol=1e-12)
    np.testing.assert_array_equal(kin.joint_angles(q), angles)
    np.testing.assert_allclose(kin.upper_body_rotation(q), rotation, atol=1e-12)


def test_configuration_rejects_a_non_rotation_and_a_wrong_joint_count(kin):
    angles = np.zeros(24)
    with pytest.raises(ConfigError, match="rotation"):
        kin.configuration(np.zeros(3), 2.0 * np.eye(3), angles)
    with pytest.raises(ConfigError, match="joint_angles"):
        kin.configuration(np.zeros(3), np.eye(3), np.zeros(23))


def test_unknown_frame_raises_model_error_listing_the_sites(kin):
    with pytest.raises(ModelError, match="left_sole"):
        kin.frame_id("left_heel")


def test_site_frames_and_com_match_mujoco(kin, scene_model):
    rng = np.random.default_rng(1)
    data = mujoco.MjData(scene_model)
    sites = [*(f"{s}_{n}" for s in SIDES for n in ("sole", "toe_tip", "hip")), "torso_point"]
    for _ in range(5):
        q = _random_configuration(kin, rng)
        data.qpos[:] = pinocchio_q_to_mujoco(q)
        mujoco.mj_kinematics(scene_model, data)
        mujoco.mj_comPos(scene_model, data)
        for site in sites:
            np.testing.assert_allclose(
                kin.frame_placement(q, site).translation, data.site(site).xpos, atol=1e-12
            )
        for side in SIDES:
            np.testing.assert_allclose(
                kin.sole_pose(q, side).rotation, data.site(f"{side}_sole").xmat.reshape(3, 3), atol=1e-12
            )
        robot_root = scene_model.body("upper_body").id
        np.testing.assert_allclose(kin.com(q), data.subtree_com[robot_root], atol=1e-12)
    assert len(sites) == 7


def test_frame_jacobian_matches_finite_differences(kin):
    rng = np.random.default_rng(2)
    eps = 1e-7
    for frame in ("left_sole", "right_toe_tip", "upper_body"):
        q = _random_configuration(kin, rng)
        J = kin.frame_jacobian(q, frame)
        m0 = kin.frame_placement(q, frame)
        fd = np.empty_like(J)
        for i in range(kin.nv):
            dv = np.zeros(kin.nv)
            dv[i] = eps
            m1 = kin.frame_placement(pin.integrate(kin.model, q, dv), frame)
            fd[:3, i] = (m1.translation - m0.translation) / eps
            fd[3:, i] = pin.log3(m1.rotation @ m0.rotation.T) / eps
        np.testing.assert_allclose(J, fd, atol=1e-5)


def test_com_jacobian_matches_finite_differences(kin):
    rng = np.random.default_rng(3)
    eps = 1e-7
    q = _random_configuration(kin, rng)
    J = kin.com_jacobian(q)
    c0 = kin.com(q)
    fd = np.column_stack(
        [(kin.com(pin.integrate(kin.model, q, eps * np.eye(kin.nv)[i])) - c0) / eps for i in range(kin.nv)]
    )
    np.testing.assert_allclose(J, fd, atol=1e-6)
    assert np.abs(J).max() > 0.1


def test_stand_keyframe_puts_both_soles_flat_on_the_floor(kin):
    q = kin.robot.stand_configuration
    for side in SIDES:
        sole = kin.sole_pose(q, side)
        assert abs(sole.translation[2]) < 1e-5
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-5)  # keyframe angles have 6 digits
    assert kin.total_mass == pytest.approx(kin.robot.total_mass)

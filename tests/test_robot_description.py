"""planners.robot.describe_robot() agrees with an independent recomputation from the compiled MuJoCo model."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from planners.errors import ModelError
from planners.frames import pinocchio_q_to_mujoco
from planners.robot import FOOT_MASS_BODIES, SIDES, free_flyer_joint

TOL = 1e-9  # [m], [kg]


def _forward(model: mujoco.MjModel, key: str) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(key).id)
    mujoco.mj_forward(model, data)
    return data


@pytest.fixture(scope="module")
def at_zero(scene_model) -> mujoco.MjData:
    return _forward(scene_model, "zero")


@pytest.fixture(scope="module")
def at_stand(scene_model) -> mujoco.MjData:
    return _forward(scene_model, "stand")


def _anchor(model, data, joint: str) -> np.ndarray:
    return data.xanchor[model.joint(joint).id]


def _foot_mass_body_ids(model, side: str) -> list[int]:
    return [model.body(f"{side}_{b}").id for b in FOOT_MASS_BODIES]


@pytest.mark.parametrize("side", SIDES)
def test_leg_lengths_are_the_distances_between_joint_anchors(robot, scene_model, at_zero, side):
    hip, knee = (
        _anchor(scene_model, at_zero, f"{side}_hip_pitch"),
        _anchor(scene_model, at_zero, f"{side}_knee"),
    )
    ankle = _anchor(scene_model, at_zero, f"{side}_ankle_pitch")
    assert robot.thigh_length == pytest.approx(np.linalg.norm(knee - hip), abs=TOL)
    assert robot.shank_length == pytest.approx(np.linalg.norm(ankle - knee), abs=TOL)
    assert robot.leg_length_max == pytest.approx(0.88, abs=1e-12)
    # The ankle axes intersect; hip yaw, roll and pitch axes intersect (LOLA_SPEC.md s. 10).
    np.testing.assert_allclose(ankle, _anchor(scene_model, at_zero, f"{side}_ankle_roll"), atol=TOL)
    for joint in ("hip_yaw", "hip_roll"):
        np.testing.assert_allclose(hip, _anchor(scene_model, at_zero, f"{side}_{joint}"), atol=TOL)


@pytest.mark.parametrize("side", SIDES)
def test_foot_geometry_comes_from_anchors_sites_and_the_sole_box(robot, scene_model, at_zero, side):
    ankle = _anchor(scene_model, at_zero, f"{side}_ankle_pitch")
    sole = at_zero.site(f"{side}_sole").xpos
    toe_axis = _anchor(scene_model, at_zero, f"{side}_toe")
    toe_tip = at_zero.site(f"{side}_toe_tip").xpos
    foot = scene_model.geom(f"{side}_foot_collision")
    foot_center = at_zero.geom(f"{side}_foot_collision").xpos
    toe = at_zero.geom(f"{side}_toe_collision")
    assert robot.ankle_height == pytest.approx(ankle[2] - sole[2], abs=TOL)
    assert robot.toe_axis_x == pytest.approx(toe_axis[0] - ankle[0], abs=TOL)
    assert robot.toe_length == pytest.approx(toe_tip[0] - toe_axis[0], abs=TOL)
    assert robot.heel_length == pytest.approx(ankle[0] - (foot_center[0] - foot.size[0]), abs=TOL)
    assert robot.foot_width == pytest.approx(2.0 * foot.size[1], abs=TOL)
    # Sole plate and toe: bottoms in the sole plane, front of the plate at the toe axis, toe ends at its tip.
    assert foot_center[2] - foot.size[2] == pytest.approx(sole[2], abs=TOL)
    assert toe.xpos[2] - scene_model.geom(toe.id).size[2] == pytest.approx(sole[2], abs=TOL)
    assert foot_center[0] + foot.size[0] == pytest.approx(toe_axis[0], abs=TOL)
    assert toe.xpos[0] + scene_model.geom(toe.id).size[0] == pytest.approx(toe_tip[0], abs=TOL)
    assert toe_axis[2] == pytest.approx(sole[2], abs=TOL)


def test_masses_m_f_and_m_b_come_from_the_body_masses(robot, scene_model):
    for side in SIDES:
        ids = _foot_mass_body_ids(scene_model, side)
        assert robot.foot_mass == pytest.approx(scene_model.body_mass[ids].sum(), abs=TOL)
    assert robot.total_mass == pytest.approx(scene_model.body_mass.sum(), abs=TOL)
    assert robot.upper_body_mass == pytest.approx(robot.total_mass - 2.0 * robot.foot_mass, abs=TOL)
    assert (robot.foot_mass, robot.upper_body_mass) == pytest.approx((4.5, 51.0), abs=1e-9)


def test_torso_point_is_the_com_of_the_upper_body_mass_bodies_at_stand(robot, scene_model, at_stand):
    """r_b of the three-mass model: the CoM of every body not lumped into a foot mass, within 1 mm."""
    feet = {b for side in SIDES for b in _foot_mass_body_ids(scene_model, side)}
    bodies = [b for b in range(1, scene_model.nbody) if b not in feet]
    assert len(bodies) == scene_model.nbody - 1 - 8
    masses = scene_model.body_mass[bodies]
    assert masses.sum() == pytest.approx(robot.upper_body_mass, abs=TOL)
    com_b = masses @ at_stand.xipos[bodies] / masses.sum()
    torso_point = at_stand.site("torso_point").xpos
    assert np.linalg.norm(com_b - torso_point) < 1e-3
    # The description holds the same site, in the upper-body frame.
    base = scene_model.body("upper_body").id
    local = at_stand.xmat[base].reshape(3, 3).T @ (torso_point - at_stand.xpos[base])
    np.testing.assert_allclose(robot.torso_point_in_upper_body, local, atol=TOL)


@pytest.mark.parametrize("side", SIDES)
def test_foot_mass_point_is_the_com_of_the_foot_mass_bodies_in_the_sole_frame(
    robot, scene_model, at_stand, side
):
    ids = _foot_mass_body_ids(scene_model, side)
    masses = scene_model.body_mass[ids]
    com_f = masses @ at_stand.xipos[ids] / masses.sum()
    sole = at_stand.site(f"{side}_sole")
    in_sole = sole.xmat.reshape(3, 3).T @ (com_f - sole.xpos)
    np.testing.assert_allclose(robot.foot_mass_point, in_sole, atol=TOL)


@pytest.mark.parametrize("side", SIDES)
def test_hip_offset_is_the_hip_site_relative_to_the_torso_point(robot, scene_model, at_zero, side):
    base = scene_model.body("upper_body").id
    rotation = at_zero.xmat[base].reshape(3, 3)
    offset = rotation.T @ (at_zero.site(f"{side}_hip").xpos - at_zero.site("torso_point").xpos)
    np.testing.assert_allclose(robot.hip_offset[side], offset, atol=TOL)
    np.testing.assert_allclose(
        at_zero.site(f"{side}_hip").xpos, _anchor(scene_model, at_zero, f"{side}_hip_pitch")
    )


def test_hardware_limits_are_the_joint_ranges(robot, scene_model):
    assert len(robot.joint_names) == 24
    for i, name in enumerate(robot.joint_names):
        lo, hi = scene_model.joint(name).range
        assert robot.hardware_limits.lower[i] == pytest.approx(lo, abs=1e-12), name
        assert robot.hardware_limits.upper[i] == pytest.approx(hi, abs=1e-12), name


def test_software_limits_lie_5_deg_inside_except_2_deg_at_the_shoulder_adduction_stop(robot):
    hw, sw = robot.hardware_limits, robot.software_limits
    inner_lower = np.rad2deg(sw.lower - hw.lower)
    inner_upper = np.rad2deg(hw.upper - sw.upper)
    checked = 0
    for i, name in enumerate(robot.joint_names):
        # Adduction moves the right arm toward +y (upper stop) and the left arm toward -y (lower stop).
        lower_margin = 2.0 if name == "left_shoulder_roll" else 5.0
        upper_margin = 2.0 if name == "right_shoulder_roll" else 5.0
        assert inner_lower[i] == pytest.approx(lower_margin, abs=1e-9), name
        assert inner_upper[i] == pytest.approx(upper_margin, abs=1e-9), name
        assert sw.lower[i] < sw.upper[i], name
        checked += 1
    assert checked == 24


def test_stand_configuration_is_the_stand_keyframe(robot, scene_model):
    np.testing.assert_allclose(
        pinocchio_q_to_mujoco(robot.stand_configuration), scene_model.key("stand").qpos
    )


def _model(*joints: tuple[str, object]) -> pin.Model:
    """A chain of the given (name, Pinocchio joint model) from the universe."""
    model = pin.Model()
    parent = 0
    for name, joint in joints:
        parent = model.addJoint(parent, joint, pin.SE3.Identity(), name)
    return model


def test_free_flyer_joint_needs_exactly_one_and_only_hinges_besides():
    root, hinge = ("root", pin.JointModelFreeFlyer()), ("h", pin.JointModelRY())
    ball = ("s", pin.JointModelSpherical())
    assert free_flyer_joint(_model(root, hinge), "m.xml") == 1
    with pytest.raises(ModelError, match="needs exactly one free-flyer joint, found: none"):
        free_flyer_joint(_model(hinge), "m.xml")
    with pytest.raises(ModelError, match="joint 's' has 4 coordinates"):
        free_flyer_joint(_model(root, ball), "m.xml")


def test_the_pinocchio_model_is_a_fresh_copy_of_the_parsed_file(tmp_path):
    """load_pinocchio_model parses a file once and hands out copies: equal to a fresh parse, independent of
    each other, and parsed again when the file changes."""
    import shutil

    import pinocchio as pin

    from planners.robot import DEFAULT_MODEL_PATH, load_pinocchio_model

    first, second = load_pinocchio_model(), load_pinocchio_model()
    assert first == pin.buildModelFromMJCF(str(DEFAULT_MODEL_PATH))
    first.lowerPositionLimit[7] += 1.0
    assert (
        second.lowerPositionLimit[7]
        == load_pinocchio_model().lowerPositionLimit[7]
        != first.lowerPositionLimit[7]
    )
    copy = tmp_path / DEFAULT_MODEL_PATH.name
    shutil.copy(DEFAULT_MODEL_PATH, copy)
    assert load_pinocchio_model(copy).njoints == second.njoints
    copy.write_text(copy.read_text().replace('joint name="right_toe"', 'joint name="right_toe_renamed"'))
    assert "right_toe_renamed" in list(load_pinocchio_model(copy).names)

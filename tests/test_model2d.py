"""The 2-D sagittal model: hand computation, Pinocchio 3-D agreement, slopes, z_min / z_max bounds."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from torso_contexts import walk_context

from planners.errors import InfeasibleStep
from planners.frames import roll_pitch_yaw
from planners.robot import SIDES
from planners.torso.inputs2d import SagittalInputs, headings
from planners.torso.model2d import SAGITTAL_JOINTS, Model2D


def _const(value):
    value = np.asarray(value, dtype=float)
    return lambda t, nu=0: np.broadcast_to(
        value if nu == 0 else 0 * value, (*np.shape(t), *value.shape)
    ).copy()


def _inputs(model: Model2D, h_x, z_ankle, pitch=0.0) -> SagittalInputs:
    """Inputs (2, n) straight from h_x and ankle heights (the same for both legs unless given per leg)."""
    h_x = np.atleast_2d(np.asarray(h_x, float)) * np.ones((2, 1))
    z = np.atleast_2d(np.asarray(z_ankle, float)) * np.ones_like(h_x)
    phi = np.atleast_2d(np.asarray(pitch, float)) * np.ones_like(h_x)
    return SagittalInputs(np.arange(h_x.shape[1], dtype=float), h_x, z, phi, -phi)


def test_joint_angles_match_a_hand_computation_of_a_vertical_bent_leg(robot):
    model = Model2D(robot)
    l1 = robot.thigh_length
    knee = np.deg2rad(60.0)
    h = 2.0 * l1 * np.cos(knee / 2.0)  # isosceles triangle (l1 = l2): hip straight above the ankle
    assert robot.thigh_length == pytest.approx(robot.shank_length)
    inputs = _inputs(model, [0.0], [0.08])
    q = model.joint_angles(inputs, np.array([0.08 + h + model.hip_drop]))
    np.testing.assert_allclose(q[:, 0, 0], [-knee / 2.0, knee, -knee / 2.0], atol=1e-12)


def test_joint_angles_match_a_hand_computation_with_the_ankle_ahead_and_the_foot_pitched(robot):
    model = Model2D(robot)
    l1, l2 = robot.thigh_length, robot.shank_length
    h_x, h_z, phi = 0.2, 0.75, 0.1
    h = np.hypot(h_x, h_z)
    alpha = np.arccos((l1**2 + l2**2 - h**2) / (2 * l1 * l2))  # eq. (1A)
    gamma1 = np.arccos((h**2 + l2**2 - l1**2) / (2 * h * l2))  # eq. (1B)
    gamma2 = np.arccos((l1**2 + h**2 - l2**2) / (2 * l1 * h))  # eq. (1C)
    expected = [
        -gamma2 - np.arccos(h_z / h),  # eq. (1D), h_x > 0
        np.pi - alpha,
        (np.pi - gamma1 + np.arctan(abs(h_x / h_z))) - np.pi + phi,  # paper's q2 mapped to the MJCF ankle
    ]
    inputs = _inputs(model, [h_x], [0.1], [phi])
    q = model.joint_angles(inputs, np.array([0.1 + h_z + model.hip_drop]))
    np.testing.assert_allclose(q[:, 0, 0], expected, atol=1e-12)


def _random_sagittal_pose(pin_model, rng):
    q = pin.neutral(pin_model)
    yaw = rng.uniform(-1.0, 1.0)
    q[:3] = rng.uniform(-1.0, 1.0, 3)
    q[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(0.0, 0.0, yaw)).coeffs()
    ranges = {
        "hip_yaw": (-0.3, 0.3),
        "hip_pitch": (-0.9, 0.4),
        "knee": (0.05, 1.8),
        "ankle_pitch": (-0.7, 0.6),
    }
    ranges["toe"] = (-0.6, 0.2)
    angles = {}
    for side in SIDES:
        while True:  # foot pitch (the sum of the pitch joints) within +-1.2 rad, as in walking
            sample = {joint: rng.uniform(lo, hi) for joint, (lo, hi) in ranges.items()}
            if abs(sample["hip_pitch"] + sample["knee"] + sample["ankle_pitch"]) < 1.2:
                break
        for joint, value in sample.items():
            angles[f"{side}_{joint}"] = value
            q[pin_model.joints[pin_model.getJointId(f"{side}_{joint}")].idx_q] = value
    return q, yaw, angles


def test_joint_angles_match_pinocchio_forward_kinematics_in_sagittal_poses(robot, pin_model):
    """Random base pose and yaw, hip yaw, pitch joints and toe (rolls 0): FK, then the 2-D model back."""
    data = pin_model.createData()
    model = Model2D(robot)
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(20):
        q, yaw, angles = _random_sagittal_pose(pin_model, rng)
        pin.forwardKinematics(pin_model, data, q)
        pin.updateFramePlacements(pin_model, data)
        r_b = data.oMf[pin_model.getFrameId("torso_point")].translation.copy()
        position, pitch, foot_yaw, toe = {}, {}, {}, {}
        for side in SIDES:
            sole = data.oMf[pin_model.getFrameId(f"{side}_sole")]
            _, phi, psi = roll_pitch_yaw(sole.rotation)
            position[side], pitch[side] = _const(sole.translation.copy()), _const(phi)
            foot_yaw[side], toe[side] = np.array([psi]), _const(angles[f"{side}_toe"])
        t = np.array([0.0])
        inputs = model.sample(t, _const(r_b[:2]), position, pitch, toe, np.array([yaw]), foot_yaw)
        q2d = model.as_dict(model.joint_angles(inputs, np.array([r_b[2]])))
        for name, value in q2d.items():
            assert value[0] == pytest.approx(angles[name], abs=1e-6), name
            checked += 1
    assert checked == 20 * 2 * len(SAGITTAL_JOINTS)


def test_slopes_match_finite_differences(robot):
    model = Model2D(robot)
    rng = np.random.default_rng(1)
    inputs = _inputs(model, rng.uniform(-0.3, 0.3, (2, 40)), rng.uniform(0.05, 0.2, (2, 40)), 0.1)
    z = inputs.z_ankle.max(axis=0) + model.hip_drop + rng.uniform(0.6, 0.8, 40)
    _, slopes = model.joint_angles_and_slopes(inputs, z)
    eps = 1e-7
    numeric = (model.joint_angles(inputs, z + eps) - model.joint_angles(inputs, z - eps)) / (2 * eps)
    np.testing.assert_allclose(slopes, numeric, rtol=1e-5, atol=1e-6)


def test_z_max_is_where_the_limiting_leg_is_stretched(robot):
    model = Model2D(robot)
    rng = np.random.default_rng(2)
    inputs = _inputs(model, rng.uniform(-0.4, 0.4, (2, 30)), rng.uniform(0.0, 0.2, (2, 30)))
    _, z_max = model.z_bounds(inputs)
    knee = model.joint_angles(inputs, z_max)[1]
    np.testing.assert_allclose(knee.min(axis=0), 0.0, atol=1e-6)
    assert np.all(model.joint_angles(inputs, z_max - 0.01)[1] > 0.01)


def test_z_at_knee_leaves_the_straighter_leg_exactly_that_flexion(robot):
    model = Model2D(robot)
    rng = np.random.default_rng(4)
    inputs = _inputs(model, rng.uniform(-0.3, 0.3, (2, 30)), rng.uniform(0.0, 0.2, (2, 30)))
    np.testing.assert_allclose(model.z_at_knee(inputs, 0.0), model.z_bounds(inputs)[1], atol=1e-12)
    checked = 0
    for knee in np.deg2rad([10.0, 30.0, 40.0]):
        z = model.z_at_knee(inputs, knee)
        q1 = model.joint_angles(inputs, z)[1]
        np.testing.assert_allclose(q1.min(axis=0), knee, atol=1e-6)
        assert np.all(z < model.z_bounds(inputs)[1])
        checked += 1
    assert checked == 3


def test_software_z_min_lies_above_the_hardware_one_and_keeps_the_software_limits(robot):
    model = Model2D(robot)
    rng = np.random.default_rng(5)
    n = 200
    inputs = _inputs(
        model, rng.uniform(-0.45, 0.45, (2, n)), rng.uniform(0.0, 0.15, (2, n)), rng.uniform(-0.2, 0.4, n)
    )
    z_hw, z_max = model.z_bounds(inputs)
    z_sw, z_max_sw = model.z_bounds(inputs, software=True)
    np.testing.assert_array_equal(z_max, z_max_sw)
    assert np.all(z_sw >= z_hw - 1e-12) and np.any(z_sw > z_hw + 1e-3)
    open_ = z_sw < z_max - 2e-3
    assert open_.sum() > n // 4
    q = model.joint_angles(inputs, z_sw + 1e-6)
    ok = (q[2] >= model.software_lower[2] - 1e-9) & (q[1] <= model.software_upper[1] + 1e-9)
    assert np.all(ok.all(axis=0)[open_])


def _feasible(model: Model2D, inputs: SagittalInputs, z: np.ndarray) -> np.ndarray:
    """Per sample: both ankles above the dorsiflexion limit and both knees below full flexion (hardware)."""
    q = model.joint_angles(inputs, z)
    ok = (q[2] >= model.hardware_lower[2]) & (q[1] <= model.hardware_upper[1])
    return ok.all(axis=0)


def test_z_min_is_the_lowest_height_within_the_ankle_and_knee_limits(robot):
    model = Model2D(robot)
    rng = np.random.default_rng(3)
    n = 200
    inputs = _inputs(
        model, rng.uniform(-0.45, 0.45, (2, n)), rng.uniform(0.0, 0.15, (2, n)), rng.uniform(-0.2, 0.4, n)
    )
    z_min, z_max = model.z_bounds(inputs)
    normal = z_min < z_max - 2e-3
    assert normal.sum() > n // 2
    assert np.all(_feasible(model, inputs, z_min + 1e-6)[normal])
    # Just below z_min, some limit is violated wherever z_min is set by a limit (not the knee's floor).
    binding = normal & (z_min > inputs.z_ankle.max(axis=0) + model.hip_drop + 0.01)
    assert binding.sum() > 10
    assert not np.any(_feasible(model, inputs, z_min - 1e-4)[binding])
    # And every height between z_min and z_max is feasible (the feasible set is one interval).
    for s in np.linspace(0.0, 1.0, 11):
        z = z_min + s * (z_max - z_min)
        assert np.all(_feasible(model, inputs, z + 1e-9)[normal])


def test_bounds_keep_a_normal_step_open_and_cross_without_nan_stepping_down(robot):
    model = Model2D(robot)
    # Normal flat double support: feet 0.3 m apart, hips between them.
    normal = _inputs(model, np.array([[-0.15], [0.15]]), np.array([[0.08], [0.08]]))
    z_min, z_max = model.z_bounds(normal)
    assert z_min[0] < z_max[0]
    # Stepping down a 12.5 cm platform with a long step: back foot high and far behind, front foot low.
    down = _inputs(model, np.array([[-0.3], [0.25]]), np.array([[0.205], [0.08]]))
    z_min, z_max = model.z_bounds(down)
    assert z_min[0] > z_max[0]
    q = model.joint_angles(down, np.linspace(z_max[0] - 0.1, z_min[0] + 0.1, 50))
    assert np.all(np.isfinite(q))


def test_bounds_of_a_leg_beyond_dorsiflexion_when_stretched_fall_back_to_its_top(robot):
    model = Model2D(robot)
    # Hip 0.7 m ahead of the ankle: even the stretched leg leans more than the dorsiflexion limit allows.
    inputs = _inputs(model, [-0.7], [0.08])
    z_min, z_max = model.z_bounds(inputs)
    assert np.isfinite(z_min).all() and z_min[0] == pytest.approx(z_max[0])


def test_a_foot_beyond_the_stretched_leg_raises_infeasible_step(robot):
    context = walk_context(robot, [0.0, 0.0, 0.3, 0.6], [0.0] * 4)
    model = Model2D(robot)
    inputs = model.sample_context(context, np.linspace(context.t_start, context.t_end, 20))
    model.check_reach(inputs, context.steps)  # a normal walk passes
    far = SagittalInputs(
        inputs.t,
        inputs.h_x + np.where(inputs.t > 1.0, 1.0, 0.0),
        *(inputs.z_ankle, inputs.foot_pitch, inputs.toe_angle),
    )
    with pytest.raises(InfeasibleStep) as info:
        model.check_reach(far, context.steps)
    assert info.value.step == 1 and info.value.t > 1.0


def test_headings_without_yaw_trajectories_follow_the_footholds(robot):
    context = walk_context(robot, [0.0, 0.0, 0.3, 0.6], [0.0] * 4)
    t = np.linspace(context.t_start, context.t_end, 30)
    foot_yaw, torso_yaw = headings(context, t)
    assert all(np.allclose(foot_yaw[s], 0.0) for s in SIDES) and np.allclose(torso_yaw, 0.0)
    turned = type(context)(**{**context.__dict__, "foot_yaw": {s: _const(0.2) for s in SIDES}})
    foot_yaw, torso_yaw = headings(turned, t)
    assert np.allclose(foot_yaw["left"], 0.2) and np.allclose(torso_yaw, 0.2)

"""lola_sim.control.compiled.tree against Pinocchio: joint and frame placements, CoM, Jacobians, integrate."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from lola_sim.control.compiled import tree as ct
from planners.errors import ModelError
from planners.robot import load_pinocchio_model

FRAMES = ("left_sole", "right_sole", "upper_body", "left_toe_tip", "right_hip", "torso_point")


@pytest.fixture(scope="module")
def model(robot) -> pin.Model:
    return load_pinocchio_model(robot.model_path)


@pytest.fixture(scope="module")
def tree(model) -> ct.KinematicTree:
    return ct.build_tree(model, FRAMES)


def _random_configurations(model: pin.Model, n: int, seed: int = 0) -> list[np.ndarray]:
    """``n`` random configurations: base anywhere within a few metres, any orientation, joints within
    +-pi (beyond the hardware limits: the kinematics do not care)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = pin.neutral(model)
        q[0:3] = rng.uniform(-3.0, 3.0, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(-np.pi, np.pi, model.nq - 7)
        out.append(q)
    return out


def _work(tree: ct.KinematicTree) -> tuple[np.ndarray, np.ndarray]:
    nj = len(tree.parent)
    return np.empty((nj, 3, 3)), np.empty((nj, 3))


def _fk(tree: ct.KinematicTree, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    oR, op = _work(tree)
    ct.forward_kinematics(tree.parent, tree.axis, tree.q_index, tree.placement_R, tree.placement_p, q, oR, op)
    return oR, op


def test_joint_placements_match_pinocchio(model, tree):
    data = model.createData()
    worst = 0.0
    for q in _random_configurations(model, 50):
        oR, op = _fk(tree, q)
        pin.forwardKinematics(model, data, q)
        for j in range(model.njoints):
            worst = max(worst, np.abs(oR[j] - data.oMi[j].rotation).max())
            worst = max(worst, np.abs(op[j] - data.oMi[j].translation).max())
    assert worst < 1e-12


def test_frame_poses_match_pinocchio(model, tree):
    data = model.createData()
    R, p = np.empty((3, 3)), np.empty(3)
    worst = 0.0
    for q in _random_configurations(model, 50, seed=1):
        oR, op = _fk(tree, q)
        pin.forwardKinematics(model, data, q)
        for f, name in enumerate(FRAMES):
            ct.frame_pose(tree.frame_joint, tree.frame_R, tree.frame_p, oR, op, f, R, p)
            expected = pin.updateFramePlacement(model, data, model.getFrameId(name))
            worst = max(worst, np.abs(R - expected.rotation).max(), np.abs(p - expected.translation).max())
    assert worst < 1e-12


def test_center_of_mass_and_total_mass_match_pinocchio(model, tree):
    data = model.createData()
    com = np.empty(3)
    for q in _random_configurations(model, 50, seed=2):
        oR, op = _fk(tree, q)
        total = ct.center_of_mass(tree.mass, tree.lever, oR, op, com)
        np.testing.assert_allclose(com, pin.centerOfMass(model, data, q, False), rtol=0, atol=1e-12)
        assert total == pytest.approx(pin.computeTotalMass(model), rel=1e-14)


def test_a_moved_joint_moves_only_its_subtree(model, tree):
    """The compiled kinematics are not trivially equal: a knee angle moves the foot, not the head."""
    q = pin.neutral(model)
    _, op0 = _fk(tree, q)
    knee = model.getJointId("left_knee")
    q[model.idx_qs[knee]] = 0.5
    _, op1 = _fk(tree, q)
    foot, head = model.getJointId("left_ankle_pitch"), model.getJointId("head_tilt")
    assert np.abs(op1[foot] - op0[foot]).max() > 0.05
    np.testing.assert_array_equal(op1[head], op0[head])


def test_unknown_frame_is_rejected_with_the_available_names(model):
    with pytest.raises(ModelError, match="left_sole"):
        ct.build_tree(model, ("left_soul",))


def test_frame_and_com_jacobians_match_pinocchio(model, tree):
    data = model.createData()
    nj, nv = model.njoints, model.nv
    R, p, J, J_com = np.empty((3, 3)), np.empty(3), np.empty((6, nv)), np.empty((3, nv))
    sub_mass, sub_moment = np.empty(nj), np.empty((nj, 3))
    worst_frame = worst_com = 0.0
    for q in _random_configurations(model, 50, seed=3):
        oR, op = _fk(tree, q)
        pin.computeJointJacobians(model, data, q)
        for f, name in enumerate(FRAMES):
            ct.frame_pose(tree.frame_joint, tree.frame_R, tree.frame_p, oR, op, f, R, p)
            J.fill(np.nan)  # every entry must be written
            ct.frame_jacobian_lwa(tree.parent, tree.axis, tree.v_index, tree.frame_joint[f], p, oR, op, J)
            fid = model.getFrameId(name)
            pin.updateFramePlacement(model, data, fid)
            expected = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            worst_frame = max(worst_frame, np.abs(J - expected).max())
        J_com.fill(np.nan)
        ct.com_jacobian(tree.parent, tree.axis, tree.v_index, tree.mass, tree.lever, oR, op, sub_mass,
                        sub_moment, J_com)  # fmt: skip
        worst_com = max(worst_com, np.abs(J_com - pin.jacobianCenterOfMass(model, data, q, False)).max())
    assert worst_frame < 1e-12
    assert worst_com < 1e-12


@pytest.mark.parametrize("scale", [1e-7, 1e-3, 0.3, 2.0])
def test_integrate_matches_pinocchio(model, scale):
    """Small steps (the Taylor branch), tick-sized and large ones (base rotations beyond pi)."""
    rng = np.random.default_rng(4)
    out = np.empty(model.nq)
    worst = 0.0
    for q in _random_configurations(model, 50, seed=5):
        v = scale * rng.normal(size=model.nv)
        ct.integrate(q, v, out)
        worst = max(worst, np.abs(out - pin.integrate(model, q, v)).max())
    assert worst < 1e-12

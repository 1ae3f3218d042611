"""MuJoCo and Pinocchio read the same MJCF the same way: kinematics, masses, CoM, inertias and limits."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from lola_sim.world.model import as_block, build_joint_table
from planners.frames import mujoco_qpos_to_pinocchio

N_CONFIGURATIONS = 100
TOLERANCE = 1e-9


def _random_qpos(model: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    """A random configuration: base anywhere in a 2 m box with any orientation, joints inside their ranges."""
    qpos = np.zeros(model.nq)
    qpos[0:3] = rng.uniform([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0])
    quat_wxyz = rng.normal(size=4)
    qpos[3:7] = quat_wxyz / np.linalg.norm(quat_wxyz)
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            lo, hi = model.jnt_range[j]
            qpos[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
    return qpos


def _frames_of_type(pin_model: pin.Model, frame_type: pin.FrameType) -> dict[str, int]:
    return {f.name: i for i, f in enumerate(pin_model.frames) if f.type == frame_type}


@pytest.fixture(scope="module")
def configurations(scene_model) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    return [_random_qpos(scene_model, rng) for _ in range(N_CONFIGURATIONS)]


def test_every_site_pose_matches_pinocchio_over_random_configurations(scene_model, pin_model, configurations):
    sites = _frames_of_type(pin_model, pin.FrameType.OP_FRAME)
    mj_sites = [scene_model.site(i).name for i in range(scene_model.nsite)]
    assert sorted(sites) == sorted(mj_sites)
    data, pdata = mujoco.MjData(scene_model), pin_model.createData()
    max_pos, max_rot, checked = 0.0, 0.0, 0
    for qpos in configurations:
        data.qpos[:] = qpos
        mujoco.mj_kinematics(scene_model, data)
        pin.framesForwardKinematics(pin_model, pdata, mujoco_qpos_to_pinocchio(qpos))
        for name in mj_sites:
            oMf = pdata.oMf[sites[name]]
            max_pos = max(max_pos, np.abs(oMf.translation - data.site(name).xpos).max())
            max_rot = max(max_rot, np.abs(oMf.rotation - data.site(name).xmat.reshape(3, 3)).max())
            checked += 1
    assert checked == N_CONFIGURATIONS * scene_model.nsite
    assert max_pos < TOLERANCE, f"max site position error {max_pos:.3g} m"
    assert max_rot < TOLERANCE, f"max site rotation-matrix error {max_rot:.3g}"


def test_every_body_pose_matches_pinocchio_over_random_configurations(scene_model, pin_model, configurations):
    bodies = _frames_of_type(pin_model, pin.FrameType.BODY)
    mj_bodies = [scene_model.body(i).name for i in range(1, scene_model.nbody)]
    assert set(mj_bodies) <= set(bodies)
    data, pdata = mujoco.MjData(scene_model), pin_model.createData()
    max_err = 0.0
    for qpos in configurations:
        data.qpos[:] = qpos
        mujoco.mj_kinematics(scene_model, data)
        pin.framesForwardKinematics(pin_model, pdata, mujoco_qpos_to_pinocchio(qpos))
        for name in mj_bodies:
            oMf = pdata.oMf[bodies[name]]
            max_err = max(max_err, np.abs(oMf.translation - data.body(name).xpos).max())
            max_err = max(max_err, np.abs(oMf.rotation - data.body(name).xmat.reshape(3, 3)).max())
    assert len(mj_bodies) == 25
    assert max_err < TOLERANCE, f"max body pose error {max_err:.3g}"


def test_total_mass_and_whole_body_com_match_pinocchio(scene_model, pin_model, configurations):
    assert pin.computeTotalMass(pin_model) == pytest.approx(scene_model.body_mass.sum(), abs=TOLERANCE)
    base = scene_model.body("upper_body").id
    assert scene_model.body_subtreemass[base] == pytest.approx(scene_model.body_mass.sum(), abs=TOLERANCE)
    data, pdata = mujoco.MjData(scene_model), pin_model.createData()
    max_err = 0.0
    for qpos in configurations:
        data.qpos[:] = qpos
        mujoco.mj_forward(scene_model, data)
        com = pin.centerOfMass(pin_model, pdata, mujoco_qpos_to_pinocchio(qpos))
        max_err = max(max_err, np.abs(com - data.subtree_com[base]).max())
    assert len(configurations) == N_CONFIGURATIONS
    assert max_err < TOLERANCE, f"max whole-body CoM error {max_err:.3g} m"


def test_every_body_inertia_matches_pinocchio(scene_model, pin_model):
    """Mass, CoM in the body frame and rotational inertia about the CoM, body by body."""
    checked = 0
    for b in range(1, scene_model.nbody):
        body = scene_model.body(b)
        joint_name = scene_model.joint(body.jntadr[0]).name
        inertia = pin_model.inertias[pin_model.getJointId(joint_name)]
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, body.iquat)
        rotation = rotation.reshape(3, 3)
        expected = rotation @ np.diag(body.inertia) @ rotation.T
        assert inertia.mass == pytest.approx(body.mass[0], abs=TOLERANCE), body.name
        np.testing.assert_allclose(inertia.lever, body.ipos, atol=TOLERANCE, err_msg=body.name)
        np.testing.assert_allclose(inertia.inertia, expected, atol=TOLERANCE, err_msg=body.name)
        checked += 1
    assert checked == 25


def test_gravity_torques_of_the_joints_match_pinocchio(scene_model, pin_model, configurations):
    """Joint-space gravity torques depend on every mass and CoM; the base block uses other conventions."""
    table = build_joint_table(scene_model, pin_model)
    data, pdata = mujoco.MjData(scene_model), pin_model.createData()
    max_err = 0.0
    for qpos in configurations[:20]:
        data.qpos[:] = qpos
        data.qvel[:] = 0.0
        mujoco.mj_forward(scene_model, data)
        tau = pin.computeGeneralizedGravity(pin_model, pdata, mujoco_qpos_to_pinocchio(qpos))
        max_err = max(max_err, np.abs(tau[table.pin_v] - data.qfrc_bias[table.mj_dof]).max())
    assert max_err < 1e-9, f"max gravity torque error {max_err:.3g} N m"


def test_joint_ranges_are_identical_in_mujoco_and_pinocchio(scene_model, pin_model):
    table = build_joint_table(scene_model, pin_model)
    assert len(table) == 24
    for joint in table.joints:
        lo, hi = scene_model.joint(joint.name).range
        assert pin_model.lowerPositionLimit[joint.pin_q] == pytest.approx(lo, abs=1e-12), joint.name
        assert pin_model.upperPositionLimit[joint.pin_q] == pytest.approx(hi, abs=1e-12), joint.name
        assert lo < hi, joint.name


def test_every_collision_geom_is_named(scene_model):
    """A fall message names the geom that touched the ground
    (lola_sim.control.python_tick.ClosedLoop.fallen)."""
    robot_geoms = [g for g in range(scene_model.ngeom) if scene_model.geom_bodyid[g] != 0]
    colliding = [g for g in robot_geoms if scene_model.geom_contype[g] or scene_model.geom_conaffinity[g]]
    assert len(colliding) >= 15
    assert [g for g in colliding if not scene_model.geom(g).name] == []


def test_as_block_is_a_slice_for_one_increasing_block_and_the_indices_otherwise():
    assert as_block(np.array([3, 4, 5])) == slice(3, 6)
    for indices in ([3, 5, 6], [5, 4, 3]):
        np.testing.assert_array_equal(as_block(np.array(indices)), indices)

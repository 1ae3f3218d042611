"""Talos built from example-robot-data's URDF: MuJoCo (lola_sim.world.robots.talos) and Pinocchio
(planners.robots.talos, the URDF read by Pinocchio's own parser) agree on kinematics, masses and CoM; the
robot stands on its servos; the contract's sites sit where the URDF and SRDF put the joints and soles."""

from __future__ import annotations

from importlib import metadata

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from planners.errors import ModelError
from planners.frames import mujoco_qpos_to_pinocchio
from planners.robots import talos

try:
    metadata.distribution(talos.PACKAGE)
except metadata.PackageNotFoundError:  # pragma: no cover - `make test` installs it (the dev extra)
    pytest.skip(f"{talos.PACKAGE} is not installed: {talos.INSTALL_HINT}", allow_module_level=True)

from lola_sim.world.model import build_joint_table
from lola_sim.world.robots import talos as talos_mujoco

N_CONFIGURATIONS = 100
TOLERANCE = 1e-9
STAND_TIME = 5.0  # [s]
MAX_HEIGHT_CHANGE = 0.02  # [m]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return talos_mujoco.load_scene_model()


@pytest.fixture(scope="module")
def pmodel() -> pin.Model:
    return talos.load_pinocchio_model()


@pytest.fixture(scope="module")
def configurations(model) -> list[np.ndarray]:
    """Base anywhere in a 2 m box with any orientation, every joint uniform inside its range."""
    rng = np.random.default_rng(0)
    result = []
    for _ in range(N_CONFIGURATIONS):
        qpos = np.zeros(model.nq)
        qpos[0:3] = rng.uniform([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0])
        quat = rng.normal(size=4)
        qpos[3:7] = quat / np.linalg.norm(quat)
        for j in range(1, model.njnt):
            qpos[model.jnt_qposadr[j]] = rng.uniform(*model.jnt_range[j])
        result.append(qpos)
    return result


def _frames(pmodel: pin.Model, frame_type: pin.FrameType) -> dict[str, int]:
    return {f.name: i for i, f in enumerate(pmodel.frames) if f.type == frame_type}


def test_mujoco_and_pinocchio_number_the_32_joints_alike(model, pmodel):
    mj = [model.joint(j).name for j in range(1, model.njnt)]
    assert mj == [pmodel.names[j] for j in range(2, pmodel.njoints)]
    assert len(mj) == 32
    assert model.nq == pmodel.nq == 39
    table = build_joint_table(model, pmodel)
    np.testing.assert_array_equal(table.mj_qpos, table.pin_q)


def test_every_site_pose_matches_pinocchio_over_random_configurations(model, pmodel, configurations):
    frames = _frames(pmodel, pin.FrameType.OP_FRAME)
    sites = [model.site(i).name for i in range(model.nsite)]
    assert sorted(sites) == sorted(frames)
    assert {"imu", "torso_point", "left_sole", "right_sole", "left_ankle", "right_hip"} <= set(sites)
    data, pdata = mujoco.MjData(model), pmodel.createData()
    max_pos = max_rot = 0.0
    for qpos in configurations:
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(pmodel, pdata, mujoco_qpos_to_pinocchio(qpos))
        for name in sites:
            oMf = pdata.oMf[frames[name]]
            max_pos = max(max_pos, np.abs(oMf.translation - data.site(name).xpos).max())
            max_rot = max(max_rot, np.abs(oMf.rotation - data.site(name).xmat.reshape(3, 3)).max())
    assert max_pos < TOLERANCE, f"max site position error {max_pos:.3g} m"
    assert max_rot < TOLERANCE, f"max site rotation-matrix error {max_rot:.3g}"


def test_every_body_pose_matches_pinocchio_over_random_configurations(model, pmodel, configurations):
    frames = _frames(pmodel, pin.FrameType.BODY)
    bodies = [model.body(i).name for i in range(1, model.nbody)]
    assert len(bodies) == 33
    data, pdata = mujoco.MjData(model), pmodel.createData()
    max_err = 0.0
    for qpos in configurations:
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(pmodel, pdata, mujoco_qpos_to_pinocchio(qpos))
        for name in bodies:
            oMf = pdata.oMf[frames[name]]
            max_err = max(max_err, np.abs(oMf.translation - data.body(name).xpos).max())
            max_err = max(max_err, np.abs(oMf.rotation - data.body(name).xmat.reshape(3, 3)).max())
    assert max_err < TOLERANCE, f"max body pose error {max_err:.3g}"


def test_total_mass_and_whole_body_com_match_pinocchio(model, pmodel, configurations):
    assert model.body_mass.sum() == pytest.approx(pin.computeTotalMass(pmodel), abs=TOLERANCE)
    assert model.body_mass.sum() == pytest.approx(90.272192, abs=1e-6)  # the URDF's links, added up
    base = model.body(talos.BASE_LINK).id
    data, pdata = mujoco.MjData(model), pmodel.createData()
    max_err = 0.0
    for qpos in configurations:
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        com = pin.centerOfMass(pmodel, pdata, mujoco_qpos_to_pinocchio(qpos))
        max_err = max(max_err, np.abs(com - data.subtree_com[base]).max())
    assert max_err < TOLERANCE, f"max whole-body CoM error {max_err:.3g} m"


def test_joint_ranges_are_the_urdf_limits_in_both_libraries(model, pmodel):
    table = build_joint_table(model, pmodel)
    assert len(table) == 32
    for joint in table.joints:
        lo, hi = model.joint(joint.name).range
        assert pmodel.lowerPositionLimit[joint.pin_q] == pytest.approx(lo, abs=1e-12), joint.name
        assert pmodel.upperPositionLimit[joint.pin_q] == pytest.approx(hi, abs=1e-12), joint.name
        assert lo < hi, joint.name
    assert model.joint(talos.leg_joint("left", "knee")).range == pytest.approx([0.0, 2.618])


def test_each_servo_is_a_position_actuator_limited_to_the_urdf_effort(model):
    for name, effort in (("leg_left_4_joint", 300.0), ("leg_right_1_joint", 100.0), ("torso_1_joint", 78.0)):
        act = model.actuator(name)
        assert model.jnt_actfrcrange[model.joint(name).id] == pytest.approx([-effort, effort])
        assert act.forcerange == pytest.approx([-effort, effort])
        assert act.gainprm[0] == pytest.approx(effort / talos_mujoco.SATURATION_ANGLE)
        assert act.ctrlrange == pytest.approx(model.joint(name).range)
        assert model.dof_armature[model.joint(name).dofadr[0]] == pytest.approx(0.1)  # SRDF: 1e-5 * 100^2


def test_hip_and_ankle_axes_meet_at_their_sites(pmodel):
    """The contract's hip and ankle sites are where the three hip and the two ankle axes cross."""
    for side in talos.SIDES:
        for role in ("hip_roll", "hip_pitch", "ankle_roll"):
            placement = pmodel.jointPlacements[pmodel.getJointId(talos.leg_joint(side, role))]
            np.testing.assert_allclose(placement.translation, 0.0, atol=1e-12, err_msg=f"{side} {role}")


def test_the_sole_is_the_srdf_rectangle_below_the_ankle_and_inside_the_foot_mesh(model):
    sole = talos.sole_size()
    assert (sole.length, sole.width, sole.ankle_height) == (0.205, 0.122, 0.107)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("zero").id)
    mujoco.mj_forward(model, data)
    for side in talos.SIDES:
        sole_site = data.site(f"{side}_sole")
        ankle = data.site(f"{side}_ankle").xpos
        assert ankle - sole_site.xpos == pytest.approx([0.0, 0.0, sole.ankle_height], abs=1e-12)
        box = model.geom(talos_mujoco.sole_geom(side))
        assert 2.0 * box.size[:2] == pytest.approx([sole.length, sole.width])
        gid = model.geom(f"leg_{side}_6_link_collision0").id
        mesh = model.geom_dataid[gid]
        verts = model.mesh_vert[
            model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]
        ]
        world = verts @ data.geom_xmat[gid].reshape(3, 3).T + data.geom_xpos[gid] - sole_site.xpos
        lo, hi = world.min(axis=0), world.max(axis=0)
        # The rectangle lies inside the mesh's footprint, within 2 cm of each of its edges.
        assert lo[0] <= -sole.length / 2 < lo[0] + 0.02 and hi[0] - 0.02 < sole.length / 2 <= hi[0]
        assert lo[1] <= -sole.width / 2 < lo[1] + 0.02 and hi[1] - 0.02 < sole.width / 2 <= hi[1]
        assert abs(lo[2]) < 1e-3  # the mesh's bottom is the sole plane
        toe_tip = data.site(f"{side}_toe_tip").xpos - sole_site.xpos
        assert toe_tip == pytest.approx([sole.length / 2, 0.0, 0.0], abs=1e-12)


def test_only_the_sole_boxes_of_the_feet_collide_and_every_collision_geom_is_named(model):
    feet = {
        model.body(talos.leg_joint(s, "ankle_roll").removesuffix("_joint") + "_link").id for s in talos.SIDES
    }
    robot = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0]
    colliding = [g for g in robot if model.geom_contype[g] or model.geom_conaffinity[g]]
    assert len(colliding) > 40
    assert [g for g in colliding if not model.geom(g).name] == []
    on_feet = sorted(model.geom(g).name for g in colliding if model.geom_bodyid[g] in feet)
    assert on_feet == ["left_foot_collision", "right_foot_collision"]
    # Robot geoms never collide with one another (contype 2 & conaffinity 1 == 0).
    assert all(model.geom_contype[g] & model.geom_conaffinity[h] == 0 for g in colliding for h in colliding)


@pytest.fixture(scope="module")
def standing(model, pmodel):
    table = build_joint_table(model, pmodel)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    np.testing.assert_array_equal(data.ctrl[table.mj_actuator], model.key("stand").qpos[table.mj_qpos])
    mujoco.mj_forward(model, data)
    base = model.body(talos.BASE_LINK).id
    z0 = data.xpos[base, 2]
    heights = []
    for _ in range(round(STAND_TIME / model.opt.timestep)):
        mujoco.mj_step(model, data)
        heights.append(data.xpos[base, 2])
    return data, z0, np.array(heights)


def test_stand_keyframe_is_the_srdf_half_sitting_posture_with_the_soles_on_the_floor(model, pmodel):
    q = pmodel.referenceConfigurations["stand"]
    assert q[2] == pytest.approx(1.01927, abs=1e-4)  # the SRDF's own base height, to its 5 digits
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    for side in talos.SIDES:
        assert data.site(f"{side}_sole").xpos[2] == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(data.site(f"{side}_sole").xmat.reshape(3, 3), np.eye(3), atol=2e-3)
    assert data.joint(talos.leg_joint("left", "knee")).qpos[0] == pytest.approx(0.859395)


def test_talos_stands_for_5_s_with_the_base_within_2_cm_and_comes_to_rest(model, standing):
    data, z0, heights = standing
    assert heights.size == 5000
    assert np.abs(heights - z0).max() < MAX_HEIGHT_CHANGE
    assert np.abs(data.qvel).max() < 1e-2


def test_standing_raises_no_mujoco_warning(standing):
    data, _, _ = standing
    counts = {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(len(data.warning))}
    assert all(n == 0 for n in counts.values()), counts


def test_foot_sensors_carry_the_weight_above_them(model, standing):
    """The F/T sensor at a sole site measures at the foot body: it carries everything but the two feet."""
    data, _, _ = standing
    below = sum(model.body_subtreemass[model.site_bodyid[model.site(f"{s}_sole").id]] for s in talos.SIDES)
    weight = (model.body_mass.sum() - below) * -model.opt.gravity[2]
    fz = sum(
        (data.site(f"{s}_sole").xmat.reshape(3, 3) @ data.sensor(f"{s}_foot_force").data)[2]
        for s in talos.SIDES
    )
    assert -fz == pytest.approx(weight, rel=0.02)
    assert data.sensor("imu_accel").data[2] == pytest.approx(9.81, abs=0.05)


def test_a_missing_example_robot_data_is_a_model_error_that_says_what_to_install(monkeypatch):
    def missing(name: str):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(talos.metadata, "distribution", missing)
    with pytest.raises(ModelError, match=r"pip install 'lola-sim\[talos\]'"):
        talos.urdf_path()


def test_the_recording_draws_talos_from_its_visual_meshes(model):
    """Talos' visual geoms are meshes: the recording's layout turns each body's into one Rerun Mesh3D."""
    from lola_sim.recording import layout

    shapes = layout.body_shapes(model, model.body(talos.BASE_LINK).id)
    assert set(shapes) == {"meshes"}
    mesh = shapes["meshes"]
    n_vertices = sum(
        model.mesh_vertnum[model.geom_dataid[g]]
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == model.body(talos.BASE_LINK).id
        and model.geom_group[g] == layout.VISUAL_GROUP
    )
    assert len(mesh.vertex_positions.as_arrow_array()) == n_vertices > 100


def test_an_srdf_sole_size_without_an_attribute_is_a_model_error_naming_it(tmp_path):
    text = talos.srdf_path().read_text(encoding="utf-8")
    broken = tmp_path / "talos.srdf"
    broken.write_text(text.replace('depth="', 'deep="'), encoding="utf-8")  # both feet
    assert talos.sole_size().ankle_height > 0.0  # the installed file has it
    with pytest.raises(ModelError, match=r"talos\.srdf: no attribute named '.*size@depth'"):
        talos.sole_size(broken)


def test_a_urdf_or_srdf_element_without_an_attribute_is_a_model_error_naming_it():
    import xml.etree.ElementTree as ET
    from pathlib import Path

    joint = ET.fromstring('<joint name="j"><child link="body"/></joint>')
    assert talos_mujoco._attribute(joint, "child", "link", Path("x.urdf")) == "body"
    assert talos_mujoco._attribute(joint, ".", "name", Path("x.urdf")) == "j"
    with pytest.raises(ModelError, match=r"x\.urdf: no attribute named 'joint/child@mass'"):
        talos_mujoco._attribute(joint, "child", "mass", Path("x.urdf"))
    with pytest.raises(ModelError, match=r"x\.urdf: no attribute named 'joint/parent@link'"):
        talos_mujoco._attribute(joint, "parent", "link", Path("x.urdf"))

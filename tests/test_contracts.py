"""Every name the design relies on exists in the MJCF: joints, actuators, sites, sensors, keyframes."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from lola_sim.world.scene import ROBOT_CONTACT_GEOMS
from planners.robot import DEFAULT_MODEL_PATH, LEG_JOINTS, SIDES

#: DESIGN.md's joint names.
DESIGN_JOINTS = (
    "pelvis_yaw",
    "pelvis_roll",
    *(f"{side}_{joint}" for side in SIDES for joint in LEG_JOINTS),
    *(f"{side}_{joint}" for side in SIDES for joint in ("shoulder_pitch", "shoulder_roll", "elbow")),
    "head_pan",
    "head_tilt",
)
SITES = (
    "imu",
    "torso_point",
    *(f"{side}_{site}" for side in SIDES for site in ("hip", "ankle", "sole", "toe_axis", "toe_tip")),
)
#: Sensor name -> (MuJoCo sensor type, site it is attached to).
SITE_SENSORS = {
    "imu_orientation": (mujoco.mjtSensor.mjSENS_FRAMEQUAT, "imu"),
    "imu_gyro": (mujoco.mjtSensor.mjSENS_GYRO, "imu"),
    "imu_accel": (mujoco.mjtSensor.mjSENS_ACCELEROMETER, "imu"),
    **{f"{s}_foot_force": (mujoco.mjtSensor.mjSENS_FORCE, f"{s}_sole") for s in SIDES},
    **{f"{s}_foot_torque": (mujoco.mjtSensor.mjSENS_TORQUE, f"{s}_sole") for s in SIDES},
}


def _id(model: mujoco.MjModel, objtype: mujoco.mjtObj, name: str) -> int:
    return mujoco.mj_name2id(model, objtype, name)


def _design_md_joint_names(text: str) -> list[str]:
    """The joint names of DESIGN.md's "Joint names" convention, ``left_`` names mirrored to ``right_``."""
    start = text.index("Joint names")
    sentence = text[start : text.index("Actuators share", start)]
    names = [name for name in re.findall(r"`([a-z_]+)`", sentence) if name != "right_"]
    return names + [name.replace("left_", "right_", 1) for name in names if name.startswith("left_")]


def test_joint_names_are_the_ones_design_md_lists():
    design = Path(__file__).resolve().parents[2] / "shared" / "DESIGN.md"
    if not design.is_file():
        pytest.skip(f"{design} is not beside the checkout")
    listed = _design_md_joint_names(design.read_text(encoding="utf-8"))
    assert len(listed) == len(set(listed)) == 24
    assert sorted(listed) == sorted(DESIGN_JOINTS)


def test_model_has_24_actuated_hinge_joints_and_30_dof(scene_model):
    hinges = [scene_model.joint(j).name for j in range(scene_model.njnt) if scene_model.jnt_type[j] == 3]
    assert sorted(hinges) == sorted(DESIGN_JOINTS)
    assert scene_model.nu == 24
    assert scene_model.nv == 30
    assert scene_model.nq == 31
    assert scene_model.jnt_type[scene_model.joint("floating_base").id] == mujoco.mjtJoint.mjJNT_FREE


@pytest.mark.parametrize("joint", DESIGN_JOINTS)
def test_every_joint_has_a_position_actuator_of_the_same_name(scene_model, joint):
    act = _id(scene_model, mujoco.mjtObj.mjOBJ_ACTUATOR, joint)
    assert act >= 0, f"no actuator '{joint}'"
    assert scene_model.actuator_trntype[act] == mujoco.mjtTrn.mjTRN_JOINT
    assert scene_model.actuator_trnid[act, 0] == scene_model.joint(joint).id
    # A position servo: force = kp * ctrl - kp * q - kv * qdot.
    kp = scene_model.actuator_gainprm[act, 0]
    assert kp > 0.0
    assert scene_model.actuator_biasprm[act, 1] == -kp
    assert scene_model.actuator_biasprm[act, 2] < 0.0
    np.testing.assert_allclose(
        scene_model.actuator_ctrlrange[act], scene_model.joint(joint).range, atol=1e-12
    )


@pytest.mark.parametrize("joint", DESIGN_JOINTS)
def test_every_joint_has_an_encoder_and_a_velocity_sensor(scene_model, joint):
    for suffix, sensor_type in (
        ("pos", mujoco.mjtSensor.mjSENS_JOINTPOS),
        ("vel", mujoco.mjtSensor.mjSENS_JOINTVEL),
    ):
        sensor = _id(scene_model, mujoco.mjtObj.mjOBJ_SENSOR, f"{joint}_{suffix}")
        assert sensor >= 0, f"no sensor '{joint}_{suffix}'"
        assert scene_model.sensor_type[sensor] == sensor_type
        assert scene_model.sensor_objid[sensor] == scene_model.joint(joint).id


@pytest.mark.parametrize("site", SITES)
def test_every_site_exists(scene_model, site):
    assert _id(scene_model, mujoco.mjtObj.mjOBJ_SITE, site) >= 0, f"no site '{site}'"


@pytest.mark.parametrize("sensor", sorted(SITE_SENSORS))
def test_imu_and_foot_sensors_sit_at_their_sites(scene_model, sensor):
    sensor_type, site = SITE_SENSORS[sensor]
    sid = _id(scene_model, mujoco.mjtObj.mjOBJ_SENSOR, sensor)
    assert sid >= 0, f"no sensor '{sensor}'"
    assert scene_model.sensor_type[sid] == sensor_type
    assert scene_model.sensor_objtype[sid] == mujoco.mjtObj.mjOBJ_SITE
    assert scene_model.sensor_objid[sid] == scene_model.site(site).id


def test_keyframes_stand_and_zero_exist_and_stand_commands_its_own_joint_angles(scene_model):
    stand, zero = scene_model.key("stand"), scene_model.key("zero")
    assert np.all(zero.qpos[7:] == 0.0)
    checked = 0
    for joint in DESIGN_JOINTS:
        qpos = stand.qpos[scene_model.joint(joint).qposadr[0]]
        assert stand.ctrl[scene_model.actuator(joint).id] == pytest.approx(qpos, abs=1e-12), joint
        lo, hi = scene_model.joint(joint).range
        assert lo < qpos < hi, joint
        checked += 1
    assert checked == 24


@pytest.mark.parametrize("geom", ROBOT_CONTACT_GEOMS)
def test_foot_and_toe_collision_geoms_exist_and_touch_only_the_terrain(scene_model, geom):
    gid = _id(scene_model, mujoco.mjtObj.mjOBJ_GEOM, geom)
    assert gid >= 0, f"no geom '{geom}'"
    assert (scene_model.geom_contype[gid], scene_model.geom_conaffinity[gid]) == (2, 1)


def test_robot_collision_geoms_never_collide_with_each_other(scene_model):
    """contype 2 / conaffinity 1 on the robot: (2 & 1) == 0, so robot pairs are never checked."""
    robot = [g for g in range(scene_model.ngeom) if scene_model.geom_bodyid[g] != 0]
    colliding = [g for g in robot if scene_model.geom_contype[g] or scene_model.geom_conaffinity[g]]
    assert len(colliding) >= 4 + 2  # feet, toes and at least the torso and pelvis
    for g in colliding:
        assert (scene_model.geom_contype[g], scene_model.geom_conaffinity[g]) == (2, 1)
    floor = scene_model.geom("floor").id
    assert (scene_model.geom_contype[floor], scene_model.geom_conaffinity[floor]) == (1, 1)


def test_every_body_has_an_explicit_inertial():
    """Pinocchio takes mass from colliding geoms for bodies without <inertial> (TOOLCHAIN_NOTES.md)."""
    tree = ET.parse(DEFAULT_MODEL_PATH)
    bodies = list(tree.getroot().iter("body"))
    assert len(bodies) == 25
    missing = [b.get("name") for b in bodies if b.find("inertial") is None]
    assert missing == []
    for body in bodies:
        inertial = body.find("inertial")
        assert float(inertial.get("mass")) > 0.0, body.get("name")
        assert inertial.get("diaginertia") or inertial.get("fullinertia"), body.get("name")

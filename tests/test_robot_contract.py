"""The robot contract (planners.robot) on every registered robot: each description passes the contract's
checks, its MuJoCo model carries the contract's sites where Pinocchio has them, and the checks catch a
broken declaration. docs/BRING_YOUR_OWN_ROBOT.md tells a new robot's author to run this file."""

from __future__ import annotations

import dataclasses
from importlib import metadata

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from lola_sim.world.robots import load_flat_scene
from planners.errors import ModelError, UnknownRobot
from planners.frames import mujoco_qpos_to_pinocchio
from planners.robot import REQUIRED_LEG_ROLES, SIDES, check_description
from planners.robots import ROBOTS, describe

try:
    metadata.distribution("example-robot-data")
    _MISSING = ()
except metadata.PackageNotFoundError:  # pragma: no cover - `make test` installs it (the dev extra)
    _MISSING = ("talos",)

REGISTERED = [
    pytest.param(r, marks=pytest.mark.skipif(r in _MISSING, reason="no example-robot-data")) for r in ROBOTS
]


@pytest.mark.parametrize("name", REGISTERED)
def test_every_registered_robot_passes_the_contract_checks(name):
    robot = describe(name)
    assert robot.name == name
    assert check_description(robot) == []
    for side in SIDES:
        assert set(REQUIRED_LEG_ROLES) <= set(robot.leg_joints[side])
        assert len(robot.leg_joint_indices(side)) == (7 if robot.has_toe else 6)


@pytest.mark.parametrize("name", REGISTERED)
def test_every_registered_robot_has_the_contract_sites_in_mujoco_where_pinocchio_has_them(name):
    """20 random configurations; test_model.py and test_talos_model.py check 100 and every body too."""
    robot, model = describe(name), load_flat_scene(name)
    pmodel = robot.pinocchio_model()
    frames = {f.name: i for i, f in enumerate(pmodel.frames) if f.type == pin.FrameType.OP_FRAME}
    sites = [model.site(i).name for i in range(model.nsite)]
    assert set(frames) <= set(sites) | {"universe"} and set(sites) <= set(frames)
    rng = np.random.default_rng(1)
    data, pdata = mujoco.MjData(model), pmodel.createData()
    worst = 0.0
    for _ in range(20):
        mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
        for j in range(1, model.njnt):
            data.qpos[model.jnt_qposadr[j]] = rng.uniform(*model.jnt_range[j])
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(pmodel, pdata, mujoco_qpos_to_pinocchio(data.qpos))
        for s in sites:
            worst = max(worst, np.abs(pdata.oMf[frames[s]].translation - data.site(s).xpos).max())
    assert worst < 1e-9
    # The servos hold the stand keyframe's joint angles.
    np.testing.assert_array_equal(model.key("stand").ctrl, model.key("stand").qpos[7:])


def test_talos_is_a_robot_without_toes_whose_foot_rolls_about_the_sole_front_edge():
    if "talos" in _MISSING:
        pytest.skip("no example-robot-data")
    talos, lola = describe("talos"), describe("lola")
    assert lola.has_toe and not talos.has_toe
    assert (talos.thigh_length, talos.shank_length, talos.ankle_height) == pytest.approx((0.38, 0.325, 0.107))
    assert (talos.heel_length, talos.toe_axis_x, talos.toe_length) == pytest.approx((0.1025, 0.1025, 0.0))
    assert talos.foot_width == pytest.approx(0.122)
    model = load_flat_scene("talos")
    knee_body = model.body(talos.leg_joint("left", "knee").replace("_joint", "_link")).id
    assert talos.foot_mass == pytest.approx(model.body_subtreemass[knee_body], abs=1e-12)
    assert talos.total_mass == pytest.approx(model.body_mass.sum(), abs=1e-9)
    with pytest.raises(ModelError, match="toe"):
        talos.leg_joint("left", "toe")


def test_the_checks_catch_a_swapped_role_a_missing_role_and_a_floating_stand():
    lola = describe("lola")
    legs = {s: dict(r) for s, r in lola.leg_joints.items()}
    legs["left"]["hip_pitch"], legs["left"]["knee"] = legs["left"]["knee"], legs["left"]["hip_pitch"]
    problems = check_description(dataclasses.replace(lola, leg_joints=legs))
    assert "left hip_pitch: its axis misses the site 'left_hip'" in problems
    legs = {s: dict(r) for s, r in lola.leg_joints.items()}
    del legs["right"]["ankle_roll"]
    assert check_description(dataclasses.replace(lola, leg_joints=legs)) == [
        "right leg: no joint with the role 'ankle_roll'"
    ]
    lifted = lola.stand_configuration.copy()
    lifted[2] += 0.01
    problems = check_description(dataclasses.replace(lola, stand_configuration=lifted))
    assert problems == [f"stand: the {s} sole is not level on z = 0" for s in SIDES]
    assert (
        check_description(dataclasses.replace(lola, heel_length=-0.3))[0]
        == "heel length is -0.3, must be positive"
    )


def test_an_unknown_robot_names_the_registered_ones():
    with pytest.raises(UnknownRobot, match="unknown robot 'asimo'; available: lola, talos"):
        describe("asimo")
    with pytest.raises(UnknownRobot):
        load_flat_scene("asimo")


def test_the_fall_threshold_is_the_robots_unless_the_run_sets_one():
    from lola_sim.control.python_tick import ClosedLoop, FallDetection
    from lola_sim.world.scene import build_scene

    robot, scene = describe("lola"), build_scene()
    assert (
        ClosedLoop(scene, dataclasses.replace(robot, min_base_height=0.75)).fall.min_upper_body_height == 0.75
    )
    chosen = ClosedLoop(scene, robot, fall=FallDetection(min_upper_body_height=0.5))
    assert chosen.fall.min_upper_body_height == 0.5


def test_the_pelvis_joints_are_derived_from_the_model():
    """The joints between the base and the hips, by axis: Lola's pelvis roll and yaw, none on Talos."""
    lola = describe("lola")
    assert lola.pelvis_joints == {"roll": "pelvis_roll", "yaw": "pelvis_yaw"}
    assert all(j in lola.joint_names for j in lola.pelvis_joints.values())
    assert describe("talos").pelvis_joints == {}

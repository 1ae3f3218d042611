"""The stabilizer: force distribution, admittance signs, pattern sampling, standing under pushes in MuJoCo."""

from __future__ import annotations

import math

import numpy as np
import pytest
from stand_pattern import stand_pattern

from lola_sim.control.controller import ControllerConfig, ControllerOutput
from lola_sim.control.force_control import (
    HEEL_UP_BLEND,
    AdmittanceGains,
    FootAdmittance,
    SolePlacement,
    SoleRegion,
    distribute_zmp,
)
from lola_sim.control.measured_zmp import measured_zmp
from lola_sim.control.python_tick import ClosedLoop, stand_at
from lola_sim.control.reference import sample_pattern
from lola_sim.control.support import SupportOffsets
from lola_sim.world.scene import build_scene
from planners.errors import ConfigError
from planners.robot import SIDES, describe_robot

#: All feedback off: the IK replays the pattern (position control only).
NO_FEEDBACK = {
    "tilt_kp": 0.0,
    "tilt_kd": 0.0,
    "dcm_gain": 0.0,
    "com_gain": 0.0,
    "foot_moment_gain": 0.0,
    "foot_force_gain": 0.0,
}
#: How far a foot may end up from where it stood after a push [m]. A lateral push rocks the robot onto one
#: foot; the unloaded leg springs back by its joint compliance (hip roll kp 5000 N m/rad under ~50 N m)
#: and sets its foot down about a centimetre inward.
SLIDE = 0.015
REGION = SoleRegion(-0.05, 0.12, 0.06)
GAINS = AdmittanceGains(
    moment_gain=0.01,
    rotation_leak=1.0,
    rotation_limit=0.1,
    force_gain=1e-4,
    height_leak=1.0,
    height_limit=0.02,
    swing_leak=10.0,
    dt=0.001,
)


def _world_wrench(wrench, sole):
    """A foot's (T_x, T_y, F_z) in its heading frame as world force and torque vectors."""
    tx, ty, fz = wrench
    return (
        np.array([0.0, 0.0, fz]),
        np.array([sole.cos_yaw * tx - sole.sin_yaw * ty, sole.sin_yaw * tx + sole.cos_yaw * ty, 0.0]),
    )


def test_distributed_wrenches_have_the_desired_zmp_inside_the_support():
    rng = np.random.default_rng(0)
    region = SoleRegion(-0.05, 0.12, 0.06)
    checked = 0
    for _ in range(200):
        yaw = rng.uniform(-0.5, 0.5)
        c, s = math.cos(yaw), math.sin(yaw)
        left = SolePlacement(0.3 * rng.uniform() - 0.09 * s, 0.09 * c, c, s)
        right = SolePlacement(0.09 * s, -0.09 * c, c, s)
        alpha, offset = rng.uniform(0.05, 0.95), rng.uniform(-0.04, 0.04)
        zmp = np.array([right.x, right.y]) + alpha * np.array([left.x - right.x, left.y - right.y])
        zmp += offset * np.array([c, s])  # along the feet, so the CoP stays on both soles
        wrenches = distribute_zmp(tuple(zmp), 600.0, {"left": left, "right": right}, region)
        soles = {"left": left, "right": right}
        world = {side: _world_wrench(w, soles[side]) for side, w in wrenches.items()}
        position = {side: np.array([soles[side].x, soles[side].y, 0.0]) for side in SIDES}
        got = measured_zmp(
            position, {k: v[0] for k, v in world.items()}, {k: v[1] for k, v in world.items()}, 1.0
        )
        np.testing.assert_allclose(got[:2], zmp, atol=1e-9)
        assert sum(w[2] for w in wrenches.values()) == pytest.approx(600.0)
        checked += 1
    assert checked == 200


def test_a_zmp_beyond_the_toe_asks_for_the_cop_at_the_sole_edge():
    region = SoleRegion(-0.05, 0.12, 0.06)
    wrench = distribute_zmp((0.5, 0.0), 500.0, {"left": SolePlacement(0.0, 0.0, 1.0, 0.0)}, region)
    assert wrench["left"] == pytest.approx((0.0, -0.12 * 500.0, 500.0))


def test_a_heel_up_foot_asks_for_its_cop_on_the_toe_segment():
    robot = describe_robot()
    margin = 0.015
    region = SoleRegion.of(robot, margin)
    flat = (-robot.heel_length + margin, robot.toe_axis_x - margin)
    assert region.x_range(0.0) == flat and region.x_range(0.05) == flat  # flat, or toe joint bent down
    for pitch in (HEEL_UP_BLEND, 0.2, 0.5):  # toe flat on the ground, heel up by ``pitch``
        axis = robot.toe_axis_x * math.cos(pitch)
        assert region.x_range(-pitch) == pytest.approx((axis + margin, axis + robot.toe_length - margin))
    lo, hi = region.x_range(-0.5 * HEEL_UP_BLEND)  # half-way through the blend
    assert flat[0] < lo < robot.toe_axis_x < hi and flat[1] < hi
    # A ZMP under the heel of a heel-up foot asks for the CoP at the toe segment's rear edge (the region's
    # lower bound), a ZMP past the toe tip for its front edge.
    sole = SolePlacement(0.0, 0.0, 1.0, 0.0, -0.3)
    axis = robot.toe_axis_x * math.cos(0.3)
    for zmp_x, cop_x in ((-0.05, axis + margin), (0.5, axis + robot.toe_length - margin)):
        wrench = distribute_zmp((zmp_x, 0.0), 500.0, {"left": sole}, region)
        assert wrench["left"] == pytest.approx((0.0, -cop_x * 500.0, 500.0))
    assert SoleRegion(-0.05, 0.12, 0.06).x_range(-0.3) == (-0.05, 0.12)  # no toe segment: flat always


def test_admittance_turns_the_toe_down_and_the_edge_down_to_move_the_cop():
    admittance = FootAdmittance(GAINS)
    # Desired: CoP 5 cm ahead and 2 cm to the left of the measured CoP under 500 N.
    desired = {"left": (0.02 * 500.0, -0.05 * 500.0, 500.0)}
    measured = {"left": (0.0, 0.0, 500.0), "right": (0.0, 0.0, 0.0)}
    for _ in range(100):
        admittance.update(desired, measured)
    roll, pitch = admittance.rotation["left"]
    assert pitch > 0.01  # toe down
    assert roll < -0.005  # left edge down (positive roll lifts it)
    assert admittance.rotation["right"] == [0.0, 0.0]


def test_admittance_raises_the_foot_that_carries_more_than_its_share():
    admittance = FootAdmittance(GAINS)
    desired = {"left": (0.0, 0.0, 300.0), "right": (0.0, 0.0, 300.0)}
    measured = {"left": (0.0, 0.0, 400.0), "right": (0.0, 0.0, 200.0)}
    for _ in range(100):
        admittance.update(desired, measured)
    assert admittance.height("left") > 0.0 > admittance.height("right")
    assert admittance.height("left") == pytest.approx(-admittance.height("right"))


def test_a_foot_without_contact_relaxes_to_the_plan():
    admittance = FootAdmittance(GAINS)
    admittance.rotation["left"][:] = [0.05, -0.05]
    measured = {s: (0.0, 0.0, 300.0) for s in SIDES}
    for _ in range(1000):
        admittance.update({"right": (0.0, 0.0, 300.0)}, measured)
    assert np.abs(admittance.rotation["left"]).max() < 1e-4


def test_negative_gain_is_rejected():
    with pytest.raises(ConfigError, match="tilt_kp"):
        ControllerConfig(tilt_kp=-1.0)


def test_pattern_samples_match_the_pattern_and_clamp_outside(robot, scene_model):
    qpos, _ = stand_at(scene_model, robot, (0.2, -0.1, 0.4), 0.0)
    pattern = stand_pattern(robot, qpos, 1.0)
    ref = sample_pattern(pattern, 0.25)
    assert len(ref) == 751
    assert ref.index(0.0) == 0 and ref.index(5.0) == 750 and ref.index(0.5) == 250
    np.testing.assert_allclose(ref.com[100], pattern.com(0.35))
    c, s = math.cos(0.4), math.sin(0.4)
    np.testing.assert_allclose(ref.foot_rotation["left"][0][:2, :2], [[c, -s], [s, c]])
    assert ref.contact["right"].all()


@pytest.fixture(scope="module")
def flat_scene():
    return build_scene()


def _stand(flat_scene, robot, config, push_newton, axis, seconds=3.0):
    """Stand ``seconds``, pushed 0.1 s at 0.5 s: (loop, fall message or None, start CoM, feet)."""
    loop = ClosedLoop(flat_scene, robot, config)
    qpos, feet = stand_at(flat_scene.model, robot, (0.0, 0.0, 0.0), 0.0)
    loop.reset(qpos, feet, sample_pattern(stand_pattern(robot, qpos, seconds), 0.0))
    body = flat_scene.model.body("upper_body").id
    start_com = loop.ground_truth_com()
    for _ in range(round(seconds * 1000)):
        loop.data.xfrc_applied[body, axis] = push_newton if 0.5 <= loop.time < 0.6 else 0.0
        loop.step()
        fallen = loop.fallen()
        if fallen:
            return loop, fallen, start_com, feet
    return loop, None, start_com, feet


@pytest.mark.parametrize(("push", "axis"), [(150.0, 1), (-150.0, 1), (200.0, 0)])
def test_stands_through_a_push_and_returns_upright(flat_scene, robot, push, axis):
    loop, fallen, start_com, feet = _stand(flat_scene, robot, ControllerConfig(), push, axis)
    assert fallen is None
    assert np.linalg.norm(loop.ground_truth_com()[:2] - start_com[:2]) < 0.01
    assert np.abs(loop.state.tilt).max() < np.deg2rad(1.0)
    for side in SIDES:  # the feet did not slide
        assert np.linalg.norm(loop.data.site(f"{side}_sole").xpos[:2] - feet[side].position[:2]) < SLIDE


def test_the_feedback_saves_a_forward_push_that_topples_the_position_controlled_robot(flat_scene, robot):
    _, fallen_without, _, _ = _stand(flat_scene, robot, ControllerConfig(**NO_FEEDBACK), 200.0, 0)
    assert fallen_without is not None
    _, fallen_with, _, _ = _stand(flat_scene, robot, ControllerConfig(), 200.0, 0)
    assert fallen_with is None


class _Contact:
    """The part of an EstimatedState that SupportOffsets reads."""

    def __init__(self, contact, foot_position):
        self.contact, self.foot_position = contact, foot_position


def test_a_foothold_error_shifts_the_ik_frame_and_fades_during_the_next_swing():
    support = SupportOffsets(decay_rate=5.0, dt=0.001)
    planned = {"left": (0.3, 0.09), "right": (0.0, -0.09)}
    both = {"left": np.array([0.3, 0.09, 0.0]), "right": np.array([0.004, -0.09, 0.0])}  # right 4 mm ahead
    # The right foot lifts and touches down 4 mm ahead; both feet carry the same load.
    support.update(_Contact({"left": True, "right": False}, both), planned, {"left": 600.0, "right": 0.0})
    support.update(_Contact({"left": True, "right": True}, both), planned, {"left": 300.0, "right": 300.0})
    assert support.offset["right"] == pytest.approx([0.004, 0.0])
    assert support.shift == pytest.approx([0.002, 0.0])
    # The left foot swings and lands 1 cm short of its planned foothold.
    support.update(_Contact({"left": False, "right": True}, both), planned, {"left": 0.0, "right": 600.0})
    assert support.shift == pytest.approx([0.004, 0.0])
    landed = dict(both, left=np.array([0.29, 0.09, 0.0]))
    support.update(_Contact({"left": True, "right": True}, landed), planned, {"left": 300.0, "right": 300.0})
    assert support.offset["left"] == pytest.approx([-0.01, 0.0])
    assert support.shift == pytest.approx([-0.003, 0.0])  # force-weighted mean of both offsets
    # On the left foot alone the IK frame carries that foot's error; the right foot's offset fades during
    # its swing, so its IK target (planned + offset - shift) lands it on its planned world position.
    for _ in range(1000):
        support.update(
            _Contact({"left": True, "right": False}, landed), planned, {"left": 600.0, "right": 0.0}
        )
    assert support.shift == pytest.approx([-0.01, 0.0])
    assert np.abs(support.offset["right"]).max() < 1e-4


def test_reset_starts_the_robot_at_rest_on_the_plan_with_its_soles_where_they_stood(flat_scene, robot):
    """The first sample's CoM 2 cm behind the keyframe's: MuJoCo starts in its IK solution, not at qpos."""
    loop = ClosedLoop(flat_scene, robot, ControllerConfig())
    qpos, feet = stand_at(flat_scene.model, robot, (0.0, 0.0, 0.0), 0.0)
    pattern = stand_pattern(robot, qpos, 1.0)
    reference = sample_pattern(pattern, 0.0)
    reference.com[:, 0] -= 0.02
    loop.reset(qpos, feet, reference)
    np.testing.assert_allclose(loop.ground_truth_com(), reference.com[0], atol=1e-6)
    for side, site in zip(SIDES, ("left_sole", "right_sole"), strict=True):
        np.testing.assert_allclose(loop.data.site(site).xpos, feet[side].position, atol=1e-6)
    assert not loop.data.qvel.any()
    np.testing.assert_allclose(loop.data.ctrl[loop.actuators], loop.controller.joint_targets_now())


def test_a_controller_output_without_its_reference_index_is_rejected():
    fields = {name: np.zeros(3) for name in ControllerOutput._fields if name != "reference_index"}
    with pytest.raises(TypeError, match="reference_index"):
        ControllerOutput(**fields)
    assert ControllerOutput(**fields, reference_index=7).reference_index == 7

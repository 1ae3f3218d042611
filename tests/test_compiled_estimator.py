"""The compiled estimator against SensorReader + StateEstimator on the ticks of a closed-loop walk."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from python_walk import PythonWalk

from lola_sim.control.compiled.estimator import EstimateArrays, estimator_arrays, run_estimate, run_reset
from lola_sim.control.sensors import SensorNoise
from lola_sim.world.model import build_joint_table
from planners.errors import ModelError, UsageError
from planners.robot import SIDES

TICKS = 1700
"""Closed-loop ticks of flat_walk [ms]: the weight shift, the first step's lift-off (0.83 s) and touch-down
(1.39 s), the right foot's roll onto its toe axis (1.55 s) and its flickering contact before lift-off."""
TOLERANCE = 1e-9


def _compared(state, frame, out):
    """(name, Python value, compiled value) of every estimate output."""
    pairs = [
        ("frame_q", frame.q, out.frame_q),
        ("frame_q_dot", frame.q_dot, out.frame_q_dot),
        ("q", state.q, out.q),
        ("base", state.base_position, out.base),
        ("base_rotation", state.base_rotation, out.base_rotation),
        ("base_velocity", state.base_velocity, out.base_velocity),
        ("angular_velocity", state.angular_velocity, out.angular_velocity),
        ("tilt", state.tilt, out.tilt),
        ("tilt_rate", state.tilt_rate, out.tilt_rate),
        ("com", state.com, out.com),
        ("com_velocity", state.com_velocity, out.com_velocity),
        ("zmp", state.zmp, out.zmp),
    ]
    for name in ("foot_position", "foot_rotation", "foot_force", "foot_torque"):
        pairs.append((name, np.array([getattr(state, name)[s] for s in SIDES]), getattr(out, name)))
    return pairs


@pytest.fixture(scope="module")
def walk(robot):
    """Walk flat_walk in the Python closed loop with the compiled estimator in lockstep; per tick, the
    largest difference per output, the contact flags of both and the compiled odometry's rolling points."""
    walk = PythonWalk(robot)
    loop, scene, feet = walk.loop, walk.scene, walk.feet
    joints = build_joint_table(scene.model, loop.controller.ik.kinematics.model)
    arrays = estimator_arrays(scene.model, joints, robot, model=loop.controller.ik.kinematics.model)
    out = EstimateArrays.allocate(len(joints), loop.controller.ik.kinematics.model.nq)
    soles = np.array([feet[s].position for s in SIDES])
    run_reset(arrays, out, loop.data.sensordata, loop.data.time, soles)
    diffs, contacts, points = [], [], []

    def record():
        diff = {}
        for name, a, b in _compared(loop.state, loop.frame, out):
            a = np.asarray(a, dtype=float)
            assert np.array_equal(np.isnan(a), np.isnan(b)), f"{name} NaN pattern at t={loop.time}"
            diff[name] = float(np.nan_to_num(np.abs(a - b)).max())
        diffs.append(diff)
        contacts.append(([loop.state.contact[s] for s in SIDES], out.contact.tolist()))
        points.append(arrays.point.copy())

    record()
    for _ in range(TICKS):
        walk.tick()
        run_estimate(arrays, out, loop.data.sensordata, loop.data.time)
        record()
    return diffs, contacts, np.array(points)


def test_contact_flags_equal_on_every_tick_through_lift_off_and_touch_down(walk):
    _, contacts, _ = walk
    assert len(contacts) == TICKS + 1
    for k, (python, compiled) in enumerate(contacts):
        assert python == compiled, f"tick {k}: Python {python}, compiled {compiled}"
    flags = np.array([python for python, _ in contacts])
    single = flags.sum(axis=1) == 1
    assert single.sum() > 100, "the walk should reach single support"
    changes = np.diff(flags.astype(int), axis=0)
    assert (changes == -1).any(), "a lift-off"
    assert (changes == 1).any(), "a touch-down"


def test_every_output_matches_the_python_estimator_to_1e_9(walk):
    diffs, _, _ = walk
    worst = {name: max(d[name] for d in diffs) for name in diffs[0]}
    assert len(worst) == 16
    bad = {name: value for name, value in worst.items() if not value <= TOLERANCE}
    assert not bad, f"outputs beyond {TOLERANCE}: {bad}"


def test_a_foot_rolls_over_to_its_toe_axis_during_the_walk(walk):
    """The heel-to-toe roll (the 2 mm hysteresis) happens, so the comparison above covers it."""
    _, _, points = walk
    assert (points == 1).any() and (points == 0).any()


@pytest.fixture(scope="module")
def joints(scene_model, pin_model):
    return build_joint_table(scene_model, pin_model)


def test_the_noise_settings_reach_the_arrays(scene_model, joints, robot, pin_model):
    """The noise itself is drawn per tick (tests/test_compiled_loop.py walks it against the Python reader)."""
    noise = SensorNoise(encoder_std=1e-4, gyro_std=5e-3, gyro_bias=(0.1, 0.2, 0.3), force_std=2.0)
    scale = estimator_arrays(scene_model, joints, robot, model=pin_model, noise=noise).noise_scale
    np.testing.assert_array_equal(scale, [0.0, 0.0, 2.0, 0.0, 1e-4, 0.0, 5e-3, 0.0, 0.1, 0.2, 0.3])
    ideal = estimator_arrays(scene_model, joints, robot, model=pin_model).noise_scale
    assert not ideal.any()


def test_an_imu_rotated_against_the_base_is_rejected(scene_model, joints, robot, pin_model):
    model = pin.Model(pin_model)
    imu = model.getFrameId("imu")
    frame = model.frames[imu]
    frame.placement = pin.SE3(pin.utils.rotate("z", 0.1), frame.placement.translation)
    model.frames[imu] = frame
    with pytest.raises(ModelError, match="IMU frame"):
        estimator_arrays(scene_model, joints, robot, model=model)


def test_estimate_before_reset_raises(scene_model, joints, robot, pin_model):
    arrays = estimator_arrays(scene_model, joints, robot, model=pin_model)
    out = EstimateArrays.allocate(len(joints), pin_model.nq)
    data = mujoco.MjData(scene_model)
    mujoco.mj_forward(scene_model, data)
    with pytest.raises(UsageError, match="before reset"):
        run_estimate(arrays, out, data.sensordata, data.time)

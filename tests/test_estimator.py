"""The state estimator against MuJoCo ground truth: CoM, base pose, contact and ZMP while swaying."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lola_sim.control.estimator import EstimatorConfig, StateEstimator
from lola_sim.control.measured_zmp import measured_zmp
from lola_sim.control.sensors import SensorReader
from lola_sim.world.model import build_joint_table
from planners.errors import ConfigError, UsageError
from planners.robot import SIDES

SWAY_AMPLITUDE = 0.06
"""Hip and ankle roll offset [rad] of the sway that shifts the weight from foot to foot."""
SWAY_FREQUENCY = 0.5
"""[Hz]."""


@pytest.fixture(scope="module")
def joints(scene_model, pin_model):
    return build_joint_table(scene_model, pin_model)


def _ground_truth_cop(model, data):
    """Centre of pressure (x, y) [m] of all floor contacts (ground truth ZMP on flat ground)."""
    moment, fz = np.zeros(2), 0.0
    for i in range(data.ncon):
        local = np.zeros(6)
        mujoco.mj_contactForce(model, data, i, local)
        normal_force = local[0] * data.contact[i].frame[2]  # the normal's z component times its force
        moment += normal_force * data.contact[i].pos[:2]
        fz += normal_force
    return moment / fz


def _sway(scene_model, joints, robot, seconds):
    """Run the robot swaying from foot to foot; yield (data, estimate) every tick with sensors current."""
    data = mujoco.MjData(scene_model)
    mujoco.mj_resetDataKeyframe(scene_model, data, scene_model.key("stand").id)
    mujoco.mj_forward(scene_model, data)
    reader, estimator = SensorReader(scene_model, joints), StateEstimator(robot, joints)
    estimator.reset(reader.read(data), {s: data.site(f"{s}_sole").xpos.copy() for s in SIDES})
    ctrl0 = data.ctrl.copy()
    roll = {s: (joints[f"{s}_hip_roll"].mj_actuator, joints[f"{s}_ankle_roll"].mj_actuator) for s in SIDES}
    for _ in range(int(seconds * 1000)):
        a = SWAY_AMPLITUDE * np.sin(2.0 * np.pi * SWAY_FREQUENCY * data.time)
        data.ctrl[:] = ctrl0
        for hip, ankle in roll.values():
            data.ctrl[hip], data.ctrl[ankle] = a, -a
        mujoco.mj_step(scene_model, data)
        mujoco.mj_forward(scene_model, data)
        yield data, estimator.update(reader.read(data))


def test_com_and_base_match_ground_truth_while_swaying(scene_model, joints, robot):
    com_err, base_err, tilt_err, single_support = 0.0, 0.0, 0.0, 0
    for data, est in _sway(scene_model, joints, robot, 3.0):
        com_err = max(com_err, np.linalg.norm(est.com - data.subtree_com[1]))
        base_err = max(base_err, np.linalg.norm(est.base_position - data.qpos[:3]))
        tilt_err = max(tilt_err, np.abs(est.base_rotation - data.xmat[1].reshape(3, 3)).max())
        single_support += sum(est.contact.values()) == 1
    assert single_support > 200, "the sway should lift a foot for a while"
    assert com_err < 0.01
    assert base_err < 0.01
    assert tilt_err < 1e-9


def test_measured_zmp_matches_the_contact_centre_of_pressure(scene_model, joints, robot):
    errors = [
        np.linalg.norm(est.zmp[:2] - _ground_truth_cop(scene_model, data))
        for k, (data, est) in enumerate(_sway(scene_model, joints, robot, 2.0))
        if k % 20 == 0 and k > 0
    ]
    assert len(errors) > 50
    # The foot's own weight (0.5 kg of 60 kg) sits below the sensor: a millimetre-level bias at most.
    assert max(errors) < 0.005


def test_contact_flags_follow_the_vertical_force_with_hysteresis(scene_model, joints, robot):
    cfg = EstimatorConfig()
    loaded, unloaded, lifted = 0, 0, 0
    for _, est in _sway(scene_model, joints, robot, 3.0):
        for s in SIDES:
            fz = est.foot_force[s][2]
            if fz > cfg.contact_on_force:
                assert est.contact[s], f"{s} foot carries {fz:.1f} N but is not in contact"
                loaded += 1
            elif fz < cfg.contact_off_force:
                assert not est.contact[s], f"{s} foot carries {fz:.1f} N but is in contact"
                unloaded += 1
            lifted += not est.contact[s]
    # Both branches must have been exercised: the sway loads both feet and lifts one for a while.
    assert loaded > 1000
    assert unloaded > 100
    assert lifted >= unloaded


def test_zmp_of_one_foot_is_its_centre_of_pressure():
    position = {"left": np.array([1.0, 2.0, 0.1])}
    force = {"left": np.array([0.0, 0.0, 100.0])}
    torque = {"left": np.array([5.0, -3.0, 0.0])}  # T_x = p_y F_z, T_y = -p_x F_z
    np.testing.assert_allclose(measured_zmp(position, force, torque, 1.0), [1.03, 2.05, 0.1])


def test_zmp_is_nan_without_contact_force():
    position = {"left": np.zeros(3)}
    assert np.isnan(measured_zmp(position, {"left": np.zeros(3)}, {"left": np.zeros(3)}, 1.0)).all()


def test_update_before_reset_is_an_error(scene_model, joints, robot):
    data = mujoco.MjData(scene_model)
    mujoco.mj_forward(scene_model, data)
    with pytest.raises(UsageError, match="before reset"):
        StateEstimator(robot, joints).update(SensorReader(scene_model, joints).read(data))


def test_bad_hysteresis_is_rejected():
    with pytest.raises(ConfigError, match="contact_off_force"):
        EstimatorConfig(contact_on_force=20.0, contact_off_force=30.0)

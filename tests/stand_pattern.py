"""Test helper: a Pattern that holds the ``stand`` pose (a stand-in for the planner in controller tests)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from planners.frames import mujoco_qpos_to_pinocchio
from planners.pattern import Pattern, TorsoHeightPlan
from planners.robot import SIDES, RobotDescription, load_pinocchio_model


class Constant:
    """A constant trajectory: value for nu = 0, zeros for every derivative."""

    def __init__(self, value):
        self.value = np.asarray(value, dtype=float)

    def __call__(self, t, nu=0):
        t = np.asarray(t, dtype=float)
        v = self.value if nu == 0 else np.zeros_like(self.value)
        return np.broadcast_to(v, t.shape + v.shape).copy()


def stand_pattern(
    robot: RobotDescription, qpos: np.ndarray, duration: float, zmp_offset=(0.0, 0.0)
) -> Pattern:
    """Hold the MuJoCo configuration ``qpos`` for ``duration`` [s]: its CoM, soles and heading.

    ``zmp_offset`` [m] shifts the reference ZMP away from the CoM's ground projection.
    """
    model = load_pinocchio_model(robot.model_path)
    data = model.createData()
    com = pin.centerOfMass(model, data, mujoco_qpos_to_pinocchio(qpos))
    pin.updateFramePlacements(model, data)
    feet = {s: data.oMf[model.getFrameId(f"{s}_sole")] for s in SIDES}
    rot = feet["left"].rotation
    yaw = math.atan2(rot[1, 0], rot[0, 0])
    torso_point = data.oMf[model.getFrameId("torso_point")].translation.copy()
    zmp = com[:2] + np.asarray(zmp_offset, dtype=float)
    return Pattern(
        steps=(),
        t_start=0.0,
        t_end=duration,
        t_replan=math.inf,
        foot_position={s: Constant(feet[s].translation) for s in SIDES},
        foot_yaw={s: Constant(yaw) for s in SIDES},
        foot_pitch={s: Constant(0.0) for s in SIDES},
        toe_angle={s: Constant(0.0) for s in SIDES},
        torso_point=Constant(torso_point),
        com=Constant(com),
        torso_yaw=Constant(yaw),
        zmp=Constant(zmp),
        contact_moments=Constant([0.0, 0.0]),
        torso_height=TorsoHeightPlan("constant", Constant(torso_point[2])),
        contact={s: Constant(1.0) for s in SIDES},
    )

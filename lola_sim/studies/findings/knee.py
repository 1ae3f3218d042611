"""Finding (b): the 2-D model's knee against the full 3-D IK stepping up, and the leg lengths behind it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from lola_sim.simulation.planner_only import plan_walk
from lola_sim.studies.findings import FindingError, planned_steps, step_window
from lola_sim.world.scenario import load_scenario
from planners.evaluation import evaluate_pattern
from planners.ik import WholeBodyIK
from planners.ik_config import IKConfig
from planners.kinematics import RobotKinematics
from planners.robot import SIDES, RobotDescription, describe_robot
from planners.torso.model2d import Model2D

PAPER_GAP = np.deg2rad(15.0)
"""The knee gap the paper reports stepping up onto the platform (Validation of kinematic model) [rad]."""


@dataclass(frozen=True)
class LegLengths:
    """Why the knees differ at one sample: the hip-ankle distance h of the 2-D model and of the 3-D IK.

    Both models turn h into the knee angle by the same law of cosines (Appendix, eqs. 1A-1C; in 3-D because
    the hip axes meet in one point and so do the ankle axes), so a knee gap is a gap in h. In the 2-D model
    the hip centre sits a fixed ``hip_drop_2d`` below the torso point r_b = (x_b, z_b) and in the sagittal
    plane of the ankle; in 3-D the pelvis joints, the upper body's tilt and the lateral offset change h.
    """

    h_2d: float
    """Hip-ankle distance of the 2-D model [m] (from its knee angle)."""
    h_3d: float
    """|hip centre - ankle centre| of the 3-D IK [m]."""
    hip_drop_2d: float
    """Torso point above the hip centre in the 2-D model [m] (a constant of the model)."""
    hip_drop_3d: float
    """Torso point z minus hip centre z in the 3-D IK [m] (pelvis roll and yaw, upper-body tilt)."""
    torso_point_below_plan: float
    """z_b minus the 3-D torso point's z [m] (the 3-D IK tracks the three-mass CoM, not r_b)."""
    lateral: float
    """Hip centre to ankle centre across the foot's heading in 3-D [m] (the 2-D model has none)."""
    needed_for_paper_gap: float
    """How much shorter than ``h_2d`` h must be for a 3-D knee :data:`PAPER_GAP` more bent [m]."""
    pelvis_roll_for_paper_gap: float
    """Pelvis roll that lowers this hip centre (upper body upright) by ``needed_for_paper_gap`` [rad]."""
    pelvis_roll_limit: float
    """The model's hardware limit of the pelvis roll in that direction [rad]."""


@dataclass(frozen=True)
class KneeModelGap:
    """Finding (b): 2-D model knee against the full 3-D IK of the planned pattern while stepping up."""

    joint: str
    t: float
    max_abs_difference: float
    """max |q_2d - q_3d| over both knees in the window [rad]."""
    difference: float
    """q_2d - q_3d there [rad]; < 0: the 2-D knee nearer its lower (stretched) limit (paper: conservative)."""
    share_2d_below: float
    """Share of the window's samples (both knees) with q_2d < q_3d [-]."""
    pelvis_roll_max: float
    """Largest |pelvis_roll| of the 3-D IK [rad] (the paper credits hip and pelvis DoF for the gap)."""
    pelvis_yaw_max: float
    """Largest |pelvis_yaw| of the 3-D IK [rad]."""
    hip_roll_max: float
    """Largest |hip_roll| of the 3-D IK, both legs [rad]."""
    torso_height_error_max: float
    """Largest |z of the 3-D torso point - z_b| [m] (the IK tracks the three-mass CoM, not r_b)."""
    converged: bool
    legs: LegLengths
    """The hip-ankle distances at ``t`` for ``joint``'s leg."""


#: The 3-D models finding (b) compares the 2-D model with: label -> whole-body IK settings.
#: "null space": the redundancy resolved as Lola's IK does (pelvis free, leg joint-limit avoidance);
#: "posture held": the 1 kHz controller's square IK (pelvis, arms and head held at the stand posture).
KNEE_IK_VARIANTS: dict[str, IKConfig] = {
    "null space": IKConfig(null_space=True),
    "posture held": IKConfig(),
}


def knee_model_gap(
    scenario: str = "platform_12_5", method: str = "on", dt: float = 0.01, ik_config: IKConfig | None = None
) -> KneeModelGap:
    """Finding (b): max |q_2d - q_3d| of the knees stepping up, on the planned patterns (planner only).

    Args:
        ik_config: the 3-D IK (default: ``KNEE_IK_VARIANTS["null space"]``).

    Raises:
        FindingError: the scenario has no step up.
    """
    robot = describe_robot()
    walk = plan_walk(load_scenario(scenario), method)
    up = {s.index for s in step_window(planned_steps(walk), 1.0)[2]}
    config = KNEE_IK_VARIANTS["null space"] if ik_config is None else ik_config
    ik, names = WholeBodyIK(robot, config), robot.joint_names
    best, below, total, pelvis, yaw, hip, dz, converged = None, 0, 0, 0.0, 0.0, 0.0, 0.0, True
    for pattern in walk.patterns:
        step = pattern.steps[0]
        if step.index not in up:
            continue
        ev = evaluate_pattern(pattern, robot, step.t_start, step.t_end, dt=dt, ik=ik)
        d: dict[str, Any] = dict(pattern.torso_height.diagnostics)
        converged &= ev.converged
        pelvis = max(
            pelvis, float(np.abs(ev.joint_angles[:, names.index(robot.pelvis_joints["roll"])]).max())
        )
        yaw = max(yaw, float(np.abs(ev.joint_angles[:, names.index(robot.pelvis_joints["yaw"])]).max()))
        for side in SIDES:
            knee = robot.leg_joint(side, "knee")
            q3 = ev.joint_angles[:, names.index(knee)]
            q2 = np.interp(ev.times, d["t"], d["q_2d"][knee])
            diff = q2 - q3
            hip_roll = robot.leg_joint(side, "hip_roll")
            hip = max(hip, float(np.abs(ev.joint_angles[:, names.index(hip_roll)]).max()))
            below, total = below + int((diff < 0.0).sum()), total + diff.size
            k = int(np.argmax(np.abs(diff)))
            if best is None or abs(diff[k]) > best[2]:
                t = float(ev.times[k])
                z_b = float(pattern.torso_height.z_b(t))
                legs = leg_lengths(robot, ik.kinematics, ev.configurations[k], side, float(q2[k]), z_b)
                best = (knee, t, abs(float(diff[k])), float(diff[k]), legs)
        z3 = np.array([ik.kinematics.torso_point(q)[2] for q in ev.configurations])
        dz = max(dz, float(np.abs(z3 - np.asarray(pattern.torso_height.z_b(ev.times))).max()))
    if best is None:
        raise FindingError(f"findings: {scenario} with '{method}' has no step up to measure the knee on")
    joint, t, gap, difference, legs = best
    return KneeModelGap(
        joint, t, gap, difference, below / total, pelvis, yaw, hip, dz, bool(converged), legs
    )  # fmt: skip


def leg_lengths(
    robot: RobotDescription, kinematics: RobotKinematics, q: np.ndarray, side: str, knee_2d: float, z_b: float
) -> LegLengths:
    """:class:`LegLengths` of ``side``'s leg at the 3-D configuration ``q`` whose 2-D knee is ``knee_2d``
    [rad], the planned torso height there being ``z_b`` [m]."""
    model2d = Model2D(robot)
    l1, l2 = model2d.l1, model2d.l2

    def h_of(knee: float) -> float:  # law of cosines, knee = 0 stretched (eqs. 1A-1C solved for h)
        return float(np.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * np.cos(knee)))

    hip = kinematics.hip_position(q, side)
    sole = kinematics.sole_pose(q, side)
    ankle = sole.translation + sole.rotation @ np.array([0.0, 0.0, robot.ankle_height])
    heading = sole.rotation[:2, 0] / np.linalg.norm(sole.rotation[:2, 0])
    leg = hip - ankle
    lateral = float(leg[0] * -heading[1] + leg[1] * heading[0])
    torso_z = float(kinematics.torso_point(q)[2])
    needed = h_of(knee_2d) - h_of(knee_2d + PAPER_GAP)
    roll, limit = _pelvis_roll_lowering(robot, kinematics, side, needed)
    return LegLengths(
        h_of(knee_2d), float(np.linalg.norm(leg)), model2d.hip_drop, torso_z - float(hip[2]), z_b - torso_z,
        abs(lateral), needed, roll, limit,
    )  # fmt: skip


def _pelvis_roll_lowering(
    robot: RobotDescription, kinematics: RobotKinematics, side: str, drop: float
) -> tuple[float, float]:
    """Smallest pelvis roll [rad] that lowers ``side``'s hip centre by ``drop`` [m] (upper body upright, all
    other joints zero), and the hardware limit in that direction [rad]; NaN roll if no roll does."""
    model = kinematics.model
    q0 = pin.neutral(model)
    joint = model.getJointId(robot.pelvis_joints["roll"])
    data = model.createData()
    pin.forwardKinematics(model, data, q0)
    placement = data.oMi[joint]
    axis = placement.rotation @ np.asarray(data.joints[joint].S).reshape(6)[3:6]  # angular part, in world
    offset = kinematics.hip_position(q0, side) - placement.translation
    angles = np.linspace(-np.pi / 2.0, np.pi / 2.0, 18001)
    lowered = np.array([offset[2] - (pin.exp3(axis * a) @ offset)[2] for a in angles])
    ok = lowered >= drop - 1e-12  # a grid of 0.01 deg
    i = robot.joint_index(robot.pelvis_joints["roll"])
    if not ok.any():
        return float("nan"), float(robot.hardware_limits.upper[i])
    roll = float(angles[ok][np.argmin(np.abs(angles[ok]))])
    limit = robot.hardware_limits.upper[i] if roll > 0.0 else robot.hardware_limits.lower[i]
    return roll, float(limit)

"""The 1 kHz whole-body IK step (planners.ik.WholeBodyIK.track) in Numba: tasks, Cholesky solve, clamp."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lola_sim.control.compiled.kernels import kernel, numba_global
from lola_sim.control.compiled.tree import (
    build_tree,
    com_jacobian,
    forward_kinematics,
    frame_jacobian_lwa,
    frame_pose,
    integrate,
)
from planners.errors import ConfigError, ModelError, NumericalError
from planners.ik_config import IKConfig
from planners.ik_tasks import POSTURE_START, TASK_ROWS, TaskStack
from planners.kinematics import RobotKinematics
from planners.robot import SIDES, RobotDescription

#: Numba's unsigned 64-bit integer (the loop counters of :func:`cholesky_solve` and :func:`ik_track`).
uint64 = numba_global("uint64", lambda nb: nb.uint64)

#: Pinocchio's log3 thresholds: machine epsilon and its Taylor precision of degree 2, eps^(1/3).
_EPS, _PREC = float(np.finfo(float).eps), float(np.finfo(float).eps) ** (1.0 / 3.0)


#: Frames of the IK's tree, in this order: the upper body, then the soles in SIDES order.
def ik_frames(robot: RobotDescription) -> tuple[str, ...]:
    """The frames the compiled IK poses: the base frame, then the two soles."""
    return (robot.base_frame, *(f"{s}_sole" for s in SIDES))


_TOE_ROW = TASK_ROWS[-1][1]  # the first toe row; from here on every row of Jw is a constant unit row


class IKArrays(NamedTuple):
    """Everything :func:`ik_track` needs besides the targets (Python side; pass the fields in this order).

    The :class:`~lola_sim.control.compiled.tree.KinematicTree` fields (frames :func:`ik_frames`); ``sqrt_w``
    and ``inv_sqrt_w`` (30,) the row weights' square roots and their inverses (TaskStack); ``toe_q`` (2,) and
    ``posture_q`` (10,) the q indices of the toe and posture joints, ``stand_posture`` (10,) the latter's
    ``stand`` angles [rad]; ``joint_q``, ``joint_v`` (24,) the q and v indices of the joints and ``lower``,
    ``upper`` (24,) their clamp (``IKConfig.clamp_limits``) [rad] (``robot.joint_names`` order);
    IKConfig's ``damping``, ``error_damping`` [-] and ``max_step`` [rad or m]. Work: joint placements ``oR``,
    ``op``, subtree masses, frame poses ``pose_R`` (3, 3, 3), ``pose_p`` (3, 3), task error ``e`` and
    weighted error ``ew`` (30,), weighted Jacobian ``Jw`` (30, nv; toe and posture rows constant), normal
    matrix ``A`` (nv, nv; upper triangle), right-hand side / step ``b`` (nv,).
    """

    parent: np.ndarray
    axis: np.ndarray
    q_index: np.ndarray
    v_index: np.ndarray
    placement_R: np.ndarray
    placement_p: np.ndarray
    mass: np.ndarray
    lever: np.ndarray
    frame_joint: np.ndarray
    frame_R: np.ndarray
    frame_p: np.ndarray
    sqrt_w: np.ndarray
    inv_sqrt_w: np.ndarray
    toe_q: np.ndarray
    posture_q: np.ndarray
    stand_posture: np.ndarray
    joint_q: np.ndarray
    joint_v: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    damping: float
    error_damping: float
    max_step: float
    oR: np.ndarray
    op: np.ndarray
    sub_mass: np.ndarray
    sub_moment: np.ndarray
    pose_R: np.ndarray
    pose_p: np.ndarray
    e: np.ndarray
    ew: np.ndarray
    Jw: np.ndarray
    A: np.ndarray
    b: np.ndarray


def ik_arrays(robot: RobotDescription, config: IKConfig) -> IKArrays:
    """The arrays of :class:`~planners.ik.WholeBodyIK` (``robot``, ``config``) for :func:`ik_track`.

    Raises:
        ConfigError: ``config.null_space`` (not compiled), ``damping`` not > 0 (the Cholesky solve needs a
            positive definite matrix).
        ModelError: the MJCF lacks a frame or joint the tasks use, the upper body is not the free-flyer
            joint frame, a joint is not RX/RY/RZ.
    """
    if config.null_space:
        raise ConfigError(
            "IKConfig", "null_space", "True: not compiled", "False; planners.ik.WholeBodyIK has it"
        )
    if not config.damping > 0.0:
        raise ConfigError("IKConfig", "damping", f"got {config.damping} for the compiled step", "> 0")
    kin = RobotKinematics(robot)
    tasks = TaskStack(kin, config)
    torso = kin.model.frames[kin.upper_body_frame]
    if torso.parentJoint != kin.base_joint_id or not torso.placement.isIdentity():
        problem = f"frame '{robot.base_frame}' must be the free-flyer joint frame, identity placement"
        raise ModelError(str(robot.model_path), "", "", problem=problem)
    frames = ik_frames(robot)
    tree = build_tree(kin.model, frames)
    knees = {robot.leg_joint(s, "knee") for s in SIDES}
    lower, upper = config.clamp_limits(
        robot.joint_names, robot.hardware_limits.lower, robot.hardware_limits.upper, knees
    )
    nj, nv, n_rows = len(tree.parent), kin.nv, tasks.n_rows
    return IKArrays(
        *tree,
        sqrt_w=tasks.sqrt_w.copy(),
        inv_sqrt_w=tasks.inv_sqrt_w.copy(),
        toe_q=kin.joint_q_index[tasks.toe_joints].astype(np.int64) if robot.has_toe else np.full(2, -1),
        posture_q=kin.joint_q_index[tasks.posture_joints].astype(np.int64),
        stand_posture=tasks.stand_posture.copy(),
        joint_q=kin.joint_q_index.astype(np.int64),
        joint_v=kin.joint_v_index.astype(np.int64),
        lower=lower,
        upper=upper,
        damping=float(config.damping),
        error_damping=float(config.error_damping),
        max_step=float(config.max_step),
        oR=np.empty((nj, 3, 3)),
        op=np.empty((nj, 3)),
        sub_mass=np.empty(nj),
        sub_moment=np.empty((nj, 3)),
        pose_R=np.empty((len(frames), 3, 3)),
        pose_p=np.empty((len(frames), 3)),
        e=np.zeros(n_rows),
        ew=np.zeros(n_rows),
        Jw=tasks.Jw.copy(),  # toe and posture rows set; the others are written every step
        A=np.zeros((nv, nv)),
        b=np.zeros(nv),
    )


@kernel
def log3_error(target, R, e, row) -> None:
    """``e[row:row + 3] = log3(target R^T)`` [rad] (world axes), as Pinocchio's log3: the product's first
    two columns renormalized, a Taylor series near 0 and the axis from the diagonal near pi."""
    M00 = target[0, 0] * R[0, 0] + target[0, 1] * R[0, 1] + target[0, 2] * R[0, 2]
    M10 = target[1, 0] * R[0, 0] + target[1, 1] * R[0, 1] + target[1, 2] * R[0, 2]
    M20 = target[2, 0] * R[0, 0] + target[2, 1] * R[0, 1] + target[2, 2] * R[0, 2]
    M01 = target[0, 0] * R[1, 0] + target[0, 1] * R[1, 1] + target[0, 2] * R[1, 2]
    M11 = target[1, 0] * R[1, 0] + target[1, 1] * R[1, 1] + target[1, 2] * R[1, 2]
    M21 = target[2, 0] * R[1, 0] + target[2, 1] * R[1, 1] + target[2, 2] * R[1, 2]
    n0 = np.sqrt(M00 * M00 + M10 * M10 + M20 * M20)
    n1 = np.sqrt(M01 * M01 + M11 * M11 + M21 * M21)
    a0, a1, a2 = M00 / n0, M10 / n0, M20 / n0
    b0, b1, b2 = M01 / n1, M11 / n1, M21 / n1
    c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0  # col2 = col0 x col1
    a0, a1, a2 = b1 * c2 - b2 * c1, b2 * c0 - b0 * c2, b0 * c1 - b1 * c0  # col0 = col1 x col2
    tr = a0 + b1 + c2  # the renormalized Rn has the columns a, b, c
    cos_value = (tr - 1.0) / 2.0
    if cos_value >= -1.0 + _PREC:
        expansion = np.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
        theta = np.arccos(cos_value) if tr <= 3.0 - _PREC else expansion
        u0, u1, u2 = 0.5 * (b2 - c1), 0.5 * (c0 - a2), 0.5 * (a1 - b0)  # unSkew(Rn)
        n2 = u0 * u0 + u1 * u1 + u2 * u2
        t = theta / np.sin(theta) if theta >= _PREC else 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0
        e[row], e[row + 1], e[row + 2] = t * u0, t * u1, t * u2
        return
    # near pi: the axis from the largest of 2 Rn_kk - tr + 1 (Pinocchio's compute_theta_axis)
    v0, v1, v2 = 2.0 * a0 - tr + 1.0, 2.0 * b1 - tr + 1.0, 2.0 * c2 - tr + 1.0
    k = (0 if v0 >= v2 else 2) if v0 >= v1 else (1 if v1 >= v2 else 2)
    Rn = ((a0, b0, c0), (a1, b1, c1), (a2, b2, c2))
    i1, i2 = (k + 1) % 3, (k + 2) % 3
    val = v0 if k == 0 else (v1 if k == 1 else v2)
    s = np.sqrt(val + _EPS + _EPS * _EPS) * (1.0 if Rn[i2][i1] >= Rn[i1][i2] else -1.0)
    h = 1.0 / (2.0 * s)
    x0, x1, x2 = s / 2.0, h * (Rn[i1][k] + Rn[k][i1]), h * (Rn[i2][k] + Rn[k][i2])
    w = h * (Rn[i2][i1] - Rn[i1][i2])
    norm = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    theta = 2.0 * np.arctan2(norm, w)
    e[row + k], e[row + i1], e[row + i2] = theta * (x0 / norm), theta * (x1 / norm), theta * (x2 / norm)


@kernel
def cholesky_solve(A, b) -> None:
    """Solve ``A x = b`` in place (``b`` becomes x) for a symmetric positive definite ``A`` (n, n) given by
    its upper triangle, overwritten by U (``A = U^T U``); row-oriented, four rows of U per pass (uint64
    loop ranges: no negative-index wraparound, so that LLVM vectorizes them).

    Raises:
        NumericalError: a pivot is not > 0 (``A`` not positive definite, or NaN).
    """
    n = A.shape[0]
    un = uint64(n)
    for j in range(n):
        uj = uint64(j)
        k = 0
        while k + 4 <= j:  # row j -= rows k..k+3 of U times their column-j entries
            u0, u1, u2, u3 = A[k, j], A[k + 1, j], A[k + 2, j], A[k + 3, j]
            for i in range(uj, un):
                A[j, i] -= (A[k, i] * u0 + A[k + 1, i] * u1) + (A[k + 2, i] * u2 + A[k + 3, i] * u3)
            k += 4
        while k < j:
            u0 = A[k, j]
            for i in range(uj, un):
                A[j, i] -= A[k, i] * u0
            k += 1
        d = A[j, j]
        if not d > 0.0:
            raise NumericalError("the IK normal matrix is not positive definite")
        d = np.sqrt(d)
        A[j, j] = d
        for i in range(uj + uint64(1), un):
            A[j, i] /= d
    for k in range(n):  # U^T y = b
        b[k] /= A[k, k]
        yk = b[k]
        for i in range(uint64(k) + uint64(1), un):
            b[i] -= A[k, i] * yk
    for i in range(n - 1, -1, -1):  # U x = y
        s = b[i]
        for k in range(i + 1, n):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]


@kernel
def ik_track(
    parent, axis, q_index, v_index, placement_R, placement_p, mass, lever, frame_joint, frame_R, frame_p,
    sqrt_w, inv_sqrt_w, toe_q, posture_q, stand_posture, joint_q, joint_v, lower, upper,
    damping, error_damping, max_step,
    oR, op, sub_mass, sub_moment, pose_R, pose_p, e, ew, Jw, A, b,
    q, com_target, torso_R, foot_position, foot_rotation, toe_angle, q_out,
) -> float:  # fmt: skip
    """One damped Gauss-Newton step from ``q`` (nq,) into ``q_out`` (nq, not ``q``): WholeBodyIK.track.

    Targets (world): ``com_target`` (3,) [m], upper-body rotation ``torso_R`` (3, 3), sole positions
    ``foot_position`` (2, 3) [m] and rotations ``foot_rotation`` (2, 3, 3) (SIDES order), ``toe_angle``
    (2,) [rad]; the posture rows keep the ``stand`` posture. Rows as planners.ik_tasks.TASK_ROWS.
    ``dv = (Jw^T Jw + lambda I)^-1 Jw^T ew``, ``lambda = damping + error_damping ew.ew``, scaled to
    ``max_step``, integrated, the 24 joints clamped to [lower, upper]. Returns the linearized residual
    ``max |(ew - Jw dv) / sqrt_w|`` [m or rad] with dv the step taken (clamp included).

    Raises:
        NumericalError: the task error is not finite.
    """
    nv, n_rows, un = A.shape[0], e.shape[0], uint64(A.shape[0])
    forward_kinematics(parent, axis, q_index, placement_R, placement_p, q, oR, op)
    com_jacobian(parent, axis, v_index, mass, lever, oR, op, sub_mass, sub_moment, Jw[0:3])
    for a in range(3):
        e[a] = com_target[a] - sub_moment[0, a] / sub_mass[0]
    for f in range(3):
        frame_pose(frame_joint, frame_R, frame_p, oR, op, f, pose_R[f], pose_p[f])
    # upper body = free-flyer frame: its rotation Jacobian is R in the base angular columns (rows 3-5)
    log3_error(torso_R, pose_R[0], e, 3)
    for a in range(3):
        for c in range(3):
            Jw[3 + a, v_index[1] + 3 + c] = pose_R[0, a, c]
    for s in range(2):  # soles: position rows, then rotation rows
        row, f = 6 + 6 * s, 1 + s
        for a in range(3):
            e[row + a] = foot_position[s, a] - pose_p[f, a]
        log3_error(foot_rotation[s], pose_R[f], e, row + 3)
        frame_jacobian_lwa(parent, axis, v_index, frame_joint[f], pose_p[f], oR, op, Jw[row : row + 6])
        e[_TOE_ROW + s] = toe_angle[s] - q[toe_q[s]] if toe_q[s] >= 0 else 0.0  # -1: no toe joint
    for k in range(posture_q.shape[0]):
        e[POSTURE_START + k] = stand_posture[k] - q[posture_q[k]]
    for r in range(_TOE_ROW):  # weight the rows written here (toe and posture rows are constant)
        w = sqrt_w[r]
        for c in range(nv):
            Jw[r, c] *= w
    weighted = 0.0
    for r in range(n_rows):
        ew[r] = e[r] * sqrt_w[r]
        weighted += ew[r] * ew[r]
    if not np.isfinite(weighted):
        raise NumericalError("IK targets give a non-finite task error")
    # A = Jw^T Jw + lambda I (upper triangle), b = Jw^T ew: sums of the rows' outer products, three rows per
    # pass up to the toe rows, then the unit rows (toes, posture) one by one
    diagonal = damping + error_damping * weighted
    for i in range(nv):
        b[i], A[i, i] = 0.0, diagonal
        for j in range(uint64(i) + uint64(1), un):
            A[i, j] = 0.0
    for r in range(0, _TOE_ROW, 3):
        e0, e1, e2 = ew[r], ew[r + 1], ew[r + 2]
        for i in range(nv):
            x0, x1, x2 = Jw[r, i], Jw[r + 1, i], Jw[r + 2, i]
            if x0 != 0.0 or x1 != 0.0 or x2 != 0.0:
                b[i] += (x0 * e0 + x1 * e1) + x2 * e2
                for j in range(uint64(i), un):
                    A[i, j] += (x0 * Jw[r, j] + x1 * Jw[r + 1, j]) + x2 * Jw[r + 2, j]
    for r in range(_TOE_ROW, n_rows):
        for i in range(nv):
            if Jw[r, i] != 0.0:
                b[i] += Jw[r, i] * ew[r]
                for j in range(uint64(i), un):
                    A[i, j] += Jw[r, i] * Jw[r, j]
    cholesky_solve(A, b)
    peak = 0.0
    for i in range(nv):
        peak = max(peak, abs(b[i]))
    if peak > max_step:
        scale = max_step / peak
        for i in range(nv):
            b[i] *= scale
    integrate(q, b, q_out)
    for k in range(joint_q.shape[0]):
        n = joint_q[k]
        if q_out[n] > upper[k]:
            q_out[n] = upper[k]
        if q_out[n] < lower[k]:
            q_out[n] = lower[k]
        b[joint_v[k]] = q_out[n] - q[n]  # the step taken on the joint (revolute: the angle change)
    residual = 0.0
    for r in range(n_rows):
        s = ew[r]
        for c in range(nv):
            s -= Jw[r, c] * b[c]
        x = abs(s * inv_sqrt_w[r])
        residual = x if x > residual or x != x else residual  # a NaN stays (as np.maximum.reduce)
    return residual

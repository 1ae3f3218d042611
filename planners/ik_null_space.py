"""Redundancy resolution of the whole-body IK: a secondary cost minimized in the null space of the tasks."""

from __future__ import annotations

import numpy as np

from .kinematics import RobotKinematics
from .robot import SIDES


class NullSpaceStep:
    """The step of ``IKConfig(null_space=True)`` (planners/ik.py): the task rows as (LM-damped) constraints,
    the secondary cost minimized in their null space.

    The secondary cost: the posture of the given posture joints (``posture_weight``, the pelvis joints
    ``pelvis_weight``) plus joint-limit avoidance of the 12 leg joints below the toes,
    ``limit_avoidance_weight * ((q - q_mid) / range)^2`` with the hardware ranges. Its rows are joint rows,
    so they and the Hessian H = J2^T J2 + damping I are constant. Each step solves the KKT system

        [[H, J1^T], [J1, -delta I]] [dv; -lambda] = [J2^T e2; e1]

    (all rows weighted), with ``delta`` the Levenberg-Marquardt term of the task rows, so the tasks are met
    exactly at convergence and damped far from it, like the square system of planners.ik.WholeBodyIK.
    """

    def __init__(
        self,
        kin: RobotKinematics,
        posture_joints: np.ndarray,
        toe_joints: np.ndarray,
        n_task_rows: int,
        *,
        posture_weight: float,
        pelvis_weight: float,
        limit_avoidance_weight: float,
        damping: float,
    ):
        """Build the constant secondary rows and the KKT work arrays.

        Args:
            kin: the IK's kinematics (joint coordinate indices, nv).
            posture_joints: indices (``robot.joint_names`` order) of the posture joints; the secondary
                error's first rows, in this order.
            toe_joints: indices of the toe joints (tasks, left out of the limit avoidance).
            n_task_rows: rows of the task Jacobian the constraints take.
        """
        from scipy.linalg import solve  # here, not at import: only this IK needs SciPy (planners/lapack.py)

        self._solve_kkt = solve
        robot = kin.robot
        toes = set(np.asarray(toe_joints).tolist())
        legs = np.array([i for s in SIDES for i in robot.leg_joint_indices(s) if i not in toes], dtype=int)
        pelvis = _pelvis_joints(kin)
        posture_w = [pelvis_weight if i in pelvis else posture_weight for i in posture_joints]
        lower, upper = robot.hardware_limits.lower[legs], robot.hardware_limits.upper[legs]
        self._n_posture = len(posture_joints)
        self._leg_q = kin.joint_q_index[legs]
        self._leg_mid = 0.5 * (lower + upper)
        self._sqrt_w2 = np.sqrt(np.concatenate([posture_w, limit_avoidance_weight / (upper - lower) ** 2]))
        n2, n1, nv = self._sqrt_w2.size, n_task_rows, kin.nv
        columns = np.concatenate([kin.joint_v_index[posture_joints], kin.joint_v_index[legs]])
        self._J2w = np.zeros((n2, nv))
        self._J2w[np.arange(n2), columns] = self._sqrt_w2
        self._e2 = np.empty(n2)
        n = nv + n1
        self._nv = nv
        self._K = np.zeros((n, n))
        self._K[:nv, :nv] = self._J2w.T @ self._J2w + damping * np.eye(nv)
        self._K_delta = self._K.reshape(-1)[nv * n + nv :: n + 1]  # a view of the lower-right diagonal
        self._rhs = np.empty(n)

    def solve(
        self, J1w: np.ndarray, e1w: np.ndarray, e_posture: np.ndarray, q: np.ndarray, delta: float
    ) -> np.ndarray:
        """The step dv (nv,) for the weighted task rows ``J1w``, ``e1w``, the posture error ``e_posture``
        (target - q of the posture joints [rad]) at ``q`` and the task damping ``delta``."""
        nv, K, rhs, e2 = self._nv, self._K, self._rhs, self._e2
        e2[: self._n_posture] = e_posture
        np.subtract(self._leg_mid, q[self._leg_q], out=e2[self._n_posture :])
        e2 *= self._sqrt_w2
        K[nv:, :nv] = J1w
        K[:nv, nv:] = J1w.T
        self._K_delta[:] = -delta
        np.dot(self._J2w.T, e2, out=rhs[:nv])
        rhs[nv:] = e1w
        try:
            return self._solve_kkt(K, rhs, assume_a="sym", check_finite=False)[:nv]
        except np.linalg.LinAlgError:  # only without damping: a singular system, minimum-norm step
            return np.linalg.lstsq(K, rhs, rcond=None)[0][:nv]


def _pelvis_joints(kin) -> set[int]:
    """Indices (``robot.joint_names`` order) of the joints between the floating base and the hips
    (``RobotDescription.pelvis_joints``: Lola's pelvis yaw and roll; none on Talos)."""
    robot = kin.robot
    return {robot.joint_index(n) for n in robot.pelvis_joints.values()}

"""One step of the whole-body IK: damped Gauss-Newton on the configuration manifold, joints clamped."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .errors import ModelError, NumericalError
from .ik_config import IKConfig
from .ik_null_space import NullSpaceStep
from .ik_tasks import POSTURE_START, TaskStack
from .kinematics import RobotKinematics
from .lapack import posv_lower_bound
from .robot import SIDES, RobotDescription

#: ``ndarray.max`` without its Python-level wrapper (the tick calls it twice).
_max = np.maximum.reduce


class GaussNewtonStep:
    """The step of :class:`~planners.ik.WholeBodyIK` from the task stack's last linearization.

    ``dv = (J^T W J + lambda I)^-1 J^T W e`` by one Cholesky solve, with the Levenberg-Marquardt damping
    ``lambda = damping + error_damping * e^T W e``; with ``IKConfig.null_space`` the KKT step of
    :class:`~planners.ik_null_space.NullSpaceStep` instead (the task rows met, the secondary cost minimized
    in their null space). Then ``dv`` is scaled down to ``max_step``, ``q <- integrate(q, dv)`` and the 24
    joint angles are clamped to the hardware limits (the base coordinates never are).
    """

    def __init__(self, kin: RobotKinematics, tasks: TaskStack, config: IKConfig):
        """Build the work arrays of the normal equations (or of the null-space step) and the joint limits.

        Args:
            kin: the IK's kinematics (model, joint coordinate indices, hardware limits).
            tasks: the task stack whose ``e`` and ``Jw`` each step reads.
            config: damping, ``max_step`` and the null-space weights.

        Raises:
            ModelError: the joint coordinates of ``q`` or ``v`` are not one contiguous block in one order.
        """
        robot, nv, c = kin.robot, kin.nv, config
        self._model = kin.model
        self._tasks = tasks
        # The task stack's arrays (written in place by it), read by every step.
        self._e, self._Jw, self._sqrt_w, self._inv_sqrt_w = tasks.e, tasks.Jw, tasks.sqrt_w, tasks.inv_sqrt_w
        # Hardware limits in the order of the joint coordinates in q (a contiguous block, clamped as a view).
        self._joint_slice = _contiguous_slice(kin.joint_q_index, robot)
        order = np.argsort(kin.joint_q_index)
        hw = robot.hardware_limits
        knees = {robot.leg_joint(s, "knee") for s in SIDES}
        lower, upper = c.clamp_limits(robot.joint_names, hw.lower, hw.upper, knees)
        self._lower, self._upper = lower[order].copy(), upper[order].copy()
        self._max_step = c.max_step
        self._ew = np.empty(tasks.n_rows)
        self._r = np.empty(tasks.n_rows)
        self._A = np.empty((nv, nv))
        # A is symmetric: A.T is the same matrix in Fortran order, which LAPACK takes without a copy (its
        # lower triangle, lower=1, holds the upper triangle of A).
        self._A_fortran = self._A.T
        self._A_diagonal = self._A.reshape(-1)[:: nv + 1]  # a view of A's diagonal
        self._b = np.empty(nv)  # J^T W e, overwritten in place by the step dv
        # dposv on A (lower triangle of A.T) and b in place, its ctypes arguments built once
        self._posv = posv_lower_bound(self._A_fortran, self._b)
        self._abs_dv = np.empty(nv)
        self._damping, self._error_damping = c.damping, c.error_damping
        # The joint velocity coordinates, contiguous and in the order of the joint coordinates in q: the step
        # actually taken on a joint is then the change of its angle (for linearized_residual).
        self._joint_v_slice = _contiguous_slice(kin.joint_v_index, robot)
        if not np.array_equal(np.argsort(kin.joint_v_index), order):
            problem = "the joint coordinates of q and v are not in the same order"
            raise ModelError(str(robot.model_path), "", "", problem=problem)
        self._null_space = c.null_space
        self._null_space_step_solver = (
            NullSpaceStep(
                kin,
                tasks.posture_joints,
                tasks.toe_joints,
                POSTURE_START,
                posture_weight=c.posture_weight,
                pelvis_weight=c.pelvis_weight,
                limit_avoidance_weight=c.limit_avoidance_weight,
                damping=c.damping,
            )
            if c.null_space
            else None
        )

    def take(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """One damped Gauss-Newton step after ``tasks.update(q, ..., jacobians=True)`` at the same ``q``;
        the step taken (after the max-step scaling, before the joint clamp) is left in ``self._b``.

        The weighted Jacobian rows of the toe and posture tasks are constant and set once by the task stack.
        With ``IKConfig.null_space`` the step is :meth:`_null_space_step`'s instead.

        Raises:
            NumericalError: the task error is not finite.
        """
        self._tasks.fill_jacobians()
        if self._null_space:
            return self._null_space_step(q, t)
        Jw, ew, A, b = self._Jw, self._ew, self._A, self._b
        np.multiply(self._e, self._sqrt_w, out=ew)
        np.dot(Jw.T, Jw, out=A)
        np.dot(Jw.T, ew, out=b)
        weighted = float(ew.dot(ew))
        if not math.isfinite(weighted):
            raise NumericalError(f"IK targets at t={t:.3f} s give a non-finite task error")
        self._A_diagonal += self._damping + self._error_damping * weighted
        if self._posv() != 0:  # cannot happen with damping > 0; without it, a
            b[:] = np.linalg.lstsq(Jw, ew, rcond=None)[0]  # singular system: the minimum-norm step
        return self._integrate(q)

    def linearized_residual(self, q: np.ndarray, q_new: np.ndarray) -> float:
        """Largest task error after the step from ``q`` to ``q_new`` just taken by :meth:`take` [m or rad],
        linearized at ``q``: ``max |e - J dv|`` with ``dv`` the step actually taken (joint clamping
        included); with ``null_space`` over the task rows only."""
        # The step actually taken: joint coordinates as clamped (revolute joints: dv_j = q_j,new - q_j).
        dv, js, r = self._b, self._joint_slice, self._r
        np.subtract(q_new[js], q[js], out=dv[self._joint_v_slice])
        np.dot(self._Jw, dv, out=r)
        np.subtract(self._ew, r, out=r)  # W^1/2 (e - J dv)
        np.multiply(r, self._inv_sqrt_w, out=r)
        rows = r[:POSTURE_START] if self._null_space else r  # null_space: the posture is no task
        return float(_max(np.abs(rows, out=rows)))

    def _null_space_step(self, q: np.ndarray, t: float) -> np.ndarray:
        """The step of ``IKConfig.null_space`` (planners/ik_null_space.py) after ``fill_jacobians``."""
        ew = self._ew
        np.multiply(self._e, self._sqrt_w, out=ew)
        e1w = ew[:POSTURE_START]
        weighted = float(e1w.dot(e1w))
        if not math.isfinite(weighted):
            raise NumericalError(f"IK targets at t={t:.3f} s give a non-finite task error")
        delta = self._damping + self._error_damping * weighted
        assert self._null_space_step_solver is not None  # take() calls this only with IKConfig.null_space
        self._b[:] = self._null_space_step_solver.solve(
            self._Jw[:POSTURE_START], e1w, self._tasks.e_posture, q, delta
        )
        return self._integrate(q)

    def _integrate(self, q: np.ndarray) -> np.ndarray:
        """``q`` moved by the step in ``self._b`` (scaled to ``max_step``), joints clamped to the limits."""
        b = self._b
        peak = float(_max(np.abs(b, out=self._abs_dv)))
        if peak > self._max_step:
            b *= self._max_step / peak
        q = pin.integrate(self._model, q, b)
        joints = q[self._joint_slice]  # a view: the 24 joint coordinates, contiguous in q
        np.minimum(joints, self._upper, out=joints)
        np.maximum(joints, self._lower, out=joints)
        return q


def _contiguous_slice(indices: np.ndarray, robot: RobotDescription) -> slice:
    """The slice covering ``indices`` (of ``robot``'s model) when they are a permutation of a contiguous
    range.

    Raises:
        ModelError: they are not (the joint coordinates must then be gathered one by one).
    """
    lo, hi = int(indices.min()), int(indices.max()) + 1
    if hi - lo != len(indices) or len(set(indices.tolist())) != len(indices):
        problem = f"joint coordinates {indices.tolist()} are not one contiguous block of q"
        raise ModelError(str(robot.model_path), "", "", problem=problem)
    return slice(lo, hi)

"""Whole-body inverse kinematics (CoM, upper-body orientation, sole poses, toes, posture) by weighted DLS."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from .errors import ConfigError, IKNotConverged
from .ik_null_space import NullSpaceStep
from .ik_targets import IKTargets
from .kinematics import LWA, RobotKinematics
from .robot import SIDES, RobotDescription


@dataclass(frozen=True)
class IKConfig:
    """Weights and numerics of :class:`WholeBodyIK`.

    Every weight multiplies the squared task error in the least-squares cost. By default the tasks (CoM 3,
    upper-body orientation 3, two soles 6 each, two toes, the 10 posture joints) make a square 30 x 30
    system, so at a reachable target every weight only shapes the path, not the solution; near singular or
    unreachable targets (stretched knees) the weights choose what gives way first: the posture, then CoM and
    upper-body orientation, last the feet. With ``null_space`` the posture is no task but part of a
    secondary cost, and ``posture_weight``, ``pelvis_weight`` and ``limit_avoidance_weight`` decide the
    solution (the task weights still only shape the path).

    Raises (on construction):
        ConfigError: a weight or ``max_step`` is not > 0, or a damping is negative.
    """

    com_weight: float = 1.0
    """Whole-body CoM task [1/m^2]."""
    torso_weight: float = 1.0
    """Upper-body orientation task [1/rad^2]."""
    foot_position_weight: float = 10.0
    """Sole-site position tasks [1/m^2]."""
    foot_rotation_weight: float = 10.0
    """Sole-frame orientation tasks [1/rad^2]."""
    toe_weight: float = 1.0
    """Toe joint-angle tasks [1/rad^2]."""
    posture_weight: float = 1e-2
    """Posture task on pelvis, arms and head [1/rad^2] (weak)."""
    damping: float = 1e-10
    """Constant regularization of the step, added to the normal equations' diagonal [-]."""
    error_damping: float = 1e-3
    """Levenberg-Marquardt term: the diagonal also gets this times the weighted squared error [-]."""
    max_step: float = 0.3
    """Largest change of one coordinate per iteration [rad or m]; longer steps are scaled down."""
    null_space: bool = False
    """Redundancy resolution instead of the square system. The CoM, upper-body, sole and toe tasks (20 rows)
    become constraints; the 10 DoF they leave (pelvis, arms, head) minimize a secondary cost in their null
    space: the posture task (``posture_weight``, arms and head; ``pelvis_weight``, pelvis) plus joint-limit
    avoidance of the 12 leg joints below the toes, ``limit_avoidance_weight * ((q - q_mid) / range)^2``
    with the hardware ranges. Lola's IK resolves its redundancy the same way; the paper credits the hip and
    pelvis DoF for the gap between the 2-D model and the full kinematics. ``False``: pelvis, arms and head
    stay at the posture (the 1 kHz controller's choice)."""
    pelvis_weight: float = 1e-2
    """Posture weight of the two pelvis joints in the null-space cost [1/rad^2] (``null_space`` only)."""
    limit_avoidance_weight: float = 1e-2
    """Weight of the leg joints' limit-avoidance cost [-] (``null_space`` only)."""

    def __post_init__(self) -> None:
        for name in (
            "com_weight",
            "torso_weight",
            "foot_position_weight",
            "foot_rotation_weight",
            "toe_weight",
            "posture_weight",
            "max_step",
            "pelvis_weight",
            "limit_avoidance_weight",
        ):
            if not getattr(self, name) > 0.0:
                raise ConfigError("IKConfig", name, f"got {getattr(self, name)!r}", "> 0")
        for name in ("damping", "error_damping"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError("IKConfig", name, f"got {getattr(self, name)!r}", ">= 0")


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`WholeBodyIK.solve`."""

    q: np.ndarray
    """Pinocchio configuration (quaternion x, y, z, w); after any step, joints within the hardware limits."""
    residual: float
    """Largest task error at ``q`` [m or rad] (max norm over all task components; the posture counts only
    without ``IKConfig.null_space``)."""
    iterations: int
    """Gauss-Newton steps taken."""
    converged: bool
    """``residual <= tolerance``."""
    worst_task: str = ""
    """When not converged: the task holding the largest error component (``com``, ``torso``,
    ``left_foot``, ``right_foot``, ``toe``, ``posture:<joint>``); empty when converged."""


class IKStep(NamedTuple):
    """Outcome of :meth:`WholeBodyIK.track`: one Gauss-Newton step, no second model evaluation."""

    q: np.ndarray
    """Pinocchio configuration after the step (a new array); joints within the hardware limits."""
    residual: float
    """Largest task error after the step [m or rad], linearized at the warm start: ``max |e - J dv|`` with
    ``dv`` the step actually taken (joint clamping included); with ``null_space`` over the task rows only.
    It omits the step's second-order terms (about ``|dv|^2``, ~1e-6 for a 1 ms tick) but keeps what the
    damping and the limits leave."""


#: Rows of the stacked task vector: (name, start, stop). The sole tasks are 6-D (position, then rotation).
_TASK_ROWS = (
    ("com", 0, 3),
    ("torso", 3, 6),
    (f"{SIDES[0]}_foot", 6, 12),
    (f"{SIDES[1]}_foot", 12, 18),
    ("toe", 18, 20),
)
_POSTURE_START = _TASK_ROWS[-1][2]  # the posture rows follow the tasks
#: The same rows as slices by task name (the two sole tasks under their side).
_ROWS = {name.removesuffix("_foot"): slice(start, stop) for name, start, stop in _TASK_ROWS}
_COM, _TORSO, _TOE = _ROWS["com"], _ROWS["torso"], _ROWS["toe"]
_FEET = (_ROWS[SIDES[0]], _ROWS[SIDES[1]])

#: ``ndarray.max`` without its Python-level wrapper (the tick calls it twice).
_max = np.maximum.reduce


class WholeBodyIK:
    """Weighted damped least squares over all velocity DoF (base and joints), on the configuration manifold.

    One iteration: ``computeJointJacobians`` (forward kinematics and joint Jacobians in one pass), the CoM
    Jacobian, two sole and one upper-body frame Jacobian (LOCAL_WORLD_ALIGNED), the stacked errors
    ``e`` (positions as differences, rotations as ``log3(R_target R^T)`` in world), then
    ``dv = (J^T W J + lambda I)^-1 J^T W e`` by one Cholesky solve and ``q <- integrate(q, dv)``.
    ``lambda = damping + error_damping * e^T W e`` (Levenberg-Marquardt), so the step is plain Gauss-Newton
    at convergence and damped far from it or near the stretched-knee singularity.

    Joint limits: after every step the 24 joint angles are **clamped** to the hardware limits. A target that
    needs a joint past its limit therefore leaves a residual and ``converged = False`` instead of an
    illegal configuration. The base coordinates are never clamped. There is no active set: a joint clamped
    while the other joints compensate its planned motion (say, a posture target past an arm's limit moving
    the CoM) leaves a task residual too, in both modes.

    Two entry points: :meth:`solve` iterates to a tolerance and re-evaluates the error at the result (pattern
    IK); :meth:`track` takes exactly one step and linearizes the residual instead (the 1 kHz tick, about
    half the cost of ``solve(max_iterations=1)``).

    With ``IKConfig.null_space`` each step solves a KKT system instead (:meth:`_null_space_step`): the 20
    task rows are met, the secondary cost is minimized in their null space, and residuals count the task rows
    only.
    """

    def __init__(self, robot: RobotDescription, config: IKConfig | None = None):
        """Build the solver and its work arrays.

        Raises:
            ModelError: the MJCF lacks a frame or joint the tasks use.
            ValueError: the joint coordinates of ``q`` or ``v`` are not one contiguous block in one order.
        """
        self.robot = robot
        self.config = config if config is not None else IKConfig()
        self.kinematics = kin = RobotKinematics(robot)
        self._model, self._data = kin.model, kin.data
        nv = kin.nv
        leg = {i for s in SIDES for i in robot.leg_joint_indices(s)}
        self._posture_joints = np.array([i for i in range(len(robot.joint_names)) if i not in leg], dtype=int)
        self._posture_q = kin.joint_q_index[self._posture_joints]
        self._toe_joints = np.array([robot.joint_index(f"{s}_toe") for s in SIDES], dtype=int)
        self._toe_q = kin.joint_q_index[self._toe_joints]
        self._stand_posture = kin.joint_angles(robot.stand_configuration)[self._posture_joints].copy()
        # Hardware limits in the order of the joint coordinates in q (a contiguous block, clamped as a view).
        self._joint_slice = _contiguous_slice(kin.joint_q_index)
        order = np.argsort(kin.joint_q_index)
        self._lower = robot.hardware_limits.lower[order].copy()
        self._upper = robot.hardware_limits.upper[order].copy()
        self._max_step = self.config.max_step
        n_rows = _POSTURE_START + len(self._posture_joints)
        c = self.config
        w = np.empty(n_rows)
        w[_COM], w[_TORSO] = c.com_weight, c.torso_weight
        for rows in _FEET:  # position rows, then rotation rows
            w[rows.start : rows.start + 3], w[rows.start + 3 : rows.stop] = (
                c.foot_position_weight,
                c.foot_rotation_weight,
            )
        w[_TOE], w[_POSTURE_START:] = c.toe_weight, c.posture_weight
        self._sqrt_w = np.sqrt(w)
        self._inv_sqrt_w = 1.0 / self._sqrt_w
        # The weighted Jacobian W^1/2 J: the toe and posture rows are constant (weighted unit rows), set here;
        # the CoM, upper-body and sole rows are written in place every linearization.
        self._Jw = np.zeros((n_rows, nv))
        for k, vi in enumerate(kin.joint_v_index[self._toe_joints]):
            self._Jw[_TOE.start + k, vi] = self._sqrt_w[_TOE.start + k]
        for k, vi in enumerate(kin.joint_v_index[self._posture_joints]):
            self._Jw[_POSTURE_START + k, vi] = self._sqrt_w[_POSTURE_START + k]
        self._Jw_com, self._Jw_torso = self._Jw[_COM], self._Jw[_TORSO]
        # The upper body is the floating base: when its frame is the free-flyer joint frame (no rotation
        # offset), its orientation Jacobian (world axes) is its rotation R in the base angular-velocity
        # columns and zero elsewhere, exactly what getFrameJacobian returns; the step then writes R instead.
        torso = kin.model.frames[kin.upper_body_frame]
        b = kin.base_v_index
        self._Jw_torso_angular = (
            self._Jw[_TORSO, b + 3 : b + 6]
            if torso.parentJoint == kin.base_joint_id and np.array_equal(torso.placement.rotation, np.eye(3))
            else None
        )
        self._torso_R = np.eye(3)
        self._Jw_feet = tuple(self._Jw[rows] for rows in _FEET)
        self._sqrt_w_com, self._sqrt_w_torso = self._sqrt_w[_COM, None], self._sqrt_w[_TORSO, None]
        self._sqrt_w_feet = tuple(self._sqrt_w[rows, None] for rows in _FEET)
        self._e = np.zeros(n_rows)
        self._ew = np.empty(n_rows)
        self._abs_e = np.empty(n_rows)
        self._r = np.empty(n_rows)
        self._A = np.empty((nv, nv))
        # A is symmetric: A.T is the same matrix in Fortran order, which LAPACK takes without a copy (its
        # lower triangle, lower=1, holds the upper triangle of A).
        self._A_fortran = self._A.T
        self._A_diagonal = self._A.reshape(-1)[:: nv + 1]  # a view of A's diagonal
        self._b = np.empty(nv)  # J^T W e, overwritten in place by the step dv
        self._abs_dv = np.empty(nv)
        self._damping, self._error_damping = c.damping, c.error_damping
        self._frames = (kin.upper_body_frame, kin.sole_frame[SIDES[0]], kin.sole_frame[SIDES[1]])
        # Views of the task error, one per task block (written in place every linearization).
        self._e_com, self._e_torso = self._e[_COM], self._e[_TORSO]
        self._e_feet = tuple((self._e[r.start : r.start + 3], self._e[r.start + 3 : r.stop]) for r in _FEET)
        self._e_posture = self._e[_POSTURE_START:]
        # The joint velocity coordinates, contiguous and in the order of the joint coordinates in q: the step
        # actually taken on a joint is then the change of its angle (for the linearized residual of track()).
        self._joint_v_slice = _contiguous_slice(kin.joint_v_index)
        if not np.array_equal(np.argsort(kin.joint_v_index), order):
            raise ValueError("the joint coordinates of q and v are not in the same order")
        self._null_space = c.null_space
        self._null_space_step_solver = (
            NullSpaceStep(
                kin,
                self._posture_joints,
                self._toe_joints,
                _POSTURE_START,
                posture_weight=c.posture_weight,
                pelvis_weight=c.pelvis_weight,
                limit_avoidance_weight=c.limit_avoidance_weight,
                damping=c.damping,
            )
            if c.null_space
            else None
        )

    # ------------------------------------------------------------------ public API
    def solve(
        self, targets: IKTargets, q_init: np.ndarray, *, max_iterations: int, tolerance: float, t: float = 0.0
    ) -> IKResult:
        """Iterate from ``q_init`` until every task error is within ``tolerance`` or the budget is spent.

        Args:
            targets: the task targets (world).
            q_init: warm start, a Pinocchio configuration (nq,); not modified.
            max_iterations: most Gauss-Newton steps (1-2 for the 1 kHz controller, ~50 for pattern IK).
            tolerance: convergence bound on the max-norm task error [m or rad]; with ``null_space`` also on
                the last step actually taken (joint clamp included), so that the secondary cost has settled.
            t: time [s] of the sample, only for messages.

        Returns:
            The configuration after the last step and its residual (the error is re-evaluated at the
            returned ``q``; the controller's 1-iteration tick costs one linearization more than one step).

        Raises:
            ValueError: ``q_init`` or ``targets.posture`` has the wrong shape, ``max_iterations < 0``, or the
                task error is not finite (a NaN in ``q_init`` or in the targets).
        """
        q = np.asarray(q_init, dtype=float)  # never written: every step makes a new array
        if q.shape != (self._model.nq,):
            raise ValueError(
                f"q_init must be a Pinocchio configuration of shape ({self._model.nq},), got {q.shape}"
            )
        if max_iterations < 0:
            raise ValueError(f"max_iterations must be >= 0, got {max_iterations}")
        if targets.posture is None:
            posture = self._stand_posture
        elif len(targets.posture) == len(self.robot.joint_names):
            posture = np.asarray(targets.posture, dtype=float)[self._posture_joints]
        else:
            raise ValueError(f"targets.posture must have {len(self.robot.joint_names)} joint angles")
        it, moved = 0, math.inf
        while True:
            residual = self._errors(q, targets, posture, jacobians=it < max_iterations)
            if not math.isfinite(residual):
                raise ValueError(f"IK targets at t={t:.3f} s give a non-finite task error")
            # null_space: the secondary cost has converged when a step no longer moves q
            settled = not self._null_space or moved <= tolerance
            if (residual <= tolerance and settled) or it >= max_iterations:
                break
            q_new = self._step(q, t)
            if self._null_space:  # the step actually taken, the joint clamp included
                moved = float(_max(np.abs(q_new - q)))
            q = q_new
            it += 1
        if it == 0:
            q = q.copy()  # the result never aliases the caller's array
        converged = residual <= tolerance
        worst = "" if converged else self._worst_task()
        return IKResult(q=q, residual=residual, iterations=it, converged=converged, worst_task=worst)

    def solve_or_raise(
        self, targets: IKTargets, q_init: np.ndarray, *, max_iterations: int, tolerance: float, t: float = 0.0
    ) -> IKResult:
        """:meth:`solve`, raising when the tolerance is not reached.

        Raises:
            IKNotConverged: with ``t``, the residual, the iterations and the worst task.
            ValueError: as :meth:`solve`.
        """
        result = self.solve(targets, q_init, max_iterations=max_iterations, tolerance=tolerance, t=t)
        if not result.converged:
            raise IKNotConverged(t, result.residual, result.iterations, task=result.worst_task)
        return result

    def track(
        self,
        q: np.ndarray,
        com: np.ndarray,
        torso_rotation: np.ndarray,
        foot_position: Mapping[str, np.ndarray],
        foot_rotation: Mapping[str, np.ndarray],
        toe_angle: Mapping[str, float],
        *,
        t: float = 0.0,
    ) -> IKStep:
        """One Gauss-Newton step from ``q`` toward the targets: the 1 kHz controller's tick.

        The step is the one of ``solve(IKTargets(...), q, max_iterations=1)`` (same ``q`` out), without
        its second model evaluation: the residual is linearized at ``q`` (see :class:`IKStep`). The targets
        are :class:`IKTargets`' fields (world, ``foot_*`` and ``toe_angle`` per side) and are not checked
        here (the caller builds them from a checked pattern); the posture task keeps the ``stand`` posture.

        Args:
            q: warm start, a Pinocchio configuration (nq,); not modified.
            com: CoM target [m] (3,).
            torso_rotation: upper-body orientation target (3, 3).
            foot_position: sole-site targets [m] (3,) per side.
            foot_rotation: sole-frame orientation targets (3, 3) per side.
            toe_angle: toe joint-angle targets [rad] per side.
            t: time [s], only for messages.

        Raises:
            ValueError: the task error is not finite (a NaN in ``q`` or in the targets).
        """
        self._task_errors(
            q, com, torso_rotation, foot_position, foot_rotation, toe_angle, self._stand_posture, True
        )
        q_new = self._step(q, t)
        # The step actually taken: joint coordinates as clamped (revolute joints: dv_j = q_j,new - q_j).
        dv, js, r = self._b, self._joint_slice, self._r
        np.subtract(q_new[js], q[js], out=dv[self._joint_v_slice])
        np.dot(self._Jw, dv, out=r)
        np.subtract(self._ew, r, out=r)  # W^1/2 (e - J dv)
        np.multiply(r, self._inv_sqrt_w, out=r)
        rows = r[:_POSTURE_START] if self._null_space else r  # null_space: the posture is no task
        return IKStep(q_new, float(_max(np.abs(rows, out=rows))))

    def solve_sequence(
        self,
        targets_seq: Sequence[IKTargets],
        q_init: np.ndarray,
        *,
        max_iterations: int = 50,
        tolerance: float = 1e-6,
    ) -> list[IKResult]:
        """Solve each sample warm-started from the previous one's solution (pattern IK); never raises on
        non-convergence: each :class:`IKResult` says whether it converged.

        Raises:
            ValueError: as :meth:`solve`.
        """
        results, q = [], q_init
        for targets in targets_seq:
            res = self.solve(targets, q, max_iterations=max_iterations, tolerance=tolerance)
            results.append(res)
            q = res.q
        return results

    def solve_trajectory(
        self,
        targets_seq: Sequence[IKTargets],
        q_init: np.ndarray,
        *,
        max_iterations: int = 50,
        tolerance: float = 1e-6,
        times: Sequence[float] | None = None,
    ) -> np.ndarray:
        """Pattern IK to convergence, warm-started sample to sample: configurations (n, nq).

        Raises:
            IKNotConverged: at the first sample that misses ``tolerance`` (``t`` from ``times`` if given,
                else the sample index).
            ValueError: as :meth:`solve`, or ``times`` has another length than ``targets_seq``.
        """
        if times is not None and len(times) != len(targets_seq):
            raise ValueError(f"times has {len(times)} entries, targets_seq {len(targets_seq)}")
        out = np.empty((len(targets_seq), self._model.nq))
        q = q_init
        for k, targets in enumerate(targets_seq):
            t = float(times[k]) if times is not None else float(k)
            q = self.solve_or_raise(targets, q, max_iterations=max_iterations, tolerance=tolerance, t=t).q
            out[k] = q
        return out

    def initial_guess(self, targets: IKTargets) -> np.ndarray:
        """A cold start: the ``stand`` configuration turned to the torso target and moved so that its CoM
        lies on the CoM target."""
        kin = self.kinematics
        stand = self.robot.stand_configuration
        position, rotation = kin.base_pose(stand)
        com = kin.com(stand)
        new_rotation = np.asarray(targets.torso_rotation) @ rotation.T
        lever = com - position
        new_position = np.asarray(targets.com) - new_rotation @ lever
        return kin.configuration(new_position, new_rotation @ rotation, kin.joint_angles(stand))

    # ------------------------------------------------------------------ internals
    def _errors(self, q: np.ndarray, targets: IKTargets, posture: np.ndarray, jacobians: bool) -> float:
        """Forward kinematics and the stacked task error at ``q``; return its max norm.

        With ``jacobians``, the same kinematics pass also computes the joint Jacobians and the CoM Jacobian
        for a following :meth:`_step`.
        """
        self._task_errors(
            q,
            targets.com,
            targets.torso_rotation,
            targets.foot_position,
            targets.foot_rotation,
            targets.toe_angle,
            posture,
            jacobians,
        )
        np.abs(self._e, out=self._abs_e)
        return float(_max(self._abs_e[:_POSTURE_START] if self._null_space else self._abs_e))

    def _task_errors(
        self,
        q: np.ndarray,
        com: np.ndarray,
        torso_rotation: np.ndarray,
        foot_position: Mapping[str, np.ndarray],
        foot_rotation: Mapping[str, np.ndarray],
        toe_angle: Mapping[str, float],
        posture: np.ndarray,
        jacobians: bool,
    ) -> None:
        """Fill ``self._e`` (and with ``jacobians`` the CoM rows of ``self._Jw``) at ``q``."""
        model, data, e = self._model, self._data, self._e
        torso_frame, first_frame, second_frame = self._frames
        first, second = SIDES
        if jacobians:
            pin.computeJointJacobians(model, data, q)  # forward kinematics and joint Jacobians in one pass
            # also sets data.com[0]
            np.multiply(pin.jacobianCenterOfMass(model, data, False), self._sqrt_w_com, out=self._Jw_com)
            np.subtract(com, data.com[0], out=self._e_com)
        else:
            np.subtract(com, pin.centerOfMass(model, data, q, False), out=self._e_com)  # runs FK too
        self._torso_R = rotation = pin.updateFramePlacement(model, data, torso_frame).rotation
        self._e_torso[:] = pin.log3(torso_rotation.dot(rotation.T))
        (first_position, first_rotation), (second_position, second_rotation) = self._e_feet
        oMf = pin.updateFramePlacement(model, data, first_frame)
        np.subtract(foot_position[first], oMf.translation, out=first_position)
        first_rotation[:] = pin.log3(foot_rotation[first].dot(oMf.rotation.T))
        oMf = pin.updateFramePlacement(model, data, second_frame)
        np.subtract(foot_position[second], oMf.translation, out=second_position)
        second_rotation[:] = pin.log3(foot_rotation[second].dot(oMf.rotation.T))
        toe = _TOE.start
        e[toe] = toe_angle[first] - q[self._toe_q[0]]
        e[toe + 1] = toe_angle[second] - q[self._toe_q[1]]
        np.subtract(posture, q[self._posture_q], out=self._e_posture)

    def _step(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """One damped Gauss-Newton step after ``_task_errors(q, ..., jacobians=True)`` at the same ``q``;
        the step taken (after the max-step scaling, before the joint clamp) is left in ``self._b``.

        The weighted Jacobian rows of the toe and posture tasks are constant and set once in ``__init__``.
        With ``IKConfig.null_space`` the step is :meth:`_null_space_step`'s instead.

        Raises:
            ValueError: the task error is not finite.
        """
        self._fill_jacobians()
        if self._null_space:
            return self._null_space_step(q, t)
        Jw, ew, A, b = self._Jw, self._ew, self._A, self._b
        np.multiply(self._e, self._sqrt_w, out=ew)
        np.dot(Jw.T, Jw, out=A)
        np.dot(Jw.T, ew, out=b)
        weighted = float(ew.dot(ew))
        if not math.isfinite(weighted):
            raise ValueError(f"IK targets at t={t:.3f} s give a non-finite task error")
        self._A_diagonal += self._damping + self._error_damping * weighted
        _, dv, info = dposv(self._A_fortran, b, lower=1, overwrite_a=1, overwrite_b=1)
        if info != 0:  # cannot happen with damping > 0; without it, a singular system: minimum-norm step
            b[:] = np.linalg.lstsq(Jw, ew, rcond=None)[0]
        elif dv is not b:
            b[:] = dv
        return self._integrate(q)

    def _fill_jacobians(self) -> None:
        """Write the upper-body and sole rows of ``self._Jw`` from the joint Jacobians of the last pass."""
        model, data = self._model, self._data
        torso_frame, first_frame, second_frame = self._frames
        if self._Jw_torso_angular is not None:
            np.multiply(self._torso_R, self._sqrt_w_torso, out=self._Jw_torso_angular)
        else:
            torso_jacobian = pin.getFrameJacobian(model, data, torso_frame, LWA)[3:6]
            np.multiply(torso_jacobian, self._sqrt_w_torso, out=self._Jw_torso)
        np.multiply(
            pin.getFrameJacobian(model, data, first_frame, LWA), self._sqrt_w_feet[0], out=self._Jw_feet[0]
        )
        np.multiply(
            pin.getFrameJacobian(model, data, second_frame, LWA), self._sqrt_w_feet[1], out=self._Jw_feet[1]
        )

    def _null_space_step(self, q: np.ndarray, t: float) -> np.ndarray:
        """The step of ``IKConfig.null_space`` (planners/ik_null_space.py) after ``_fill_jacobians``."""
        ew = self._ew
        np.multiply(self._e, self._sqrt_w, out=ew)
        e1w = ew[:_POSTURE_START]
        weighted = float(e1w.dot(e1w))
        if not math.isfinite(weighted):
            raise ValueError(f"IK targets at t={t:.3f} s give a non-finite task error")
        delta = self._damping + self._error_damping * weighted
        self._b[:] = self._null_space_step_solver.solve(
            self._Jw[:_POSTURE_START], e1w, self._e_posture, q, delta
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

    def _worst_task(self) -> str:
        k = int(np.argmax(np.abs(self._e[:_POSTURE_START] if self._null_space else self._e)))
        if k >= _POSTURE_START:
            return f"posture:{self.robot.joint_names[self._posture_joints[k - _POSTURE_START]]}"
        return next(name for name, start, stop in _TASK_ROWS if start <= k < stop)


def _contiguous_slice(indices: np.ndarray) -> slice:
    """The slice covering ``indices`` when they are a permutation of a contiguous range.

    Raises:
        ValueError: they are not (the joint coordinates must then be gathered one by one).
    """
    lo, hi = int(indices.min()), int(indices.max()) + 1
    if hi - lo != len(indices) or len(set(indices.tolist())) != len(indices):
        raise ValueError(f"joint coordinates {indices.tolist()} are not one contiguous block of q")
    return slice(lo, hi)

"""Whole-body inverse kinematics (CoM, upper-body orientation, sole poses, toes, posture) by weighted DLS."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .errors import ConfigError, IKNotConverged, NumericalError
from .ik_config import IKConfig
from .ik_step import GaussNewtonStep
from .ik_targets import IKTargets
from .ik_tasks import POSTURE_START, TaskStack
from .kinematics import RobotKinematics
from .robot import RobotDescription

#: ``ndarray.max`` without its Python-level wrapper.
_max = np.maximum.reduce


@dataclass(frozen=True)
class IKResult:
    """Outcome of :meth:`~planners.ik.WholeBodyIK.solve`."""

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
    """Outcome of :meth:`~planners.ik.WholeBodyIK.track`: a Gauss-Newton step, no second model evaluation."""

    q: np.ndarray
    """Pinocchio configuration after the step (a new array); joints within the hardware limits."""
    residual: float
    """Largest task error after the step [m or rad], linearized at the warm start: ``max |e - J dv|`` with
    ``dv`` the step actually taken (joint clamping included); with ``null_space`` over the task rows only.
    It omits the step's second-order terms (about ``|dv|^2``, ~1e-6 for a 1 ms tick) but keeps what the
    damping and the limits leave."""


class WholeBodyIK:
    """Weighted damped least squares over all velocity DoF (base and joints), on the configuration manifold.

    One iteration: ``computeJointJacobians`` (forward kinematics and joint Jacobians in one pass), the CoM
    Jacobian, two sole and one upper-body frame Jacobian (LOCAL_WORLD_ALIGNED), the stacked errors
    ``e`` (positions as differences, rotations as ``log3(R_target R^T)`` in world; :class:`TaskStack`), then
    ``dv = (J^T W J + lambda I)^-1 J^T W e`` by one Cholesky solve and ``q <- integrate(q, dv)``
    (:class:`GaussNewtonStep`). ``lambda = damping + error_damping * e^T W e`` (Levenberg-Marquardt), so
    the step is plain Gauss-Newton at convergence and damped far from it or near the stretched-knee
    singularity.

    Joint limits: after every step the 24 joint angles are **clamped** to the hardware limits. A target that
    needs a joint past its limit therefore leaves a residual and ``converged = False`` instead of an
    illegal configuration. The base coordinates are never clamped. There is no active set: a joint clamped
    while the other joints compensate its planned motion (say, a posture target past an arm's limit moving
    the CoM) leaves a task residual too, in both modes.

    Two entry points: :meth:`solve` iterates to a tolerance and re-evaluates the error at the result (pattern
    IK); :meth:`track` takes exactly one step and linearizes the residual instead (the 1 kHz tick, about
    half the cost of ``solve(max_iterations=1)``).

    With ``IKConfig.null_space`` each step solves a KKT system instead (planners/ik_null_space.py): the 20
    task rows are met, the secondary cost is minimized in their null space, and residuals count the task rows
    only.
    """

    def __init__(
        self,
        robot: RobotDescription,
        config: IKConfig | None = None,
        *,
        kinematics: RobotKinematics | None = None,
    ):
        """Build the solver and its work arrays (on ``kinematics`` of ``robot``, else on its own).

        Raises:
            ModelError: the MJCF lacks a frame or joint the tasks use.
            ModelError: the joint coordinates of ``q`` or ``v`` are not one contiguous block in one order.
        """
        self.robot = robot
        self.config = config if config is not None else IKConfig()
        self.kinematics = kin = RobotKinematics(robot) if kinematics is None else kinematics
        self._model = kin.model
        self._tasks = tasks = TaskStack(kin, self.config)
        self._stepper = GaussNewtonStep(kin, tasks, self.config)
        self._e, self._abs_e = tasks.e, np.empty(tasks.n_rows)
        self._null_space = self.config.null_space
        self._last: tuple | None = None
        """(q, the targets but the CoM, posture) of the last solve's final evaluation when it computed the
        Jacobians (for ``solve(..., reuse=True)``); ``None``: none to reuse."""

    def twin(self) -> WholeBodyIK:
        """Another solver of the same robot and config on the same Pinocchio model, with its own data and work
        arrays (cheap: the model is not loaded again); its solutions are this solver's to the bit."""
        return WholeBodyIK(self.robot, self.config, kinematics=self.kinematics.twin())

    # ------------------------------------------------------------------ public API
    def solve(
        self,
        targets: IKTargets,
        q_init: np.ndarray,
        *,
        max_iterations: int,
        tolerance: float,
        t: float = 0.0,
        reuse: bool = False,
    ) -> IKResult:
        """Iterate from ``q_init`` until every task error is within ``tolerance`` or the budget is spent.

        With ``reuse``, when ``q_init`` is the very ``q`` this solver's last solve returned and ``targets``
        share that solve's torso, foot, toe and posture target objects (only the CoM target changed, as from
        one off candidate to the next at a sample, planners/torso/off.py), the first evaluation reuses the
        kinematics that solve left at ``q_init`` (the same forward kinematics, Jacobians and errors) and
        recomputes the CoM error only: the same numbers without one evaluation. The caller promises that
        nothing else used this solver's kinematics (``kinematics``, ``initial_guess``, ``track``) since;
        otherwise the evaluation is done as without ``reuse``.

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
            ConfigError: ``q_init`` or ``targets.posture`` has the wrong shape, or ``max_iterations < 0``.
            NumericalError: the task error is not finite (a NaN in ``q_init`` or in the targets).
        """
        q = np.asarray(q_init, dtype=float)  # never written: every step makes a new array
        if q.shape != (self._model.nq,):
            raise ConfigError(
                "WholeBodyIK.solve",
                "q_init",
                f"shape {q.shape}",
                f"a Pinocchio configuration, ({self._model.nq},)",
            )
        if max_iterations < 0:
            raise ConfigError("WholeBodyIK.solve", "max_iterations", f"got {max_iterations}", ">= 0")
        if targets.posture is None:
            posture = self._tasks.stand_posture
        elif len(targets.posture) == len(self.robot.joint_names):
            posture = np.asarray(targets.posture, dtype=float)[self._tasks.posture_joints]
        else:
            n = len(self.robot.joint_names)
            raise ConfigError(
                "WholeBodyIK.solve", "targets.posture", f"{len(targets.posture)} angles", f"{n}"
            )
        # The loop of _errors and the step, its arguments bound once (the off method solves ~170 times a
        # cycle; tests/test_ik.py checks it against _errors and GaussNewtonStep.take step by step).
        update, take, null_space = self._tasks.update, self._stepper.take, self._null_space
        e, abs_e = self._e, self._abs_e
        task_errors = abs_e[:POSTURE_START] if null_space else abs_e
        com, torso, feet, soles, toes = (
            targets.com,
            targets.torso_rotation,
            targets.foot_position,
            targets.foot_rotation,
            targets.toe_angle,
        )
        last, self._last = self._last, None
        kept = (
            reuse
            and last is not None
            and last[0] is q_init
            and last[1] is torso
            and last[2] is feet
            and last[3] is soles
            and last[4] is toes
            and last[5] is targets.posture
        )
        it, moved = 0, math.inf
        while True:
            if kept:  # the kinematics and errors at q_init are the last solve's: only the CoM error is new
                np.subtract(com, self._tasks.model_com(), out=self._tasks.e_com)
                kept = False
            else:
                update(q, com, torso, feet, soles, toes, posture, it < max_iterations)  # = _errors(...)
            np.abs(e, out=abs_e)
            residual = float(_max(task_errors))
            if not math.isfinite(residual):
                raise NumericalError(f"IK targets at t={t:.3f} s give a non-finite task error")
            # null_space: the secondary cost has converged when a step no longer moves q
            if (residual <= tolerance and (not null_space or moved <= tolerance)) or it >= max_iterations:
                break
            q_new = take(q, t)
            if null_space:  # the step actually taken, the joint clamp included
                moved = float(_max(np.abs(q_new - q)))
            q = q_new
            it += 1
        if it == 0:
            q = q.copy()  # the result never aliases the caller's array
        if it < max_iterations:  # the last evaluation at q computed the Jacobians: reusable
            self._last = (q, torso, feet, soles, toes, targets.posture)
        converged = residual <= tolerance
        worst = "" if converged else self._tasks.worst_task(tasks_only=self._null_space)
        return IKResult(q=q, residual=residual, iterations=it, converged=converged, worst_task=worst)

    def solve_or_raise(
        self, targets: IKTargets, q_init: np.ndarray, *, max_iterations: int, tolerance: float, t: float = 0.0
    ) -> IKResult:
        """:meth:`solve`, raising when the tolerance is not reached.

        Raises:
            IKNotConverged: with ``t``, the residual, the iterations and the worst task.
            ConfigError, NumericalError: as :meth:`solve`.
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
            NumericalError: the task error is not finite (a NaN in ``q`` or in the targets).
        """
        self._last = None  # the kinematics are another q's now
        self._tasks.update(
            q, com, torso_rotation, foot_position, foot_rotation, toe_angle, self._tasks.stand_posture, True
        )
        q_new = self._stepper.take(q, t)
        return IKStep(q_new, self._stepper.linearized_residual(q, q_new))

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
            ConfigError, NumericalError: as :meth:`solve`.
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
            ConfigError, NumericalError: as :meth:`solve`, or (ConfigError) ``times`` has another length
                than ``targets_seq``.
        """
        if times is not None and len(times) != len(targets_seq):
            raise ConfigError(
                "WholeBodyIK.solve_trajectory",
                "times",
                f"{len(times)} entries",
                f"one per target ({len(targets_seq)})",
            )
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
        self._last = None  # kin.com below moves the kinematics to another q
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
        for a following step.
        """
        self._last = None
        self._tasks.update(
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
        return float(_max(self._abs_e[:POSTURE_START] if self._null_space else self._abs_e))

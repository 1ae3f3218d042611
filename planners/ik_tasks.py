"""The whole-body IK's stacked tasks (CoM, upper body, soles, toes, posture): errors and weighted Jacobian."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from .ik_config import IKConfig
from .kinematics import LWA, RobotKinematics
from .robot import SIDES

#: Rows of the stacked task vector: (name, start, stop). The sole tasks are 6-D (position, then rotation).
TASK_ROWS = (
    ("com", 0, 3),
    ("torso", 3, 6),
    (f"{SIDES[0]}_foot", 6, 12),
    (f"{SIDES[1]}_foot", 12, 18),
    ("toe", 18, 20),
)
POSTURE_START = TASK_ROWS[-1][2]  # the posture rows follow the tasks
#: The same rows as slices by task name (the two sole tasks under their side).
_ROWS = {name.removesuffix("_foot"): slice(start, stop) for name, start, stop in TASK_ROWS}
_COM, _TORSO, _TOE = _ROWS["com"], _ROWS["torso"], _ROWS["toe"]
_FEET = (_ROWS[SIDES[0]], _ROWS[SIDES[1]])


class TaskStack:
    """The stacked task error ``e`` and weighted Jacobian ``W^1/2 J`` of :class:`~planners.ik.WholeBodyIK`.

    Rows (:data:`TASK_ROWS`): CoM, upper-body orientation, the two soles (position, then rotation), the two
    toe angles, then from :data:`POSTURE_START` the posture of the joints outside the legs (pelvis, arms,
    head). Errors are ``target - current`` in world: positions [m], rotations ``log3(R_target R^T)`` [rad],
    joint angles [rad]. The CoM, upper-body and sole rows of the Jacobian (LOCAL_WORLD_ALIGNED) are written
    in place every linearization; the toe and posture rows are constant (weighted unit rows), set here.
    ``e``, ``e_posture``, ``Jw``, ``sqrt_w`` and ``inv_sqrt_w`` are the arrays the IK step reads.
    """

    def __init__(self, kin: RobotKinematics, config: IKConfig):
        """Build the row weights, the constant Jacobian rows and the in-place views of each task block.

        Args:
            kin: the IK's kinematics (model, data, frames, joint coordinate indices).
            config: the task weights.
        """
        robot = kin.robot
        self._model, self._data, self._joint_names = kin.model, kin.data, robot.joint_names
        leg = {i for s in SIDES for i in robot.leg_joint_indices(s)}
        self.posture_joints = np.array([i for i in range(len(robot.joint_names)) if i not in leg], dtype=int)
        """Indices (``robot.joint_names`` order) of the posture joints, in the order of the posture rows."""
        self._posture_q = kin.joint_q_index[self.posture_joints]
        toes = [robot.role_index(s, "toe") for s in SIDES] if robot.has_toe else []
        self.toe_joints = np.array(toes, dtype=int)
        """Indices of the two toe joints (``SIDES`` order); none on a robot without toes, whose two toe rows
        then stay zero (no error, no Jacobian: the foot rolls about the sole's front edge instead)."""
        self._toe_q = kin.joint_q_index[self.toe_joints] if robot.has_toe else None
        self.stand_posture = kin.joint_angles(robot.stand_configuration)[self.posture_joints].copy()
        """The ``stand`` keyframe's angles of the posture joints [rad]."""
        self.n_rows = n_rows = POSTURE_START + len(self.posture_joints)
        c = config
        w = np.empty(n_rows)
        w[_COM], w[_TORSO] = c.com_weight, c.torso_weight
        for rows in _FEET:  # position rows, then rotation rows
            w[rows.start : rows.start + 3], w[rows.start + 3 : rows.stop] = (
                c.foot_position_weight,
                c.foot_rotation_weight,
            )
        w[_TOE], w[POSTURE_START:] = c.toe_weight, c.posture_weight
        self.sqrt_w = np.sqrt(w)
        self.inv_sqrt_w = 1.0 / self.sqrt_w
        # The weighted Jacobian W^1/2 J: the toe and posture rows are constant (weighted unit rows), set here;
        # the CoM, upper-body and sole rows are written in place every linearization.
        self.Jw = np.zeros((n_rows, kin.nv))
        for k, vi in enumerate(kin.joint_v_index[self.toe_joints]):
            self.Jw[_TOE.start + k, vi] = self.sqrt_w[_TOE.start + k]
        for k, vi in enumerate(kin.joint_v_index[self.posture_joints]):
            self.Jw[POSTURE_START + k, vi] = self.sqrt_w[POSTURE_START + k]
        self._Jw_com, self._Jw_torso = self.Jw[_COM], self.Jw[_TORSO]
        # The upper body is the floating base: when its frame is the free-flyer joint frame (no rotation
        # offset), its orientation Jacobian (world axes) is its rotation R in the base angular-velocity
        # columns and zero elsewhere, exactly what getFrameJacobian returns; the step then writes R instead.
        torso = kin.model.frames[kin.upper_body_frame]
        b = kin.base_v_index
        self._Jw_torso_angular = (
            self.Jw[_TORSO, b + 3 : b + 6]
            if torso.parentJoint == kin.base_joint_id and np.array_equal(torso.placement.rotation, np.eye(3))
            else None
        )
        self._torso_R = np.eye(3)
        self._Jw_feet = tuple(self.Jw[rows] for rows in _FEET)
        self._sqrt_w_com, self._sqrt_w_torso = self.sqrt_w[_COM, None], self.sqrt_w[_TORSO, None]
        self._sqrt_w_feet = tuple(self.sqrt_w[rows, None] for rows in _FEET)
        self._frames = (kin.upper_body_frame, kin.sole_frame[SIDES[0]], kin.sole_frame[SIDES[1]])
        # The task error and its views, one per task block (written in place every linearization).
        self.e = np.zeros(n_rows)
        self._e_com, self._e_torso = self.e[_COM], self.e[_TORSO]
        self.e_com = self._e_com
        """The CoM rows of ``e`` (a view)."""
        self._e_feet = tuple((self.e[r.start : r.start + 3], self.e[r.start + 3 : r.stop]) for r in _FEET)
        self.e_posture = self.e[POSTURE_START:]

    def update(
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
        """Fill ``e`` (and with ``jacobians`` the CoM rows of ``Jw``) at ``q``.

        The targets are :class:`~planners.ik_targets.IKTargets`' fields (world); ``posture`` holds the
        angles [rad] of the posture joints. With ``jacobians`` the kinematics pass also computes the joint
        Jacobians that :meth:`fill_jacobians` reads.
        """
        model, data, e = self._model, self._data, self.e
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
        if self._toe_q is not None:
            toe = _TOE.start
            e[toe] = toe_angle[first] - q[self._toe_q[0]]
            e[toe + 1] = toe_angle[second] - q[self._toe_q[1]]
        np.subtract(posture, q[self._posture_q], out=self.e_posture)

    def fill_jacobians(self) -> None:
        """Write the upper-body and sole rows of ``Jw`` from the joint Jacobians of the last
        ``update(..., jacobians=True)``."""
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

    def model_com(self) -> np.ndarray:
        """The whole-body CoM [m] (3,) that the last :meth:`update` computed (``data.com[0]``)."""
        return self._data.com[0]

    def worst_task(self, tasks_only: bool) -> str:
        """The task holding the largest component of ``e`` (``posture:<joint>`` for a posture row); with
        ``tasks_only`` the posture rows are left out."""
        k = int(np.argmax(np.abs(self.e[:POSTURE_START] if tasks_only else self.e)))
        if k >= POSTURE_START:
            return f"posture:{self._joint_names[self.posture_joints[k - POSTURE_START]]}"
        return next(name for name, start, stop in TASK_ROWS if start <= k < stop)

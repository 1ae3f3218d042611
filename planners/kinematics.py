"""Full 3-D kinematics of the Lola MJCF in Pinocchio: named frames, forward kinematics, CoM, q <-> joints."""

from __future__ import annotations

import copy

import numpy as np
import pinocchio as pin

from .errors import ConfigError, ModelError
from .robot import SIDES, RobotDescription, free_flyer_joint

#: Frame kinds searched by :meth:`RobotKinematics.frame_id`, in order: MJCF sites, then bodies.
_FRAME_TYPES = (pin.FrameType.OP_FRAME, pin.FrameType.BODY)

#: Pinocchio's reference frame of every Jacobian here: origin at the frame, axes of the world.
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class RobotKinematics:
    """Pinocchio model and data of the MJCF behind a :class:`RobotDescription`, with named access.

    A configuration ``q`` (length :attr:`nq`) is Pinocchio's: the free-flyer base (position [m], quaternion
    x, y, z, w) followed by the joint angles [rad]; velocities ``v`` (length :attr:`nv`) start with the base
    twist in the base frame. Joint angles as a 24-vector follow ``robot.joint_names``; their places in ``q``
    and ``v`` come from Pinocchio's ``idx_qs`` / ``idx_vs`` (:attr:`joint_q_index`, :attr:`joint_v_index`).

    The object owns one ``pin.Data``; its methods are not thread-safe.
    """

    def __init__(self, robot: RobotDescription):
        """Load the model of ``robot.model_path``.

        Raises:
            ModelError: the file, a joint of ``robot.joint_names`` or the free-flyer base is missing.
        """
        self.robot = robot
        self.model = robot.pinocchio_model()
        self.data = self.model.createData()
        model = self.model
        path = str(robot.model_path)
        self.base_joint_id = free_flyer_joint(model, path)
        self.base_q_index = int(model.idx_qs[self.base_joint_id])
        """First of the 7 base coordinates in ``q``."""
        self.base_v_index = int(model.idx_vs[self.base_joint_id])
        """First of the 6 base velocity coordinates in ``v``."""
        q_idx, v_idx = [], []
        for name in robot.joint_names:
            if not model.existJointName(name):
                raise ModelError(path, "joint", name, list(model.names))
            jid = model.getJointId(name)
            q_idx.append(model.idx_qs[jid])
            v_idx.append(model.idx_vs[jid])
        self.joint_q_index = np.array(q_idx, dtype=int)
        """Index in ``q`` of each actuated joint, in ``robot.joint_names`` order."""
        self.joint_v_index = np.array(v_idx, dtype=int)
        """Index in ``v`` of each actuated joint, in ``robot.joint_names`` order."""
        self.upper_body_frame = self.frame_id(robot.base_frame)
        # World -> free-flyer joint placement, and joint -> upper-body frame (both identity for lola.xml).
        self._base_offset = pin.SE3(model.jointPlacements[self.base_joint_id])
        self._base_frame_offset = pin.SE3(model.frames[self.upper_body_frame].placement)
        self.sole_frame = {s: self.frame_id(f"{s}_sole") for s in SIDES}
        self.toe_tip_frame = {s: self.frame_id(f"{s}_toe_tip") for s in SIDES}
        self.hip_frame = {s: self.frame_id(f"{s}_hip") for s in SIDES}
        self.torso_point_frame = self.frame_id("torso_point")

    def twin(self) -> RobotKinematics:
        """The same kinematics (model, frames, indices: shared, never written), a ``pin.Data`` of its own."""
        twin = copy.copy(self)
        twin.data = self.model.createData()
        return twin

    @property
    def nq(self) -> int:
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        return int(self.model.nv)

    @property
    def total_mass(self) -> float:
        """M [kg] as Pinocchio sums it."""
        return float(pin.computeTotalMass(self.model))

    def frame_id(self, name: str) -> int:
        """Id of the frame of an MJCF site (OP_FRAME) or, failing that, of a body.

        Raises:
            ModelError: no site or body has that name.
        """
        for kind in _FRAME_TYPES:
            if self.model.existFrame(name, kind):
                return int(self.model.getFrameId(name, kind))
        names = [f.name for f in self.model.frames if f.type in _FRAME_TYPES]
        raise ModelError(str(self.robot.model_path), "site or body", name, names)

    # ----------------------------------------------------------------- configuration <-> joint angles
    def configuration(
        self, base_position: np.ndarray, base_rotation: np.ndarray, joint_angles: np.ndarray
    ) -> np.ndarray:
        """Pinocchio configuration from the base pose (world) and the 24 joint angles [rad].

        Args:
            base_position: upper-body frame (MJCF body ``upper_body``) origin in world [m], (3,).
            base_rotation: upper-body frame orientation in world, (3, 3) rotation matrix.
            joint_angles: (24,) in ``robot.joint_names`` order [rad].

        Raises:
            ConfigError: a shape is wrong or ``base_rotation`` is not a rotation matrix.
        """
        rotation = np.asarray(base_rotation, dtype=float)
        if rotation.shape != (3, 3) or not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6):
            raise ConfigError(
                "RobotKinematics", "base_rotation", f"got {rotation!r}", "a (3, 3) rotation matrix"
            )
        angles = self._check_angles(joint_angles)
        desired = pin.SE3(pin.Quaternion(rotation).normalized().matrix(), np.asarray(base_position, float))
        joint_motion = self._base_offset.actInv(desired) * self._base_frame_offset.inverse()
        q = pin.neutral(self.model)
        b = self.base_q_index
        q[b : b + 7] = pin.SE3ToXYZQUAT(joint_motion)
        q[self.joint_q_index] = angles
        return q

    def base_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position [m] (3,) and rotation (3, 3) in world of the upper-body frame of a configuration."""
        b = self.base_q_index
        joint_motion = pin.XYZQUATToSE3(np.asarray(q[b : b + 7], dtype=float))
        placement = self._base_offset * joint_motion * self._base_frame_offset
        return placement.translation.copy(), placement.rotation.copy()

    def joint_angles(self, q: np.ndarray) -> np.ndarray:
        """The 24 joint angles [rad] of one configuration (nq,) or of many (n, nq) -> (n, 24)."""
        return np.asarray(q)[..., self.joint_q_index]

    def with_joint_angles(self, q: np.ndarray, joint_angles: np.ndarray) -> np.ndarray:
        """A copy of ``q`` with its 24 joint angles [rad] replaced (base pose kept)."""
        out = np.array(q, dtype=float)
        out[self.joint_q_index] = self._check_angles(joint_angles)
        return out

    def joint_velocities(self, v: np.ndarray) -> np.ndarray:
        """The 24 joint velocities [rad/s] of a velocity vector (nv,) or (n, nv)."""
        return np.asarray(v)[..., self.joint_v_index]

    def _check_angles(self, joint_angles: np.ndarray) -> np.ndarray:
        angles = np.asarray(joint_angles, dtype=float)
        n = len(self.robot.joint_names)
        if angles.shape != (n,):
            raise ConfigError(
                "RobotKinematics",
                "joint_angles",
                f"shape {angles.shape}",
                f"shape ({n},), robot.joint_names order",
            )
        return angles

    # ----------------------------------------------------------------- forward kinematics
    def forward(self, q: np.ndarray) -> None:
        """Forward kinematics of joints and all frames at ``q`` into :attr:`data`."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def frame_placement(self, q: np.ndarray, frame: str | int) -> pin.SE3:
        """World placement of a site or body frame at ``q`` (a copy).

        Raises:
            ModelError: no site or body has that name.
        """
        fid = frame if isinstance(frame, int) else self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.SE3(pin.updateFramePlacement(self.model, self.data, fid))

    def sole_pose(self, q: np.ndarray, side: str) -> pin.SE3:
        """Placement of the sole site (the pattern's foot pose) of ``side`` in world."""
        return self.frame_placement(q, self._side(self.sole_frame, side))

    def toe_tip_position(self, q: np.ndarray, side: str) -> np.ndarray:
        """Toe-tip site of ``side`` in world [m]."""
        return self.frame_placement(q, self._side(self.toe_tip_frame, side)).translation.copy()

    def hip_position(self, q: np.ndarray, side: str) -> np.ndarray:
        """Hip centre site of ``side`` in world [m]."""
        return self.frame_placement(q, self._side(self.hip_frame, side)).translation.copy()

    def torso_point(self, q: np.ndarray) -> np.ndarray:
        """The paper's r_b (site ``torso_point``) in world [m]."""
        return self.frame_placement(q, self.torso_point_frame).translation.copy()

    def upper_body_rotation(self, q: np.ndarray) -> np.ndarray:
        """Orientation (3, 3) of the upper body in world."""
        return self.frame_placement(q, self.upper_body_frame).rotation.copy()

    def com(self, q: np.ndarray) -> np.ndarray:
        """Whole-body centre of mass in world [m]."""
        return pin.centerOfMass(self.model, self.data, q, False).copy()

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """d com / d v, (3, nv), world axes."""
        return pin.jacobianCenterOfMass(self.model, self.data, q, False).copy()

    def frame_jacobian(self, q: np.ndarray, frame: str | int) -> np.ndarray:
        """(6, nv) Jacobian of a frame, LOCAL_WORLD_ALIGNED: rows linear velocity of its origin, then angular
        velocity, both in world axes.

        Raises:
            ModelError: no site or body has that name.
        """
        fid = frame if isinstance(frame, int) else self.frame_id(frame)
        pin.computeJointJacobians(self.model, self.data, q)  # also refreshes data.oMi (TOOLCHAIN_NOTES)
        pin.updateFramePlacement(self.model, self.data, fid)
        return pin.getFrameJacobian(self.model, self.data, fid, LWA).copy()

    def _side(self, table: dict[str, int], side: str) -> int:
        if side not in table:
            raise ConfigError("RobotKinematics", "side", f"got {side!r}", ", ".join(SIDES))
        return table[side]

"""Rotation and quaternion helpers; the one place where MuJoCo's and Pinocchio's quaternion orders meet."""

from __future__ import annotations

import numpy as np

#: Positions of x, y, z, w in a MuJoCo quaternion: ``quat_wxyz[WXYZ_TO_XYZW]`` is Pinocchio's order (a
#: gather that converts as it copies, e.g. straight out of ``MjData.sensordata``).
WXYZ_TO_XYZW = (1, 2, 3, 0)


def quat_wxyz_to_xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """Convert a quaternion from MuJoCo order (w, x, y, z) to Pinocchio order (x, y, z, w)."""
    q = np.asarray(quat_wxyz, dtype=float)
    return np.concatenate([q[..., 1:4], q[..., :1]], axis=-1)


def quat_xyzw_to_wxyz(quat_xyzw: np.ndarray) -> np.ndarray:
    """Convert a quaternion from Pinocchio order (x, y, z, w) to MuJoCo order (w, x, y, z)."""
    q = np.asarray(quat_xyzw, dtype=float)
    return np.concatenate([q[..., 3:4], q[..., :3]], axis=-1)


def mujoco_qpos_to_pinocchio(qpos: np.ndarray) -> np.ndarray:
    """MuJoCo qpos (free joint first, quaternion w-first) to a Pinocchio configuration (x, y, z, w).

    Both libraries order the remaining joints the same way for a model loaded from one MJCF file.
    """
    q = np.array(qpos, dtype=float)
    q[3:7] = quat_wxyz_to_xyzw(q[3:7])
    return q


def pinocchio_q_to_mujoco(q: np.ndarray) -> np.ndarray:
    """Inverse of :func:`mujoco_qpos_to_pinocchio`."""
    qpos = np.array(q, dtype=float)
    qpos[3:7] = quat_xyzw_to_wxyz(qpos[3:7])
    return qpos


def rot_z(yaw: float) -> np.ndarray:
    """Rotation matrix about the world z axis by ``yaw`` [rad]."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(pitch: float) -> np.ndarray:
    """Rotation matrix about the y axis by ``pitch`` [rad] (positive pitches +x toward -z)."""
    c, s = np.cos(pitch), np.sin(pitch)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(roll: float) -> np.ndarray:
    """Rotation matrix about the x axis by ``roll`` [rad]."""
    c, s = np.cos(roll), np.sin(roll)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def roll_pitch_yaw(rotation: np.ndarray) -> tuple[float, float, float]:
    """Z-Y-X Euler angles (roll, pitch, yaw) [rad] of a rotation matrix, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r = np.asarray(rotation)
    pitch = float(np.arcsin(np.clip(-r[2, 0], -1.0, 1.0)))
    roll = float(np.arctan2(r[2, 1], r[2, 2]))
    yaw = float(np.arctan2(r[1, 0], r[0, 0]))
    return roll, pitch, yaw


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle [rad] to (-pi, pi]."""
    return -((-np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi)

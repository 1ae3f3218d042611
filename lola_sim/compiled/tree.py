"""Kinematic tree of the Pinocchio model as arrays, with forward kinematics, frames and CoM in Numba."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numba import njit

from planners.errors import ModelError

#: Frame kinds searched for a frame name, in order: MJCF sites, then bodies (as RobotKinematics.frame_id).
_FRAME_TYPES = (pin.FrameType.OP_FRAME, pin.FrameType.BODY)

#: ``KinematicTree.axis`` of the universe joint and of the free flyer; revolute joints have 0, 1, 2 (x, y, z).
UNIVERSE, FREE_FLYER = -1, -2
_REVOLUTE_AXIS = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


class KinematicTree(NamedTuple):
    """The joints, bodies and requested frames of a ``pin.Model`` as plain arrays (built once, Python side).

    Joints are in Pinocchio's order (parents before children); joint 0 is the universe. Placements are in the
    parent joint's frame [m]; ``lever`` is the CoM of each joint's body in its joint frame [m].
    """

    parent: np.ndarray
    """int64 (nj,): parent joint index (``model.parents``)."""
    axis: np.ndarray
    """int64 (nj,): 0/1/2 revolute about x/y/z of the joint frame, -1 universe, -2 free flyer."""
    q_index: np.ndarray
    """int64 (nj,): first coordinate of each joint in q (``model.idx_qs``)."""
    v_index: np.ndarray
    """int64 (nj,): first coordinate of each joint in v (``model.idx_vs``)."""
    placement_R: np.ndarray
    """(nj, 3, 3): rotation of ``model.jointPlacements[j]`` (joint frame in its parent joint frame)."""
    placement_p: np.ndarray
    """(nj, 3): translation of ``model.jointPlacements[j]`` [m]."""
    mass: np.ndarray
    """(nj,): mass of each joint's body [kg]."""
    lever: np.ndarray
    """(nj, 3): CoM of each joint's body in its joint frame [m]."""
    frame_joint: np.ndarray
    """int64 (nf,): parent joint of each requested frame."""
    frame_R: np.ndarray
    """(nf, 3, 3): rotation of each requested frame in its parent joint frame."""
    frame_p: np.ndarray
    """(nf, 3): origin of each requested frame in its parent joint frame [m]."""


def build_tree(model: pin.Model, frame_names: Sequence[str]) -> KinematicTree:
    """The arrays of ``model`` and of the frames ``frame_names`` (MJCF sites first, then bodies).

    Raises:
        ModelError: a frame name is neither a site nor a body.
        ValueError: a joint is neither the universe, the free flyer nor revolute about x, y or z, or the
            free-flyer joint placement is not the identity.
    """
    nj = model.njoints
    axis = np.empty(nj, dtype=np.int64)
    axis[0] = UNIVERSE
    for j in range(1, nj):
        kind = model.joints[j].shortname()
        if kind == "JointModelFreeFlyer":
            if j != 1 or model.parents[j] != 0 or not model.jointPlacements[j].isIdentity():
                name = model.names[j]
                raise ValueError(f"free-flyer joint '{name}' must be joint 1 with an identity placement")
            axis[j] = FREE_FLYER
        elif kind in _REVOLUTE_AXIS:
            axis[j] = _REVOLUTE_AXIS[kind]
        else:
            raise ValueError(f"joint '{model.names[j]}' is a {kind}: only RX, RY, RZ and one free flyer")
    frame_ids = [_frame_id(model, name) for name in frame_names]
    frames = [model.frames[f] for f in frame_ids]
    return KinematicTree(
        parent=np.array(model.parents, dtype=np.int64),
        axis=axis,
        q_index=np.array(model.idx_qs, dtype=np.int64),
        v_index=np.array(model.idx_vs, dtype=np.int64),
        placement_R=np.array([m.rotation for m in model.jointPlacements], dtype=float).reshape(nj, 3, 3),
        placement_p=np.array([m.translation for m in model.jointPlacements], dtype=float).reshape(nj, 3),
        mass=np.array([i.mass for i in model.inertias], dtype=float),
        lever=np.array([i.lever for i in model.inertias], dtype=float).reshape(nj, 3),
        frame_joint=np.array([f.parentJoint for f in frames], dtype=np.int64),
        frame_R=np.array([f.placement.rotation for f in frames], dtype=float).reshape(len(frames), 3, 3),
        frame_p=np.array([f.placement.translation for f in frames], dtype=float).reshape(len(frames), 3),
    )


def _frame_id(model: pin.Model, name: str) -> int:
    for kind in _FRAME_TYPES:
        if model.existFrame(name, kind):
            return int(model.getFrameId(name, kind))
    names = [f.name for f in model.frames if f.type in _FRAME_TYPES]
    raise ModelError(model.name, "site or body", name, names)


@njit(cache=True)
def _rotate_rows(oR, j, a, ma, mb, mc, r00, r01, r02, r10, r11, r12, r20, r21, r22) -> None:
    """Row ``a`` of ``oR[j]`` = row (ma, mb, mc) times the rotation r."""
    oR[j, a, 0] = ma * r00 + mb * r10 + mc * r20
    oR[j, a, 1] = ma * r01 + mb * r11 + mc * r21
    oR[j, a, 2] = ma * r02 + mb * r12 + mc * r22


@njit(cache=True)
def forward_kinematics(parent, axis, q_index, placement_R, placement_p, q, oR, op) -> None:
    """World placements of every joint frame at configuration ``q`` (nq,): rotations ``oR`` (nj, 3, 3) and
    origins ``op`` (nj, 3) [m] (``oMi = oMi[parent] * jointPlacement * jMj(q)``); joint 0 is the identity."""
    for a in range(3):
        op[0, a] = 0.0
        for b in range(3):
            oR[0, a, b] = 1.0 if a == b else 0.0
    for j in range(1, parent.shape[0]):
        i = parent[j]
        k = axis[j]
        # oMi[parent] * jointPlacement
        for a in range(3):
            s = op[i, a]
            for c in range(3):
                s += oR[i, a, c] * placement_p[j, c]
            op[j, a] = s
            for b in range(3):
                s = 0.0
                for c in range(3):
                    s += oR[i, a, c] * placement_R[j, c, b]
                oR[j, a, b] = s
        if k == -2:  # free flyer: translation q[0:3] in the joint placement frame, quaternion q[3:7]
            n = q_index[j]
            m00, m01, m02 = oR[j, 0, 0], oR[j, 0, 1], oR[j, 0, 2]
            m10, m11, m12 = oR[j, 1, 0], oR[j, 1, 1], oR[j, 1, 2]
            m20, m21, m22 = oR[j, 2, 0], oR[j, 2, 1], oR[j, 2, 2]
            x, y, z = q[n], q[n + 1], q[n + 2]
            op[j, 0] += m00 * x + m01 * y + m02 * z
            op[j, 1] += m10 * x + m11 * y + m12 * z
            op[j, 2] += m20 * x + m21 * y + m22 * z
            tx, ty, tz, tw = q[n + 3], q[n + 4], q[n + 5], q[n + 6]
            x2, y2, z2 = 2.0 * tx, 2.0 * ty, 2.0 * tz
            wx, wy, wz = x2 * tw, y2 * tw, z2 * tw
            xx, xy, xz = x2 * tx, y2 * tx, z2 * tx
            yy, yz, zz = y2 * ty, z2 * ty, z2 * tz
            r00, r01, r02 = 1.0 - (yy + zz), xy - wz, xz + wy
            r10, r11, r12 = xy + wz, 1.0 - (xx + zz), yz - wx
            r20, r21, r22 = xz - wy, yz + wx, 1.0 - (xx + yy)
            _rotate_rows(oR, j, 0, m00, m01, m02, r00, r01, r02, r10, r11, r12, r20, r21, r22)
            _rotate_rows(oR, j, 1, m10, m11, m12, r00, r01, r02, r10, r11, r12, r20, r21, r22)
            _rotate_rows(oR, j, 2, m20, m21, m22, r00, r01, r02, r10, r11, r12, r20, r21, r22)
        elif k >= 0:  # revolute about joint-frame axis k: right-multiply by the elementary rotation
            angle = q[q_index[j]]
            s, c = np.sin(angle), np.cos(angle)
            u, w = (k + 1) % 3, (k + 2) % 3  # R_k(angle): e_u -> c e_u + s e_w, e_w -> -s e_u + c e_w
            for a in range(3):
                ru, rw = oR[j, a, u], oR[j, a, w]
                oR[j, a, u] = c * ru + s * rw
                oR[j, a, w] = c * rw - s * ru


@njit(cache=True)
def frame_pose(frame_joint, frame_R, frame_p, oR, op, f, R_out, p_out) -> None:
    """World placement of requested frame ``f`` after :func:`forward_kinematics`: rotation ``R_out`` (3, 3)
    and origin ``p_out`` (3,) [m]."""
    j = frame_joint[f]
    for a in range(3):
        s = op[j, a]
        for c in range(3):
            s += oR[j, a, c] * frame_p[f, c]
        p_out[a] = s
        for b in range(3):
            s = 0.0
            for c in range(3):
                s += oR[j, a, c] * frame_R[f, c, b]
            R_out[a, b] = s


@njit(cache=True)
def center_of_mass(mass, lever, oR, op, out) -> float:
    """Whole-body CoM in world [m] into ``out`` (3,) after :func:`forward_kinematics`; returns the total
    mass [kg]."""
    total, cx, cy, cz = 0.0, 0.0, 0.0, 0.0
    for j in range(1, mass.shape[0]):
        m = mass[j]
        lx, ly, lz = lever[j, 0], lever[j, 1], lever[j, 2]
        cx += m * (op[j, 0] + oR[j, 0, 0] * lx + oR[j, 0, 1] * ly + oR[j, 0, 2] * lz)
        cy += m * (op[j, 1] + oR[j, 1, 0] * lx + oR[j, 1, 1] * ly + oR[j, 1, 2] * lz)
        cz += m * (op[j, 2] + oR[j, 2, 0] * lx + oR[j, 2, 1] * ly + oR[j, 2, 2] * lz)
        total += m
    out[0], out[1], out[2] = cx / total, cy / total, cz / total
    return total

"""Kinematic tree of the Pinocchio model as arrays, with forward kinematics, frames and CoM in Numba."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from lola_sim.control.compiled.kernels import kernel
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
        ModelError: a joint is neither the universe, the free flyer nor revolute about x, y or z, or the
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
                problem = f"free-flyer joint '{name}' must be joint 1 with an identity placement"
                raise ModelError(model.name, "", "", problem=problem)
            axis[j] = FREE_FLYER
        elif kind in _REVOLUTE_AXIS:
            axis[j] = _REVOLUTE_AXIS[kind]
        else:
            problem = f"joint '{model.names[j]}' is a {kind}: only RX, RY, RZ and one free flyer"
            raise ModelError(model.name, "", "", problem=problem)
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


@kernel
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
        for a in range(3):  # oMi[parent] * jointPlacement
            s = op[i, a]
            for c in range(3):
                s += oR[i, a, c] * placement_p[j, c]
            op[j, a] = s
            for b in range(3):
                s = 0.0
                for c in range(3):
                    s += oR[i, a, c] * placement_R[j, c, b]
                oR[j, a, b] = s
        if k == -2:  # free flyer (identity placement, child of the universe): q[0:3], quaternion q[3:7]
            n = q_index[j]
            op[j, 0], op[j, 1], op[j, 2] = q[n], q[n + 1], q[n + 2]
            x, y, z, w = q[n + 3], q[n + 4], q[n + 5], q[n + 6]
            tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z  # Eigen's Quaternion::toRotationMatrix
            twx, twy, twz, txx, txy, txz = tx * w, ty * w, tz * w, tx * x, ty * x, tz * x
            tyy, tyz, tzz = ty * y, tz * y, tz * z
            oR[j, 0, 0], oR[j, 0, 1], oR[j, 0, 2] = 1.0 - (tyy + tzz), txy - twz, txz + twy
            oR[j, 1, 0], oR[j, 1, 1], oR[j, 1, 2] = txy + twz, 1.0 - (txx + tzz), tyz - twx
            oR[j, 2, 0], oR[j, 2, 1], oR[j, 2, 2] = txz - twy, tyz + twx, 1.0 - (txx + tyy)
        elif k >= 0:  # revolute about joint-frame axis k: right-multiply by the elementary rotation
            angle = q[q_index[j]]
            s, c = np.sin(angle), np.cos(angle)
            u, w = (k + 1) % 3, (k + 2) % 3  # R_k(angle): e_u -> c e_u + s e_w, e_w -> -s e_u + c e_w
            for a in range(3):
                ru, rw = oR[j, a, u], oR[j, a, w]
                oR[j, a, u] = c * ru + s * rw
                oR[j, a, w] = c * rw - s * ru


@kernel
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


@kernel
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


@kernel
def frame_jacobian_lwa(parent, axis, v_index, joint, point, oR, op, J_out) -> None:
    """(6, nv) Jacobian into ``J_out`` of a frame fixed to ``joint`` with world origin ``point`` (3,) [m],
    LOCAL_WORLD_ALIGNED (``pin.getFrameJacobian(.., LWA)``): rows linear velocity of the origin [m/s], then
    angular velocity [rad/s], both in world axes; columns v (base twist in the base frame, then joints)."""
    J_out[:, :] = 0.0
    j = joint
    while j > 0:
        col = v_index[j]
        if axis[j] == -2:  # free flyer: v[0:3] linear, v[3:6] angular velocity, both in the joint frame
            for k in range(3):
                _point_column(oR[j, 0, k], oR[j, 1, k], oR[j, 2, k], op, j, point, J_out, col + 3 + k)
                for a in range(3):
                    J_out[a, col + k] = oR[j, a, k]
        else:
            k = axis[j]
            _point_column(oR[j, 0, k], oR[j, 1, k], oR[j, 2, k], op, j, point, J_out, col)
        j = parent[j]


@kernel
def _point_column(wx, wy, wz, op, j, point, J_out, col) -> None:
    """Column ``col`` of a point Jacobian for a rotation about world axis w through ``op[j]``:
    linear ``w x (point - op[j])``, angular ``w``."""
    _cross_column(wx, wy, wz, point[0] - op[j, 0], point[1] - op[j, 1], point[2] - op[j, 2], J_out, col)
    J_out[3, col], J_out[4, col], J_out[5, col] = wx, wy, wz


@kernel
def _cross_column(wx, wy, wz, dx, dy, dz, J_out, col) -> None:
    """Rows 0-2 of column ``col`` of ``J_out`` = w x d."""
    J_out[0, col] = wy * dz - wz * dy
    J_out[1, col] = wz * dx - wx * dz
    J_out[2, col] = wx * dy - wy * dx


@kernel
def com_jacobian(parent, axis, v_index, mass, lever, oR, op, sub_mass, sub_moment, J_out) -> None:
    """(3, nv) Jacobian of the whole-body CoM [m per unit of v] into ``J_out``, world axes
    (``pin.jacobianCenterOfMass(model, data, q, False)``), after :func:`forward_kinematics`.

    ``sub_mass`` (nj,) and ``sub_moment`` (nj, 3) are work arrays: each joint's subtree mass [kg] and mass
    moment ``sum m_i c_i`` in world [kg m]. Column of joint j: ``(m_sub / M) w_j x (c_sub - o_j)``.
    """
    nj = parent.shape[0]
    for j in range(nj):
        m = mass[j]
        sub_mass[j] = m
        for a in range(3):
            sub_moment[j, a] = m * (
                op[j, a] + oR[j, a, 0] * lever[j, 0] + oR[j, a, 1] * lever[j, 1] + oR[j, a, 2] * lever[j, 2]
            )
    for j in range(nj - 1, 0, -1):  # children after parents: accumulate the subtrees
        i = parent[j]
        sub_mass[i] += sub_mass[j]
        for a in range(3):
            sub_moment[i, a] += sub_moment[j, a]
    inv_total = 1.0 / sub_mass[0]
    for j in range(1, nj):
        # (m_sub / M) w x (c_sub - o) = w x (moment_sub - m_sub o) / M
        scale = sub_mass[j] * inv_total
        dx = (sub_moment[j, 0] - sub_mass[j] * op[j, 0]) * inv_total
        dy = (sub_moment[j, 1] - sub_mass[j] * op[j, 1]) * inv_total
        dz = (sub_moment[j, 2] - sub_mass[j] * op[j, 2]) * inv_total
        col = v_index[j]
        if axis[j] == -2:  # free flyer: angular columns, and the base's linear velocity moves the subtree
            for k in range(3):
                _cross_column(oR[j, 0, k], oR[j, 1, k], oR[j, 2, k], dx, dy, dz, J_out, col + 3 + k)
                for a in range(3):
                    J_out[a, col + k] = scale * oR[j, a, k]
        else:
            k = axis[j]
            _cross_column(oR[j, 0, k], oR[j, 1, k], oR[j, 2, k], dx, dy, dz, J_out, col)


@kernel
def integrate(q, v, out) -> None:
    """``out = pin.integrate(model, q, v)`` for a free flyer at q[0:7], v[0:6] followed by revolute joints
    (q[7 + i] + v[6 + i]): base pose ``M exp6(v[0:6])`` with the twist in the base frame, quaternion
    (x, y, z, w) on the side of the old one (positive dot product), first-order normalized like Pinocchio."""
    ux, uy, uz, wx, wy, wz = v[0], v[1], v[2], v[3], v[4], v[5]
    t2 = wx * wx + wy * wy + wz * wz
    t = np.sqrt(t2)
    if t < 1e-4:  # Taylor series of the coefficients below (errors ~t^4 / 720)
        a, b, h, c = 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0, 0.5 - t2 / 48.0, 1.0 - t2 / 8.0
    else:
        a, b = (1.0 - np.cos(t)) / t2, (t - np.sin(t)) / (t2 * t)
        h, c = np.sin(0.5 * t) / t, np.cos(0.5 * t)
    # exp6 translation V u, V = I + a [w]x + b [w]x^2
    cx, cy, cz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux
    ccx, ccy, ccz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
    px, py, pz = ux + a * cx + b * ccx, uy + a * cy + b * ccy, uz + a * cz + b * ccz
    x, y, z, w = q[3], q[4], q[5], q[6]
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz, txx, txy, txz = tx * w, ty * w, tz * w, tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    out[0] = q[0] + (1.0 - (tyy + tzz)) * px + (txy - twz) * py + (txz + twy) * pz
    out[1] = q[1] + (txy + twz) * px + (1.0 - (txx + tzz)) * py + (tyz - twx) * pz
    out[2] = q[2] + (txz - twy) * px + (tyz + twx) * py + (1.0 - (txx + tyy)) * pz
    # quaternion product q * (h w, c)
    ex, ey, ez = h * wx, h * wy, h * wz
    nx = w * ex + x * c + y * ez - z * ey
    ny = w * ey - x * ez + y * c + z * ex
    nz = w * ez + x * ey - y * ex + z * c
    nw = w * c - x * ex - y * ey - z * ez
    alpha = (3.0 - (nx * nx + ny * ny + nz * nz + nw * nw)) * 0.5
    if nx * x + ny * y + nz * z + nw * w < 0.0:  # the side of the old quaternion (rotations beyond pi)
        alpha = -alpha
    out[3], out[4], out[5], out[6] = alpha * nx, alpha * ny, alpha * nz, alpha * nw
    for i in range(7, q.shape[0]):
        out[i] = q[i] + v[i - 1]

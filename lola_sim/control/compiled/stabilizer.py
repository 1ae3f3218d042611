"""The stabilizer of lola_sim.control.controller (WalkingController.update up to the IK) compiled with Numba.

A port of the tick's (a) inclination control, (c) DCM feedback and CoM integral, (b) force distribution and
foot admittance (lola_sim.control.force_control), the foothold offsets and IK-frame shift
(lola_sim.control.support) and the wrench low-pass, in the same operations and order as the Python twin. Side
index 0 = left, 1 = right.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from lola_sim.control.compiled.kernels import kernel
from lola_sim.control.compiled.layout import GAIN, gains_array
from lola_sim.control.compiled.reference_arrays import ReferenceArrays, reference_index
from lola_sim.control.controller import ControllerConfig
from lola_sim.control.force_control import HEEL_UP_BLEND, SoleRegion
from planners.robot import RobotDescription

# Places in the ``gains`` array (compile-time constants for Numba), from its layout (layout.GAIN_NAMES).
TILT_KP = GAIN["tilt_kp"]
TILT_KD = GAIN["tilt_kd"]
DCM_GAIN = GAIN["dcm_gain"]
COM_GAIN = GAIN["com_gain"]
COM_LEAK = GAIN["com_leak"]
COM_LIMIT = GAIN["com_correction_limit"]
DT = GAIN["dt"]
REGION_X_MIN = GAIN["region_x_min"]
REGION_X_MAX = GAIN["region_x_max"]
REGION_HALF_WIDTH = GAIN["region_half_width"]
WRENCH_ALPHA = GAIN["wrench_alpha"]
SUPPORT_KEEP = GAIN["support_keep"]
MOMENT_GAIN = GAIN["moment_gain"]
ROTATION_LEAK = GAIN["rotation_leak"]
ROTATION_LIMIT = GAIN["rotation_limit"]
FORCE_GAIN = GAIN["force_gain"]
HEIGHT_LEAK = GAIN["height_leak"]
HEIGHT_LIMIT = GAIN["height_limit"]
SWING_LEAK = GAIN["swing_leak"]
TRACK_FOOTHOLDS = GAIN["track_footholds"]
TOE_AXIS_X = GAIN["toe_axis_x"]
TOE_LENGTH = GAIN["toe_length"]
REGION_MARGIN = GAIN["region_margin"]


def stabilizer_gains(config: ControllerConfig, robot: RobotDescription) -> np.ndarray:
    """The float64 ``gains`` array of :func:`stabilize`, entries named by ``layout.GAIN_NAMES``: the
    controller's gains as they are, the sole region ``SoleRegion.of(robot, zmp_margin)``, the wrench
    low-pass alpha = 1 - exp(-2 pi f_c dt), the foothold-offset decay per tick exp(-decay dt), the admittance
    gains (``config.admittance_gains()``) and ``track_footholds`` as 1.0 or 0.0."""
    region = SoleRegion.of(robot, config.zmp_margin)
    adm = config.admittance_gains()
    return gains_array(
        {
            "tilt_kp": config.tilt_kp,
            "tilt_kd": config.tilt_kd,
            "dcm_gain": config.dcm_gain,
            "com_gain": config.com_gain,
            "com_leak": config.com_leak,
            "com_correction_limit": config.com_correction_limit,
            "dt": config.dt,
            "region_x_min": region.x_min,
            "region_x_max": region.x_max,
            "region_half_width": region.half_width,
            "wrench_alpha": 1.0 - math.exp(-2.0 * math.pi * config.wrench_cutoff * config.dt),
            "support_keep": math.exp(-config.foothold_offset_decay * config.dt),
            "moment_gain": adm.moment_gain,
            "rotation_leak": adm.rotation_leak,
            "rotation_limit": adm.rotation_limit,
            "force_gain": adm.force_gain,
            "height_leak": adm.height_leak,
            "height_limit": adm.height_limit,
            "swing_leak": adm.swing_leak,
            "track_footholds": 1.0 if config.track_footholds else 0.0,
            "toe_axis_x": region.toe_axis_x,
            "toe_length": region.toe_length,
            "region_margin": region.margin,
        }
    )


class StabilizerState(NamedTuple):
    """The stabilizer's persistent feedback state (mutated in place by :func:`stabilize`)."""

    dc: np.ndarray
    """CoM target correction (x, y) [m], (2,)."""
    wrench: np.ndarray
    """Low-passed measured (T_x [N m], T_y [N m], F_z [N]) per side, foot heading frame, (2, 3)."""
    offset: np.ndarray
    """Foothold offsets o_i (x, y) [m] (lola_sim.control.support), (2, 2)."""
    shift: np.ndarray
    """IK-frame shift delta (x, y) [m], (2,)."""
    previous_contact: np.ndarray
    """Contact flags of the last tick (bool, (2,)); True after a reset, as in SupportOffsets."""
    rotation: np.ndarray
    """Admittance (roll, pitch) per foot, foot frame [rad], (2, 2)."""
    height_difference: np.ndarray
    """Admittance left-minus-right height [m], (1,)."""

    @classmethod
    def zeros(cls) -> StabilizerState:
        """The state after WalkingController.reset_feedback."""
        state = cls(
            np.zeros(2), np.zeros((2, 3)), np.zeros((2, 2)), np.zeros(2), np.ones(2, dtype=np.bool_),
            np.zeros((2, 2)), np.zeros(1),
        )  # fmt: skip
        return state

    def reset(self) -> None:
        """In place: WalkingController.reset_feedback (FootAdmittance.reset, SupportOffsets.reset)."""
        for a in (self.dc, self.wrench, self.offset, self.shift, self.rotation, self.height_difference):
            a[...] = 0.0
        self.previous_contact[...] = True


class StabilizerOutput(NamedTuple):
    """What :func:`stabilize` writes each tick (allocated once)."""

    com_target: np.ndarray
    """CoM target of the IK (plan plus correction, IK frame) [m], (3,)."""
    foot_position: np.ndarray
    """Sole targets of the IK (IK frame, admittance height applied) [m], (2, 3)."""
    foot_rotation: np.ndarray
    """Sole orientation targets (planned rotation times Rx(roll) Ry(pitch)), (2, 3, 3)."""
    toe_angle: np.ndarray
    """Planned toe angles [rad], (2,)."""
    zmp_desired: np.ndarray
    """Desired ZMP after inclination and DCM feedback (x, y) [m], (2,)."""
    zmp_reference: np.ndarray
    """Planned ZMP (x, y) [m] of the tracked sample, (2,) (logging)."""
    com_reference: np.ndarray
    """Planned CoM [m] of the tracked sample, (3,) (logging)."""

    @classmethod
    def zeros(cls) -> StabilizerOutput:
        return cls(np.zeros(3), np.zeros((2, 3)), np.zeros((2, 3, 3)), np.zeros(2), np.zeros(2), np.zeros(2),
                   np.zeros(3))  # fmt: skip


@kernel
def _max(a: float, b: float) -> float:
    """Python's ``max(a, b)`` (keeps ``a`` unless ``b > a``)."""
    return b if b > a else a


@kernel
def _min(a: float, b: float) -> float:
    """Python's ``min(a, b)`` (keeps ``a`` unless ``b < a``)."""
    return b if b < a else a


@kernel
def _clamp(x: float, limit: float) -> float:
    """``min(limit, max(-limit, x))``."""
    return _min(limit, _max(-limit, x))


@kernel
def _sole_wrench(
    c: float, s: float, ox: float, oy: float, fz: float, gains: np.ndarray, toe_angle: float,
    cut_lo: float, cut_hi: float,
) -> tuple:  # fmt: skip
    """force_control._sole_wrench: (T_x, T_y, F_z) of a CoP offset (ox, oy) (world axes) from the sole
    point under ``fz`` [N], clamped to the sole region in the heading frame (heading cos ``c``, sin ``s``)
    of a foot whose toe joint is at ``toe_angle`` [rad] and whose part on its tread is ``cut_lo .. cut_hi``
    [m] (SoleRegion.x_range)."""
    x_lo, x_hi = gains[REGION_X_MIN], gains[REGION_X_MAX]
    blend = -toe_angle / HEEL_UP_BLEND
    if blend > 0.0 and gains[TOE_LENGTH] > 0.0:
        blend = _min(1.0, blend)
        axis = gains[TOE_AXIS_X] * math.cos(toe_angle)
        lo, hi = axis + gains[REGION_MARGIN], axis + gains[TOE_LENGTH] - gains[REGION_MARGIN]
        x_lo, x_hi = x_lo + blend * (lo - x_lo), x_hi + blend * (hi - x_hi)
    x_lo, x_hi = _max(x_lo, cut_lo + gains[REGION_MARGIN]), _min(x_hi, cut_hi - gains[REGION_MARGIN])
    if x_lo > x_hi:
        x_lo = x_hi = 0.5 * (x_lo + x_hi)
    hx = _min(x_hi, _max(x_lo, c * ox + s * oy))
    hw = gains[REGION_HALF_WIDTH]
    hy = _min(hw, _max(-hw, -s * ox + c * oy))
    return hy * fz, -hx * fz, fz


@kernel
def stabilize(
    t, tilt, tilt_rate, com, com_velocity, contact, foot_position_est, foot_force, foot_torque,
    t0, dt, n, ref_com, ref_com_velocity, ref_zmp, ref_omega, ref_torso_cos, ref_torso_sin,
    ref_foot_position, ref_foot_rotation, ref_foot_cos, ref_foot_sin, ref_toe_angle, ref_sole_x_cut,
    gains, dc, wrench, offset, shift, previous_contact, rotation, height_difference,
    com_target, foot_position, foot_rotation, toe_angle, zmp_desired, zmp_reference, com_reference,
) -> int:  # fmt: skip
    """One tick of WalkingController.update without the IK; returns the tracked reference index k.

    Args (world frame of the pattern, SI units):
        t: estimate time [s]; tilt, tilt_rate: upper-body (roll, pitch) [rad], [rad/s] (2,); com,
            com_velocity: estimated CoM [m], [m/s] (3,); contact: (2,) bool; foot_position_est: estimated
            sole points (2, 3) [m]; foot_force, foot_torque: world ground reaction about each sole point
            (2, 3) [N], [N m].
        t0 ... ref_sole_x_cut: the fields of a :class:`ReferenceArrays` (torso_point, torso_rotation left
            out).
        gains: :func:`stabilizer_gains`.
        dc ... height_difference: the fields of a :class:`StabilizerState`, updated in place.
        com_target ... com_reference: the fields of a :class:`StabilizerOutput`, written.
    """
    k = reference_index(t, t0, dt, n)
    # wrench low-pass (WalkingController._filter_wrenches), moments in the foot heading frame
    a = gains[WRENCH_ALPHA]
    for s in range(2):
        tx, ty, fz = foot_torque[s, 0], foot_torque[s, 1], foot_force[s, 2]
        c, sn = ref_foot_cos[s, k], ref_foot_sin[s, k]
        wrench[s, 0] += a * (c * tx + sn * ty - wrench[s, 0])
        wrench[s, 1] += a * (-sn * tx + c * ty - wrench[s, 1])
        wrench[s, 2] += a * (fz - wrench[s, 2])
    f_total = _max(wrench[0, 2] + wrench[1, 2], 1.0)
    if gains[TRACK_FOOTHOLDS] != 0.0:  # SupportOffsets.update
        keep = gains[SUPPORT_KEEP]
        for s in range(2):
            if contact[s]:
                if not previous_contact[s]:  # touch-down
                    offset[s, 0] = foot_position_est[s, 0] - ref_foot_position[s, k, 0]
                    offset[s, 1] = foot_position_est[s, 1] - ref_foot_position[s, k, 1]
            else:
                offset[s, 0] *= keep
                offset[s, 1] *= keep
            previous_contact[s] = contact[s]
        total = sum_x = sum_y = 0.0
        for s in range(2):
            if contact[s]:
                w = _max(wrench[s, 2], 1.0)
                total += w
                sum_x += w * offset[s, 0]
                sum_y += w * offset[s, 1]
        if total != 0.0:
            shift[0], shift[1] = sum_x / total, sum_y / total

    # (a) inclination control: desired contact moments from the tilt, as a ZMP shift (heading frame).
    dtx = -(gains[TILT_KP] * tilt[0] + gains[TILT_KD] * tilt_rate[0])
    dty = -(gains[TILT_KP] * tilt[1] + gains[TILT_KD] * tilt_rate[1])
    cy, sy = ref_torso_cos[k], ref_torso_sin[k]
    dpx_h, dpy_h = -dty / f_total, dtx / f_total
    # (c) DCM feedback into the desired ZMP and the CoM integral.
    omega = ref_omega[k]
    cx, cy_, cz = ref_com[k, 0], ref_com[k, 1], ref_com[k, 2]
    ex, ey = com[0] - cx, com[1] - cy_
    evx, evy = com_velocity[0] - ref_com_velocity[k, 0], com_velocity[1] - ref_com_velocity[k, 1]
    kxi = gains[DCM_GAIN]
    px = ref_zmp[k, 0] + kxi * (ex + evx / omega) + cy * dpx_h - sy * dpy_h
    py = ref_zmp[k, 1] + kxi * (ey + evy / omega) + sy * dpx_h + cy * dpy_h
    lim, step, kc, leak = gains[COM_LIMIT], gains[DT], gains[COM_GAIN], gains[COM_LEAK]
    dc[0] = _clamp(dc[0] + step * (-kc * ex - leak * dc[0]), lim)
    dc[1] = _clamp(dc[1] + step * (-kc * ey - leak * dc[1]), lim)

    # (b) force distribution (force_control.distribute_zmp) and admittance (FootAdmittance.update).
    lx, ly = ref_foot_position[0, k, 0] + offset[0, 0], ref_foot_position[0, k, 1] + offset[0, 1]
    rx, ry = ref_foot_position[1, k, 0] + offset[1, 0], ref_foot_position[1, k, 1] + offset[1, 1]
    l_tx = l_ty = l_fz = r_tx = r_ty = r_fz = 0.0
    if contact[0] and contact[1]:
        ax, ay = lx - rx, ly - ry
        alpha = ((px - rx) * ax + (py - ry) * ay) / _max(ax * ax + ay * ay, 1e-12)
        alpha = _min(1.0, _max(0.0, alpha))
        ox, oy = px - (rx + alpha * ax), py - (ry + alpha * ay)
        l_tx, l_ty, l_fz = _sole_wrench(
            ref_foot_cos[0, k], ref_foot_sin[0, k], ox, oy, alpha * f_total, gains, ref_toe_angle[0, k],
            ref_sole_x_cut[0, k, 0], ref_sole_x_cut[0, k, 1],
        )  # fmt: skip
        r_fz = (1.0 - alpha) * f_total
        r_tx, r_ty, r_fz = _sole_wrench(
            ref_foot_cos[1, k], ref_foot_sin[1, k], ox, oy, r_fz, gains, ref_toe_angle[1, k],
            ref_sole_x_cut[1, k, 0], ref_sole_x_cut[1, k, 1],
        )  # fmt: skip
    elif contact[0]:
        l_tx, l_ty, l_fz = _sole_wrench(
            ref_foot_cos[0, k], ref_foot_sin[0, k], px - lx, py - ly, f_total, gains, ref_toe_angle[0, k],
            ref_sole_x_cut[0, k, 0], ref_sole_x_cut[0, k, 1],
        )  # fmt: skip
    elif contact[1]:
        r_tx, r_ty, r_fz = _sole_wrench(
            ref_foot_cos[1, k], ref_foot_sin[1, k], px - rx, py - ry, f_total, gains, ref_toe_angle[1, k],
            ref_sole_x_cut[1, k, 0], ref_sole_x_cut[1, k, 1],
        )  # fmt: skip
    step, rlim, kt = gains[DT], gains[ROTATION_LIMIT], gains[MOMENT_GAIN]
    rleak, swing = gains[ROTATION_LEAK], gains[SWING_LEAK]
    for s in range(2):
        r0, r1 = rotation[s, 0], rotation[s, 1]
        if contact[s]:
            tx_d, ty_d = (l_tx, l_ty) if s == 0 else (r_tx, r_ty)
            droll = kt * (wrench[s, 0] - tx_d) - rleak * r0
            dpitch = kt * (wrench[s, 1] - ty_d) - rleak * r1
        else:
            droll, dpitch = -swing * r0, -swing * r1
        rotation[s, 0] = _clamp(r0 + step * droll, rlim)
        rotation[s, 1] = _clamp(r1 + step * dpitch, rlim)
    dz = height_difference[0]
    if contact[0] and contact[1]:
        err = (wrench[0, 2] - wrench[1, 2]) - (l_fz - r_fz)
        ddz = gains[FORCE_GAIN] * err - gains[HEIGHT_LEAK] * dz
    else:
        ddz = -swing * dz
    height_difference[0] = _clamp(dz + step * ddz, gains[HEIGHT_LIMIT])

    # the IK targets (WalkingController._modified_feet), IK frame shifted by delta
    d0, d1 = shift[0], shift[1]
    com_target[0], com_target[1], com_target[2] = cx + dc[0] - d0, cy_ + dc[1] - d1, cz
    for s in range(2):
        height = 0.5 * height_difference[0] if s == 0 else -0.5 * height_difference[0]
        foot_position[s, 0] = ref_foot_position[s, k, 0] + (offset[s, 0] - d0)
        foot_position[s, 1] = ref_foot_position[s, k, 1] + (offset[s, 1] - d1)
        foot_position[s, 2] = ref_foot_position[s, k, 2] + height
        roll, pitch = rotation[s, 0], rotation[s, 1]
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        m10, m12, m20, m22 = sr * sp, -sr * cp, -cr * sp, cr * cp  # roll_pitch_matrix: Rx(roll) Ry(pitch)
        for i in range(3):
            q0, q1, q2 = (
                ref_foot_rotation[s, k, i, 0],
                ref_foot_rotation[s, k, i, 1],
                ref_foot_rotation[s, k, i, 2],
            )
            foot_rotation[s, i, 0] = q0 * cp + q1 * m10 + q2 * m20
            foot_rotation[s, i, 1] = q0 * 0.0 + q1 * cr + q2 * sr
            foot_rotation[s, i, 2] = q0 * sp + q1 * m12 + q2 * m22
        toe_angle[s] = ref_toe_angle[s, k]
    zmp_desired[0], zmp_desired[1] = px, py
    zmp_reference[0], zmp_reference[1] = ref_zmp[k, 0], ref_zmp[k, 1]
    com_reference[0], com_reference[1], com_reference[2] = cx, cy_, cz
    return k


def stabilize_arrays(
    t: float, estimate, ref: ReferenceArrays, gains: np.ndarray, state: StabilizerState, out: StabilizerOutput
) -> int:
    """:func:`stabilize` on NamedTuples (Python side, tests): ``estimate`` has the fields tilt, tilt_rate,
    com, com_velocity, contact, foot_position, foot_force, foot_torque of the compiled estimator's arrays."""
    e = estimate
    return stabilize(
        t, e.tilt, e.tilt_rate, e.com, e.com_velocity, e.contact,
        e.foot_position, e.foot_force, e.foot_torque,
        ref.t0, ref.dt, ref.n, ref.com, ref.com_velocity, ref.zmp, ref.omega, ref.torso_cos, ref.torso_sin,
        ref.foot_position, ref.foot_rotation, ref.foot_cos, ref.foot_sin, ref.toe_angle, ref.sole_x_cut,
        gains, *state, *out,
    )  # fmt: skip

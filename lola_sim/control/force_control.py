"""Foot force/moment control: the desired ZMP split into foot wrenches, and the admittance that tracks them.

Conventions: each foot's wrench is the ground reaction about its sole point in the foot's heading frame
(x along the foot, y to its left, z up). A CoP offset (p_x, p_y) from the sole point under a vertical
force F_z gives T_x = p_y F_z and T_y = -p_x F_z. Positive foot pitch turns the toe down (pattern.py), so
a CoP that must move forward (T_y,des < T_y) asks for more pitch: d(pitch)/dt = K_T (T_y - T_y,des); the
same holds for roll (positive roll lifts the foot's left edge): d(roll)/dt = K_T (T_x - T_x,des).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from planners.robot import SIDES, RobotDescription

#: A foot's wrench as the controller tracks it: (T_x [N m], T_y [N m], F_z [N]) in its heading frame.
Wrench = tuple[float, float, float]


#: Heel-up pitch [rad] over which the desired-CoP region moves from the flat sole to the toe segment.
HEEL_UP_BLEND = 0.02


@dataclass(frozen=True)
class SoleRegion:
    """Where a desired CoP may lie, relative to the sole point in the foot's heading frame [m].

    A flat foot: ``x_min .. x_max`` (the sole behind the toe joint). A foot whose toe segment stands flat
    while its heel is up (heel-off, toe-first landing: toe angle ``-p`` for a heel-up pitch ``p``) touches
    with the toe segment only, from the toe axis (``toe_axis_x cos p`` ahead of the sole point) to the toe
    tip, shrunk by ``margin``; over the first :data:`HEEL_UP_BLEND` of pitch the bounds move linearly from
    the one to the other. ``toe_length = 0``: no toe segment, the flat region at every toe angle.
    """

    x_min: float
    x_max: float
    half_width: float
    toe_axis_x: float = 0.0
    """Toe axis ahead of the sole point [m]."""
    toe_length: float = 0.0
    """Toe segment from the axis to the tip [m] (0: the flat region only)."""
    margin: float = 0.0
    """Distance kept from the toe segment's ends [m]."""

    @classmethod
    def of(cls, robot: RobotDescription, margin: float) -> SoleRegion:
        """The flat sole behind the toe joint and the toe segment of ``robot``, shrunk by ``margin`` [m]."""
        return cls(
            -robot.heel_length + margin,
            robot.toe_axis_x - margin,
            robot.foot_width / 2.0 - margin,
            toe_axis_x=robot.toe_axis_x,
            toe_length=robot.toe_length,
            margin=margin,
        )

    def x_range(
        self, toe_angle: float, cut_lo: float = -math.inf, cut_hi: float = math.inf
    ) -> tuple[float, float]:
        """(x_min, x_max) [m] of a contact foot whose toe joint is at ``toe_angle`` [rad] (class doc), within
        the part ``cut_lo .. cut_hi`` [m] of the sole on its tread (``ReferenceSamples.sole_x_cut``) shrunk by
        ``margin``; where nothing of it is left, the middle of what the cut leaves."""
        blend = -toe_angle / HEEL_UP_BLEND
        if not (blend > 0.0 and self.toe_length > 0.0):
            x_lo, x_hi = self.x_min, self.x_max
        else:
            blend = min(1.0, blend)
            axis = self.toe_axis_x * math.cos(toe_angle)
            lo, hi = axis + self.margin, axis + self.toe_length - self.margin
            x_lo, x_hi = self.x_min + blend * (lo - self.x_min), self.x_max + blend * (hi - self.x_max)
        x_lo, x_hi = max(x_lo, cut_lo + self.margin), min(x_hi, cut_hi - self.margin)
        if x_lo > x_hi:
            x_lo = x_hi = 0.5 * (x_lo + x_hi)
        return x_lo, x_hi

    def clamp(self, x: float, y: float, toe_angle: float = 0.0) -> tuple[float, float]:
        x_lo, x_hi = self.x_range(toe_angle)
        return min(x_hi, max(x_lo, x)), min(self.half_width, max(-self.half_width, y))


class SolePlacement(NamedTuple):
    """A contact sole: sole point (x, y) in world [m], the cos/sin of its heading, its planned toe angle
    [rad] (which part of the sole touches, :class:`SoleRegion`) and the part of it on its tread along its
    heading [m] (``ReferenceSamples.sole_x_cut``) (built every tick)."""

    x: float
    y: float
    cos_yaw: float
    sin_yaw: float
    toe_angle: float = 0.0
    cut_lo: float = -math.inf
    cut_hi: float = math.inf


def distribute_zmp(
    zmp: tuple[float, float], total_force: float, soles: Mapping[str, SolePlacement], region: SoleRegion
) -> dict[str, Wrench]:
    """Desired wrench of each contact foot such that their ZMP is ``zmp`` (x, y, world) [m].

    Two feet: the force share alpha of the left foot is the projection of the ZMP on the line from the
    right to the left sole point (clamped to [0, 1]); the part of the ZMP off that line becomes the same
    CoP offset under both feet. One foot carries everything. Each CoP is clamped to ``region`` (the toe
    segment of a heel-up foot, :meth:`SoleRegion.x_range`), so a ZMP outside the support polygon asks for
    the nearest achievable wrench.
    """
    if not soles:
        return {}
    px, py = zmp
    if len(soles) == 2:
        first, second = SIDES
        left, right = soles[first], soles[second]
        ax, ay = left.x - right.x, left.y - right.y
        alpha = ((px - right.x) * ax + (py - right.y) * ay) / max(ax * ax + ay * ay, 1e-12)
        alpha = min(1.0, max(0.0, alpha))
        ox, oy = px - (right.x + alpha * ax), py - (right.y + alpha * ay)
        return {
            first: _sole_wrench(left, ox, oy, alpha * total_force, region),
            second: _sole_wrench(right, ox, oy, (1.0 - alpha) * total_force, region),
        }
    ((side, sole),) = soles.items()
    return {side: _sole_wrench(sole, px - sole.x, py - sole.y, total_force, region)}


def _sole_wrench(sole: SolePlacement, ox: float, oy: float, fz: float, region: SoleRegion) -> Wrench:
    """The wrench of a CoP offset (ox, oy) (world axes) from the sole point under ``fz``, clamped to
    ``region`` in the foot's heading frame."""
    c, s = sole.cos_yaw, sole.sin_yaw
    x_lo, x_hi = region.x_range(sole.toe_angle, sole.cut_lo, sole.cut_hi)
    hx = min(x_hi, max(x_lo, c * ox + s * oy))
    hy = min(region.half_width, max(-region.half_width, -s * ox + c * oy))
    return (hy * fz, -hx * fz, fz)


@dataclass(frozen=True)
class AdmittanceGains:
    """Gains of :class:`FootAdmittance` (see :class:`lola_sim.control.controller.ControllerConfig`)."""

    moment_gain: float
    """K_T [rad/(N m s)]."""
    rotation_leak: float
    """[1/s]."""
    rotation_limit: float
    """[rad]."""
    force_gain: float
    """[m/(N s)]."""
    height_leak: float
    """[1/s]."""
    height_limit: float
    """[m]."""
    swing_leak: float
    """Leak of a foot without contact [1/s]."""
    dt: float
    """[s]."""


class FootAdmittance:
    """Leaky, limited integrators of each foot's (roll, pitch) and of the left-minus-right height.

    A foot tipping over an edge measures its CoP beyond the desired region's limit: the law then turns
    the foot back toward flat contact (toe up when tipping over the toe), which brings the heel down and
    rights the robot.
    """

    def __init__(self, gains: AdmittanceGains):
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        self.rotation = {s: [0.0, 0.0] for s in SIDES}
        """(roll, pitch) added to each foot's planned orientation, in the foot frame [rad]."""
        self.height_difference = 0.0
        """Left foot raised by half of it, right foot lowered by half [m]."""

    def height(self, side: str) -> float:
        """Height modification of one foot [m]."""
        return 0.5 * self.height_difference if side == SIDES[0] else -0.5 * self.height_difference

    def update(self, desired: Mapping[str, Wrench], measured: Mapping[str, Sequence[float]]) -> None:
        """One tick. ``desired`` holds the contact feet only; the others relax to the plan.

        In double support the height difference follows the vertical force difference: a foot that
        carries more than its share is raised, d(dz)/dt = K_F ((F_l - F_r) - (F_l,des - F_r,des)) - dz / T.
        """
        g, dt = self.gains, self.gains.dt
        lim = g.rotation_limit
        for s in SIDES:
            rot = self.rotation[s]
            if s in desired:
                tx_d, ty_d, _ = desired[s]
                tx, ty, _ = measured[s]
                droll = g.moment_gain * (tx - tx_d) - g.rotation_leak * rot[0]
                dpitch = g.moment_gain * (ty - ty_d) - g.rotation_leak * rot[1]
            else:
                droll, dpitch = -g.swing_leak * rot[0], -g.swing_leak * rot[1]
            rot[0] = min(lim, max(-lim, rot[0] + dt * droll))
            rot[1] = min(lim, max(-lim, rot[1] + dt * dpitch))
        dz = self.height_difference
        if len(desired) == 2:
            left, right = SIDES
            err = (measured[left][2] - measured[right][2]) - (desired[left][2] - desired[right][2])
            ddz = g.force_gain * err - g.height_leak * dz
        else:
            ddz = -g.swing_leak * dz
        self.height_difference = min(g.height_limit, max(-g.height_limit, dz + dt * ddz))


def roll_pitch_matrix(roll: float, pitch: float) -> np.ndarray:
    """Rx(roll) @ Ry(pitch): the admittance rotation in the foot frame, (3, 3)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    # built flat and reshaped: cheaper than from nested rows (twice every tick)
    return np.array((cp, 0.0, sp, sr * sp, cr, -sr * cp, -cr * sp, sr, cr * cp)).reshape(3, 3)

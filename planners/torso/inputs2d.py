"""The 2-D sagittal model's inputs sampled from the pattern: sample times, headings, h_x and ankle heights.

Inputs are r_b = (x_b, y_b, z_b), the sole points r_fi, the foot pitch phi and the toe angle phi_toe
(paper, Appendix). The torso is upright, so the hip is r_b + Rz(torso yaw) hip_offset and only its height
depends on z_b: everything else is sampled here once per planning cycle, before z_b is known.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..pattern import Step, Trajectory
from ..pattern_tables import MeanYaw
from ..robot import SIDES
from .base import TorsoHeightContext

_EPS = 1e-9


@dataclass(frozen=True)
class SagittalInputs:
    """The 2-D model's inputs sampled at ``t``: everything that does not depend on z_b.

    Per-leg arrays have shape (2, n) with the legs in :data:`planners.robot.SIDES` order.
    """

    t: np.ndarray
    """Sample times [s], shape (n,)."""
    h_x: np.ndarray
    """Ankle minus hip along the foot heading [m] (> 0: ankle ahead of the hip)."""
    z_ankle: np.ndarray
    """Ankle height in world [m]."""
    foot_pitch: np.ndarray
    """The paper's phi [rad] (> 0: heel up)."""
    toe_angle: np.ndarray
    """The paper's phi_toe [rad] (toe joint angle)."""


def horizon_samples(steps: tuple[Step, ...], dt: float) -> np.ndarray:
    """Sample times [s] over the steps at about ``dt`` [s], with every step's start and end among them."""
    pieces = [np.linspace(s.t_start, s.t_end, max(2, int(np.ceil(s.duration / dt))) + 1)[:-1] for s in steps]
    return np.concatenate([*pieces, [steps[-1].t_end]])


def _heading_from_steps(steps: tuple[Step, ...], side: str, t: np.ndarray) -> np.ndarray:
    """Foot yaw [rad] from the steps: held in stance, blended (smoothstep) from lift-off to touch-down."""
    yaw = np.full(t.shape, steps[0].start[side].yaw, dtype=float)
    for step in steps:
        start = step.start[side].yaw
        yaw = np.where(t >= step.t_start, start, yaw)
        if step.swing_side == side:
            span = max(step.t_touchdown - step.t_liftoff, _EPS)
            s = np.clip((t - step.t_liftoff) / span, 0.0, 1.0)
            blend = start + (s * s * (3.0 - 2.0 * s)) * (step.target.yaw - start)
            yaw = np.where(t >= step.t_start, blend, yaw)
    return yaw


def headings(context: TorsoHeightContext, t: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Foot yaw per side and torso yaw [rad] at ``t`` [s], each shape (n,).

    From the context when it has them; otherwise the feet hold their foothold headings (blended through
    the swing) and the torso faces the mean of the two feet.
    """
    t = np.asarray(t, dtype=float)
    if context.foot_yaw is not None:
        foot_yaw = {s: np.asarray(context.foot_yaw[s](t), dtype=float).reshape(t.shape) for s in SIDES}
    else:
        foot_yaw = {s: _heading_from_steps(context.steps, s, t) for s in SIDES}
    torso_yaw = context.torso_yaw
    if isinstance(torso_yaw, MeanYaw) and torso_yaw.foot_yaw is context.foot_yaw:
        # MeanYaw's sum over the foot yaws sampled above (the generator's torso yaw), not sampled again
        return foot_yaw, cast(np.ndarray, 0.5 * sum(foot_yaw[s] for s in SIDES))
    if torso_yaw is not None:
        return foot_yaw, np.asarray(torso_yaw(t), dtype=float).reshape(t.shape)
    left, right = foot_yaw["left"], foot_yaw["right"]
    return foot_yaw, right + 0.5 * np.angle(np.exp(1j * (left - right)))


def sample_inputs(
    hip_xy: np.ndarray,
    ankle_height: float,
    t: np.ndarray,
    torso_xy: Trajectory,
    foot_position: Mapping[str, Trajectory],
    foot_pitch: Mapping[str, Trajectory],
    toe_angle: Mapping[str, Trajectory],
    torso_yaw: np.ndarray,
    foot_yaw: Mapping[str, np.ndarray],
) -> SagittalInputs:
    """Sample the model's inputs at ``t`` [s].

    Args:
        hip_xy: horizontal hip offsets in the upper-body frame [m], shape (2, 2) (leg in ``SIDES``, x/y).
        ankle_height: ankle above the sole point of a flat foot [m].
        t: sample times [s], shape (n,).
        torso_xy: (x_b, y_b)(t) [m] (shape (n, 2) or more columns; the first two are used).
        foot_position: sole points in world [m] per side.
        foot_pitch: phi(t) [rad] per side.
        toe_angle: phi_toe(t) [rad] per side.
        torso_yaw: upper-body yaw [rad] at ``t``, shape (n,).
        foot_yaw: foot yaw [rad] at ``t`` per side, shape (n,).
    """
    t = np.asarray(t, dtype=float)
    xy = np.asarray(torso_xy(t))[:, :2]
    c, s = np.cos(torso_yaw), np.sin(torso_yaw)
    # Both legs at once, (leg, sample[, x/y]): every step is elementwise, the same numbers as leg by leg.
    off_x, off_y = hip_xy[:, 0, None], hip_xy[:, 1, None]
    hip = xy + np.stack([c * off_x - s * off_y, s * off_x + c * off_y], axis=-1)
    sole = np.array([np.asarray(foot_position[side](t)) for side in SIDES])
    phi = np.array([np.asarray(foot_pitch[side](t), dtype=float).reshape(t.shape) for side in SIDES])
    yaw = np.array([np.asarray(foot_yaw[side], dtype=float) for side in SIDES])
    heading = np.stack([np.cos(yaw), np.sin(yaw)], axis=-1)
    # ankle = sole + Rz(yaw) Ry(phi) (0, 0, ankle height): forward by a sin(phi), up by a cos(phi)
    ankle_xy = sole[..., :2] + (ankle_height * np.sin(phi))[..., None] * heading
    h_x = np.sum((ankle_xy - hip) * heading, axis=-1)
    z_ankle = sole[..., 2] + ankle_height * np.cos(phi)
    toe = np.array([np.asarray(toe_angle[side](t), dtype=float).reshape(t.shape) for side in SIDES])
    return SagittalInputs(t, h_x, z_ankle, phi, toe)

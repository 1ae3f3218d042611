"""Hand-built torso-height contexts for the torso tests: footholds, swing paths and x_b as scipy splines."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.interpolate import CubicSpline, make_interp_spline

from planners.pattern import FootPose, PlannedState, Step
from planners.robot import RobotDescription
from planners.torso.base import TorsoHeightContext

STEP_WIDTH = 0.18
NOMINAL_HEIGHT = 1.10
"""z_b above the mean foot height at the start and in the contexts [m] (stand: 1.13)."""


def _smoothstep(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def walk_context(
    robot: RobotDescription,
    footholds_x: Sequence[float],
    footholds_z: Sequence[float],
    *,
    first: int = 0,
    n_steps: int = 2,
    duration: float = 0.8,
    ds_share: float = 0.2,
    clearance: float = 0.06,
    heel_off: float = 0.0,
    z0: float | None = None,
    z_rate: tuple[float, float] = (0.0, 0.0),
) -> TorsoHeightContext:
    """A straight walk: foothold j at (x_j, +-STEP_WIDTH/2, z_j), left for even j; step k swings foot k to
    k + 2 over foot k + 1. The context covers steps ``first .. first + n_steps - 1``.

    x_b passes over the stance foot at mid single support (cubic spline through those points), y_b sways
    toward the stance foot. ``heel_off`` [rad] rotates the swing foot about its toe axis before lift-off
    (and back during swing); the sole points follow that rotation.
    """
    xs, zs = np.asarray(footholds_x, float), np.asarray(footholds_z, float)
    n_total = len(xs) - 2
    a = robot.toe_axis_x

    def foot(j: int) -> np.ndarray:
        return np.array([xs[j], STEP_WIDTH / 2 if j % 2 == 0 else -STEP_WIDTH / 2, zs[j]])

    steps = []
    for k in range(n_total):
        t0 = k * duration
        swing = "left" if k % 2 == 0 else "right"
        stance = "right" if swing == "left" else "left"
        start = {swing: FootPose(foot(k), 0.0), stance: FootPose(foot(k + 1), 0.0)}
        lo, td = t0 + 0.5 * ds_share * duration, t0 + (1.0 - 0.5 * ds_share) * duration
        steps.append(Step(k, swing, start, FootPose(foot(k + 2), 0.0), t0, lo, td, t0 + duration, clearance))

    t = np.linspace(0.0, n_total * duration, 40 * n_total + 1)
    position = {s: np.zeros((t.size, 3)) for s in ("left", "right")}
    pitch = {s: np.zeros(t.size) for s in ("left", "right")}
    for side in ("left", "right"):
        for i, ti in enumerate(t):
            k = min(int(ti // duration), n_total - 1)
            step = steps[k]
            if step.swing_side != side:
                j = k + 1
                position[side][i], pitch[side][i] = foot(j), 0.0
                continue
            p0, p1 = foot(k), foot(k + 2)
            if ti < step.t_liftoff:  # heel-off about the toe axis
                phi = heel_off * _smoothstep((ti - step.t_start) / (step.t_liftoff - step.t_start))
                toe = p0 + np.array([a, 0.0, 0.0])
                position[side][i] = toe + np.array([-a * np.cos(phi), 0.0, a * np.sin(phi)])
                pitch[side][i] = phi
            elif ti <= step.t_touchdown:
                s = (ti - step.t_liftoff) / (step.t_touchdown - step.t_liftoff)
                lifted = p0 + np.array([a - a * np.cos(heel_off), 0.0, a * np.sin(heel_off)])
                xyz = lifted + _smoothstep(s) * (p1 - lifted)
                apex = max(p0[2], p1[2]) + clearance
                if s < 0.5:
                    xyz[2] = lifted[2] + (apex - lifted[2]) * _smoothstep(2.0 * s)
                else:
                    xyz[2] = apex + (p1[2] - apex) * _smoothstep(2.0 * s - 1.0)
                position[side][i] = xyz
                pitch[side][i] = heel_off * (1.0 - _smoothstep(2.0 * s))
            else:
                position[side][i], pitch[side][i] = p1, 0.0

    def spline(values: np.ndarray):
        return make_interp_spline(t, values, k=5)

    foot_position = {s: spline(position[s]) for s in position}
    foot_pitch = {s: spline(pitch[s]) for s in pitch}
    toe_angle = {s: spline(-pitch[s]) for s in pitch}
    mids = np.array([s.mid_single_support for s in steps])
    x_mid = np.array([xs[k + 1] for k in range(n_total)])
    y_mid = np.array([0.05 if steps[k].stance_side == "left" else -0.05 for k in range(n_total)])
    tt = np.concatenate([[mids[0] - duration], mids, [mids[-1] + duration]])
    horizontal = CubicSpline(
        tt,
        np.stack(
            [
                np.concatenate([[2 * x_mid[0] - x_mid[1]], x_mid, [2 * x_mid[-1] - x_mid[-2]]]),
                np.concatenate([[-y_mid[0]], y_mid, [-y_mid[-1]]]),
            ],
            axis=-1,
        ),
    )
    horizon = tuple(steps[first : first + n_steps])
    t_start = horizon[0].t_start
    feet_z = 0.5 * (zs[first] + zs[first + 1])
    z_start = feet_z + NOMINAL_HEIGHT if z0 is None else z0
    xy, vxy, axy = horizontal(t_start), horizontal(t_start, 1), horizontal(t_start, 2)
    initial = PlannedState(
        t=t_start,
        position=np.array([xy[0], xy[1], z_start]),
        velocity=np.array([vxy[0], vxy[1], z_rate[0]]),
        acceleration=np.array([axy[0], axy[1], z_rate[1]]),
    )
    return TorsoHeightContext(
        robot=robot,
        steps=horizon,
        foot_position=foot_position,
        foot_pitch=foot_pitch,
        toe_angle=toe_angle,
        horizontal_estimate=horizontal,
        initial=initial,
        nominal_height=NOMINAL_HEIGHT,
    )

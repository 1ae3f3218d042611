"""The capture terminal condition of a planning horizon: the divergent component of the steps beyond it.

A horizon that later steps continue ends with its CoM's divergent component at the value that lets a linear
inverted pendulum follow the reference ZMP of all later steps and come to rest after the last
(:func:`divergent_component` of the :func:`virtual_zmp_waypoints` of those steps), so a short horizon
(paper: two steps) neither stops the robot at its end nor leaves a mismatch for the next cycle to repair.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .pattern import FootPose, Step
from .robot import RobotDescription
from .three_mass import ThreeMassModel
from .zmp import ZmpConfig, transfer_point


def virtual_zmp_waypoints(
    steps: Sequence[Step], robot: RobotDescription, config: ZmpConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Waypoint times [s] and (x, y) [m] of the body's virtual ZMP p_b = (M p - m_f (r_f1 + r_f2)) / m_b
    over the steps: p the reference ZMP's waypoints (planners/zmp.py: transfer point, rear, ahead per step,
    the final transfer point), r_fi the foot mass points (the swing foot's moves from lift-off to touch-down).
    """
    offset = np.asarray(robot.foot_mass_point[:2], float)

    def mass_point(pose: FootPose) -> np.ndarray:
        c, s = np.cos(pose.yaw), np.sin(pose.yaw)
        return np.asarray(pose.position[:2], float) + np.array(
            [c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]]
        )

    def along(pose: FootPose, d: float) -> np.ndarray:
        return np.asarray(pose.position[:2], float) + d * np.array([np.cos(pose.yaw), np.sin(pose.yaw)])

    m_f, m_b = robot.foot_mass, robot.upper_body_mass
    times, virtual = [], []
    for st in steps:
        stance, swing = st.start[st.stance_side], st.start[st.swing_side]
        feet_before = mass_point(stance) + mass_point(swing)
        feet_after = mass_point(stance) + mass_point(st.target)
        for t, p, f in (
            (st.t_start, transfer_point(swing, stance, robot, config), feet_before),
            (st.t_liftoff, along(stance, -config.behind_ankle), feet_before),
            (st.t_touchdown, along(stance, config.ahead_ankle), feet_after),
        ):
            times.append(t)
            virtual.append(((m_b + 2 * m_f) * p - m_f * f) / m_b)
    last = steps[-1]
    final = transfer_point(last.start[last.stance_side], last.target, robot, config)
    final_feet = mass_point(last.start[last.stance_side]) + mass_point(last.target)
    times.append(last.t_end - last.settle_time)
    virtual.append(((m_b + 2 * m_f) * final - m_f * final_feet) / m_b)
    return np.array(times), np.array(virtual)


def divergent_component(times: np.ndarray, points: np.ndarray, t_ref: float, omega: float) -> np.ndarray:
    """xi_b(t_ref) = integral_t_ref^inf omega e^(-omega (s - t_ref)) p_b(s) ds [m] for the piecewise-linear
    virtual ZMP through the waypoints from ``t_ref`` on (a waypoint must lie at ``t_ref``), constant after.

    Three-mass model with the body at constant height, omega^2 = g / height: the body is a linear inverted
    pendulum about p_b, and this xi_b = x_b + x_b'/omega is the one that stays bounded (walks on over the
    later steps and comes to rest at the end): the terminal condition of a horizon that the steps continue.
    """
    keep = times >= t_ref - 1e-9
    t, p = times[keep], points[keep]
    e = np.exp(-omega * (t - t_ref))[:, None]
    slope = np.diff(p, axis=0) / np.diff(t)[:, None]
    # integral over [a, b] of omega e^(-omega (s - T)) (p_a + slope (s - a)) ds, then the constant tail.
    pieces = e[:-1] * p[:-1] - e[1:] * p[1:] + slope / omega * (e[:-1] - e[1:])
    return pieces.sum(axis=0) + e[-1] * p[-1]


def capture_point(
    virtual_zmp: tuple[np.ndarray, np.ndarray], model: ThreeMassModel, t_end: float, omega: float
) -> np.ndarray:
    """(x, y) [m] of the superposed CoM's divergent component at the horizon's end ``t_end`` [s] that walks
    on over the later steps: the body's :func:`divergent_component` of ``virtual_zmp`` (their
    :func:`virtual_zmp_waypoints`) and the foot mass points at ``t_end``, mass-weighted; the
    ``terminal_point`` of ``planners.collocation.solve_horizontal``'s ``"capture"`` terminal.
    """
    xi_b = divergent_component(*virtual_zmp, t_end, omega)
    feet_t = sum(np.asarray(f(t_end))[:2] for f in model.foot_points.values())
    return (model.body_mass * xi_b + model.foot_mass * feet_t) / model.total_mass

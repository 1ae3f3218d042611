"""Foot and toe trajectories over a step sequence (planning-cycle stage 2) as C2 PPolys; contact soles.

Each step's swing foot moves as planners/swing.py plans it (heel-off, swing, heel strike); stance feet and
feet between their swings hold still. Every piece starts and ends at rest, so the quintic Hermite PPolys
through the pieces' knots are C2 (polynomial pieces exact, the circular heel-off and roll motions sampled
every ``FootTrajectoryConfig.knot_spacing``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from .errors import ConfigError
from .pattern import Step, Trajectory
from .polynomial import PPoly, quintic_hermite, sorted_unique, step_function
from .robot import SIDES, RobotDescription
from .swing import (
    FootTrajectoryConfig as FootTrajectoryConfig,
    SwingPlan,
    heel_off_motion,
    plan_swing,
    roll_motion,
    swing_motion,
)
from .terrain import Terrain


@dataclass(frozen=True)
class FootTrajectories:
    """Stage 2's output; every mapping is per side, every trajectory vectorized ``f(t, nu)``."""

    position: Mapping[str, Trajectory]
    """Sole point in world [m]."""
    yaw: Mapping[str, Trajectory]
    pitch: Mapping[str, Trajectory]
    """The paper's phi [rad] (+ heel up)."""
    toe_angle: Mapping[str, Trajectory]
    """The paper's phi_toe [rad] (toe joint, - toe up)."""
    contact: Mapping[str, Trajectory]
    """1.0 while the foot touches the ground (heel-off and heel strike included), else 0.0."""
    swings: tuple[SwingPlan, ...]
    """One per step, in step order."""
    terrain: Terrain = field(default_factory=Terrain)
    """What the feet stand on: a sole reaching over a tread's nosing has its contact cut to the tread."""
    landing: SwingPlan | None = None
    """The step before the first one, if its toe-first landing roll runs on past the first step's start."""


def _unique_knots(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate phase samples in time order, dropping a knot that repeats the previous one's time."""
    t = np.concatenate([p[0] for p in parts])
    values = np.concatenate([p[1] for p in parts], axis=1)
    keep = np.concatenate([[True], np.diff(t) > 1e-12])
    return t[keep], values[:, keep]


def _samples(t0: float, t1: float, spacing: float) -> np.ndarray:
    return np.linspace(t0, t1, max(2, int(np.ceil((t1 - t0) / spacing)) + 1))


_Part = tuple[np.ndarray, np.ndarray]
"""Knot times (n,) [s] and the foot's six columns at them, (3, n, 6): sole point (x, y, z) [m], yaw, pitch
and toe angle [rad]; value, first and second time derivative on the first axis."""


def _columns(motion: tuple[np.ndarray, ...]) -> np.ndarray:
    """(position (3, n, 3), yaw, pitch, toe (3, n)) of planners/swing.py's motions as one (3, n, 6) array."""
    position, *angles = motion
    out = np.empty((*position.shape[:2], 6))
    out[..., :3] = position
    for j, angle in enumerate(angles, start=3):
        out[..., j] = angle
    return out


def swing_parts(plan: SwingPlan, robot: RobotDescription, knot_spacing: float) -> tuple[_Part, ...]:
    """The knots of one swing's pieces in time order: heel-off (if the heel rises before lift-off), swing
    (lift-off, start and end of the horizontal motion, apex, lowering, touch-down) and roll to flat, the
    heel-off and roll sampled every ``knot_spacing`` [s]. The roll (last part) is also where a toe-first
    landing continues in the next window.

    A function of the plan (immutable), the robot's foot geometry and the spacing, so it is cached: each
    step is in two windows of the two-step horizon, and a toe-first landing's roll in a third. The arrays
    are read-only (shared by every window that holds the step)."""
    key = (id(plan), id(robot), float(knot_spacing))
    entry = _SWING_PARTS.get(key)
    if entry is not None and entry[0] is plan and entry[1] is robot:
        return entry[2]
    if len(_SWING_PARTS) >= _SWING_PARTS_MAX:
        _SWING_PARTS.clear()
    parts = _compute_swing_parts(plan, robot, knot_spacing)
    for tk, columns in parts:
        tk.flags.writeable = columns.flags.writeable = False
    _SWING_PARTS[key] = (plan, robot, parts)  # holds both, so their ids cannot be reused meanwhile
    return parts


_SWING_PARTS: dict[tuple[int, int, float], tuple[SwingPlan, RobotDescription, tuple[_Part, ...]]] = {}
"""Cache of :func:`swing_parts` by the identity of the plan and the robot (a few walks' worth)."""
_SWING_PARTS_MAX = 256


def _compute_swing_parts(plan: SwingPlan, robot: RobotDescription, knot_spacing: float) -> tuple[_Part, ...]:
    """:func:`swing_parts`, computed."""
    parts = []
    if plan.t_heel_off < plan.t_liftoff:
        tk = _samples(plan.t_heel_off, plan.t_liftoff, knot_spacing)
        parts.append((tk, _columns(heel_off_motion(plan, tk, robot))))
    tk = sorted_unique(
        [plan.t_liftoff, plan.t_move, plan.t_apex, plan.t_lower, plan.t_arrive, plan.t_touchdown]
    )
    parts.append((tk, _columns(swing_motion(plan, tk))))
    tk = _samples(plan.t_touchdown, plan.t_flat, knot_spacing)
    parts.append((tk, _columns(roll_motion(plan, tk, robot))))
    return tuple(parts)


def foot_trajectories(
    steps: Sequence[Step],
    robot: RobotDescription,
    terrain: Terrain,
    config: FootTrajectoryConfig | None = None,
    swings: Sequence[SwingPlan] | None = None,
    previous: SwingPlan | None = None,
) -> FootTrajectories:
    """Sole-point position, yaw, pitch, toe angle and contact of both feet over the steps.

    Args:
        steps: consecutive steps (stage 1); the feet hold still before the first and after the last.
        robot: foot geometry (heel length, toe axis, toe length, width).
        terrain: what the swing foot must clear.
        config: shape parameters; default ``FootTrajectoryConfig()``.
        swings: the steps' :func:`plan_swing` results (same robot, terrain and config), one per step, if
            already planned (the generator plans each step's swing once, not in every window); ``None``:
            planned here.
        previous: the swing plan of the step before ``steps[0]``: a toe-first landing's roll that ends after
            ``steps[0].t_start`` continues at the start (the only case where a foot is not flat at rest at
            the first step's start; planners/swing.py).

    Raises:
        InfeasibleStep: no swing shape keeps the sole above the terrain (with the step and the time).
        ConfigError: ``steps`` is empty, or ``swings`` is not one plan per step.
    """
    if not steps:
        raise ConfigError("foot_trajectories", "steps", "none", "at least one step")
    config = FootTrajectoryConfig() if config is None else config
    if swings is None:
        swings = tuple(plan_swing(step, robot, terrain, config) for step in steps)
    elif len(swings) != len(steps):
        raise ConfigError(
            "foot_trajectories", "swings", f"{len(swings)} swing plans", f"one per step ({len(steps)})"
        )
    swings = tuple(swings)
    t_first = steps[0].t_start
    if previous is not None and not previous.t_flat > t_first + 1e-9:
        previous = None
    position, yaw, pitch, toe, contact = {}, {}, {}, {}, {}
    for side in SIDES:
        first = steps[0].start[side]
        start = np.zeros((3, 1, 6))  # at rest, flat
        start[0, 0, :3], start[0, 0, 3] = first.position, first.yaw
        parts = [(np.array([steps[0].t_start]), start)]
        first_swing = swings[0]
        if first_swing.side == side and first_swing.t_heel_off < t_first - 1e-9:
            parts = []  # its heel-off began in the step before (stepping down, planners/swing.py)
        elif previous is not None and previous.side == side:
            # The roll's own knots (from its touch-down), so the window's curves equal the whole walk's.
            parts = [swing_parts(previous, robot, config.knot_spacing)[-1]]
        switches = []
        for plan in (p for p in swings if p.side == side):
            parts += swing_parts(plan, robot, config.knot_spacing)
            switches += [plan.t_liftoff, plan.t_touchdown]
        last_t = parts[-1][0][-1]
        if steps[-1].t_end > last_t + 1e-12:
            end = parts[-1][1][:, -1:].copy()
            end[1:] = 0.0
            parts.append((np.array([steps[-1].t_end]), end))
        t, values = _unique_knots(parts)
        # One quintic Hermite for the six columns (elementwise, so each column is what its own would be).
        columns = quintic_hermite(t, values[0], values[1], values[2])
        position[side] = PPoly(columns.c[..., :3], columns.x, extrapolate=True)
        yaw[side], pitch[side], toe[side] = (
            PPoly(columns.c[..., j], columns.x, extrapolate=True) for j in (3, 4, 5)
        )
        contact[side] = step_function(np.array(switches), np.arange(len(switches) + 1) % 2 == 0)
    return FootTrajectories(position, yaw, pitch, toe, contact, swings, terrain, previous)


def contact_soles(feet: FootTrajectories, robot: RobotDescription, t: float) -> dict[str, np.ndarray]:
    """The part of each sole on the ground at ``t`` [s]: world (x, y) corners (k, 2) [m], per side in contact.

    Flat foot: the whole sole, heel to toe tip; heel-off and a toe-first landing: the toe segment; heel
    strike: the heel edge. A sole
    reaching over a tread's nosing keeps only its part on the tread (``Terrain.cut``); corners in
    counter-clockwise order.
    """
    out = {}
    w = 0.5 * robot.foot_width
    for side in SIDES:
        plans = feet.swings if feet.landing is None else (feet.landing, *feet.swings)
        plan = next((p for p in plans if p.side == side and p.t_heel_off < t < p.t_flat), None)
        if plan is not None and plan.t_liftoff <= t < plan.t_touchdown:
            continue
        if plan is not None and t < plan.t_liftoff and plan.heel_off_pitch > 0.0:
            x, origin, yaw = np.array([0.0, robot.toe_length]), plan.toe_axis, plan.yaw_start
        elif plan is not None and t >= plan.t_touchdown and plan.toe_strike_pitch > 0.0:
            # toe_strike_axis: set with every toe_strike_pitch > 0 (plan_swing)
            x, origin, yaw = (
                np.array([0.0, robot.toe_length]),
                cast(np.ndarray, plan.toe_strike_axis),
                plan.yaw_target,
            )
        elif plan is not None and t >= plan.t_touchdown and plan.heel_strike_pitch > 0.0:
            x, origin, yaw = np.array([0.0]), plan.heel_edge, plan.yaw_target
        else:
            x = np.array([-robot.heel_length, robot.toe_axis_x + robot.toe_length])
            origin, yaw = np.asarray(feet.position[side](t)), float(feet.yaw[side](t))
        u, left = np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)])
        ring = [(x[0], -w), (x[-1], -w), (x[-1], w), (x[0], w)] if len(x) > 1 else [(x[0], -w), (x[0], w)]
        corners = np.array([origin[:2] + xi * u + yi * left for xi, yi in ring])
        out[side] = feet.terrain.cut(corners, float(origin[2]))
    return out

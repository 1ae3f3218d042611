"""Walking parameters p_wp (planning-cycle stage 1): footholds and step timing from the step commands.

Choices (DESIGN.md "The planning cycle", stage 1):

* Footholds. The swing foot lands ``length`` ahead of the stance foot and ``step_width`` (+ ``lateral``,
  +left) to its side, both in the stance foot's heading frame; its yaw is the stance yaw plus ``turn``; its
  height is the highest terrain under its sole (never typed twice). The sole lies on one level, or reaches
  past the edge of the box it stands on over lower terrain by at most that box's ``overhang`` (a stair
  tread's nosing, ``planners.terrain.Footing``). A turn that would bring the swing sole closer
  than ``StepLimits.min_foot_gap`` to the stance sole (the outer foot turning in, toes converging) widens
  the step outward just enough; turning with the foot on the side of the turn (the inner foot opens) needs
  no widening, so for a turn the inner foot should step first.
* Timing. A step runs from mid double support to mid double support (planners/pattern.py): lift-off
  ``duration * double_support_share / 2`` after ``t_start``, touch-down ``duration * (1 - share)`` later,
  ``t_end`` another half double support later. The walk starts from ``stand`` with both feet at the
  initial poses: the first step's first double-support half lasts ``start_shift_time`` (weight shift onto
  the stance foot) instead.
* The end. After the last command a closing step (index ``len(commands)``) puts the trailing foot beside
  the leading one (length 0, no turn, nominal width) with the last command's timing and clearance; it then
  stays in double support for ``settle_time`` (``Step.settle_time``), so ``steps[-1].t_end`` is when the
  walk is over. Without commands the closing step alone squares the feet.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import InfeasibleStep, PlanningError
from .frames import wrap_angle
from .pattern import FootPose, Step, StepCommand
from .robot import SIDES, RobotDescription
from .terrain import Terrain

#: Height differences under one sole below this are the same level [m].
LEVEL_TOLERANCE = 1e-6


@dataclass(frozen=True)
class StepLimits:
    """Reach limits of one step, in the stance foot's heading frame."""

    max_length: float
    """Largest |forward displacement| of the swing foot relative to the stance foot [m]."""
    max_height_change: float
    """Largest |target height - stance foot height| [m]."""
    max_width: float
    """Largest lateral distance between the two sole points [m]."""
    min_foot_gap: float
    """Smallest lateral gap between the two soles' inner edges [m] (feet never cross)."""
    max_turn: float
    """Largest |turn| of one step [rad]."""

    @classmethod
    def from_robot(cls, robot: RobotDescription, min_foot_gap: float = 0.02) -> StepLimits:
        """Limits from the leg geometry: 0.65 L_max long, 0.23 L_max high (0.2 m for Lola), 0.5 L_max wide;
        the turn within the smaller hip-yaw hardware range of the two legs."""
        hip_yaw = [robot.role_index(s, "hip_yaw") for s in SIDES]
        lower, upper = robot.hardware_limits.lower[hip_yaw], robot.hardware_limits.upper[hip_yaw]
        return cls(
            max_length=0.65 * robot.leg_length_max,
            max_height_change=0.23 * robot.leg_length_max,
            max_width=0.5 * robot.leg_length_max,
            min_foot_gap=min_foot_gap,
            max_turn=float(min(np.min(-lower), np.min(upper))),
        )


#: Height [m] by which a drop may exceed the start of a drop-dependent blend by rounding alone (stair
#: heights are sums of rises): :func:`drop_share` ignores that much.
DROP_ROUNDING = 1e-6


def drop_share(drop: float, lo: float, hi: float) -> float:
    """How far a step-down height ``drop`` [m] lies between ``lo`` and ``hi`` [m], in [0, 1]: 0 up to ``lo``
    (and rounding above it, :data:`DROP_ROUNDING`), 1 from ``hi`` on, linear between. The deep-drop
    settings of the swing (``FootTrajectoryConfig.deep_drop``) and of ``on``'s landing weight
    (``OnConfig.landing_drop``) blend in with it."""
    return float(np.clip((drop - lo - DROP_ROUNDING) / (hi - lo - DROP_ROUNDING), 0.0, 1.0))


def sole_points(robot: RobotDescription, n_x: int = 9, n_y: int = 5, inflate: float = 0.0) -> np.ndarray:
    """A grid (n_x * n_y, 2) over the flat sole rectangle, heel to toe tip, in the sole frame [m].

    The outer rows are the rectangle's edges (the corners included); ``inflate`` [m] grows it on all sides.
    A read-only array, cached by the foot's dimensions (every swing check asks for the same grid).
    """
    dimensions = (robot.heel_length, robot.toe_axis_x, robot.toe_length, robot.foot_width)
    return _sole_grid(*(float(v) for v in dimensions), int(n_x), int(n_y), float(inflate))


@functools.lru_cache(maxsize=64)
def _sole_grid(
    heel_length: float,
    toe_axis_x: float,
    toe_length: float,
    foot_width: float,
    n_x: int,
    n_y: int,
    inflate: float,
) -> np.ndarray:
    """:func:`sole_points` for these foot dimensions [m], computed."""
    x = np.linspace(-heel_length - inflate, toe_axis_x + toe_length + inflate, n_x)
    y = np.linspace(-0.5 * foot_width - inflate, 0.5 * foot_width + inflate, n_y)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    grid = np.stack([gx.ravel(), gy.ravel()], axis=-1)
    grid.flags.writeable = False
    return grid


def _heading(yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward and left unit vectors (2,) of a heading yaw [rad]."""
    return np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)])


def _to_world(points: np.ndarray, xy: np.ndarray, yaw: float) -> np.ndarray:
    forward, left = _heading(yaw)
    return xy + points[:, :1] * forward + points[:, 1:] * left


def _validate_command(index: int, t: float, cmd: StepCommand, limits: StepLimits) -> None:
    if not cmd.duration > 0.0:
        raise InfeasibleStep(index, t, "step duration must be positive", duration=cmd.duration)
    if not 0.0 < cmd.double_support_share < 1.0:
        raise InfeasibleStep(
            index, t, "double_support_share must lie in (0, 1)", share=cmd.double_support_share
        )
    if not cmd.clearance >= 0.0:
        raise InfeasibleStep(index, t, "clearance must be non-negative", clearance=cmd.clearance)
    if abs(cmd.length) > limits.max_length:
        raise InfeasibleStep(
            index, t, "step longer than the legs reach", length=cmd.length, max_length=limits.max_length
        )
    if abs(cmd.turn) > limits.max_turn:
        raise InfeasibleStep(
            index, t, "turn beyond the hip-yaw range", turn=cmd.turn, max_turn=limits.max_turn
        )


def _foothold(
    index: int,
    t_touchdown: float,
    cmd: StepCommand,
    swing: str,
    stance: FootPose,
    step_width: float,
    terrain: Terrain,
    robot: RobotDescription,
    limits: StepLimits,
) -> FootPose:
    """Where the swing foot lands; validated against the limits and the terrain."""
    side_sign = 1.0 if swing == "left" else -1.0
    lateral = side_sign * step_width + cmd.lateral  # in the stance heading frame, +left
    min_lateral = robot.foot_width + limits.min_foot_gap
    if side_sign * lateral < min_lateral:
        raise InfeasibleStep(
            index,
            t_touchdown,
            f"the {swing} foot would cross the stance foot",
            lateral_distance=side_sign * lateral,
            min_distance=min_lateral,
        )
    # Turning in: widen until the swing sole clears the stance sole's inner edge by min_foot_gap.
    turned = sole_points(robot, n_x=2, n_y=2)
    c, s = np.cos(cmd.turn), np.sin(cmd.turn)
    corner_lateral = side_sign * (lateral + s * turned[:, 0] + c * turned[:, 1])
    gap = float(np.min(corner_lateral)) - 0.5 * robot.foot_width
    if gap < limits.min_foot_gap:
        lateral += side_sign * (limits.min_foot_gap - gap)
    if abs(lateral) > limits.max_width:
        raise InfeasibleStep(
            index,
            t_touchdown,
            "step wider than the legs reach",
            width=abs(lateral),
            max_width=limits.max_width,
        )
    forward, left = _heading(stance.yaw)
    xy = np.asarray(stance.position[:2]) + cmd.length * forward + lateral * left
    yaw = float(stance.yaw + cmd.turn)
    sole = _to_world(sole_points(robot), xy, yaw)
    z_min, z_max = terrain.height_range_under(sole)
    footing = terrain.footing(sole)
    if z_max - z_min > LEVEL_TOLERANCE and not footing.allowed:
        allowed = footing.box.overhang if footing.box is not None else 0.0
        reach = {"overhang": footing.overhang, "max_overhang": allowed} if allowed > 0.0 else {}
        raise InfeasibleStep(
            index,
            t_touchdown,
            f"the {swing} sole at x={xy[0]:.3f}, y={xy[1]:.3f} straddles a terrain edge",
            z_min=z_min,
            z_max=z_max,
            **reach,
        )
    height_change = z_max - float(stance.position[2])
    if abs(height_change) > limits.max_height_change:
        raise InfeasibleStep(
            index,
            t_touchdown,
            "step higher than the legs reach",
            height_change=height_change,
            max_height_change=limits.max_height_change,
        )
    return FootPose(position=np.array([xy[0], xy[1], z_max]), yaw=yaw)


def _check_initial_foot(
    side: str, pose: FootPose, terrain: Terrain, robot: RobotDescription, t0: float
) -> None:
    z_min, z_max = terrain.height_range_under(_to_world(sole_points(robot), pose.position[:2], pose.yaw))
    if z_max - z_min > LEVEL_TOLERANCE or abs(float(pose.position[2]) - z_max) > 5e-3:
        raise InfeasibleStep(
            0,
            t0,
            f"the initial {side} foot does not stand flat on the terrain",
            foot_z=float(pose.position[2]),
            z_min=z_min,
            z_max=z_max,
        )


def plan_steps(
    commands: Sequence[StepCommand],
    terrain: Terrain,
    robot: RobotDescription,
    initial_feet: Mapping[str, FootPose],
    first_swing: str,
    step_width: float,
    t0: float = 0.0,
    start_shift_time: float = 0.8,
    settle_time: float = 1.0,
    limits: StepLimits | None = None,
) -> tuple[Step, ...]:
    """The walking parameters of every commanded step plus the closing step (see the module docstring).

    Args:
        commands: the scenario's steps, relative to the stance foot; the swing side alternates.
        terrain: gives every foothold its height.
        robot: foot geometry and leg lengths (reach limits).
        initial_feet: both sole points at ``t0`` (standing in ``stand``), per side.
        first_swing: ``"left"`` or ``"right"``.
        step_width: nominal lateral distance between the two sole points [m].
        t0: start of the walk [s].
        start_shift_time: first double-support half of the first step (weight shift) [s].
        settle_time: standing time after the closing step's touch-down and double-support half [s].
        limits: reach limits; default ``StepLimits.from_robot(robot)``.

    Returns:
        ``len(commands) + 1`` steps, back to back in time.

    Raises:
        PlanningError: ``first_swing`` is not a side, a side is missing in ``initial_feet``, or a time is
            not positive (``settle_time`` may be 0).
        InfeasibleStep: a command out of range (duration, share, clearance, length, turn, width, height
            change), feet that would cross, a sole straddling a terrain edge, or an initial foot not flat on
            the terrain; with the step index and the time.
    """
    if first_swing not in SIDES:
        raise PlanningError(f"first_swing must be one of {', '.join(SIDES)}, got '{first_swing}'")
    missing = [s for s in SIDES if s not in initial_feet]
    if missing:
        raise PlanningError(f"initial_feet lacks the {', '.join(missing)} foot (need both of {SIDES})")
    if not start_shift_time > 0.0 or not settle_time >= 0.0:
        raise PlanningError(
            f"start_shift_time must be > 0 and settle_time >= 0 [s], got {start_shift_time} and {settle_time}"
        )
    limits = StepLimits.from_robot(robot) if limits is None else limits
    for side in SIDES:
        _check_initial_foot(side, initial_feet[side], terrain, robot, t0)

    feet = {
        s: FootPose(np.asarray(initial_feet[s].position, float), float(initial_feet[s].yaw)) for s in SIDES
    }
    closing = StepCommand(length=0.0)
    if commands:
        last = commands[-1]
        closing = StepCommand(0.0, 0.0, 0.0, last.duration, last.double_support_share, last.clearance)
    swing, t, steps = first_swing, t0, []
    for index, cmd in enumerate([*commands, closing]):
        is_closing = index == len(commands)
        _validate_command(index, t, cmd, limits)
        half_ds = 0.5 * cmd.duration * cmd.double_support_share
        t_liftoff = t + (start_shift_time if index == 0 else half_ds)
        t_touchdown = t_liftoff + cmd.duration * (1.0 - cmd.double_support_share)
        stance = "right" if swing == "left" else "left"
        if is_closing:
            # Beside the leading foot, whatever the trailing foot's heading was.
            cmd = StepCommand(0.0, 0.0, 0.0, cmd.duration, cmd.double_support_share, cmd.clearance)
        target = _foothold(index, t_touchdown, cmd, swing, feet[stance], step_width, terrain, robot, limits)
        target = FootPose(target.position, float(feet[swing].yaw + wrap_angle(target.yaw - feet[swing].yaw)))
        rest = settle_time if is_closing else 0.0
        t_end = t_touchdown + half_ds + rest
        steps.append(
            Step(
                index=index,
                swing_side=swing,
                start=dict(feet),
                target=target,
                t_start=t,
                t_liftoff=t_liftoff,
                t_touchdown=t_touchdown,
                t_end=t_end,
                clearance=cmd.clearance,
                settle_time=rest,
            )
        )
        feet[swing] = target
        swing, t = stance, t_end
    return tuple(steps)

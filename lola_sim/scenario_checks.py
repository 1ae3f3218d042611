"""Feasibility of a scenario's footholds and swings at load time: the planner's own checks plus a margin.

The footholds are those of :func:`planners.steps.plan_steps` (stage 1 of the planning cycle, the same code
the run uses), so a file is judged by the convention the robot walks by. On top of the planner's checks
(reach, height change, width, feet crossing, hip-yaw range, soles straddling an edge) every sole, grown by
:data:`EDGE_MARGIN` on each side, must lie on one terrain level, which leaves room for tracking errors.
Every swing is then planned as the run plans it (:func:`planners.swing.plan_swing`), so a swing foot that
cannot clear a box is refused when the file loads, never found first mid-walk.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planners.errors import InfeasibleStep, ScenarioError
from planners.pattern import FootPose, Step
from planners.robot import SIDES, RobotDescription
from planners.steps import plan_steps, sole_points
from planners.terrain import Terrain

if TYPE_CHECKING:
    from .scenario import Scenario

EDGE_MARGIN = 0.02
"""The sole, grown by this much on every side, must lie on one terrain level [m]."""

#: Which file field an :class:`InfeasibleStep` points at, by the name of its first value.
_FIELD_OF_VALUE = {
    "length": "length",
    "turn": "turn",
    "lateral_distance": "lateral",
    "width": "lateral",
    "duration": "step_time",
    "share": "double_support",
    "clearance": "clearance",
}


def initial_feet(scenario: Scenario) -> dict[str, FootPose]:
    """Both sole points at t = 0: ``step_width`` apart about the start pose, on the terrain."""
    x0, y0, yaw0 = scenario.start
    left = np.array([-np.sin(yaw0), np.cos(yaw0)])
    feet = {}
    for side, sign in zip(SIDES, (1.0, -1.0), strict=True):
        xy = np.array([x0, y0]) + sign * 0.5 * scenario.step_width * left
        z = float(scenario.terrain.height_at(xy[0], xy[1]))
        feet[side] = FootPose(position=np.array([xy[0], xy[1], z]), yaw=yaw0)
    return feet


def sole_outline(robot: RobotDescription, foot: FootPose, grow: float = 0.0) -> np.ndarray:
    """Points (n, 2) covering the sole of ``foot`` (heel edge to toe tip) grown by ``grow`` [m], world."""
    local = sole_points(robot, n_x=15, n_y=5, inflate=grow)
    c, s = np.cos(foot.yaw), np.sin(foot.yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(foot.position[:2])


def _edge_problem(robot: RobotDescription, terrain: Terrain, side: str, foot: FootPose) -> str | None:
    """What is wrong with a foothold near an edge, or ``None``.

    The sole grown by :data:`EDGE_MARGIN` must lie on one level; on a box with an ``overhang`` (a stair
    tread) it may instead reach over lower terrain by up to that overhang plus the margin, never towards
    higher terrain (a riser)."""
    points = sole_outline(robot, foot, EDGE_MARGIN)
    z = terrain.height_at(points[:, 0], points[:, 1])
    if float(z.max() - z.min()) <= 1e-9:
        return None
    footing = terrain.footing(sole_outline(robot, foot))
    box = footing.box
    if box is not None and box.overhang > 0.0 and float(z.max()) <= footing.height + 1e-9:
        low = z < footing.height - 1e-9
        reach = float(box.distance_outside(points[low, 0], points[low, 1]).max())
        if reach <= box.overhang + EDGE_MARGIN + 1e-9:
            return None
    edges = [b.name for b in terrain.boxes if len(set(b.contains(points[:, 0], points[:, 1]))) > 1]
    x, y = foot.position[:2]
    reach_over = (
        f"; it may reach over the nosing of {box.name!r} by at most {box.overhang} m (its overhang)"
        if box is not None and box.overhang > 0.0
        else ""
    )
    return (
        f"the {side} sole at x={x:.3f}, y={y:.3f} m lies within {EDGE_MARGIN} m of the edge of terrain box "
        f"{', '.join(repr(e) for e in edges)} (heights {z.min():.3f} .. {z.max():.3f} m around it)"
        + reach_over
    )


def _source(scenario: Scenario, index: int) -> tuple[str, str]:
    """(field, where) of step ``index``: its entry in the file and a readable description."""
    if index >= len(scenario.steps):
        last = scenario.step_sources[-1].partition(" ")[0] if scenario.step_sources else "walk.steps"
        return last, f"the closing step (step {index}, added after the last command)"
    source = scenario.step_sources[index] if scenario.step_sources else f"walk.steps[{index}]"
    entry, _, note = source.partition(" ")
    where = f"step {index} ({scenario.swing_side(index)} foot)" + (f", {note.strip('()')}" if note else "")
    return entry, where


def planned_steps(scenario: Scenario, robot: RobotDescription) -> tuple[Step, ...]:
    """The scenario's steps as the planner's stage 1 makes them (closing step included).

    Raises:
        ScenarioError: a foothold the planner rejects (:class:`InfeasibleStep`), naming the step's field.
    """
    try:
        return plan_steps(
            scenario.steps,
            scenario.terrain,
            robot,
            initial_feet(scenario),
            scenario.first_swing,
            scenario.step_width,
            settle_time=scenario.settle_time,
        )
    except InfeasibleStep as exc:
        entry, where = _source(scenario, exc.step)
        first = next(iter(exc.values), "")
        field = f"{entry}.{_FIELD_OF_VALUE[first]}" if first in _FIELD_OF_VALUE else entry
        if exc.reason.startswith("the initial"):
            field, where = "walk.start", "the initial stance"
        limits = [f"{k} = {v:.4g}" for k, v in exc.values.items() if k.startswith(("max_", "min_"))]
        allowed = ", ".join(limits) if limits else "a foothold the legs reach, flat on one terrain level"
        values = ", ".join(f"{k}={v:.4g}" for k, v in exc.values.items())
        problem = f"{where}: infeasible step: {exc.reason} ({values}) at t={exc.t:.2f} s"
        raise ScenarioError(str(scenario.path), field, problem, allowed) from exc


def check_footholds(scenario: Scenario, robot: RobotDescription, swings: bool = True) -> tuple[Step, ...]:
    """Check every foothold of ``scenario`` against the robot's reach and the terrain; return the steps.

    With ``swings`` (the default) every swing is planned too (:func:`check_swings`); a listing of the
    shipped files leaves that out, since it needs the swing planner's SciPy and the files are tested.

    Raises:
        ScenarioError: the planner rejects a step (out of reach, too high, too wide, feet crossing, on an
            edge), or a sole lies within :data:`EDGE_MARGIN` of a terrain edge; names the step's field.
    """
    file = str(scenario.path)
    allowed = (
        f"the whole sole (heel {robot.heel_length:.2f} m behind, toe tip "
        f"{robot.toe_axis_x + robot.toe_length:.2f} m ahead of the sole point) plus {EDGE_MARGIN} m "
        "on one terrain level"
    )
    for side, foot in initial_feet(scenario).items():
        problem = _edge_problem(robot, scenario.terrain, side, foot)
        if problem:
            raise ScenarioError(file, "walk.start", f"the initial stance: {problem}", allowed)
    steps = planned_steps(scenario, robot)
    for step in steps:
        problem = _edge_problem(robot, scenario.terrain, step.swing_side, step.target)
        if problem:
            entry, where = _source(scenario, step.index)
            raise ScenarioError(file, entry, f"{where}: {problem}", allowed)
    if swings:
        check_swings(scenario, robot, steps)
    return steps


def check_swings(scenario: Scenario, robot: RobotDescription, steps: tuple[Step, ...]) -> None:
    """Plan every step's swing as the run will (planners/swing.py, default shape) before walking.

    Raises:
        ScenarioError: a swing foot cannot clear a terrain box between or beside its footholds; names the
            step's field, the box, the height the swing would need and the highest it may reach.
    """
    from planners.swing import FootTrajectoryConfig, plan_swing  # SciPy: only where swings are planned

    config = FootTrajectoryConfig()
    for step in steps:
        try:
            plan_swing(step, robot, scenario.terrain, config)
        except InfeasibleStep as exc:
            entry, where = _source(scenario, step.index)
            v = exc.values
            problem = (
                f"{where}: {exc.reason} at t={exc.t:.2f} s: the swing would need its sole at "
                f"z={v['apex_needed']:.3f} m over the {v['box_height']:.3f} m high box"
            )
            allowed = (
                f"swing apex at most z={v['max_apex']:.3f} m ({config.max_swing_height} m above the stance "
                f"foot): lower the box, move it out of the {robot.foot_width:.2f} m corridor the sole sweeps "
                "(plus 0.01 m), or place the footholds so that the swing passes beside it"
            )
            raise ScenarioError(str(scenario.path), entry, problem, allowed) from exc

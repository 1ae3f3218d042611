"""Feasibility checks of a scenario's footholds: leg reach, height change, terrain edges, foot overlap.

The footholds follow :class:`planners.pattern.StepCommand`: the swing foot lands ``length`` ahead of the
stance foot and ``step_width + lateral`` to its side (``lateral`` +left), in the stance foot's heading frame,
turned ``turn`` from the stance heading. Heights come from the terrain under each sole point.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planners.errors import ScenarioError
from planners.frames import rot_z
from planners.robot import RobotDescription
from planners.terrain import Terrain

if TYPE_CHECKING:
    from .scenario import Scenario

MAX_REACH_SHARE = 0.65
"""A step's horizontal reach (hypot of length and lateral) must stay within this share of L_max = l1 + l2."""
MAX_HEIGHT_CHANGE = 0.2
"""Largest height difference between consecutive footholds (stance and landing foot) [m]."""
EDGE_MARGIN = 0.02
"""The sole, grown by this much on every side, must lie on one terrain level [m] (tracking errors)."""
FOOT_GAP = 0.01
"""Smallest gap between the landing sole and the stance sole [m]."""


@dataclass(frozen=True)
class Foothold:
    """Where a sole point rests: world x, y [m], terrain height z [m] and heading yaw [rad]."""

    side: str
    x: float
    y: float
    z: float
    yaw: float


def nominal_footholds(scenario: Scenario, terrain: Terrain | None = None) -> list[Foothold]:
    """The two initial footholds (left, right) followed by one landing foothold per commanded step."""
    terrain = scenario.terrain if terrain is None else terrain
    x0, y0, yaw0 = scenario.start
    half = scenario.step_width / 2.0

    def at(side: str, xy: np.ndarray, yaw: float) -> Foothold:
        z = float(terrain.height_at(xy[0], xy[1]))
        return Foothold(side, float(xy[0]), float(xy[1]), z, float(yaw))

    mid = np.array([x0, y0])
    feet = {
        "left": at("left", mid + rot_z(yaw0)[:2, :2] @ [0.0, half], yaw0),
        "right": at("right", mid + rot_z(yaw0)[:2, :2] @ [0.0, -half], yaw0),
    }
    out = [feet["left"], feet["right"]]
    for k, cmd in enumerate(scenario.steps):
        swing = scenario.swing_side(k)
        stance = feet["right" if swing == "left" else "left"]
        sign = 1.0 if swing == "left" else -1.0
        offset = rot_z(stance.yaw)[:2, :2] @ [cmd.length, sign * scenario.step_width + cmd.lateral]
        feet[swing] = at(swing, np.array([stance.x, stance.y]) + offset, stance.yaw + cmd.turn)
        out.append(feet[swing])
    return out


def sole_corners(robot: RobotDescription, foot: Foothold, grow: float = 0.0) -> np.ndarray:
    """The (4, 2) world corners of the sole (heel edge to toe tip) grown by ``grow`` [m] on every side."""
    back = -robot.heel_length - grow
    front = robot.toe_axis_x + robot.toe_length + grow
    half = robot.foot_width / 2.0 + grow
    local = np.array([[back, -half], [front, -half], [front, half], [back, half]])
    return local @ rot_z(foot.yaw)[:2, :2].T + [foot.x, foot.y]


def _sole_samples(robot: RobotDescription, foot: Foothold, grow: float) -> np.ndarray:
    """Points covering the grown sole (a grid including its corners and edges)."""
    c = sole_corners(robot, foot, grow)
    u, v = np.meshgrid(np.linspace(0.0, 1.0, 15), np.linspace(0.0, 1.0, 5))
    u, v = u.ravel()[:, None], v.ravel()[:, None]
    return c[0] + u * (c[1] - c[0]) + v * (c[3] - c[0])


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """True when two convex quadrilaterals (4, 2) intersect (separating-axis test)."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def _edge_problem(robot: RobotDescription, terrain: Terrain, foot: Foothold) -> str | None:
    points = _sole_samples(robot, foot, EDGE_MARGIN)
    z = terrain.height_at(points[:, 0], points[:, 1])
    if float(z.max() - z.min()) <= 1e-9:
        return None
    edges = [box.name for box in terrain.boxes if len(set(box.contains(points[:, 0], points[:, 1]))) > 1]
    return (
        f"the {foot.side} sole at x={foot.x:.3f}, y={foot.y:.3f} m straddles the edge of terrain box "
        f"{', '.join(repr(e) for e in edges)} (heights {z.min():.3f} .. {z.max():.3f} m under it)"
    )


def check_footholds(scenario: Scenario, robot: RobotDescription) -> None:
    """Check every foothold of ``scenario`` against the robot's reach and the terrain.

    Raises:
        ScenarioError: a step out of reach (length or height change), a sole on a terrain edge, or a
            landing sole overlapping the stance sole; names the step and its field in the file.
    """
    file = str(scenario.path)
    feet = nominal_footholds(scenario)
    on_one_level = (
        f"the whole sole (heel {robot.heel_length:.2f} m behind, toe tip "
        f"{robot.toe_axis_x + robot.toe_length:.2f} m ahead of the sole point) "
        f"plus {EDGE_MARGIN} m on one level"
    )
    for foot in feet[:2]:
        problem = _edge_problem(robot, scenario.terrain, foot)
        if problem:
            raise ScenarioError(file, "walk.start", f"initial stance: {problem}", on_one_level)
    reach = MAX_REACH_SHARE * robot.leg_length_max
    for k, cmd in enumerate(scenario.steps):
        source = scenario.step_sources[k] if scenario.step_sources else f"walk.steps[{k}]"
        entry, _, note = source.partition(" ")
        where = f"step {k} ({scenario.swing_side(k)} foot)" + (f", {note.strip('()')}" if note else "")
        land = feet[k + 2]
        stance = next(f for f in reversed(feet[: k + 2]) if f.side != land.side)
        if np.hypot(cmd.length, cmd.lateral) > reach:
            name = "length" if abs(cmd.length) >= abs(cmd.lateral) else "lateral"
            raise ScenarioError(
                file, f"{entry}.{name}",
                f"{where}: foothold out of reach (length {cmd.length:g} m, lateral {cmd.lateral:g} m)",
                f"hypot(length, lateral) <= {reach:.3f} m = {MAX_REACH_SHARE} L_max",
            )  # fmt: skip
        dz = land.z - stance.z
        if abs(dz) > MAX_HEIGHT_CHANGE:
            raise ScenarioError(
                file, entry,
                f"{where}: foothold out of reach, it lands {dz:+.3f} m from the stance foot's height "
                f"(terrain under x={land.x:.3f}, y={land.y:.3f} m)",
                f"a height change <= {MAX_HEIGHT_CHANGE} m between consecutive footholds",
            )  # fmt: skip
        problem = _edge_problem(robot, scenario.terrain, land)
        if problem:
            raise ScenarioError(file, entry, f"{where}: {problem}", on_one_level)
        if _overlap(sole_corners(robot, land, FOOT_GAP / 2.0), sole_corners(robot, stance, FOOT_GAP / 2.0)):
            raise ScenarioError(
                file, f"{entry}.lateral",
                f"{where}: the landing sole overlaps the stance sole (lateral {cmd.lateral:g} m, "
                f"turn {np.degrees(cmd.turn):g} deg)",
                f"soles at least {FOOT_GAP} m apart (the sole is {robot.foot_width:.2f} m wide, step_width "
                f"{scenario.step_width:g} m)",
            )  # fmt: skip

"""Reference ZMP through the support polygon and the contact moments it implies (planning-cycle stage 3).

The ZMP rests at waypoints and moves between them along straight segments with the quintic smoothstep
(C2, at rest at every waypoint):

* single support of step k: from ``behind_ankle`` behind to ``ahead_ankle`` in front of the stance sole
  point, along the stance foot's axis (lift-off -> touch-down);
* double support: from there to a transfer point W at mid double support (``t_start`` of the next step),
  then to the next stance foot's rear point by lift-off. W lies in the support polygon of both halves of
  the double support, even with the smallest contacts they allow: first half, trailing sole flat and the
  leading foot on its heel edge (heel strike); second half, trailing foot on its toe segment (heel-off)
  and the leading sole flat. W is the point of that intersection (shrunk about its centroid) nearest to the
  feet midpoint, so segments from or to W stay inside the polygon;
* the walk's first step (``index == 0``) starts at the feet midpoint and reaches the stance foot's rear
  point by the heel-off start; after the last step the ZMP goes to W of the final feet (the feet midpoint
  when they stand side by side) by ``t_end - settle_time`` and rests there.

The support height p_z (ZMP height) follows the same profile between the heights of the feet involved.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError, PlanningError
from .foot_trajectory import FootTrajectories, contact_soles
from .pattern import FootPose, Step, Trajectory
from .polynomial import PPoly, rest_to_rest
from .robot import RobotDescription
from .terrain import Terrain


@dataclass(frozen=True)
class ZmpConfig:
    """Where the reference ZMP goes on each foot."""

    behind_ankle: float = 0.02
    """Single-support start: distance behind the sole point along the foot axis [m]."""
    ahead_ankle: float = 0.04
    """Single-support end: distance in front of the sole point along the foot axis [m]."""
    toe_zmp: float = 0.025
    """Ahead of the toe axis [m]: the ZMP while the stance foot stands on its toe segment alone (its heel up
    before the other foot lands, stepping down)."""
    shrink: float = 0.6
    """Scale of the double-support intersection polygon about its centroid when choosing W [-] (0, 1]."""
    cut_margin: float = 0.03
    """Distance the single-support waypoints keep from a tread's nosing that cuts the sole [m]."""

    def __post_init__(self) -> None:
        if not 0.0 < self.shrink <= 1.0:
            raise ConfigError("ZmpConfig", "shrink", f"{self.shrink} out of range", "(0, 1]")
        if not self.cut_margin >= 0.0:
            raise ConfigError("ZmpConfig", "cut_margin", f"{self.cut_margin} m out of range", ">= 0")


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z component of the cross product of 2-D vectors (..., 2)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _unique_rows(pts: np.ndarray) -> np.ndarray:
    """The distinct rows of ``pts`` (n, 2), sorted by x, then y: ``np.unique(pts, axis=0)``, which imports
    ``numpy.ma`` on its first call (18 ms of a run's first planning cycle)."""
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.any(pts[1:] != pts[:-1], axis=1)
    return pts[keep]


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (m, 2) of points (n, 2), collinear points dropped (monotone chain)."""
    pts = _unique_rows(np.round(np.asarray(points, dtype=float).reshape(-1, 2), 12))  # merge < 1e-12 m apart
    if len(pts) < 3:
        return pts

    def half(seq: np.ndarray) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in seq:
            while len(chain) >= 2 and _cross(chain[-1] - chain[-2], p - chain[-2]) <= 0.0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def polygon_margin(point: np.ndarray, hull: np.ndarray) -> float:
    """Signed distance [m] of ``point`` (2,) to the edge of a counter-clockwise convex polygon (+ inside)."""
    p = np.asarray(point, dtype=float)
    if len(hull) < 3:
        return -float(np.min(np.linalg.norm(hull - p, axis=1))) if len(hull) else -np.inf
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1)[:, None]
    inside = np.einsum("ij,ij->i", p - hull, normals)  # distance to each edge's line, > 0 on the inner side
    if np.all(inside >= 0.0):
        return float(inside.min())
    s = np.clip(np.einsum("ij,ij->i", p - hull, edges) / np.einsum("ij,ij->i", edges, edges), 0.0, 1.0)
    return -float(np.min(np.linalg.norm(hull + s[:, None] * edges - p, axis=1)))


def _clip(subject: np.ndarray, clipper: np.ndarray) -> np.ndarray:
    """Intersection of two counter-clockwise convex polygons (Sutherland-Hodgman)."""
    out = list(subject)
    for a, b in zip(clipper, np.roll(clipper, -1, axis=0), strict=True):
        edge, inp, out = b - a, out, []
        for i, q in enumerate(inp):
            p = inp[i - 1]
            side_p, side_q = _cross(edge, p - a), _cross(edge, q - a)
            if side_q >= 0.0:
                if side_p < 0.0:
                    out.append(p + (q - p) * side_p / (side_p - side_q))
                out.append(q)
            elif side_p >= 0.0:
                out.append(p + (q - p) * side_p / (side_p - side_q))
        if not out:
            break
    return np.array(out)


def _nearest_in(hull: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The point of a convex polygon nearest to ``point`` (itself if inside)."""
    if polygon_margin(point, hull) >= 0.0:
        return np.asarray(point, dtype=float)
    edges = np.roll(hull, -1, axis=0) - hull
    s = np.clip(np.einsum("ij,ij->i", point - hull, edges) / np.einsum("ij,ij->i", edges, edges), 0.0, 1.0)
    candidates = hull + s[:, None] * edges
    return candidates[int(np.argmin(np.linalg.norm(candidates - point, axis=1)))]


def _rectangle(pose: FootPose, x0: float, x1: float, half_width: float) -> np.ndarray:
    """Counter-clockwise corners (4, 2) of the sole strip x0..x1 (foot frame) of a flat foot at ``pose``."""
    u = np.array([np.cos(pose.yaw), np.sin(pose.yaw)])
    left = np.array([-u[1], u[0]])
    o = np.asarray(pose.position[:2], dtype=float)
    return np.array([o + x * u + y * half_width * left for x, y in ((x0, -1), (x1, -1), (x1, 1), (x0, 1))])


def _cut(rectangle: np.ndarray, pose: FootPose, terrain: Terrain | None) -> np.ndarray:
    """The part of a flat foot's sole strip on its footing (a tread it overhangs cuts it)."""
    return rectangle if terrain is None else terrain.cut(rectangle, float(pose.position[2]))


def transfer_point(
    trail: FootPose,
    lead: FootPose,
    robot: RobotDescription,
    config: ZmpConfig,
    terrain: Terrain | None = None,
    lead_on_toe: bool = False,
) -> np.ndarray:
    """W: the mid-double-support ZMP (x, y) [m] from the trailing to the leading foot (module docstring).

    ``lead_on_toe``: the leading foot landed toe first (planners/swing.py) and stands on its toe segment
    only until its roll to flat ends, after the step boundary: it counts with its toe segment in both halves.

    With ``terrain``, each sole keeps only its part on the tread it overhangs, and a leading heel over a
    nosing (no heel strike there, planners/swing.py) counts with its whole part on the tread.

    A function of the two feet's poses, the foot geometry, ``config`` and ``terrain`` alone, so it is
    cached: a walk's planning cycles ask for each W up to four times (two windows, the ZMP and its support
    height, the capture terminal), and each costs about 1 ms of Python polygon clipping.
    """
    key = (
        _pose_key(trail),
        _pose_key(lead),
        tuple(float(v) for v in (robot.foot_width, robot.heel_length, robot.toe_axis_x, robot.toe_length)),
        config,
        terrain,
        lead_on_toe,
    )
    w = _TRANSFER_POINTS.get(key)
    if w is None:
        if len(_TRANSFER_POINTS) >= _TRANSFER_POINTS_MAX:
            _TRANSFER_POINTS.clear()
        w = _TRANSFER_POINTS[key] = _transfer_point(trail, lead, robot, config, terrain, lead_on_toe)
    return w.copy()


_TRANSFER_POINTS: dict[tuple, np.ndarray] = {}
"""Cache of :func:`transfer_point`, by value (a few thousand walks' worth before it starts over)."""
_TRANSFER_POINTS_MAX = 4096


def _pose_key(pose: FootPose) -> tuple[float, ...]:
    """A foot pose by value: sole point (x, y, z) [m] and yaw [rad]."""
    return (*(float(v) for v in pose.position), float(pose.yaw))


def _transfer_point(
    trail: FootPose,
    lead: FootPose,
    robot: RobotDescription,
    config: ZmpConfig,
    terrain: Terrain | None,
    lead_on_toe: bool = False,
) -> np.ndarray:
    """:func:`transfer_point`, computed."""
    w, h, a = 0.5 * robot.foot_width, robot.heel_length, robot.toe_axis_x
    tip = a + robot.toe_length
    heel = _cut(_rectangle(lead, -h, -h + 1e-4, w), lead, terrain)
    lead_first = _rectangle(lead, -h, -h, w) if len(heel) >= 3 else _rectangle(lead, -h, tip, w)
    lead_second = _rectangle(lead, -h, tip, w)
    if lead_on_toe:
        lead_first = lead_second = _rectangle(lead, a, tip, w)
    first_half = convex_hull(
        np.vstack([_cut(_rectangle(trail, -h, tip, w), trail, terrain), _cut(lead_first, lead, terrain)])
    )
    second_half = convex_hull(
        np.vstack(
            [
                _cut(_rectangle(trail, a, tip, w), trail, terrain),
                _cut(lead_second, lead, terrain),
            ]
        )
    )
    both = convex_hull(_clip(first_half, second_half))  # drops the repeated and collinear vertices
    if len(both) < 3:  # degenerate: the segment toe axis (trail) - heel edge (lead) lies in both
        return 0.5 * (_rectangle(trail, a, a, w).mean(axis=0) + _rectangle(lead, -h, -h, w).mean(axis=0))
    centroid = both.mean(axis=0)
    shrunk = centroid + config.shrink * (both - centroid)
    midpoint = 0.5 * (np.asarray(trail.position[:2]) + np.asarray(lead.position[:2]))
    return _nearest_in(shrunk, midpoint)


def _on_foot(
    pose: FootPose, along: float, robot: RobotDescription, terrain: Terrain, margin: float
) -> np.ndarray:
    """(x, y, z) [m] ``along`` the foot axis from the sole point, kept ``margin`` [m] from a nosing that cuts
    the sole (the sole's part on the tread, ``Terrain.cut``).

    A function of the pose, the distances, the foot geometry and the terrain, so it is cached by value like
    :func:`transfer_point`: each step's waypoints are asked for in both windows that hold it."""
    key = (
        _pose_key(pose),
        float(along),
        tuple(float(v) for v in (robot.foot_width, robot.heel_length, robot.toe_axis_x, robot.toe_length)),
        terrain,
        float(margin),
    )
    point = _ON_FOOT.get(key)
    if point is None:
        if len(_ON_FOOT) >= _TRANSFER_POINTS_MAX:
            _ON_FOOT.clear()
        point = _ON_FOOT[key] = _compute_on_foot(pose, along, robot, terrain, margin)
    return point.copy()


_ON_FOOT: dict[tuple, np.ndarray] = {}
"""Cache of :func:`_on_foot`, by value."""


def _compute_on_foot(
    pose: FootPose, along: float, robot: RobotDescription, terrain: Terrain, margin: float
) -> np.ndarray:
    """:func:`_on_foot`, computed."""
    p = np.asarray(pose.position, dtype=float)
    u = np.array([np.cos(pose.yaw), np.sin(pose.yaw), 0.0])
    back, front = -robot.heel_length, robot.toe_axis_x + robot.toe_length
    on_tread = _cut(_rectangle(pose, back, front, 0.5 * robot.foot_width), pose, terrain)
    if len(on_tread) >= 3:
        x = (on_tread - p[:2]) @ u[:2]
        lo = x.min() + margin if x.min() > back + 1e-9 else -np.inf
        hi = x.max() - margin if x.max() < front - 1e-9 else np.inf
        along = float(np.clip(along, lo, max(lo, hi)))
    return p + along * u


def _waypoints(steps: Sequence[Step], feet: FootTrajectories, robot: RobotDescription, config: ZmpConfig):
    times: list[float] = []
    points: list[np.ndarray] = []

    def add(t: float, p: np.ndarray) -> None:
        if times and t <= times[-1] + 1e-9:
            raise PlanningError(f"ZMP waypoints out of order at t={t:.4f} s")
        times.append(t)
        points.append(np.asarray(p, dtype=float))

    before = feet.landing
    for step, plan in zip(steps, feet.swings, strict=True):
        on_toe = before is not None and before.toe_strike_pitch > 0.0 and before.t_flat > step.t_start + 1e-9
        before = plan
        stance = step.start[step.stance_side]
        swing = step.start[step.swing_side]
        rear = _on_foot(stance, -config.behind_ankle, robot, feet.terrain, config.cut_margin)
        if step.index == 0 and not times:
            add(step.t_start, 0.5 * (np.asarray(stance.position) + np.asarray(swing.position)))
            if plan.t_heel_off > step.t_start + 1e-6:
                add(plan.t_heel_off, rear)
        else:
            w = transfer_point(swing, stance, robot, config, feet.terrain, on_toe)
            add(step.t_start, np.r_[w, 0.5 * (stance.position[2] + swing.position[2])])
        add(step.t_liftoff, rear)
        later = [p for p in feet.swings if p.step == step.index + 1]
        margin = config.cut_margin
        if later and later[0].t_heel_off < step.t_touchdown - 1e-9:  # the stance heel rises before touch-down
            toe_point = _on_foot(stance, robot.toe_axis_x + config.toe_zmp, robot, feet.terrain, margin)
            add(later[0].t_heel_off, toe_point)
            add(step.t_touchdown, toe_point)
        else:
            add(step.t_touchdown, _on_foot(stance, config.ahead_ankle, robot, feet.terrain, margin))
    last = steps[-1]
    lead, trail = last.target, last.start[last.stance_side]
    last_plan = feet.swings[-1]  # ``before`` after the loop
    w = transfer_point(trail, lead, robot, config, feet.terrain, last_plan.toe_strike_pitch > 0.0)
    add(last.t_end - last.settle_time, np.r_[w, 0.5 * (lead.position[2] + trail.position[2])])
    return np.array(times), np.array(points)


def _reference(steps, feet, robot, config) -> PPoly:
    if not steps:
        raise ConfigError("reference_zmp", "steps", "none", "at least one step")
    times, points = _waypoints(steps, feet, robot, config)
    return rest_to_rest(times, points)


def reference_zmp(
    steps: Sequence[Step], feet: FootTrajectories, robot: RobotDescription, config: ZmpConfig = ZmpConfig()
) -> Trajectory:
    """Reference ZMP (x, y) [m] in world over the steps: a C2 PPoly, constant before and after.

    Args:
        steps: consecutive steps (stage 1); the first starts at the feet midpoint if its index is 0.
        feet: the foot trajectories of these steps (stage 2): heel-off and heel-strike times.
        robot: foot geometry.
        config: where the ZMP goes on each foot.

    Raises:
        ConfigError: no steps.
        PlanningError: steps whose times do not follow each other.
    """
    full = _reference(steps, feet, robot, config)
    return PPoly(full.c[..., :2], full.x, extrapolate=True)


def zmp_support_height(
    steps: Sequence[Step], feet: FootTrajectories, robot: RobotDescription, config: ZmpConfig = ZmpConfig()
) -> Trajectory:
    """p_z(t): height [m] of the support surface under the reference ZMP (same profile as the ZMP).

    On one level it is that level; in double support between two levels it blends between them.

    Raises:
        ConfigError, PlanningError: as :func:`reference_zmp`.
    """
    full = _reference(steps, feet, robot, config)
    return PPoly(full.c[..., 2], full.x, extrapolate=True)


def reference_zmp_and_support_height(
    steps: Sequence[Step], feet: FootTrajectories, robot: RobotDescription, config: ZmpConfig = ZmpConfig()
) -> tuple[Trajectory, Trajectory]:
    """:func:`reference_zmp` and :func:`zmp_support_height` from one pass over the waypoints (the planning
    cycle needs both).

    Raises:
        ConfigError, PlanningError: as :func:`reference_zmp`.
    """
    full = _reference(steps, feet, robot, config)
    return PPoly(full.c[..., :2], full.x, extrapolate=True), PPoly(full.c[..., 2], full.x, extrapolate=True)


def support_polygon(feet: FootTrajectories, robot: RobotDescription, t: float) -> np.ndarray:
    """Convex hull (m, 2) [m] of the soles' ground contacts at ``t`` [s] (see ``contact_soles``)."""
    soles = contact_soles(feet, robot, t)
    return convex_hull(np.vstack(list(soles.values())))


def contact_moments(
    zmp_xy: np.ndarray,
    total_vertical_force: np.ndarray | float,
    zmp_height: np.ndarray | float = 0.0,
    horizontal_force: np.ndarray | None = None,
) -> np.ndarray:
    """(T_x, T_y) [N m] of the contact wrench about the world origin for a ZMP (paper eq. 1; LOLA_SPEC 8.2).

    The resultant contact force F acts at the ZMP p, so T = p x F. On level ground at height 0 this is
    T_x = y_zmp F_z, T_y = -x_zmp F_z. On a platform the ZMP lies at the support height p_z and the
    horizontal force adds T_x -= p_z F_y, T_y += p_z F_x; equivalently, measure all heights relative to
    p_z and keep the level-ground formula (what planners/three_mass.py does).

    Args:
        zmp_xy: ZMP (..., 2) [m], world.
        total_vertical_force: F_z = sum_j m_j (z''_j + g) [N], broadcastable to ``zmp_xy[..., 0]``.
        zmp_height: p_z [m].
        horizontal_force: (F_x, F_y) (..., 2) [N]; needed only if ``zmp_height`` is not 0.

    Raises:
        ConfigError: ``zmp_height`` is not 0 but ``horizontal_force`` is missing.
    """
    p = np.asarray(zmp_xy, dtype=float)
    f_z = np.asarray(total_vertical_force, dtype=float)
    t_x, t_y = p[..., 1] * f_z, -p[..., 0] * f_z
    if np.any(np.asarray(zmp_height) != 0.0):
        if horizontal_force is None:
            raise ConfigError(
                "contact_moments",
                "horizontal_force",
                "None with a ZMP above z = 0",
                "the horizontal force (F_x, F_y)",
            )
        f = np.asarray(horizontal_force, dtype=float)
        t_x, t_y = t_x - zmp_height * f[..., 1], t_y + zmp_height * f[..., 0]
    return np.stack([t_x, t_y], axis=-1)

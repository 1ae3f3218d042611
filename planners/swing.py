"""One step's swing-foot motion (stage 2): heel-off about the toe axis, an edge-clearing swing, heel strike.

Per step, the swing foot (planners/pattern.py conventions: sole point, pitch + = heel up) goes through

1. flat, from ``t_start`` (mid double support: both feet flat and at rest) to the heel-off start; the
   trailing foot of a step down starts its heel-off ``early_heel_off`` before ``t_start`` instead, in the
   previous step's single support, so its ankle is not at its dorsiflexion limit when the other foot lands
   (from a drop of ``deep_drop[0]`` on, earlier and faster: ``deep_early_heel_off_share``,
   ``deep_heel_up_share``);
2. heel-off, ending at lift-off: the foot rotates about its toe axis while the toe segment stays flat and
   fixed (``toe_angle = -pitch``), so the sole point moves on a circle of radius ``toe_axis_x`` about the
   axis; the pitch at lift-off grows with how far the foot trails the stance foot (0 when it does not);
3. swing, lift-off to touch-down, at rest at both ends: height rises to the apex, may hold there, and falls
   to the target (rest-to-rest quintics), the horizontal motion and the yaw run inside a window that opens
   late when stepping up (lift before moving forward) and closes early when stepping down (move forward
   before lowering); pitch and toe blend to the heel-strike pose (toe up, toe joint 0, toe segment never
   below the foot's plane). The apex is the step's clearance above the highest terrain in the corridor the
   foot's footprint (grown by the margin) sweeps, boxes between and beside the footholds included; the
   window and a hold at the apex are chosen so that, while moving, the whole sole (toe included) keeps the
   margin from all terrain and above every box rising over both footholds, raising the apex if no window
   does; a shape whose quintics ask more than ``max_swing_acceleration`` of the foot is taken only when no
   gentler one clears at any apex (:func:`plan_swing`);
4. heel strike: touch-down on the heel edge, then the foot rolls flat about it (toe up -> flat); stepping
   down (``toe_strike_drop``), a toe-first landing instead: touch-down on the toe segment, flat on the lower
   tread with the heel up, then the foot rolls about its toe axis to flat. That roll ends after the step
   (``toe_roll_overlap``), so at the next step's start the landing foot's heel is still up while the
   trailing foot's heel-off begins: the one exception to "both feet flat at every step start"
   (planners/foot_trajectory.py continues it in the next window; planners/zmp.py keeps the ZMP on the
   toe segment meanwhile).

Every piece starts and ends at rest, so joining them (planners/foot_trajectory.py) is C2. The motions
return (value, first, second time derivative) stacked on the first axis.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from .errors import ConfigError, InfeasibleStep
from .pattern import Step
from .polynomial import blend3
from .robot import RobotDescription
from .steps import drop_share, sole_points
from .terrain import Terrain

_TOLERANCE = 1e-7
"""Penetration the clearance check tolerates [m] (rounding)."""
_LEVEL_SLACK = 5e-3
"""Height [m] by which the terrain under a toe axis or heel edge may lie below it and still support it (the
initial feet may stand this far above the terrain, planners/steps.py)."""


@dataclass(frozen=True)
class FootTrajectoryConfig:
    """Shape parameters of the foot trajectories."""

    heel_off_pitch: float = np.deg2rad(20.0)
    """Pitch at lift-off when the swing foot trails the stance foot by ``heel_off_length`` or more [rad]."""
    heel_off_length: float = 0.4
    """Trailing distance (along the stance heading) at which heel-off reaches ``heel_off_pitch`` [m]."""
    heel_off_duration: float = 0.3
    """Longest heel-off [s]; it ends at lift-off and never starts before the step's ``t_start``."""
    max_pitch_rate: float = 8.0
    """Cap on the peak pitch rate of heel-off and heel-strike roll [rad/s] (smaller pitch if too short)."""
    heel_strike_pitch: float = np.deg2rad(7.0)
    """Toe-up pitch at touch-down for a step of ``heel_strike_length`` or longer [rad] (magnitude)."""
    heel_strike_length: float = 0.3
    """Forward distance of the target ahead of the stance foot for the full heel-strike pitch [m]."""
    toe_strike_pitch: float = np.deg2rad(20.0)
    """Heel-up pitch at touch-down of a step down by ``toe_strike_drop`` or more [rad]: the foot lands on its
    toe segment (flat on the tread) and rolls about the toe axis to flat, instead of striking with the heel.
    Its ankle then lands higher (by about ``toe_axis_x`` sin(pitch)) and further from the nosing it steps
    down from, which opens the 2-D model's height window at touch-down (docs/DESIGN_NOTES.md, "Stairs").
    20 deg (was 12): with the controller IK's knee floor the larger pitch no longer stretches the landing
    knee into the trap, and it keeps the trailing ankle off its stop (DESIGN_NOTES, "Stairs: the knee
    trap ...", last paragraph)."""
    toe_roll_overlap: float = 0.5
    """A toe-first landing's roll to flat ends this many half double supports after the step's end [-]
    (the next step's start): the landing foot's heel comes down while the trailing foot's heel rises."""
    early_heel_off: float = 0.15
    """Stepping down, the trailing foot's heel-off starts this long before its step's start [s] (in the
    previous step's late single support, before the leading foot lands); 0: at the step's start."""
    deep_drop: tuple[float, float] = (0.18, 0.20)
    """Step-down heights [m] between which the trailing foot's early heel-off goes from ``early_heel_off``
    (and its pitch rising over the whole heel-off) to ``deep_early_heel_off_share`` of the step's duration
    (its pitch reached after ``deep_heel_up_share`` of the heel-off, then held to lift-off), linearly.
    Stepping down 20 cm with 0.40 m steps the 2-D height window closes about 0.06 s before the leading
    foot lands, which was when the trailing heel began to rise: its ankle reached its stop
    (docs/DESIGN_NOTES.md, "Stairs: the trailing ankle on a 20 cm step down"). Below ``deep_drop[0]``
    nothing changes (the 18 cm staircases at 0.8 s fell in their closing steps with the deep setting
    everywhere)."""
    deep_early_heel_off_share: float = 0.25
    """``early_heel_off`` for a drop of ``deep_drop[1]`` or more, as a share of the step's duration [-]
    (0.20 s at 0.8 s steps, 0.25 s at 1.0 s). With the ``on`` method's landing weight
    (``OnConfig.w_z_max_landing``), which lowers the torso before that touch-down at the trailing ankle's
    expense, a fixed 0.20 s left the ankle of 1.0 s steps 0.5 deg past its stop and a fixed 0.25 s made
    ``off`` fall after the 0.8 s step down (docs/DESIGN_NOTES.md, "Stairs: the landing of a 20 cm step
    down"); before that weight: 0.20 s."""
    deep_heel_up_share: float = 0.6
    """Share of the heel-off (its start to lift-off) after which the pitch is reached, for a drop of
    ``deep_drop[1]`` or more [-]; then held until lift-off."""
    toe_strike_drop: float = 0.1
    """Step-down height [m] from which a step lands toe first with the full ``toe_strike_pitch`` (the pitch
    grows linearly from 0 at a drop of ``toe_strike_drop / 2``; heel strike below that)."""
    roll_duration: float = 0.1
    """Longest roll from heel strike to flat [s] (ends by the step's ``t_end``)."""
    lift_share: float = 0.15
    """Share of the swing time spent lifting before the horizontal motion (and lowering after it) [-]."""
    edge_margin: float = 0.01
    """While moving horizontally every sole point keeps above all terrain within this horizontal distance
    [m] of it, and this far above terrain that rises above the higher foothold (outside the footholds)."""
    max_swing_height: float = 0.3
    """Highest apex of the sole point above the stance foot's sole [m]; a swing that needs more is refused."""
    apex_raise: float = 0.02
    """Increment by which the apex is raised when no window clears the terrain [m]."""
    max_swing_acceleration: float = 40.0
    """Peak acceleration of the swing foot [m/s^2], horizontal, rising and lowering (each a rest-to-rest
    quintic: 10 / sqrt(3) D / T^2 over the distance D in the time T), up to which a shape is taken at the
    lowest apex that clears; shapes asking for more are tried only after every apex up to
    ``max_swing_height`` failed with the gentler ones (then in the order of :func:`_shapes`, as before).
    40: above every swing of the shipped scenarios and the 68 variations of the default sets (fast_walk's
    0.99 m in 0.39 s: 37 m/s^2), so their plans are unchanged. Floor to floor over a 15 cm stone at 0.8 s
    steps, the narrowest nominal window (0.26 s for 0.67 m) asked 59 m/s^2: the foot overshot its target by
    12 cm onto the next stone's edge and the stance foot spun; holding the apex with a 0.38 s window asks
    37 (docs/DESIGN_NOTES.md, "Terrain swept wider (session 9)")."""
    knot_spacing: float = 0.01
    """Knot spacing of the sampled heel-off and roll pieces [s]."""
    check_spacing: float = 0.004
    """Time step of the clearance check [s]."""

    def __post_init__(self) -> None:
        lo, hi = self.deep_drop
        if not 0.0 < lo < hi:
            raise ConfigError(
                "FootTrajectoryConfig", "deep_drop", f"{self.deep_drop} out of order", "0 < lo < hi"
            )
        if not 0.0 < self.deep_early_heel_off_share < 0.5:
            raise ConfigError(
                "FootTrajectoryConfig",
                "deep_early_heel_off_share",
                f"{self.deep_early_heel_off_share} out of range",
                "(0, 0.5): a heel-off before the previous step's middle",
            )
        if not 0.0 < self.deep_heel_up_share <= 1.0:
            raise ConfigError(
                "FootTrajectoryConfig",
                "deep_heel_up_share",
                f"{self.deep_heel_up_share} out of range",
                "(0, 1]",
            )
        for f in fields(self):
            if f.name == "deep_drop":
                continue
            value, may_be_zero = (
                getattr(self, f.name),
                f.name in ("heel_off_pitch", "heel_strike_pitch", "toe_strike_pitch"),
            )
            if not (value >= 0.0 if may_be_zero else value > 0.0):
                raise ConfigError(
                    "FootTrajectoryConfig", f.name, f"{value} out of range", ">= 0" if may_be_zero else "> 0"
                )
        if self.lift_share >= 0.3:
            raise ConfigError(
                "FootTrajectoryConfig", "lift_share", f"{self.lift_share} too large", "(0, 0.3)"
            )


@dataclass(frozen=True)
class SwingPlan:
    """How one step's swing foot moves (world frame, SI units)."""

    step: int
    side: str
    t_heel_off: float
    t_liftoff: float
    t_touchdown: float
    t_flat: float
    """End of the heel-strike roll [s]."""
    heel_off_pitch: float
    """Pitch at lift-off [rad] (>= 0, heel up)."""
    heel_strike_pitch: float
    """Magnitude of the toe-up pitch at touch-down [rad] (pitch = -heel_strike_pitch)."""
    toe_axis: np.ndarray
    """Centre of the toe axis during heel-off (fixed on the ground) [m]."""
    heel_edge: np.ndarray
    """Centre of the heel edge during the heel-strike roll (fixed on the ground) [m]."""
    liftoff_position: np.ndarray
    touchdown_position: np.ndarray
    yaw_start: float
    yaw_target: float
    apex_height: float
    """Sole-point height at the swing apex [m]."""
    t_apex: float
    """Arrival at the apex height [s]."""
    t_lower: float
    """Start of the lowering [s] (>= ``t_apex``: the sole point holds the apex height in between)."""
    t_move: float
    """Start of the horizontal motion [s]."""
    t_arrive: float
    """End of the horizontal motion [s]."""
    min_clearance: float
    """Smallest height of the sole grid above the terrain under it while the foot moves horizontally [m]."""
    toe_strike_pitch: float = 0.0
    """Heel-up pitch at touch-down [rad] (>= 0): > 0 lands on the toe segment and rolls about the target's
    toe axis to flat (``heel_strike_pitch`` is then 0)."""
    toe_strike_axis: np.ndarray | None = None
    """Centre of the target's toe axis during a toe-first landing roll (fixed on the ground) [m]."""
    t_heel_up: float | None = None
    """When the heel-off pitch is reached [s] (held from there to lift-off); ``None``: at lift-off."""


def _angle_terms(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos(phi(t)), sin(phi(t)) and their first two time derivatives, from phi (3, n) = (phi, phi', phi'')."""
    p, dp, ddp = phi
    c, s = np.cos(p), np.sin(p)
    cos_terms = np.stack([c, -s * dp, -c * dp**2 - s * ddp])
    sin_terms = np.stack([s, c * dp, -s * dp**2 + c * ddp])
    return cos_terms, sin_terms


def _blend3(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    return blend3(t, t0, t1)


def _heading(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw), np.sin(yaw), 0.0])


def _about_toe_axis(
    axis: np.ndarray, yaw: float, pitch: np.ndarray, robot: RobotDescription
) -> tuple[np.ndarray, ...]:
    """(position (3, n, 3), yaw, pitch, toe (3, n)) of a sole point turning by ``pitch`` (value and its
    first two derivatives, (3, n)) about the fixed toe axis at ``axis`` [m], heading ``yaw`` [rad]; the toe
    segment stays flat (``toe_angle = -pitch``)."""
    c, s = _angle_terms(pitch)
    a, u, ez = robot.toe_axis_x, _heading(yaw), np.array([0.0, 0.0, 1.0])
    pos = -a * c[..., None] * u + a * s[..., None] * ez
    pos[0] += axis
    yaws = np.zeros_like(pitch)
    yaws[0] = yaw
    return pos, yaws, pitch, -pitch


def heel_off_motion(plan: SwingPlan, t: np.ndarray, robot: RobotDescription) -> tuple[np.ndarray, ...]:
    """(position (3, n, 3), yaw, pitch, toe (3, n)) during heel-off: rotation about the fixed toe axis."""
    t_up = plan.t_liftoff if plan.t_heel_up is None else plan.t_heel_up
    pitch = plan.heel_off_pitch * _blend3(t, plan.t_heel_off, t_up)
    return _about_toe_axis(plan.toe_axis, plan.yaw_start, pitch, robot)


def roll_motion(plan: SwingPlan, t: np.ndarray, robot: RobotDescription) -> tuple[np.ndarray, ...]:
    """Heel strike: rotation about the fixed heel edge from toe up to flat; a toe-first landing
    (``plan.toe_strike_pitch > 0``): rotation about the fixed toe axis from heel up to flat, the toe segment
    flat on the tread (``toe_angle = -pitch``)."""
    if plan.toe_strike_pitch > 0.0:
        pitch = plan.toe_strike_pitch * (
            np.array([1.0, 0.0, 0.0])[:, None] - _blend3(t, plan.t_touchdown, plan.t_flat)
        )
        assert plan.toe_strike_axis is not None  # plan_swing sets it with every toe_strike_pitch > 0
        return _about_toe_axis(plan.toe_strike_axis, plan.yaw_target, pitch, robot)
    pitch = -plan.heel_strike_pitch * (
        np.array([1.0, 0.0, 0.0])[:, None] - _blend3(t, plan.t_touchdown, plan.t_flat)
    )
    c, s = _angle_terms(pitch)
    h, u, ez = robot.heel_length, _heading(plan.yaw_target), np.array([0.0, 0.0, 1.0])
    pos = h * c[..., None] * u - h * s[..., None] * ez
    pos[0] += plan.heel_edge
    yaw = np.zeros_like(pitch)
    yaw[0] = plan.yaw_target
    return pos, yaw, pitch, np.zeros_like(pitch)


def swing_motion(plan: SwingPlan, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """Lift-off to touch-down, at rest at both ends.

    Stepping up, the foot keeps its heel-off pitch (toe down) until it moves forward and turns to the
    heel-strike pitch while it moves: a foot lifted behind the hip with a flat sole bends the swing ankle
    to its dorsiflexion limit, which forces the torso up against the stretched stance leg
    (docs/DESIGN_NOTES.md, "Stairs").
    """
    p0, p1 = plan.liftoff_position, plan.touchdown_position
    up = plan.heel_edge[2] > plan.toe_axis[2] + 1e-6
    s_xy = _blend3(t, plan.t_move, plan.t_arrive)
    s_all = s_xy if up else _blend3(t, plan.t_liftoff, plan.t_touchdown)
    rise, lower = _blend3(t, plan.t_liftoff, plan.t_apex), _blend3(t, plan.t_lower, plan.t_touchdown)
    pos = np.empty((3, t.size, 3))
    pos[..., :2] = s_xy[..., None] * (p1[:2] - p0[:2])
    pos[..., 2] = (plan.apex_height - p0[2]) * rise + (p1[2] - plan.apex_height) * lower
    pos[0] += p0
    yaw = (plan.yaw_target - plan.yaw_start) * s_xy
    yaw[0] += plan.yaw_start
    pitch_td = plan.toe_strike_pitch - plan.heel_strike_pitch
    pitch = (pitch_td - plan.heel_off_pitch) * s_all
    pitch[0] += plan.heel_off_pitch
    toe = (plan.heel_off_pitch - plan.toe_strike_pitch) * s_all
    toe[0] -= plan.heel_off_pitch
    return pos, yaw, pitch, toe


def sole_points_world(
    position: np.ndarray,
    yaw: np.ndarray,
    pitch: np.ndarray,
    toe_angle: np.ndarray,
    robot: RobotDescription,
    local_points: np.ndarray,
) -> np.ndarray:
    """World positions (n, k, 3) [m] of sole points given in the flat sole frame (k, 2) [m].

    Points ahead of the toe axis lie on the toe segment and turn with ``pitch + toe_angle`` about the axis.
    ``position`` (n, 3) is the sole point; ``yaw``, ``pitch``, ``toe_angle`` (n,) in [rad].
    """
    px, py = local_points[:, 0][None], local_points[:, 1][None]
    phi = np.asarray(pitch)[:, None]
    a = robot.toe_axis_x
    on_toe = px > a
    along = np.where(on_toe, a * np.cos(phi) + (px - a) * np.cos(phi + toe_angle[:, None]), px * np.cos(phi))
    down = np.where(on_toe, a * np.sin(phi) + (px - a) * np.sin(phi + toe_angle[:, None]), px * np.sin(phi))
    cy, sy = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    out = np.empty((*along.shape, 3))
    out[..., 0] = position[:, None, 0] + cy * along - sy * py
    out[..., 1] = position[:, None, 1] + sy * along + cy * py
    out[..., 2] = position[:, None, 2] - down
    return out


@dataclass(frozen=True)
class _Check:
    """Outcome of the clearance check of one swing shape."""

    clearance: float
    """Smallest height of the sole grid above the terrain under it while moving [m]."""
    worst: float
    """Worst margin [m]: penetration over the whole swing, or height above the terrain around a sole point
    minus ``edge_margin`` while moving outside the footholds; >= 0: the shape clears."""
    t: float
    """When the worst margin occurs [s]."""
    point: np.ndarray
    """The sole point (x, y, z) [m] with the worst margin."""


def _footprint(position: np.ndarray, yaw: float, robot: RobotDescription) -> tuple[np.ndarray, np.ndarray]:
    """(centre (2,), forward and left unit vectors (2, 2)) of a flat sole at a sole point [m]."""
    u = np.array([np.cos(yaw), np.sin(yaw)])
    front, back = robot.toe_axis_x + robot.toe_length, robot.heel_length
    return np.asarray(position[:2]) + 0.5 * (front - back) * u, np.stack([u, [-u[1], u[0]]])


def _over_foothold(xy: np.ndarray, foot_position: np.ndarray, yaw: float, robot: RobotDescription):
    """True where points (..., 2) [m] lie over the flat sole at a foothold."""
    centre, axes = _footprint(foot_position, yaw, robot)
    local = (xy - centre) @ axes.T
    half = (0.5 * (robot.heel_length + robot.toe_axis_x + robot.toe_length), 0.5 * robot.foot_width)
    return (np.abs(local[..., 0]) <= half[0] + 1e-9) & (np.abs(local[..., 1]) <= half[1] + 1e-9)


def _clearance(
    plan: SwingPlan, step: Step, robot: RobotDescription, terrain: Terrain, config: FootTrajectoryConfig
) -> _Check:
    """The clearance check of one swing shape (see :class:`_Check`).

    Penetration is checked over the whole swing; while the foot moves horizontally, every sole point keeps
    above all terrain within ``edge_margin`` of it, and ``edge_margin`` above it where that terrain rises
    above the higher foothold and the point is not over one of the two footholds (a box between or beside
    them that the foot must step over)."""
    n = int(np.ceil((plan.t_touchdown - plan.t_liftoff) / config.check_spacing)) + 1
    t = np.linspace(plan.t_liftoff, plan.t_touchdown, n)
    pos, yaw, pitch, toe = swing_motion(plan, t)
    pts = sole_points_world(pos[0], yaw[0], pitch[0], toe[0], robot, sole_points(robot))
    d = pts[..., 2] - terrain.height_at(pts[..., 0], pts[..., 1])
    moving = (t > plan.t_move) & (t < plan.t_arrive)
    m = config.edge_margin
    pts_moving = pts[moving]  # (moving times, points, 3), gathered once
    around = terrain.height_near(pts_moving[..., 0], pts_moving[..., 1], m)
    d_margin = np.full_like(d, np.inf)
    margin_moving = pts_moving[..., 2] - around
    xy = pts_moving[..., :2]
    own = _over_foothold(xy, step.start[step.swing_side].position, step.start[step.swing_side].yaw, robot)
    own |= _over_foothold(xy, step.target.position, step.target.yaw, robot)
    higher = max(float(step.start[step.swing_side].position[2]), float(step.target.position[2]))
    tall = around > higher + 1e-6
    d_margin[moving] = np.where(tall & ~own, margin_moving - m, margin_moving)
    margins = np.minimum(d, d_margin)
    i, k = np.unravel_index(int(np.argmin(margins)), margins.shape)
    moving_clearance = float(d[moving].min()) if np.any(moving) else float(d.min())
    return _Check(moving_clearance, float(margins[i, k]), float(t[i]), pts[i, k].copy())


def _box_at(terrain: Terrain, point: np.ndarray, margin: float):
    """The highest terrain box within ``margin`` [m] of a point (x, y, ...) [m], or ``None`` (the floor)."""
    near = [b for b in terrain.boxes if float(b.distance_outside(point[0], point[1])) <= margin + 1e-9]
    return max(near, key=lambda b: b.height, default=None)


def _edge_supported(center: np.ndarray, yaw: float, robot: RobotDescription, terrain: Terrain) -> bool:
    """True if the terrain under the sole edge across the foot through ``center`` [m] is at its height.

    Within :data:`_LEVEL_SLACK`: a foot standing in ``stand`` has its sole a little above the floor."""
    left = np.array([-np.sin(yaw), np.cos(yaw)])
    ends = center[:2] + np.outer([-0.5, 0.5], left) * robot.foot_width
    return bool(np.all(terrain.height_at(ends[:, 0], ends[:, 1]) >= center[2] - _LEVEL_SLACK))


#: Swing shapes that hold the apex (apex reached, lowering starts, horizontal motion starts, ends), shares
#: of the swing time, the lowering and the end counted from touch-down; written for stepping up (the quicker
#: rise first) and mirrored for stepping down. Tried after the nominal windows, up to rising fully before
#: moving forward and lowering only after arriving.
_HOLD_SHAPES = ((0.25, 0.35, 0.2, 0.2), (0.3, 0.3, 0.25, 0.25), (0.3, 0.3, 0.3, 0.3))
#: Peak second derivative of the rest-to-rest quintic blend over a unit distance and time, 10 / sqrt(3).
_QUINTIC_PEAK = 10.0 / np.sqrt(3.0)


def _shapes(dz: float, lift_share: float) -> list[tuple[float, float, float, float]]:
    """(f_apex, f_lower, f_move, f_arrive) of the swing shapes to try, nominal first (module docstring)."""
    ls, out = lift_share, []
    for beta in (0.0, 0.25, 0.5, 0.75, 1.0):
        if dz > 1e-6:  # apex late enough that the foot rises while it moves (see swing_motion)
            f_apex, f_move, f_arrive = 0.55 - 0.15 * beta, ls + 0.05 + 0.25 * beta, ls
        elif dz < -1e-6:
            f_apex, f_move, f_arrive = 0.6 + 0.15 * beta, ls, ls + 0.05 + 0.25 * beta
        else:
            f_apex, f_move, f_arrive = 0.5, ls + 0.2 * beta, ls + 0.2 * beta
        out.append((f_apex, 1.0 - f_apex, f_move, f_arrive))
    hold = [(b, a, d, c) for a, b, c, d in _HOLD_SHAPES] if dz < -1e-6 else list(_HOLD_SHAPES)
    return out + hold


def _peak_acceleration(duration: float, distance: float, rise: float, fall: float, *shares: float) -> float:
    """Largest peak acceleration [m/s^2] of a swing shape's three rest-to-rest quintics: the horizontal
    ``distance`` [m] in its window, the ``rise`` [m] to the apex and the ``fall`` [m] from it, over a swing
    of ``duration`` [s]; ``shares``: (f_apex, f_lower, f_move, f_arrive) as :func:`_shapes` gives them."""
    f_apex, f_lower, f_move, f_arrive = shares
    pieces = ((distance, 1.0 - f_move - f_arrive), (rise, f_apex), (fall, f_lower))
    return max(_QUINTIC_PEAK * abs(d) / (f * duration) ** 2 for d, f in pieces)


def plan_swing(
    step: Step, robot: RobotDescription, terrain: Terrain, config: FootTrajectoryConfig
) -> SwingPlan:
    """The swing of one step: heel-off and heel-strike pitches, timing and a shape that clears the terrain.

    The apex is ``step.clearance`` above the highest terrain under the corridor the flat sole, grown by
    ``config.edge_margin``, sweeps from lift-off to touch-down (every box inside it counts, between or
    beside the footholds). The shapes of :func:`_shapes` are tried in order (the nominal window, then later
    starts stepping up, earlier ends stepping down, then holding the apex) until the sole grid passes the
    check of :func:`_clearance` (no penetration; while moving, ``config.edge_margin`` from the terrain and
    above every box that rises over both footholds); if none does, the apex is raised by
    ``config.apex_raise`` up to ``config.max_swing_height`` above the stance foot and the shapes tried again.

    Raises:
        InfeasibleStep: the apex would have to exceed ``config.max_swing_height`` above the stance foot, or
            no shape clears the terrain even there; the reason names the box in the way, the values give
            the apex it needs (``apex_needed``), the highest allowed (``max_apex``, both world z [m]) and the
            box's height (``box_height``).
    """
    swing, stance = step.start[step.swing_side], step.start[step.stance_side]
    u_stance = _heading(stance.yaw)[:2]
    trailing = float((stance.position[:2] - swing.position[:2]) @ u_stance)
    ahead = float((step.target.position[:2] - stance.position[:2]) @ u_stance)
    t_ho = max(step.t_start, step.t_liftoff - config.heel_off_duration)
    drop = float(swing.position[2] - stance.position[2])
    t_up = None
    if drop > 0.5 * config.toe_strike_drop and config.early_heel_off > 0.0 and robot.has_toe:
        # The trailing foot of a step down: its heel rises in the step before, ahead of the landing (on its
        # toe segment: a foot without a toe cannot stand on its front edge alone, and keeps its heel down).
        deep = drop_share(drop, *config.deep_drop)
        deep_early = config.deep_early_heel_off_share * step.duration
        t_ho = step.t_start - config.early_heel_off - deep * (deep_early - config.early_heel_off)
        if deep > 0.0:
            share = 1.0 - deep * (1.0 - config.deep_heel_up_share)
            t_up = t_ho + share * (step.t_liftoff - t_ho)
    t_flat = min(step.t_end, step.t_touchdown + config.roll_duration)
    phi_lo = config.heel_off_pitch * np.clip(trailing / config.heel_off_length, 0.0, 1.0)
    t_pitched = step.t_liftoff if t_up is None else t_up
    phi_lo = float(min(phi_lo, config.max_pitch_rate * (t_pitched - t_ho) / 1.875))
    phi_hs = config.heel_strike_pitch * np.clip(ahead / config.heel_strike_length, 0.0, 1.0)
    phi_hs = float(min(phi_hs, config.max_pitch_rate * (t_flat - step.t_touchdown) / 1.875))
    a, h = robot.toe_axis_x, robot.heel_length
    u0, u1, ez = _heading(swing.yaw), _heading(step.target.yaw), np.array([0.0, 0.0, 1.0])
    toe_axis = np.asarray(swing.position, float) + a * u0
    heel_edge = np.asarray(step.target.position, float) - h * u1
    # A toe axis or heel edge over a tread's nosing has nothing to turn about: no heel-off / heel strike.
    if not _edge_supported(toe_axis, swing.yaw, robot, terrain):
        phi_lo = 0.0
    if not _edge_supported(heel_edge, step.target.yaw, robot, terrain):
        phi_hs = 0.0
    # Stepping down, land toe first: the toe segment flat on the tread, heel up (needs the target's toe axis
    # supported).
    dz = float(step.target.position[2] - swing.position[2])
    strike_axis = np.asarray(step.target.position, float) + a * u1
    phi_ts = config.toe_strike_pitch * float(np.clip(2.0 * (-dz) / config.toe_strike_drop - 1.0, 0.0, 1.0))
    # The toe-first roll runs on past the step's end, halfway to the next lift-off (the next step's heel-off
    # starts at t_end: both heels up at the step boundary, no instant with both feet flat).
    t_flat_toe = step.t_end + config.toe_roll_overlap * (step.t_end - step.t_touchdown)
    phi_ts = float(min(phi_ts, config.max_pitch_rate * (t_flat_toe - step.t_touchdown) / 1.875))
    if phi_ts > 0.0 and robot.has_toe and _edge_supported(strike_axis, step.target.yaw, robot, terrain):
        # (Without a toe there is no segment to land on: such a foot strikes with the heel.)
        phi_hs, t_flat = 0.0, t_flat_toe
    else:
        phi_ts = 0.0
    p_lo = toe_axis - a * np.cos(phi_lo) * u0 + a * np.sin(phi_lo) * ez
    p_td = heel_edge + h * np.cos(phi_hs) * u1 + h * np.sin(phi_hs) * ez
    if phi_ts > 0.0:
        p_td = strike_axis - a * np.cos(phi_ts) * u1 + a * np.sin(phi_ts) * ez

    # Highest terrain under the corridor the (flat) sole sweeps along its straight path, within the margin.
    s = np.linspace(0.0, 1.0, 41)
    path_xy = p_lo[:2] + s[:, None] * (p_td[:2] - p_lo[:2])
    path_yaw = swing.yaw + s * (step.target.yaw - swing.yaw)
    grid = sole_points(robot, inflate=config.edge_margin)
    flat = sole_points_world(np.c_[path_xy, np.zeros_like(s)], path_yaw, 0 * s, 0 * s, robot, grid)
    under = terrain.height_at(flat[..., 0], flat[..., 1])
    z_high = max(float(swing.position[2]), float(step.target.position[2]), float(under.max()))
    apex = max(z_high + step.clearance, p_lo[2], p_td[2])
    max_apex = float(stance.position[2]) + config.max_swing_height

    def refuse(box, needed: float, t: float, why: str) -> InfeasibleStep:
        name, height = (box.name, box.height) if box is not None else ("(floor)", 0.0)
        return InfeasibleStep(
            step.index,
            t,
            f"the {step.swing_side} swing foot cannot clear terrain box '{name}' {why}",
            apex_needed=needed,
            max_apex=max_apex,
            box_height=height,
        )

    if apex > max_apex + 1e-9:
        k = np.unravel_index(int(np.argmax(under)), under.shape)
        box = _box_at(terrain, flat[k], 0.0)
        raise refuse(
            box,
            apex,
            step.t_liftoff,
            f"in its path by the step's clearance {step.clearance:.3g} m within {config.max_swing_height} m "
            "above the stance foot",
        )

    duration = step.t_touchdown - step.t_liftoff
    distance = float(np.linalg.norm(p_td[:2] - p_lo[:2]))
    best: tuple[SwingPlan, _Check] | None = None
    lowest = apex
    # First the shapes within max_swing_acceleration at every apex, then the others (each pass in the order
    # of _shapes): the gentle ones already failed at every apex, so the second pass leaves them out.
    for gentle in (True, False):
        apex = lowest
        while True:
            for f_apex, f_lower, f_move, f_arrive in _shapes(dz, config.lift_share):
                shares = (f_apex, f_lower, f_move, f_arrive)
                peak = _peak_acceleration(duration, distance, apex - p_lo[2], apex - p_td[2], *shares)
                if (peak <= config.max_swing_acceleration) != gentle:
                    continue
                plan = SwingPlan(
                    step=step.index,
                    side=step.swing_side,
                    t_heel_off=t_ho,
                    t_heel_up=t_up,
                    t_liftoff=step.t_liftoff,
                    t_touchdown=step.t_touchdown,
                    t_flat=t_flat,
                    heel_off_pitch=phi_lo,
                    heel_strike_pitch=phi_hs,
                    toe_axis=toe_axis,
                    heel_edge=heel_edge,
                    liftoff_position=p_lo,
                    touchdown_position=p_td,
                    yaw_start=float(swing.yaw),
                    yaw_target=float(step.target.yaw),
                    apex_height=float(apex),
                    t_apex=step.t_liftoff + f_apex * duration,
                    t_lower=step.t_touchdown - f_lower * duration,
                    t_move=step.t_liftoff + f_move * duration,
                    t_arrive=step.t_touchdown - f_arrive * duration,
                    min_clearance=0.0,
                    toe_strike_pitch=phi_ts,
                    toe_strike_axis=strike_axis if phi_ts > 0.0 else None,
                )
                check = _clearance(plan, step, robot, terrain, config)
                if check.worst >= -_TOLERANCE:
                    return replace(plan, min_clearance=check.clearance)
                if best is None or check.worst > best[1].worst:
                    best = (plan, check)
            if apex >= max_apex - 1e-9:
                break
            apex = min(apex + config.apex_raise, max_apex)
    assert best is not None  # every shape of _shapes is tried in one of the two passes
    plan, check = best
    box = _box_at(terrain, check.point, config.edge_margin)
    raise refuse(
        box,
        plan.apex_height - check.worst,
        check.t,
        f"by the {config.edge_margin} m margin with any swing shape up to {config.max_swing_height} m above "
        f"the stance foot (short by {-check.worst:.3f} m at x={check.point[0]:.3f}, "
        f"y={check.point[1]:.3f} m)",
    )

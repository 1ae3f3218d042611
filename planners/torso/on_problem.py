"""One cycle's problem of the "on" method: control points, initial solution (eqs. 4-6) and cost (eq. 7)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import PlanningError
from ..pattern import Step
from ..robot import SIDES
from .base import TorsoHeightContext
from .cost2d import TorsoCost, height_floor
from .inputs2d import SagittalInputs, horizon_samples
from .model2d import Model2D, Model2DCache
from .spline import LinearMap, TorsoSpline

if TYPE_CHECKING:
    from .on import OnConfig


@dataclass(frozen=True)
class OnProblem:
    """One cycle's optimization problem: the sampled 2-D model, the spline and the cost, before solving."""

    model: Model2D
    inputs: SagittalInputs
    """The 2-D model's inputs at the integration samples ``inputs.t``."""
    z_min: np.ndarray
    """Lowest torso height the 2-D model allows at the samples [m]."""
    z_max: np.ndarray
    """Highest torso height (eq. 3) at the samples [m]."""
    z_floor: np.ndarray
    """The height floor of ``w_floor`` at the samples [m]."""
    t1: tuple[float, ...]
    """The control point t1 of each step [s]."""
    spline: TorsoSpline
    z_map: LinearMap
    """z_b at the samples as ``B @ params + b0``."""
    cost: TorsoCost
    p_init: np.ndarray
    """Parameters of the initial solution z_b,init (eqs. 4-6)."""


def control_times(step: Step, t: np.ndarray, z_max: np.ndarray, cfg: OnConfig) -> tuple[float, float]:
    """t1 and t2 of one step [s]: t1 where z_max has its minimum near lift-off (up, level) or
    touch-down (down), t2 in the middle of single support (paper, "Timing of set points")."""
    gap = cfg.min_knot_spacing
    t2 = float(np.clip(step.mid_single_support, step.t_start + 2 * gap, step.t_end - 2 * gap))
    if step.height_change < -cfg.level_tolerance:
        lo, hi, nominal = t2 + gap, step.t_end - gap, step.t_touchdown
    else:
        lo, hi, nominal = step.t_start + gap, t2 - gap, step.t_liftoff
    window = (t >= lo) & (t <= hi)
    t1 = float(np.clip(nominal, lo, hi))
    if window.any() and np.ptp(z_max[window]) > 1e-3:
        t1 = float(t[window][np.argmin(z_max[window])])
    return t1, t2


def _same_as_previous(step: Step, tolerance: float) -> bool:
    """Eq. (6)'s test: step length and height equal the previous step's (read off the start footholds)."""
    stance = step.start[step.stance_side]
    heading = np.array([np.cos(stance.yaw), np.sin(stance.yaw)])
    swing_start, target, p = step.start[step.swing_side].position, step.target.position, stance.position
    length, previous_length = heading @ (target - p)[:2], heading @ (p - swing_start)[:2]
    height, previous_height = target[2] - p[2], p[2] - swing_start[2]
    return abs(length - previous_length) < tolerance and abs(height - previous_height) < tolerance


def initial_solution(
    spline: TorsoSpline,
    steps: tuple[Step, ...],
    t1: tuple[float, ...],
    t: np.ndarray,
    z_max: np.ndarray,
    cfg: OnConfig,
) -> np.ndarray:
    """Parameters of z_b,init: eqs. (4)-(6) per step, with the initial state fixed."""
    rows, rhs = [], []

    def condition(time_a: float, nu: int, time_b: float | None = None, value: float = 0.0) -> None:
        a = spline.linear_map(np.array([time_a]), nu)
        row, offset = a.matrix[0], a.offset[0]
        if time_b is not None:
            b = spline.linear_map(np.array([time_b]), nu)
            row, offset = row - b.matrix[0], offset - b.offset[0]
        rows.append(row)
        rhs.append(value - offset)

    for step, time1 in zip(steps, t1, strict=True):
        i0, i3 = np.searchsorted(t, [step.t_start, step.t_end])
        dz_max = float(z_max[i3] - z_max[i0])
        down = step.height_change < -cfg.level_tolerance
        p_tune = cfg.p_tune_down if down else cfg.p_tune_up
        condition(time1, 1, value=dz_max / step.duration * p_tune)  # eq. (4)
        condition(step.t_end, 0, step.t_start, value=dz_max)  # eq. (5)
        if _same_as_previous(step, cfg.same_step_tolerance):  # eq. (6)
            condition(step.t_end, 1, step.t_start)
        else:
            condition(step.t_end, 1)
    return spline.solve_conditions(np.array(rows), np.array(rhs))


def top_knee_reserve(steps: tuple[Step, ...], t: np.ndarray, cfg: OnConfig) -> np.ndarray:
    """Knee flexion [rad] below which H_zm acts, per leg and sample, shape (2, n) (legs in ``SIDES`` order).

    ``cfg.top_knee`` everywhere, ``cfg.top_knee_single_support`` for the stance leg while the other foot
    is in the air (from its lift-off to its touch-down): see :class:`~planners.torso.on.OnConfig`.
    """
    knee = np.full((len(SIDES), t.size), cfg.top_knee, dtype=float)
    for step in steps:
        alone = (t >= step.t_liftoff) & (t <= step.t_touchdown)
        knee[SIDES.index(step.stance_side), alone] = cfg.top_knee_single_support
    return knee


def build_problem(context: TorsoHeightContext, cfg: OnConfig, models: Model2DCache) -> OnProblem:
    """Sample the 2-D model, place the control points, build the spline, the cost and z_b,init.

    Args:
        context: the cycle's horizon.
        cfg: the method's settings.
        models: the strategy's 2-D model per robot.

    Raises:
        InfeasibleStep: a foot beyond the stretched leg's reach.
        PlanningError: the initial state is not at the first step's start, or the control points
            do not determine an initial solution.
    """
    steps = context.steps
    if abs(context.initial.t - context.t_start) > 1e-6:
        raise PlanningError(f"on: initial state at t={context.initial.t} s, horizon starts {context.t_start}")
    model = models(context.robot)
    t = horizon_samples(steps, cfg.dt)
    inputs = model.sample_context(context, t)
    model.check_reach(inputs, steps)
    z_min, z_max = model.z_bounds(inputs)
    times = [control_times(s, t, z_max, cfg) for s in steps]
    knots = [steps[0].t_start]
    for step, (t1, t2) in zip(steps, times, strict=True):
        knots += [*sorted([t1, t2]), step.t_end]
    initial = [float(context.initial.position[2]), float(context.initial.velocity[2])]
    spline = TorsoSpline(knots, [*initial, float(context.initial.acceleration[2])])
    z_map = spline.linear_map(t)
    t1 = tuple(t1 for t1, _ in times)
    p_init = initial_solution(spline, steps, t1, t, z_max, cfg)
    use_acceleration = cfg.w_acceleration > 0.0 or cfg.w_acceleration_limit > 0.0
    acceleration = spline.linear_map(t, 2) if use_acceleration else None
    z_floor = height_floor(model, inputs, steps, context.nominal_height, cfg.floor_knee)
    z_top = model.z_at_knee(inputs, top_knee_reserve(steps, t, cfg))  # z_max for zero reserves
    cost = TorsoCost(model, inputs, z_map, z_top, cfg, z_floor, acceleration)
    return OnProblem(model, inputs, z_min, z_max, z_floor, t1, spline, z_map, cost, p_init)

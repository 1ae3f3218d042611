"""The paper's torso-height method "on": a C2 cubic spline optimized on the 2-D model (eqs. 4-7, SLSQP).

One module, in the order a reader follows a cycle: the settings (``OnConfig``), the cost of eq. (7) on the
2-D model with its analytic gradient (``TorsoCost``), one cycle's problem (control points, the initial
solution of eqs. 4-6: ``build_problem``), and the SLSQP solve (``OnStrategy``).

Documented deviations from eq. (7), each on by default:

* Height floor (``w_floor``). Eq. (7) alone makes z_b sink from cycle to cycle (flat walk: about 9 cm below
  the standing height, knees near 80 deg). The cause is the cost itself: the 2-D joint velocities fall
  monotonically as the torso lowers (knee rate ~ 1/sin(q1) for a given hip-ankle distance change), until
  H_jl stops it; SLSQP reaches the same low optimum from initial solutions 5 cm apart (eqs. 4-6 are not
  the cause) and a terminal condition at the horizon's end alone still lets the executed step dip 10 cm.
  The term penalizes the squared distance of z_b *below* z_floor = min(nominal height above the
  footholds, the height at which the straighter leg keeps ``floor_knee`` of flexion): "z_max minus a
  margin" where the paper's trajectories run, the margin a knee reserve, never above z_b,est (which the
  paper's x_b,est assumes). Above the floor eq. (7) decides alone (the cosine of fast walking remains).
  40 deg (stand: 30 deg) leaves the 1 kHz stabilizer room to extend the legs: with 30 deg the closed-loop
  fast walk lost CoM tracking after several 0.5 m steps.
* Knee reserve under z_max (``top_knee``): H_zm acts 10 deg of knee flexion below the stretched leg. At
  z_max the clamped 2-D leg has no joint velocity, so the optimizer parked the front leg there at the
  touch-down of a podium step down; in closed loop the knee hit its limit and the robot fell.
* Larger knee reserve for the stance leg in single support (``top_knee_single_support``, 20 deg): 10 deg of
  knee flexion is only 3.3 mm of leg length, less than the 4-6 mm by which the 3-D IK's torso point sits
  above z_b while the swing leg is bent far (it tracks the three-mass CoM); going up 15 cm stairs the
  stance knee reached its stretched hardware limit where the 2-D knee still had 7 deg (docs/DESIGN_NOTES.md,
  "Stairs (issue 11)"). The landing leg of a step down keeps 10 deg, so that it can come near stretched.
* Landing weight (``w_z_max_landing``, 1e9 from w_zm's 1e7, over the last ``landing_window`` = 0.15 s before
  the touch-down of a step whose target lies more than ``landing_drop`` = 18 cm below the stance foot,
  linearly with that drop up to
  ``landing_drop_full`` = 20 cm). Stepping down 20 cm the 2-D window between the trailing ankle's
  *software* limit (H_jl) and z_top is closed in the last 0.1 s before touch-down, and with equal weights
  SLSQP (converged: ftol reached, the same point with 1e-12 tolerances) settled 13 mm above z_top, the
  landing leg stretched in 2-D: in closed loop it landed 40 ms early at its knee floor and struck again at
  ~3100 N. Paired with the trailing heel's earlier deep-drop heel-off (planners/swing.py), which keeps that
  ankle where it was (docs/DESIGN_NOTES.md, "Stairs: the trailing ankle on a 20 cm step down").
* Soft |z_b_ddot| bound (``max_acceleration``, 2 m/s^2): the feet stay loaded only while z_b_ddot > -g, and
  the position-servoed robot lags a fast rise: stepping up 20 cm with 4 m/s^2 the stance knee trailed its
  target by 5-6 deg (the CoM 2.7 cm low), then caught up while the plan decelerated at -3.4 m/s^2 and the
  robot left the ground for 70 ms (docs/DESIGN_NOTES.md, "Stairs: the knee trap, the hop, the CoP region on
  the toe").
* Weights: the paper gives none. With w_jl = 1e5 the back ankle went 0.5-1 deg past its software limit
  stepping down (a quadratic penalty that cheap loses to the front knee's velocities near z_max); 1e6
  (w_zm 1e7) keeps the shipped stairs within 0.2 deg where a range of 7-14 mm is left between them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import nlopt
import numpy as np

from ..errors import ConfigError, PlanningError
from ..pattern import Step, TorsoHeightPlan, TorsoSolveReport
from ..robot import SIDES
from ..steps import drop_share
from ..validate import check_fields, check_signs
from .base import TorsoHeightContext, config_from_options, register_strategy
from .inputs2d import SagittalInputs, horizon_samples
from .model2d import Model2D, Model2DCache
from .spline import LinearMap, TorsoSpline

_STATUS = {
    nlopt.SUCCESS: "success",
    nlopt.STOPVAL_REACHED: "stopval_reached",
    nlopt.FTOL_REACHED: "ftol_reached",
    nlopt.XTOL_REACHED: "xtol_reached",
    nlopt.MAXEVAL_REACHED: "maxeval_reached",
    nlopt.MAXTIME_REACHED: "maxtime_reached",
    nlopt.FAILURE: "failure",
    nlopt.ROUNDOFF_LIMITED: "roundoff_limited",
}


@dataclass(frozen=True)
class OnConfig:
    """Settings of the "on" method (paper sections "Initial solution" and "Optimization")."""

    dt: float = 0.012
    """Integration step dt_exp of the 2-D model [s] (paper: 8 x 1.5 ms)."""
    p_tune_up: float = 1.0
    """p_tune of eq. (4) for steps going up or on level ground [-]."""
    p_tune_down: float = 1.0
    """p_tune of eq. (4) for steps going down [-]."""
    w_velocity: float = 1.0
    """w of eq. (7): weight of q_dot^T q_dot of the 2-D joints, both legs [cost per rad^2/s^2 per s]."""
    w_joint_limit: float = 1e6
    """w_jl of eq. (7): weight of the squared excess over the software limits [cost per rad^2 per s]."""
    knee_limit_factor: float = 0.1
    """Factor on w_jl for the knees: the 2-D knee is conservative (paper, "Validation") [-]."""
    w_z_max: float = 1e7
    """w_zm of eq. (7): weight of the squared excess of z_b over z_max (see ``top_knee``) [cost per m^2
    per s]."""
    top_knee: float = float(np.deg2rad(10.0))
    """H_zm acts above the height at which the straighter leg keeps this knee flexion [rad] (module
    docstring); 0: above the paper's z_max (eq. 3)."""
    top_knee_single_support: float = float(np.deg2rad(20.0))
    """``top_knee`` of the stance leg while the other foot is in the air [rad] (module docstring)."""
    w_z_max_landing: float = 1e9
    """w_zm [cost per m^2 per s] over the last ``landing_window`` before the touch-down of a deep step down
    (module docstring), reached at a drop of ``landing_drop_full``; ``w_z_max`` at ``landing_drop`` and
    less."""
    landing_window: float = 0.15
    """Time before a deep step down's touch-down over which ``w_z_max_landing`` acts [s]."""
    landing_drop: float = 0.18
    """Drop [m] from which the landing weight rises from ``w_z_max`` (linearly with the drop)."""
    landing_drop_full: float = 0.20
    """Drop [m] at which the landing weight is ``w_z_max_landing`` (the loader's largest step)."""
    w_floor: float = 1e4
    """Not in the paper (0 = eq. 7 as published): weight of the squared distance of z_b below the height
    floor (module docstring) [cost per m^2 per s]."""
    floor_knee: float = float(np.deg2rad(40.0))
    """Knee flexion the floor leaves the straighter leg [rad] (module docstring; ``stand``: 30 deg)."""
    max_acceleration: float = 2.0
    """|z_b_ddot| beyond which the soft acceleration bound acts [m/s^2]. Not in the paper: a physical guard
    (the feet stay loaded only while z_b_ddot > -g, less the servos' lag: module docstring); without it the
    spline's free end can bend below -g."""
    w_acceleration_limit: float = 1e4
    """Weight of the squared excess of |z_b_ddot| over ``max_acceleration`` [cost per (m/s^2)^2 per s]."""
    w_acceleration: float = 0.0
    """Not in the paper (0 = eq. 7 as published): weight of z_b_ddot^2 [cost per (m/s^2)^2 per s]. Eq. (7)
    alone trades large vertical accelerations (up to ~0.5 g) for lower joint velocities."""
    max_evaluations: int = 2000
    """Budget of the optimization: most cost evaluations (SLSQP iterations and line-search steps) per
    cycle; the best point found is kept (status ``maxeval_reached``). About the paper's T_opt = 400 ms at
    0.2 ms per evaluation on the development machine, unloaded; the shipped scenarios need at most ~120."""
    max_time: float = 0.4
    """Wall-clock cap of the optimization in real-time mode only (``TorsoHeightContext.real_time``) [s]
    (paper: T_opt = 400 ms); the best point found is kept (status ``maxtime_reached``)."""
    ftol_rel: float = 1e-6
    """Relative cost change at which SLSQP stops [-]."""
    xtol_abs: float = 1e-5
    """Parameter change at which SLSQP stops [m]."""
    level_tolerance: float = 0.02
    """|Height change| of a step below which it counts as level (t1 near lift-off) [m]."""
    same_step_tolerance: float = 0.01
    """Step length and height differences below which eq. (6) takes a step as a repetition [m]."""
    min_knot_spacing: float = 0.1
    """Least time between two control points [s]: t1 (lift-off comes 0.08 s after a step's start at
    0.8 s and 20 % double support) stays this far from the step's ends, so that eq. (4) does not demand
    a slope right after the fixed initial state."""
    bound_margin: float = 0.2
    """Box bounds of the parameters: this far below min z_min and above max z_max [m]."""

    def __post_init__(self) -> None:
        # Types and finiteness of every field; the sample step and the budgets bound a cycle's memory, time.
        label = "torso method 'on' (OnConfig)"
        check_fields(
            self, {"dt": (1e-3, 0.1), "max_evaluations": (1, 100_000), "max_time": (1e-6, 60.0)}, label
        )
        positive = ("dt", "max_time", "ftol_rel", "xtol_abs", "min_knot_spacing", "bound_margin")
        weights = (
            "w_velocity",
            "w_joint_limit",
            "knee_limit_factor",
            "w_z_max",
            "w_floor",
            "floor_knee",
            "top_knee",
            "top_knee_single_support",
            "w_acceleration",
            "w_z_max_landing",
            "landing_window",
        )
        check_signs(self, label, positive, (*weights, "level_tolerance"))
        if not 0.0 < self.landing_drop < self.landing_drop_full:
            raise ConfigError(
                "OnConfig",
                "landing_drop",
                f"{self.landing_drop} m with landing_drop_full = {self.landing_drop_full} m",
                "0 < landing_drop < landing_drop_full",
            )


# ---- The cost of eq. (7) on the 2-D model, with its analytic gradient through the spline's linear map.


def nominal_reference(steps: tuple[Step, ...], t: np.ndarray, nominal_height: float) -> np.ndarray:
    """The nominal height above the mean foothold height at ``t`` [m] (the floor of ``w_floor``).

    The swing foot counts with its start foothold until lift-off and its target from touch-down on,
    blended (smoothstep) in between; its lift above the ground does not raise the reference.
    """
    t = np.asarray(t, dtype=float)
    feet = 0.5 * (steps[0].start["left"].position[2] + steps[0].start["right"].position[2]) * np.ones(t.shape)
    for step in steps:
        stance = step.start[step.stance_side].position[2]
        swing = step.start[step.swing_side].position[2]
        s = np.clip((t - step.t_liftoff) / max(step.t_touchdown - step.t_liftoff, 1e-9), 0.0, 1.0)
        blend = swing + s * s * (3.0 - 2.0 * s) * (step.target.position[2] - swing)
        feet = np.where(t >= step.t_start, 0.5 * (stance + blend), feet)
    return feet + nominal_height


def height_floor(
    model: Model2D,
    inputs: SagittalInputs,
    steps: tuple[Step, ...],
    nominal_height: float,
    knee: float,
) -> np.ndarray:
    """z_floor(t) [m] at ``inputs.t``: the nominal height above the footholds, but never higher than the
    height at which the straighter leg keeps ``knee`` [rad] of flexion (:meth:`Model2D.z_at_knee`).

    The one-sided term ``w_floor`` of :class:`TorsoCost` penalizes z_b below it (see planners/torso/on.py).
    """
    nominal = nominal_reference(steps, inputs.t, nominal_height)
    return np.minimum(nominal, model.z_at_knee(inputs, knee))


def _sum(a: np.ndarray, axis: int | tuple[int, ...] | None = None) -> np.ndarray:
    """np.sum without its Python dispatch (the same pairwise reduction; about 6 calls per evaluation)."""
    return np.add.reduce(a, axis=axis)


class TorsoCost:
    """Eq. (7) on the 2-D model, f(params) and its analytic gradient through the spline's linear map.

    f = sum of w |dq|^2 / dt over sample intervals (the integral of w q_dot^T q_dot, both legs' hip, knee,
    ankle) + the trapezoidal integral of w_jl H_jl (squared excess over the software limits, the knees
    weighted by ``knee_limit_factor``) + w_zm H_zm (squared excess of z_b over z_max). Beyond the paper
    (see planners/torso/on.py): the one-sided height floor ``w_floor`` (squared distance of z_b below
    ``z_floor``), the soft bound on |z_b_ddot| and, when its weight is set, ``w_acceleration``.
    """

    def __init__(
        self,
        model: Model2D,
        inputs: SagittalInputs,
        z_map: LinearMap,
        z_max: np.ndarray,
        cfg: OnConfig,
        z_floor: np.ndarray | None = None,
        acceleration_map: LinearMap | None = None,
        z_max_weight: np.ndarray | None = None,
    ):
        self.model, self.inputs, self.z_map, self.z_max, self.cfg = model, inputs, z_map, z_max, cfg
        self.z_floor = np.full_like(z_max, -np.inf) if z_floor is None else np.asarray(z_floor, dtype=float)
        self.acceleration_map = acceleration_map
        if (cfg.w_acceleration > 0.0 or cfg.w_acceleration_limit > 0.0) and acceleration_map is None:
            raise PlanningError("on: the acceleration terms need the spline's acceleration map")
        dt = np.diff(inputs.t)
        self.inv_dt = 1.0 / dt
        self.weights = np.zeros(inputs.t.size)  # trapezoidal rule
        self.weights[:-1] += 0.5 * dt
        self.weights[1:] += 0.5 * dt
        factor = np.ones((3, 1, 1))
        factor[1] = cfg.knee_limit_factor
        self.limit_weight = cfg.w_joint_limit * factor * self.weights
        # Constant factors of the gradient, multiplied out once (the same products, in the same order).
        self._rate_gain = 2.0 * cfg.w_velocity
        self._limit_gain = 2.0 * self.limit_weight
        self.z_max_weight = None if z_max_weight is None else np.asarray(z_max_weight, dtype=float)
        """w_zm per sample [cost per m^2 per s] where it differs from ``cfg.w_z_max`` anywhere (before a
        deep landing); ``None``: ``cfg.w_z_max`` everywhere (the same arithmetic as before it existed)."""
        if self.z_max_weight is None:
            self._z_max_weights = cfg.w_z_max * self.weights
            self._z_max_gain = 2.0 * cfg.w_z_max * self.weights
        else:
            self._z_max_weights = self.z_max_weight * self.weights
            self._z_max_gain = 2.0 * self._z_max_weights
        self._floor_gain = 2.0 * cfg.w_floor * self.weights
        self._upper, self._lower = model.software_upper, model.software_lower
        self._matrix_t = z_map.matrix.T
        self._acceleration_t = None if acceleration_map is None else acceleration_map.matrix.T
        # The same arithmetic with array operands in place of Python floats (the same bits, about 0.5 us
        # less per NumPy call; a cycle makes ~40 evaluations of ~80 calls each).
        self._solver = model.solver(inputs)
        shape = (3, *inputs.h_x.shape)  # joint, leg, sample
        self._rate_gains = np.full((*shape[:2], shape[2] - 1), self._rate_gain)
        self._upper_full = np.broadcast_to(self._upper, shape).copy()
        self._lower_full = np.broadcast_to(self._lower, shape).copy()
        self._two_weights = 2.0 * self.weights
        constants = np.empty((4, inputs.t.size))
        constants[:] = np.array([0.0, cfg.max_acceleration, -cfg.max_acceleration, cfg.w_acceleration_limit])[
            :, None
        ]
        (
            self._zeros,
            self._acceleration_bound,
            self._minus_acceleration_bound,
            self._acceleration_limit_weight,
        ) = constants
        self.evaluations = 0
        """Calls so far (a call at the previous call's parameters included)."""
        self._last: tuple[bytes, float, np.ndarray] | None = None
        self.best: tuple[float, np.ndarray, np.ndarray] | None = None
        """(cost, parameters, joint angles (3, 2, n)) of the lowest cost evaluated so far (the first of
        equal ones): the diagnostics' joint angles at the optimizer's best point without solving again."""

    def __call__(self, params: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost and its gradient with respect to the spline parameters.

        A call at exactly the previous call's parameters returns that result again: NLopt's SLSQP asks for
        the same point twice in a row in about a quarter of its calls (and the first is the initial
        solution, whose cost ``OnStrategy`` has just taken)."""
        self.evaluations += 1
        key = np.asarray(params, dtype=float).tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1], self._last[2].copy()
        cost, gradient = self._evaluate(params)
        self._last = (key, cost, gradient.copy())
        return cost, gradient

    def _evaluate(self, params: np.ndarray) -> tuple[float, np.ndarray]:
        """Eq. (7) and its gradient. A term whose excess is zero at every sample adds exactly 0.0 to the
        cost and the gradient, so it is left out then (np.count_nonzero of the excess decides: NaN counts)."""
        cfg, weights = self.cfg, self.weights
        z = self.z_map(params)
        q, dq_dz = self._solver.angles_and_slopes(z)
        rate = (q[..., 1:] - q[..., :-1]) * self.inv_dt  # joint velocities between samples
        cost = cfg.w_velocity * _sum(rate * rate / self.inv_dt)
        g_rate = self._rate_gains * rate
        g_q = np.empty_like(q)  # d cost / d q: the velocity term's two neighbours, then the limit term
        g_q[..., -1] = 0.0
        np.negative(g_rate, out=g_q[..., :-1])
        g_q[..., 1:] += g_rate
        # max(q - upper, 0) - max(lower - q, 0), the same bits: q - upper, q - lower (= -(lower - q)) or 0
        over = np.maximum(q, self._lower_full)
        np.minimum(over, self._upper_full, out=over)
        np.subtract(q, over, out=over)
        if np.count_nonzero(over):
            cost += _sum(self.limit_weight * over * over)
            g_q += self._limit_gain * over
        above = np.maximum(z - self.z_max, self._zeros)
        g_z = _sum(g_q * dq_dz, axis=(0, 1))
        if np.count_nonzero(above):
            if self.z_max_weight is None:
                cost += cfg.w_z_max * _sum(weights * above * above)
            else:
                cost += _sum(self._z_max_weights * above * above)
            g_z += self._z_max_gain * above
        if cfg.w_floor > 0.0:
            below = np.maximum(self.z_floor - z, self._zeros)
            if np.count_nonzero(below):
                cost += cfg.w_floor * _sum(weights * below * below)
                g_z -= self._floor_gain * below
        gradient = self._matrix_t @ g_z
        if self.acceleration_map is not None:
            acc = self.acceleration_map(params)
            # max(acc - a_max, 0) + min(acc + a_max, 0), the same bits: acc - a_max, acc + a_max or 0
            excess = np.maximum(acc, self._minus_acceleration_bound)
            np.minimum(excess, self._acceleration_bound, out=excess)
            np.subtract(acc, excess, out=excess)
            if cfg.w_acceleration > 0.0:
                cost += cfg.w_acceleration * _sum(weights * acc * acc)
                g_acc = 2.0 * weights * (cfg.w_acceleration * acc + cfg.w_acceleration_limit * excess)
                cost += cfg.w_acceleration_limit * _sum(weights * excess * excess)
                gradient += self._acceleration_t @ g_acc
            elif np.count_nonzero(excess):  # the default: the same numbers without the zero-weight term
                g_acc = self._two_weights * (self._acceleration_limit_weight * excess)
                cost += cfg.w_acceleration_limit * _sum(weights * excess * excess)
                gradient += self._acceleration_t @ g_acc
        cost = float(cost)
        if self.best is None or cost < self.best[0]:
            self.best = (cost, np.array(params, dtype=float), q)
        return cost, gradient


# ---- One cycle's problem: control points, initial solution (eqs. 4-6), cost.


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
    z_min_software: np.ndarray
    """``z_min`` with the software limits [m] (the diagnostics)."""
    t1: tuple[float, ...]
    """The control point t1 of each step [s]."""
    spline: TorsoSpline
    z_map: LinearMap
    """z_b at the samples as ``B @ params + b0``."""
    cost: TorsoCost
    p_init: np.ndarray
    """Parameters of the initial solution z_b,init (eqs. 4-6)."""
    knot_map: LinearMap
    """The paper's z_k (heights at knots 1 .. N-1) as ``B @ params + b0`` (``TorsoSpline.knot_heights``)."""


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
    return initial_solution_and_knot_map(spline, steps, t1, t, z_max, cfg)[0]


def initial_solution_and_knot_map(
    spline: TorsoSpline,
    steps: tuple[Step, ...],
    t1: tuple[float, ...],
    t: np.ndarray,
    z_max: np.ndarray,
    cfg: OnConfig,
) -> tuple[np.ndarray, LinearMap]:
    """:func:`initial_solution` and the map of the knot heights (:meth:`TorsoSpline.knot_heights`) from one
    evaluation of the basis and its slope at the knots and the conditions' times (the same rows as one
    evaluation per time: tests/test_torso_same_numbers.py)."""
    conditions = [x for s, t_1 in zip(steps, t1, strict=True) for x in (t_1, s.t_start, s.t_end)]
    times = sorted({*spline.knots.tolist(), *conditions})
    maps = spline.linear_maps_each(np.array(times), (0, 1))
    index = {x: k for k, x in enumerate(times)}
    rows, rhs = [], []

    def condition(time_a: float, nu: int, time_b: float | None = None, value: float = 0.0) -> None:
        a = index[time_a]
        row, offset = maps[nu].matrix[a], maps[nu].offset[a]
        if time_b is not None:
            b = index[time_b]
            row, offset = row - maps[nu].matrix[b], offset - maps[nu].offset[b]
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
    knots = [index[x] for x in spline.knots[1:].tolist()]
    knot_map = LinearMap(maps[0].matrix[knots], maps[0].offset[knots])
    return spline.solve_conditions(np.array(rows), np.array(rhs)), knot_map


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


def landing_weight(steps: tuple[Step, ...], t: np.ndarray, cfg: OnConfig) -> np.ndarray:
    """w_zm per sample [cost per m^2 per s], shape (n,): ``cfg.w_z_max``, raised over the last
    ``cfg.landing_window`` before the touch-down of each step whose target lies more than ``cfg.landing_drop``
    below the stance foot, linearly
    with the drop up to ``cfg.w_z_max_landing`` at ``cfg.landing_drop_full`` (module docstring)."""
    weight = np.full(t.size, cfg.w_z_max, dtype=float)
    for step in steps:
        # The landing leg's drop below the stance foot (one rise on stairs, where the swing foot drops two).
        drop = float(step.start[step.stance_side].position[2] - step.target.position[2])
        deep = drop_share(drop, cfg.landing_drop, cfg.landing_drop_full)
        if deep > 0.0:
            window = (t >= step.t_touchdown - cfg.landing_window) & (t <= step.t_touchdown)
            w = cfg.w_z_max + deep * (cfg.w_z_max_landing - cfg.w_z_max)
            weight[window] = np.maximum(weight[window], w)
    return weight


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
    z_min, z_max, z_min_software = model.z_bounds_and_software_z_min(inputs)
    times = [control_times(s, t, z_max, cfg) for s in steps]
    knots = [steps[0].t_start]
    for step, (t1, t2) in zip(steps, times, strict=True):
        knots += [*sorted([t1, t2]), step.t_end]
    initial = [float(context.initial.position[2]), float(context.initial.velocity[2])]
    spline = TorsoSpline(knots, [*initial, float(context.initial.acceleration[2])])
    use_acceleration = cfg.w_acceleration > 0.0 or cfg.w_acceleration_limit > 0.0
    z_map, *acceleration_maps = spline.linear_maps(t, (0, 2) if use_acceleration else (0,))
    acceleration = acceleration_maps[0] if use_acceleration else None
    t1s = tuple(t1 for t1, _ in times)
    p_init, knot_map = initial_solution_and_knot_map(spline, steps, t1s, t, z_max, cfg)
    z_floor = height_floor(model, inputs, steps, context.nominal_height, cfg.floor_knee)
    z_top = model.z_at_knee(inputs, top_knee_reserve(steps, t, cfg))  # z_max for zero reserves
    landing = landing_weight(steps, t, cfg)
    z_max_weight = None if np.all(landing == cfg.w_z_max) else landing  # None: no deep landing in the horizon
    cost = TorsoCost(model, inputs, z_map, z_top, cfg, z_floor, acceleration, z_max_weight)
    return OnProblem(
        model, inputs, z_min, z_max, z_floor, z_min_software, t1s, spline, z_map, cost, p_init, knot_map
    )


class OnStrategy:
    """Torso height by the paper's method: spline with four control points per step, optimized (eq. 7)."""

    name = "on"

    def __init__(self, config: OnConfig | None = None):
        self.config = config or OnConfig()
        self._model = Model2DCache()

    def setup(self, context: TorsoHeightContext) -> OnProblem:
        """Sample the 2-D model, place the control points, build the spline, the cost and z_b,init.

        Raises:
            InfeasibleStep: a foot beyond the stretched leg's reach.
            PlanningError: the initial state is not at the first step's start, or the control points
                do not determine an initial solution.
        """
        return build_problem(context, self.config, self._model)

    def plan(self, context: TorsoHeightContext) -> TorsoHeightPlan:
        """Optimize z_b over the horizon (``context.steps``) on the 2-D model.

        Raises:
            InfeasibleStep: a foot beyond the stretched leg's reach.
            PlanningError: see :meth:`setup`.
        """
        start = time.perf_counter()  # the whole stage, as the other strategies time it
        problem = self.setup(context)
        cfg, p_init = self.config, problem.p_init
        f_init = problem.cost(p_init)[0]
        lower = min(float(problem.z_min.min()), float(p_init.min())) - cfg.bound_margin
        upper = max(float(problem.z_max.max()), float(p_init.max())) + cfg.bound_margin
        optimize_start = time.perf_counter()
        p_best, f_best, status = self._optimize(problem.cost, p_init, f_init, lower, upper, context.real_time)
        solve_time = time.perf_counter() - start
        model, inputs = problem.model, problem.inputs
        return TorsoHeightPlan(
            method=self.name,
            z_b=problem.spline.ppoly(p_best),
            solve_time=solve_time,
            report=TorsoSolveReport(
                cost_initial=f_init,
                cost_final=f_best,
                status=status,
                evaluations=problem.cost.evaluations,
                optimize_time=solve_time - (optimize_start - start),
            ),
            diagnostics={
                "t": inputs.t,
                "z_min": problem.z_min,
                "z_max": problem.z_max,
                "z_min_software": problem.z_min_software,
                "z_floor": problem.z_floor,
                "z_init": problem.z_map(p_init),
                "q_2d": model.as_dict(self._best_angles(problem, p_best)),
                "knots": problem.spline.knots,
                "knot_heights": problem.knot_map(p_best),
            },
        )

    @staticmethod
    def _best_angles(problem: OnProblem, p_best: np.ndarray) -> np.ndarray:
        """The 2-D joint angles (3, 2, n) [rad] at ``p_best``: those of the cost's evaluation there (the
        optimizer's best point is the cost's lowest one), solved again only for another point."""
        best = problem.cost.best
        if best is not None and np.array_equal(best[1], p_best):
            return best[2]
        return problem.model.joint_angles(problem.inputs, problem.z_map(p_best))

    def _optimize(
        self, cost: TorsoCost, p_init: np.ndarray, f_init: float, lower: float, upper: float, real_time: bool
    ):
        """SLSQP within the evaluation budget (and the wall-clock cap in real-time mode); returns the best
        point seen (never worse than the start)."""
        best: dict[str, Any] = {"p": p_init.copy(), "f": f_init}
        # NLopt's SLSQP with box bounds stops after one evaluation when the gradient is huge (~1e6, a bad
        # initial solution): it sees a scaled cost, of order one at the start.
        scale = 1.0 / max(f_init, 1.0)

        def objective(p: np.ndarray, grad: np.ndarray) -> float:
            f, g = cost(p)
            if grad.size:
                grad[:] = scale * g
            if f < best["f"]:
                best["p"], best["f"] = p.copy(), f
            return scale * f

        opt = nlopt.opt(nlopt.LD_SLSQP, p_init.size)
        opt.set_min_objective(objective)
        opt.set_lower_bounds(np.full(p_init.size, lower))
        opt.set_upper_bounds(np.full(p_init.size, upper))
        opt.set_maxeval(self.config.max_evaluations)
        if real_time:
            opt.set_maxtime(self.config.max_time)
        opt.set_ftol_rel(self.config.ftol_rel)
        opt.set_xtol_abs(self.config.xtol_abs)
        try:
            opt.optimize(p_init)
            status = _STATUS.get(opt.last_optimize_result(), str(opt.last_optimize_result()))
        except nlopt.RoundoffLimited:
            status = "roundoff_limited"  # SLSQP cannot improve further in floating point: keep the best
        except RuntimeError:
            if opt.last_optimize_result() != nlopt.FAILURE:
                raise
            status = "failure"  # SLSQP's line search gave up: the best point seen is still valid
        return best["p"], best["f"], status


register_strategy("on", lambda **options: OnStrategy(config_from_options(OnConfig, options, "on")))

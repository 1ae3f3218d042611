"""The paper's torso-height method "on": a C2 cubic spline optimized on the 2-D model (eqs. 4-7, SLSQP).

Its settings and the solve; planners/torso/on_problem.py builds one cycle's problem (control points,
initial solution eqs. 4-6, cost eq. 7).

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
* Soft |z_b_ddot| bound (``max_acceleration``): the feet stay loaded only while z_b_ddot > -g.
* Weights: the paper gives none. With w_jl = 1e5 the back ankle went 0.5-1 deg past its software limit
  stepping down (a quadratic penalty that cheap loses to the front knee's velocities near z_max); 1e6
  (w_zm 1e7) keeps the shipped stairs within 0.2 deg where a range of 7-14 mm is left between them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import nlopt
import numpy as np

from ..errors import ConfigError
from ..pattern import TorsoHeightPlan
from ..validate import check_fields
from .base import TorsoHeightContext, config_from_options, register_strategy
from .cost2d import TorsoCost
from .model2d import Model2DCache
from .on_problem import OnProblem, build_problem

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
    w_floor: float = 1e4
    """Not in the paper (0 = eq. 7 as published): weight of the squared distance of z_b below the height
    floor (module docstring) [cost per m^2 per s]."""
    floor_knee: float = float(np.deg2rad(40.0))
    """Knee flexion the floor leaves the straighter leg [rad] (module docstring; ``stand``: 30 deg)."""
    max_acceleration: float = 4.0
    """|z_b_ddot| beyond which the soft acceleration bound acts [m/s^2]. Not in the paper: a physical guard
    (the feet stay loaded only while z_b_ddot > -g); without it the spline's free end can bend below -g."""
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
        check_fields(
            self,
            {"dt": (1e-3, 0.1), "max_evaluations": (1, 100_000), "max_time": (1e-6, 60.0)},
            "torso method 'on' (OnConfig)",
        )
        positive = ("dt", "max_time", "ftol_rel", "xtol_abs", "min_knot_spacing", "bound_margin")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ConfigError("OnConfig", name, f"must be > 0, got {getattr(self, name)}")
        weights = (
            "w_velocity",
            "w_joint_limit",
            "knee_limit_factor",
            "w_z_max",
            "w_floor",
            "floor_knee",
            "top_knee",
            "w_acceleration",
        )
        for name in (*weights, "level_tolerance"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError("OnConfig", name, f"must be >= 0, got {getattr(self, name)}")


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
            diagnostics={
                "t": inputs.t,
                "z_min": problem.z_min,
                "z_max": problem.z_max,
                "z_min_software": model.z_bounds(inputs, software=True)[0],
                "z_floor": problem.z_floor,
                "z_init": problem.z_map(p_init),
                "q_2d": model.as_dict(model.joint_angles(inputs, problem.z_map(p_best))),
                "knots": problem.spline.knots,
                "knot_heights": problem.spline.knot_heights(p_best),
                "cost_initial": f_init,
                "cost_final": f_best,
                "status": status,
                "evaluations": problem.cost.evaluations,
                "optimize_time": solve_time - (optimize_start - start),
            },
        )

    def _optimize(
        self, cost: TorsoCost, p_init: np.ndarray, f_init: float, lower: float, upper: float, real_time: bool
    ):
        """SLSQP within the evaluation budget (and the wall-clock cap in real-time mode); returns the best
        point seen (never worse than the start)."""
        best = {"p": p_init.copy(), "f": f_init}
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

"""The paper's former torso-height method "off": a quintic per step to a final height H set on the 3-D model.

z_b runs, step by step, as a quintic from the current state (C2) to H at the step's end, at rest there
(paper, "Limitations of the current approach"). H of the executed step is the paper's Parameter
Optimization (ref. 21): a bounded 1-D search (Brent) over H that scores each candidate on the full
3-D model (Pinocchio whole-body IK) over that step, with the full-model cost of eq. (7) from
planners/evaluation.py: joint velocities of all 24 joints, the joint-limit band penalty and the IK residual.

The IK tracks the CoM, as Lola's feedback control does: the candidate r_b = (x_b, y_b from
``context.horizontal_estimate``, z_b) and the foot mass points give the three-mass model's superposed CoM.
Preview steps end at the nominal height above their mean foot height (or their ``final_torso_height``),
kept below the 2-D z_max; a step with ``final_torso_height`` set is not searched.

No height floor by default: the former method as the paper describes it. The full-model joint velocities
fall as the torso lowers, so H sinks from cycle to cycle (flat walk: about 7 cm below the standing height)
until a joint-limit band stops it. Stepping down a platform, that low torso brings the back leg's ankle to
its dorsiflexion limit (the paper's Figure 12). ``w_floor > 0`` adds the same one-sided height floor as "on"
(planners/torso/on.py): the squared distance of z_b below min(nominal height above the footholds, the 2-D
height at which the straighter leg keeps ``floor_knee``), for a comparison of the two methods on equal
terms (``lola-sim run SCENARIO --method off --torso-option w_floor=1e4``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import PlanningError
from ..evaluation import (
    EvaluationConfig,
    FiniteDifference,
    joint_limit_penalty,
    joint_velocity_cost,
    sample_weights,
)
from ..frames import rot_y, rot_z
from ..ik import WholeBodyIK
from ..ik_targets import IKTargets
from ..pattern import Step, TorsoHeightPlan, TorsoSolveReport
from ..polynomial import quintic_hermite
from ..robot import SIDES, RobotDescription
from ..three_mass import turned_offset
from ..validate import check_fields, check_signs
from .base import TorsoHeightContext, config_from_options, mean_foothold_heights, register_strategy
from .inputs2d import headings, horizon_samples
from .model2d import Model2D
from .on import height_floor


@dataclass(frozen=True)
class OffConfig:
    """Settings of the "off" method."""

    dt: float = 0.04
    """Sample step of the 3-D evaluation over the executed step [s] (coarse: it runs per candidate)."""
    dt_2d: float = 0.012
    """Sample step of the 2-D model for the search range and the diagnostics [s]."""
    search_span: float = 0.2
    """H is searched in [max(z_min, z_max - span), z_max - top_margin] at the step's end [m]."""
    top_margin: float = 0.005
    """Distance below the 2-D z_max at the step's end that bounds H [m]."""
    h_tolerance: float = 0.003
    """Bracket width at which the search stops [m]."""
    w_floor: float = 0.0
    """Weight of the squared distance of z_b below the height floor [cost per m^2 per s]; 0 (default, the
    paper's former method): none; 1e4: the floor of "on"."""
    floor_knee: float = float(np.deg2rad(40.0))
    """Knee flexion the floor leaves the straighter leg [rad] (as ``OnConfig.floor_knee``)."""
    max_candidates: int = 10
    """Budget of the search: most candidate heights evaluated on the 3-D model per cycle (status
    ``max_candidates`` when spent; the shipped scenarios converge within 5-9)."""
    max_time: float = 0.05
    """Wall-clock budget of the search in real-time mode only (``TorsoHeightContext.real_time``) [s]; when
    spent, the best candidate so far is kept (status ``max_time``)."""
    ik_tolerance: float = 1e-5
    """IK convergence bound per sample [m or rad]."""
    ik_max_iterations: int = 8
    """IK iterations per sample (warm-started from the previous candidate or sample)."""
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    """Weights of eq. (7) on the full model (the same as the run evaluation's)."""

    def __post_init__(self) -> None:
        # Types and finiteness of every field; sample steps, counts and the budget bound a cycle's memory and
        # time (each candidate solves the IK at every sample).
        bounds = {"dt": (5e-3, 0.2), "dt_2d": (1e-3, 0.1), "max_time": (1e-6, 60.0)}
        counts = {"max_candidates": (1, 100), "ik_max_iterations": (1, 100)}
        check_fields(self, bounds | counts, "torso method 'off' (OffConfig)")
        positive = ("dt", "dt_2d", "search_span", "h_tolerance", "max_time", "ik_tolerance")
        check_signs(self, "torso method 'off' (OffConfig)", positive, ("top_margin", "w_floor", "floor_knee"))


class _BudgetSpent(Exception):
    """Raised inside the search's cost function when the real-time mode's wall-clock budget is used up
    (control flow only)."""


class FinalHeightCost:
    """Eq. (7) on the full 3-D model over one step, as a function of that step's final height H [m].

    z_b(t) is the quintic from the step's initial state to (H, 0, 0) at its end, so z_b = base + H shape.
    Each call solves the whole-body IK at the samples (each warm-started from the previous call's solution
    at the same sample, the first call from the previous sample) and returns the cost; every call is kept
    in :attr:`record` as (H, cost, largest IK residual). ``floor`` (times [s], heights [m]) is the height
    floor of ``config.w_floor``, interpolated at the samples; ``None``: no floor term.
    """

    def __init__(
        self,
        context: TorsoHeightContext,
        ik: WholeBodyIK,
        state: tuple[float, float, float],
        config: OffConfig,
        floor: tuple[np.ndarray, np.ndarray] | None = None,
        solvers: list[WholeBodyIK] | None = None,
    ):
        step = context.steps[0]
        self.context, self.ik, self.config = context, ik, config
        n = max(3, int(np.ceil(step.duration / config.dt)) + 1)
        self.t = np.linspace(step.t_start, step.t_end, n)
        knots = np.array([step.t_start, step.t_end])
        v, a = np.array([state[1], 0.0]), np.array([state[2], 0.0])
        self._base = np.asarray(quintic_hermite(knots, np.array([state[0], 0.0]), v, a)(self.t))
        self._shape = np.asarray(
            quintic_hermite(knots, np.array([0.0, 1.0]), np.zeros(2), np.zeros(2))(self.t)
        )
        fixed = _fixed_targets(context, self.t)
        # Per sample, the targets but the CoM, checked once here (each call only swaps the CoM in), and what
        # the CoM adds to r_b: m_b r_b + m_f (sum of the foot mass points), over M.
        self._samples = [_targets(fixed, k, 0.0) for k in range(n)]
        self._r_b = np.empty((n, 3))
        self._r_b[:, :2] = fixed["xy"]
        self._feet_mass, (self._m_b, self._m_total) = fixed["feet_mass"], fixed["masses"]
        self._weights = sample_weights(self.t)
        self._velocities = FiniteDifference(self.t)
        # One solver per sample (twins of ik: the same numbers), so that each sample's solve starts where the
        # previous candidate's solve at that sample left its kinematics (WholeBodyIK.solve(reuse=True)).
        # ``solvers``: a pool kept by the strategy from cycle to cycle, extended here as needed.
        self._solvers = solvers if solvers is not None else []
        self._solvers.extend(ik.twin() for _ in range(n - len(self._solvers)))
        self._warm: list[np.ndarray | None] = [None] * n
        self._floor = np.full(n, -np.inf) if floor is None else np.interp(self.t, *floor)
        self.configurations = np.empty((n, ik.kinematics.nq))
        """The IK solution of the last call, per sample (Pinocchio configurations)."""
        self.record: list[tuple[float, float, float]] = []

    def z_b(self, height: float) -> np.ndarray:
        """The candidate torso height at the samples [m]."""
        return self._base + height * self._shape

    def com(self, z_b: np.ndarray) -> np.ndarray:
        """The CoM targets (n, 3) [m] for the torso heights ``z_b`` (n,) [m] at the samples: the superposed
        CoM (m_b r_b + m_f) / M of r_b = (x_b, y_b, z_b) and the foot mass points, all samples at once (each
        row the numbers of :func:`_targets`' per-sample sum)."""
        r_b = self._r_b
        r_b[:, 2] = z_b
        return (self._m_b * r_b + self._feet_mass) / self._m_total

    def __call__(self, height: float) -> float:
        cfg, ik, e = self.config, self.ik, self.config.evaluation
        z = self.z_b(height)
        com = self.com(z)
        residual = np.empty(self.t.size)
        q_prev = None
        warm, samples, solvers = self._warm, self._samples, self._solvers
        iterations, tolerance = cfg.ik_max_iterations, cfg.ik_tolerance
        for k in range(self.t.size):
            targets = samples[k].with_com(com[k])
            q0 = warm[k] if warm[k] is not None else q_prev
            q0 = ik.initial_guess(targets) if q0 is None else q0
            result = solvers[k].solve(targets, q0, max_iterations=iterations, tolerance=tolerance, reuse=True)
            self.configurations[k], residual[k] = result.q, result.residual
            q_prev = warm[k] = result.q
        angles = ik.kinematics.joint_angles(self.configurations)
        rates = self._velocities(angles)
        velocity = joint_velocity_cost(self.t, rates)
        band = e.joint_limit_band
        limits = float(self._weights @ joint_limit_penalty(angles, self.context.robot.software_limits, band))
        unreachable = float(self._weights @ (residual / e.residual_scale) ** 2)
        f = e.w_velocity * velocity + e.w_joint_limit * limits + e.w_z_max * unreachable
        below = np.maximum(self._floor - z, 0.0)
        f += cfg.w_floor * float(self._weights @ (below * below))
        self.record.append((float(height), f, float(residual.max())))
        return f


class OffStrategy:
    """Quintic per step to H; H of the executed step by a 1-D search on the full 3-D model."""

    name = "off"

    def __init__(self, config: OffConfig | None = None):
        self.config = config or OffConfig()
        self._tools: dict[int, tuple[Model2D, WholeBodyIK, list[WholeBodyIK]]] = {}

    def _tools_for(self, robot: RobotDescription) -> tuple[Model2D, WholeBodyIK, list[WholeBodyIK]]:
        """The 2-D model, the IK and the pool of per-sample IK twins (:class:`FinalHeightCost`) of a robot."""
        if id(robot) not in self._tools:
            self._tools[id(robot)] = (Model2D(robot), WholeBodyIK(robot), [])
        return self._tools[id(robot)]

    def plan(self, context: TorsoHeightContext) -> TorsoHeightPlan:
        """Choose H for ``context.steps[0]`` on the 3-D model and return the quintic z_b over the horizon.

        Raises:
            InfeasibleStep: a foot beyond the stretched leg's reach (2-D check).
            PlanningError: the initial state is not at the first step's start.
        """
        cfg, steps = self.config, context.steps
        if abs(context.initial.t - context.t_start) > 1e-6:
            raise PlanningError(
                f"off: initial state at t={context.initial.t} s, horizon starts {context.t_start}"
            )
        start = time.perf_counter()
        model, ik, solvers = self._tools_for(context.robot)
        t2d = horizon_samples(steps, cfg.dt_2d)
        inputs = model.sample_context(context, t2d)
        model.check_reach(inputs, steps)
        z_min, z_max = model.z_bounds(inputs)
        ends = np.searchsorted(t2d, [s.t_end for s in steps])
        state = (
            float(context.initial.position[2]),
            float(context.initial.velocity[2]),
            float(context.initial.acceleration[2]),
        )
        finals = [self._preview_height(context, s, float(z_max[i])) for s, i in zip(steps, ends, strict=True)]
        report: dict[str, Any] = {"status": "given", "cost_final": np.nan, "evaluations": 0}
        search: dict[str, object] = {"candidates": np.empty((0, 2))}
        z_floor = height_floor(model, inputs, steps, context.nominal_height, cfg.floor_knee)
        if steps[0].final_torso_height is None:
            top, low = self.search_range(float(z_min[ends[0]]), float(z_max[ends[0]]))
            floor = (t2d, z_floor) if cfg.w_floor > 0.0 else None
            cost = FinalHeightCost(context, ik, state, cfg, floor, solvers)
            finals[0], report, search = self._search(cost, low, top, context.real_time)
        knots = np.array([context.t_start] + [s.t_end for s in steps])
        zeros = np.zeros(len(steps))
        z_b = quintic_hermite(
            knots,
            np.array([state[0], *finals]),
            np.array([state[1], *zeros]),
            np.array([state[2], *zeros]),
        )
        return TorsoHeightPlan(
            method=self.name,
            z_b=z_b,
            solve_time=time.perf_counter() - start,
            report=TorsoSolveReport(**report),
            diagnostics={
                "t": t2d,
                "z_min": z_min,
                "z_max": z_max,
                "z_floor": z_floor,
                "q_2d": model.as_dict(model.joint_angles(inputs, np.asarray(z_b(t2d)))),
                "final_heights": np.array(finals),
                **search,
            },
        )

    def search_range(self, z_min_end: float, z_max_end: float) -> tuple[float, float]:
        """(top, low) of the H search from the 2-D bounds at the step's end [m]; a span below the top
        when the bounds cross."""
        top = z_max_end - self.config.top_margin
        low = max(z_min_end, top - self.config.search_span)
        return top, (top - self.config.search_span if low >= top else low)

    def _preview_height(self, context: TorsoHeightContext, step: Step, z_max_end: float) -> float:
        """H of a step that is not searched: its ``final_torso_height`` or the nominal height, below z_max."""
        if step.final_torso_height is not None:
            return float(step.final_torso_height)
        feet = float(mean_foothold_heights((step,))[0])
        return min(feet + context.nominal_height, z_max_end - self.config.top_margin)

    def _search(
        self, cost: FinalHeightCost, low: float, top: float, real_time: bool
    ) -> tuple[float, dict, dict]:
        """Bounded Brent search of H in [low, top] within ``max_candidates`` (and, in real-time mode,
        ``max_time``); returns H, the report's numbers and the search record (candidates, range)."""
        cfg = self.config
        deadline = time.perf_counter() + cfg.max_time

        def capped(height: float) -> float:
            if real_time and cost.record and time.perf_counter() > deadline:
                raise _BudgetSpent
            return cost(height)

        try:
            result = minimize_scalar(
                capped,
                bounds=(low, top),
                method="bounded",
                options={"xatol": cfg.h_tolerance, "maxiter": cfg.max_candidates},
            )
            status = "converged" if result.success else "max_candidates"
        except _BudgetSpent:
            status = "max_time"
        best = min(cost.record, key=lambda r: r[1])
        report: dict[str, Any] = {
            "status": status,
            "cost_final": best[1],
            "evaluations": len(cost.record),
            "ik_residual_max": best[2],
        }
        return (
            best[0],
            report,
            {"candidates": np.array([r[:2] for r in cost.record]), "search_range": (low, top)},
        )


def _fixed_targets(context: TorsoHeightContext, t: np.ndarray) -> dict:
    """Everything of the IK targets at ``t`` that does not depend on z_b (vectorized over t)."""
    robot = context.robot
    foot_yaw, torso_yaw = headings(context, t)
    feet = {s: np.asarray(context.foot_position[s](t)).reshape(t.size, 3) for s in SIDES}
    pitch = {s: np.asarray(context.foot_pitch[s](t)).reshape(t.size) for s in SIDES}
    # the foot mass points of the three-mass model (planners/three_mass.py)
    feet_mass = sum(feet[s] + turned_offset(robot.foot_mass_point, foot_yaw[s]) for s in SIDES)
    return {
        "xy": np.asarray(context.horizontal_estimate(t))[:, :2],
        "feet_mass": robot.foot_mass * feet_mass,
        "masses": (robot.upper_body_mass, robot.total_mass),
        "torso": [rot_z(y) for y in torso_yaw],
        "feet": feet,
        "rotation": {
            s: [rot_z(y) @ rot_y(p) for y, p in zip(foot_yaw[s], pitch[s], strict=True)] for s in SIDES
        },
        "toe": {s: np.asarray(context.toe_angle[s](t)).reshape(t.size) for s in SIDES},
    }


def _targets(fixed: dict, k: int, z_b: float) -> IKTargets:
    """IK targets of sample ``k`` for the torso height ``z_b`` [m]: the superposed CoM of r_b and m_f."""
    m_b, m_total = fixed["masses"]
    r_b = np.array([fixed["xy"][k, 0], fixed["xy"][k, 1], z_b])
    return IKTargets(
        com=(m_b * r_b + fixed["feet_mass"][k]) / m_total,
        torso_rotation=fixed["torso"][k],
        foot_position={s: fixed["feet"][s][k] for s in SIDES},
        foot_rotation={s: fixed["rotation"][s][k] for s in SIDES},
        toe_angle={s: float(fixed["toe"][s][k]) for s in SIDES},
    )


register_strategy("off", lambda **options: OffStrategy(config_from_options(OffConfig, options, "off")))

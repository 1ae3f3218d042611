"""Baseline "nishiwaki" (Nishiwaki 2011, paper ref. 10): the torso as high as the 2-D kinematics allow.

The upper limit is z_max of the 2-D model (eqs. 2-3) minus a margin, taken over the whole horizon so that
future limits are respected; the lower limit is ignored, as the paper says that method does. The height
is a C2 cubic spline on uniform knots joined to the current state, as high as possible within the limit
and within vertical velocity and acceleration bounds: a linear program (maximize the integral of z_b)
over the spline coefficients. Every bound is softened with a heavily weighted slack, so a start above the
limit or beyond the rate bounds still gives the closest plan instead of no plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from ..errors import PlanningError
from ..pattern import TorsoHeightPlan, TorsoSolveReport
from ..validate import check_fields, check_signs
from .base import TorsoHeightContext, config_from_options, register_strategy
from .inputs2d import horizon_samples
from .model2d import Model2DCache
from .spline import LinearMap, TorsoSpline


@dataclass(frozen=True)
class NishiwakiConfig:
    """Settings of the "nishiwaki" baseline."""

    dt: float = 0.012
    """Sample step of the limits [s] (the 2-D model's dt_exp)."""
    margin: float = 0.01
    """Distance kept below z_max [m] (about 17 deg of knee flexion for a vertical leg at 1 cm)."""
    max_velocity: float = 0.3
    """Bound on |z_b_dot| [m/s]."""
    max_acceleration: float = 2.0
    """Bound on |z_b_ddot| [m/s^2]."""
    knot_spacing: float = 0.1
    """Time between the spline's knots [s]; sets how closely z_b can follow z_max."""
    slack_weight: float = 1e3
    """Cost of violating a bound relative to the height objective [-]."""

    def __post_init__(self) -> None:
        # Types and finiteness of every field; the sample step and the knot spacing bound the LP's size.
        bounds = {"dt": (1e-3, 0.1), "knot_spacing": (0.02, 1.0)}
        label = "torso method 'nishiwaki' (NishiwakiConfig)"
        check_fields(self, bounds, label)
        check_signs(
            self,
            label,
            ("dt", "max_velocity", "max_acceleration", "knot_spacing", "slack_weight"),
            ("margin",),
        )


class NishiwakiStrategy:
    """As high as possible below z_max - margin, C2, within velocity and acceleration bounds."""

    name = "nishiwaki"

    def __init__(self, config: NishiwakiConfig | None = None):
        self.config = config or NishiwakiConfig()
        self._model = Model2DCache()

    def plan(self, context: TorsoHeightContext) -> TorsoHeightPlan:
        """Plan z_b over the horizon.

        Raises:
            InfeasibleStep: a foot beyond the stretched leg's reach.
            PlanningError: the initial state is not at the first step's start, or the LP solver fails.
        """
        cfg, steps = self.config, context.steps
        if abs(context.initial.t - context.t_start) > 1e-6:
            raise PlanningError(
                f"nishiwaki: initial state at t={context.initial.t} s, horizon starts {context.t_start}"
            )
        start = time.perf_counter()
        model = self._model(context.robot)
        t = horizon_samples(steps, cfg.dt)
        inputs = model.sample_context(context, t)
        model.check_reach(inputs, steps)
        z_min, z_max = model.z_bounds(inputs)
        n_knots = max(2, int(np.ceil((context.t_end - context.t_start) / cfg.knot_spacing)) + 1)
        knots = np.linspace(context.t_start, context.t_end, n_knots)
        initial = [float(context.initial.position[2]), float(context.initial.velocity[2])]
        spline = TorsoSpline(knots, [*initial, float(context.initial.acceleration[2])])
        # z, z_dot, z_ddot at the samples from one basis recursion (each the bits of linear_map(t, nu) alone;
        # tests/test_torso_nishiwaki.py), for the LP and for the diagnostics' joint angles
        maps = spline.linear_maps(t, (0, 1, 2))
        params, slack = self._solve(spline, maps, t, z_max - cfg.margin)
        solve_time = time.perf_counter() - start
        z = maps[0](params)
        return TorsoHeightPlan(
            method=self.name,
            z_b=spline.ppoly(params),
            solve_time=solve_time,
            report=TorsoSolveReport(status="optimal", max_slack=slack),
            diagnostics={
                "t": t,
                "z_min": z_min,
                "z_max": z_max,
                "q_2d": model.as_dict(model.joint_angles(inputs, z)),
            },
        )

    def _solve(
        self, spline: TorsoSpline, maps: list[LinearMap], t: np.ndarray, upper: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """The LP: maximize the integral of z_b subject to the softened bounds; returns (params, max slack).
        ``maps``: z_b, z_b_dot and z_b_ddot at the samples ``t`` as linear maps of the parameters.

        Variables: the spline parameters, then one slack per sample for the height, velocity and
        acceleration bounds (all >= 0).
        """
        cfg = self.config
        n, m = spline.n_params, t.size
        weights = np.zeros(m)
        weights[:-1] += 0.5 * np.diff(t)
        weights[1:] += 0.5 * np.diff(t)
        blocks = [(maps[0].matrix, 1.0, 0)]
        rhs = [upper - maps[0].offset]
        for nu, bound, slack in ((1, cfg.max_velocity, 1), (2, cfg.max_acceleration, 2)):
            for sign in (1.0, -1.0):
                blocks.append((maps[nu].matrix, sign, slack))
                rhs.append(bound - sign * maps[nu].offset)
        cost = np.concatenate(
            [-(weights @ maps[0].matrix), np.tile(cfg.slack_weight * np.maximum(weights, 1e-9), 3)]
        )
        bounds = [(None, None)] * n + [(0.0, None)] * (3 * m)
        result = linprog(
            cost, A_ub=constraint_matrix(blocks, m), b_ub=np.concatenate(rhs), bounds=bounds, method="highs"
        )
        if result.status != 0:
            raise PlanningError(f"nishiwaki: the height LP failed ({result.message})")
        return result.x[:n], float(result.x[n:].max())


def constraint_matrix(blocks: list[tuple[np.ndarray, float, int]], m: int) -> sparse.csr_matrix:
    """The LP's inequality rows: per block ``(matrix, sign, slack)`` the rows ``[sign matrix | slacks]``,
    whose slack columns hold -I in slack block ``slack`` (of 3, each m wide) and zeros elsewhere, stacked.

    Built as CSR arrays directly: per row the nonzeros of ``sign matrix`` in column order, then the slack's
    -1. That is the matrix ``sparse.vstack`` of the blocks ``sparse.hstack([csr_matrix(sign matrix), 0 or
    -I, ...])`` makes: the same data, column indices, row pointers and index type
    (tests/test_torso_nishiwaki.py), without its ~30 sparse constructions and checks per cycle.
    """
    n = blocks[0][0].shape[1]
    rows = np.arange(m)
    values = np.empty((len(blocks) * m, n + 1))
    columns = np.empty((len(blocks) * m, n + 1), dtype=np.int64)
    columns[:, :n] = np.arange(n)
    for j, (matrix, sign, slack) in enumerate(blocks):
        values[j * m : (j + 1) * m, :n] = sign * matrix
        columns[j * m : (j + 1) * m, n] = n + slack * m + rows
    values[:, n] = -1.0
    keep = values != 0.0
    keep[:, n] = True
    indptr = np.zeros(len(blocks) * m + 1, dtype=np.int64)
    np.cumsum(np.count_nonzero(keep, axis=1), out=indptr[1:])
    shape = (len(blocks) * m, n + 3 * m)
    index = np.int32 if max(shape[1], int(indptr[-1])) <= np.iinfo(np.int32).max else np.int64
    return sparse.csr_matrix((values[keep], columns[keep].astype(index), indptr.astype(index)), shape=shape)


register_strategy(
    "nishiwaki",
    lambda **options: NishiwakiStrategy(config_from_options(NishiwakiConfig, options, "nishiwaki")),
)

"""The planning cycle (DESIGN.md stages 1-5): once per step, a C2-joined Pattern over the next n_steps.

Boundary conditions of the three-mass CoM problem (``planners.collocation.solve_horizontal``): the start is
pinned to the previous pattern's r_b at its ``t_replan`` (position, velocity, acceleration: a C2 join; the
first pattern starts at rest). The end of a horizon that later steps continue is a terminal condition on
the divergent component: the value that lets a linear inverted pendulum follow the reference ZMP of all
later steps and come to rest after the last (``planners.capture``), so a short horizon (paper: two
steps) neither stops the robot at its end nor leaves a mismatch for the next cycle to repair; the horizon
that holds the walk's closing step ends at rest over the final feet and holds there (``t_replan = inf``
for the pattern that executes it).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np
import pinocchio as pin

from .capture import capture_point, virtual_zmp_waypoints
from .collocation import CollocationConfig, HorizontalProblem
from .errors import ConfigError, PlanningError
from .foot_trajectory import FootTrajectoryConfig, foot_trajectories
from .pattern import FootPose, Pattern, PlannedState, Step, StepCommand
from .pattern_tables import MeanYaw, TorsoPoint, motion_tables, sample_grid
from .polynomial import PPoly, sorted_unique
from .robot import SIDES, RobotDescription
from .steps import plan_steps
from .swing import SwingPlan, plan_swing
from .terrain import Terrain
from .three_mass import GRAVITY, ThreeMassModel
from .torso import TorsoHeightContext, make_strategy
from .torso.base import nominal_height_quintic
from .zmp import ZmpConfig, reference_zmp_and_support_height


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of the planning cycle."""

    n_steps: int = 2
    """Planning horizon [steps] (paper: 2); the first step is executed, the rest is preview."""
    torso_height: str = "on"
    """Torso-height strategy, a name from ``planners.torso.available_strategies()``; by default
    the paper's method (``planners/torso/on.py``), as everywhere in lola-sim
    (``lola_sim.defaults.DEFAULT_METHOD``)."""
    torso_options: Mapping[str, object] = field(default_factory=dict)
    """Options of that strategy (its config fields)."""
    nominal_height: float | None = None
    """z_b above the mean foot height on flat ground, z_b,est [m]; ``None``: as in the ``stand`` keyframe."""
    step_width: float | None = None
    """Nominal lateral distance of the two sole points [m]; ``None``: that of the initial feet."""
    start_shift_time: float = 0.8
    """First double-support half of the walk: the weight shift from standing [s]."""
    collocation: CollocationConfig = field(default_factory=CollocationConfig)
    """Discretization of the three-mass CoM problem (stage 5)."""
    feet: FootTrajectoryConfig = field(default_factory=FootTrajectoryConfig)
    """Shape of the foot trajectories (stage 2)."""
    zmp: ZmpConfig = field(default_factory=ZmpConfig)
    """Where the reference ZMP goes on each foot (stage 3)."""
    sample_spacing: float = 0.005
    """Longest spacing [s] of the Hermite tables of the pattern's CoM, ZMP and contact moments (also sampled
    at every spline knot); between samples they interpolate the three-mass model."""
    real_time: bool = False
    """Real-time mode: the torso-height strategy's wall-clock cap applies too
    (:attr:`planners.torso.base.TorsoHeightContext.real_time`); ``False``: plans depend on counted budgets
    only (deterministic)."""

    def __post_init__(self) -> None:
        if self.n_steps < 1:
            raise ConfigError("PlannerConfig", "n_steps", f"{self.n_steps} steps", ">= 1 (paper: 2)")
        for name in ("nominal_height", "step_width"):
            value = getattr(self, name)
            if value is not None and not value > 0.0:
                raise ConfigError("PlannerConfig", name, f"{value} m", "> 0 or None")
        if not self.sample_spacing > 0.0:
            raise ConfigError("PlannerConfig", "sample_spacing", f"{self.sample_spacing} s", "> 0")
        if not self.start_shift_time > 0.0:
            raise ConfigError("PlannerConfig", "start_shift_time", f"{self.start_shift_time} s", "> 0")


def _same_ppoly(a: object, b: object) -> bool:
    """Whether two trajectories are the same piecewise polynomial (breaks, coefficients, extrapolation)."""
    if a is b:
        return True
    return (
        isinstance(a, PPoly)
        and isinstance(b, PPoly)
        and a.extrapolate == b.extrapolate
        and np.array_equal(a.x, b.x)
        and np.array_equal(a.c, b.c)
    )


#: :func:`stand_torso_height` per model file.
_STAND_TORSO_HEIGHT: dict[Path, float] = {}


def _stand_torso_height(model: pin.Model) -> float:
    """Height of the site ``torso_point`` above the mean sole height in the ``stand`` keyframe [m]."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, model.referenceConfigurations["stand"])
    z = {
        name: data.oMf[model.getFrameId(name)].translation[2]
        for name in ("torso_point", *(f"{s}_sole" for s in SIDES))
    }
    return float(z["torso_point"] - np.mean([z[f"{s}_sole"] for s in SIDES]))


def stand_torso_height(robot: RobotDescription) -> float:
    """The ``stand`` keyframe's torso point r_b above the mean of its two sole points [m] (Pinocchio)."""
    path = Path(robot.model_path)
    if path not in _STAND_TORSO_HEIGHT:
        _STAND_TORSO_HEIGHT[path] = _stand_torso_height(robot.pinocchio_model())
    return _STAND_TORSO_HEIGHT[path]


class PatternGenerator:
    """The walking-pattern generator: plans all steps once, then one planning cycle per step.

    Each cycle (``first_pattern``, ``next_pattern``) takes the window of ``config.n_steps`` steps that starts
    with the step to execute and runs stage 2 (foot trajectories), 3 (reference ZMP), 4 (torso height from
    the strategy, given the three-mass solution with the estimated height z_b,est) and 5 (three-mass CoM
    with the strategy's z_b). The pattern's ``zmp`` and ``contact_moments`` are those of the planned motion
    (the reference up to the collocation residual), so that they agree with ``com``; ``com`` (C2),
    ``zmp`` and ``contact_moments`` (C0, C1 where the model is) are tables of the model, exact at the samples
    (``PlannerConfig.sample_spacing``).
    """

    def __init__(
        self,
        robot: RobotDescription,
        terrain: Terrain,
        commands: Sequence[StepCommand],
        initial_feet: Mapping[str, FootPose],
        first_swing: str,
        config: PlannerConfig = PlannerConfig(),
        settle_time: float = 1.0,
    ):
        """Plan the walking parameters of every step (stage 1).

        Raises:
            PlanningError: a side missing in ``initial_feet`` or a bad ``first_swing`` (from ``plan_steps``).
            InfeasibleStep: a step the legs cannot make (from ``plan_steps``).
            UnknownMethod: ``config.torso_height`` is not a registered strategy.
            ConfigError: an option the strategy does not know.
        """
        self.robot, self.terrain, self.config = robot, terrain, config
        self._strategy = make_strategy(config.torso_height, **dict(config.torso_options))
        missing = [s for s in SIDES if s not in initial_feet]
        if missing:
            raise PlanningError(f"initial_feet lacks the {', '.join(missing)} foot (need both of {SIDES})")
        width = config.step_width
        if width is None:
            left, right = (np.asarray(initial_feet[s].position, float) for s in SIDES)
            yaw = 0.5 * (initial_feet["left"].yaw + initial_feet["right"].yaw)
            width = float((left - right)[:2] @ np.array([-np.sin(yaw), np.cos(yaw)]))
        tic = time.perf_counter()
        self.steps: tuple[Step, ...] = plan_steps(
            commands,
            terrain,
            robot,
            initial_feet,
            first_swing,
            width,
            start_shift_time=config.start_shift_time,
            settle_time=settle_time,
        )
        # Beyond each horizon: the reference ZMP's waypoints of all later steps (for the terminal condition).
        self._virtual_zmp = (
            virtual_zmp_waypoints(self.steps[1:], robot, config.zmp) if len(self.steps) > 1 else None
        )
        self._steps_time = time.perf_counter() - tic
        self.nominal_height = (
            stand_torso_height(robot) if config.nominal_height is None else config.nominal_height
        )
        self._swings: dict[int, SwingPlan] = {}  # each step's swing, planned by the first window holding it

    @property
    def t_final(self) -> float:
        """When the planned walk, settling included, ends [s]."""
        return self.steps[-1].t_end

    def final_feet_midpoint(self) -> np.ndarray:
        """Planned final (x, y) of the midpoint of the two sole points [m]."""
        last = self.steps[-1]
        feet = {**last.start, last.swing_side: last.target}
        return cast(np.ndarray, 0.5 * sum(np.asarray(feet[s].position[:2], float) for s in SIDES))

    def first_pattern(self) -> Pattern:
        """The first cycle: the robot at rest in ``stand`` at ``t = steps[0].t_start``: r_b at the ``stand``
        keyframe's torso-point height above the mean foot height, over the feet midpoint such that the
        superposed CoM stands above the reference ZMP (r_b about 1 cm behind the midpoint: the foot masses
        sit ahead of the sole points).

        Raises:
            InfeasibleStep: a step the feet or the torso height cannot make (stages 2 and 4).
        """
        return self._cycle(0, None, self._steps_time)

    def next_pattern(self, previous: Pattern) -> Pattern:
        """The cycle at ``previous.t_replan``, starting from ``previous.state_at(t_replan)`` (a C2 join).

        Raises:
            PlanningError: ``previous`` is the last pattern (``t_replan`` is infinite) or does not come from
                this generator's steps.
            InfeasibleStep: a step the feet or the torso height cannot make (stages 2 and 4).
        """
        if not np.isfinite(previous.t_replan):
            raise PlanningError(
                f"the pattern from t={previous.t_start:.3f} s is the last one: it holds at rest"
            )
        k = previous.steps[0].index + 1
        if k >= len(self.steps) or abs(self.steps[k].t_start - previous.t_replan) > 1e-9:
            raise PlanningError(
                f"pattern with t_replan={previous.t_replan:.3f} s does not match step {k} of this generator"
            )
        return self._cycle(k, previous.state_at(previous.t_replan))

    def _cycle(self, k: int, initial: PlannedState | None, steps_time: float = 0.0) -> Pattern:
        t_total = time.perf_counter()
        timings: dict[str, float] = {}

        def lap(name: str, since: float) -> float:
            now = time.perf_counter()
            timings[name] = now - since
            return now

        tic = time.perf_counter()
        window = self.steps[k : k + self.config.n_steps]
        is_last = window[-1].index == self.steps[-1].index
        tic = lap("steps", tic)
        timings["steps"] += steps_time
        for step in window:
            if step.index not in self._swings:
                self._swings[step.index] = plan_swing(step, self.robot, self.terrain, self.config.feet)
        swings = [self._swings[step.index] for step in window]
        before = self._swings.get(window[0].index - 1)
        if before is None and k > 0:
            before = plan_swing(self.steps[k - 1], self.robot, self.terrain, self.config.feet)
        feet = foot_trajectories(window, self.robot, self.terrain, self.config.feet, swings, before)
        tic = lap("feet", tic)
        zmp_ref, support = reference_zmp_and_support_height(window, feet, self.robot, self.config.zmp)
        tic = lap("zmp", tic)

        model = ThreeMassModel.from_feet(self.robot, feet.position, feet.yaw, support)
        t0, t_end = window[0].t_start, window[-1].t_end
        omega = np.sqrt(GRAVITY / self.nominal_height)
        if (
            initial is None
        ):  # at rest in `stand`: r_b at its height, the superposed CoM over the reference ZMP
            z0 = stand_torso_height(self.robot) + float(
                np.mean([window[0].start[s].position[2] for s in SIDES])
            )
            xy0 = model.rest_position(np.asarray(zmp_ref(t0)), t0)
            initial = PlannedState(t0, np.r_[xy0, z0], np.zeros(3), np.zeros(3))
        # Knots at every phase change: the reference ZMP moves fast in double support.
        phases = [(s.t_liftoff, s.t_touchdown, s.t_end - s.settle_time, s.t_end) for s in window]
        breaks = sorted_unique(np.round(np.r_[t0, np.ravel(phases)], 12))
        kinks = [t for w in feet.swings for t in (w.t_heel_off, w.t_move, w.t_apex, w.t_arrive, w.t_flat)]
        kinks += [w.t_lower for w in feet.swings if w.t_lower > w.t_apex + 1e-9]  # end of an apex hold
        terminal = "rest" if is_last else "capture"
        point = None
        if not is_last:  # the CoM's divergent component that walks on over the later steps
            assert self._virtual_zmp is not None  # a later step exists
            point = capture_point(self._virtual_zmp, model, t_end, omega)
        torso_yaw = MeanYaw(feet.yaw)
        z_est = nominal_height_quintic(window, initial, self.nominal_height)  # z_b,est
        # One collocation problem, solved for z_b,est and then for the strategy's z_b.
        problem = HorizontalProblem(
            model, zmp_ref, initial, breaks, terminal, self.config.collocation, point, kinks
        )
        estimate = problem.solve(z_est)
        tic = lap("estimate", tic)
        context = TorsoHeightContext(
            robot=self.robot,
            steps=window,
            foot_position=feet.position,
            foot_pitch=feet.pitch,
            toe_angle=feet.toe_angle,
            horizontal_estimate=estimate.torso_xy,
            initial=initial,
            nominal_height=self.nominal_height,
            foot_yaw=feet.yaw,
            torso_yaw=torso_yaw,
            real_time=self.config.real_time,
        )
        height = self._strategy.plan(context)
        tic = lap("torso_height", tic)
        # A strategy that keeps z_b,est (``constant`` without offset) has its solution already.
        solution = estimate if _same_ppoly(height.z_b, z_est) else problem.solve(height.z_b)
        torso_point = TorsoPoint(solution.torso_xy, height.z_b, t_end if is_last else np.inf)
        # Samples at every knot of the inputs (slopes of the ZMP jump there), filled to sample_spacing.
        inputs = [solution.torso_xy, height.z_b, *feet.position.values(), *feet.yaw.values()]
        grid = sample_grid(inputs, t0, t_end, self.config.sample_spacing)
        com, zmp, moments = motion_tables(model, torso_point, grid)
        lap("com", tic)
        timings["total"] = time.perf_counter() - t_total + steps_time
        return Pattern(
            steps=window,
            t_start=t0,
            t_end=t_end,
            t_replan=np.inf if window[0].index == self.steps[-1].index else window[0].t_end,
            foot_position=feet.position,
            foot_yaw=feet.yaw,
            foot_pitch=feet.pitch,
            toe_angle=feet.toe_angle,
            torso_point=torso_point,
            com=com,
            torso_yaw=torso_yaw,
            zmp=zmp,
            contact_moments=moments,
            torso_height=height,
            contact=feet.contact,
            timings=timings,
            diagnostics={
                "terminal": terminal,
                "t_collocation": solution.t_collocation,
                "zmp_residual": solution.zmp_residual,
                "zmp_residual_max": solution.max_residual,
                "estimate_zmp_residual_max": estimate.max_residual,
                "reference_zmp": zmp_ref,
            },
        )

"""Planner-only walks: a scenario's planning cycles (PatternGenerator) without simulation, timed per cycle.

Used where the closed loop adds nothing: the dt_exp comparison (paper fig. 15) and the torso-optimization
timings against the horizon length in :mod:`lola_sim.studies.perf`. The start is the one
:func:`simulation.run` uses (the ``stand`` keyframe moved to the scenario's start pose,
:func:`closed_loop.stand_at`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from lola_sim.control.python_tick import stand_at
from lola_sim.world.model import load_mujoco_model
from lola_sim.world.scenario import Scenario
from planners.errors import PlanningError
from planners.generator import PatternGenerator, PlannerConfig
from planners.pattern import Pattern
from planners.robot import describe_robot


@dataclass(frozen=True)
class PlannedWalk:
    """The patterns of every planning cycle of one walk, in order, with their wall-clock timings."""

    patterns: tuple[Pattern, ...]
    cycle_time: tuple[float, ...]
    """Wall-clock time of each planning cycle (first pattern included) [s]."""
    torso_time: tuple[float, ...]
    """Wall-clock time of the torso-height strategy in each cycle [s]."""
    t_final: float
    """End of the planned walk, settling included [s]."""
    failure: str | None = None
    """The planning error that ended the walk early (the patterns before it are kept); ``None``: none."""

    @property
    def t_planned(self) -> float:
        """End of what was planned [s]: :attr:`t_final`, or the last ``t_replan`` after a failure."""
        return self.t_final if self.failure is None else float(self.patterns[-1].t_replan)

    def executed(self, fn: Callable[[Pattern, np.ndarray], np.ndarray], dt: float = 0.01):
        """Sample ``fn(pattern, t)`` on the executed part of each cycle, [t_start, t_replan), into one series.

        Args:
            fn: the quantity, e.g. ``lambda p, t: p.torso_point(t)[..., 2]`` for z_b [m].
            dt: sample spacing [s].

        Returns:
            (t [s], values) over [0, :attr:`t_planned`].
        """
        ts, vs = [], []
        for pattern in self.patterns:
            t_to = pattern.t_replan if math.isfinite(pattern.t_replan) else self.t_final + 0.5 * dt
            t = np.arange(math.ceil(pattern.t_start / dt - 1e-9), math.ceil(t_to / dt - 1e-9)) * dt
            if t.size:
                ts.append(t)
                vs.append(np.asarray(fn(pattern, t)))
        return np.concatenate(ts), np.concatenate(vs)


def plan_walk(
    scenario: Scenario,
    torso_height: str = "on",
    torso_options: Mapping[str, object] | None = None,
    n_steps: int = 2,
    max_steps: int | None = None,
) -> PlannedWalk:
    """Run every planning cycle of ``scenario`` the way :func:`simulation.run` would, without MuJoCo.

    A planning error in a later cycle ends the walk early and is kept in :attr:`PlannedWalk.failure`.

    Args:
        scenario: the walk.
        torso_height: torso-height method name.
        torso_options: options of that method (e.g. ``{"dt": 0.0015}`` for ``on``).
        n_steps: planning horizon [steps].
        max_steps: plan only the first N commanded steps; ``None``: all.

    Raises:
        ConfigError: bad planner configuration or strategy options.
        UnknownMethod: no such torso-height method.
        PlanningError: the first cycle cannot be planned (the error names the step and the time).
    """
    robot = describe_robot()
    ground = float(scenario.terrain.height_at(scenario.start[0], scenario.start[1]))
    _, feet = stand_at(load_mujoco_model(), robot, scenario.start, ground)
    commands = scenario.steps if max_steps is None else scenario.steps[:max_steps]
    config = PlannerConfig(
        n_steps=n_steps, torso_height=torso_height, torso_options=dict(torso_options or {})
    )
    t0 = time.perf_counter()
    generator = PatternGenerator(
        robot,
        scenario.terrain,
        commands,
        feet,
        scenario.first_swing,
        config,
        settle_time=scenario.settle_time,
    )
    patterns = [generator.first_pattern()]
    cycle = [time.perf_counter() - t0]
    failure = None
    while math.isfinite(patterns[-1].t_replan):
        t0 = time.perf_counter()
        try:
            patterns.append(generator.next_pattern(patterns[-1]))
        except PlanningError as exc:
            failure = f"planning cycle at t={patterns[-1].t_replan:.3f} s: {exc}"
            break
        cycle.append(time.perf_counter() - t0)
    return PlannedWalk(
        patterns=tuple(patterns),
        cycle_time=tuple(cycle),
        torso_time=tuple(float(p.torso_height.solve_time) for p in patterns),
        t_final=float(generator.t_final),
        failure=failure,
    )

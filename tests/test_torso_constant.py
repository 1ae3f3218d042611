"""Tests of the "constant" torso-height strategy (planners/torso/constant.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from footstep_walks import SCENARIOS, WIDTH, piece_jumps, standing_feet

from planners.errors import ConfigError
from planners.foot_trajectory import foot_trajectories
from planners.pattern import PlannedState
from planners.steps import plan_steps
from planners.torso import available_strategies, make_strategy
from planners.torso.base import TorsoHeightContext
from planners.torso.constant import ConstantConfig, ConstantHeight
from planners.zmp import reference_zmp

NOMINAL = 1.08


def _context(robot, scenario: str, first: int, n_steps: int, z=NOMINAL, z_dot=0.0, z_ddot=0.0):
    terrain, commands = SCENARIOS[scenario]
    all_steps = plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH)
    steps = all_steps[first : first + n_steps]
    feet = foot_trajectories(steps, robot, terrain)
    t0 = steps[0].t_start
    initial = PlannedState(
        t0, np.array([0.0, 0.0, z]), np.array([0.0, 0.0, z_dot]), np.array([0.0, 0.0, z_ddot])
    )
    return TorsoHeightContext(
        robot=robot,
        steps=steps,
        foot_position=feet.position,
        foot_pitch=feet.pitch,
        toe_angle=feet.toe_angle,
        horizontal_estimate=reference_zmp(steps, feet, robot),
        initial=initial,
        nominal_height=NOMINAL,
        foot_yaw=feet.yaw,
    )


def test_constant_is_registered_and_built_by_name():
    assert "constant" in available_strategies()
    strategy = make_strategy("constant", height_offset=-0.02)
    assert isinstance(strategy, ConstantHeight) and strategy.config.height_offset == -0.02


def test_unknown_option_raises_config_error():
    with pytest.raises(ConfigError, match="height_offset"):
        make_strategy("constant", height=1.0)


def test_flat_walk_keeps_the_nominal_height(robot):
    context = _context(robot, "flat", first=1, n_steps=2)
    plan = ConstantHeight().plan(context)
    t = np.arange(context.t_start, context.t_end, 1e-3)
    np.testing.assert_allclose(plan.z_b(t), NOMINAL, atol=1e-12)
    assert plan.method == "constant" and plan.solve_time >= 0.0
    # no solve: an empty report (no numbers in the result's cycle), frozen like the plan
    assert plan.report.row() == {}
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.report.status = "optimal"


def test_joins_the_initial_state_c2_and_is_c2_at_every_knot(robot):
    context = _context(robot, "platform", first=2, n_steps=3, z=NOMINAL + 0.03, z_dot=0.12, z_ddot=-0.8)
    z_b = ConstantHeight().plan(context).z_b
    t0 = context.t_start
    np.testing.assert_allclose([z_b(t0, nu) for nu in range(3)], [NOMINAL + 0.03, 0.12, -0.8], atol=1e-12)
    for nu in range(3):
        assert piece_jumps(z_b, nu).max() < 1e-9 * (1.0 + np.abs(z_b.c).max())


def test_platform_heights_follow_the_mean_foothold(robot):
    context = _context(robot, "platform", first=0, n_steps=8)
    plan = ConstantHeight(ConstantConfig(height_offset=0.01)).plan(context)
    for step in context.steps:
        mean = 0.5 * (step.start[step.stance_side].position[2] + step.target.position[2])
        assert plan.z_b(step.t_end) == pytest.approx(NOMINAL + 0.01 + mean, abs=1e-12)
        assert plan.z_b(step.t_end, 1) == pytest.approx(0.0, abs=1e-12)
    ends = plan.diagnostics["step_end_heights"]
    assert max(ends) == pytest.approx(NOMINAL + 0.01 + 0.125)
    # Rest-to-rest quintics: monotone within each step after the first.
    for step in context.steps[1:]:
        z = plan.z_b(np.linspace(step.t_start, step.t_end, 200))
        assert np.all(np.diff(z) >= -1e-12) or np.all(np.diff(z) <= 1e-12)
    after = plan.z_b(np.linspace(context.t_end, context.t_end + 2.0, 20))
    np.testing.assert_allclose(after, ends[-1], atol=1e-12)


def test_config_and_options_together_are_rejected():
    with pytest.raises(ConfigError):
        ConstantHeight(ConstantConfig(), height_offset=0.1)

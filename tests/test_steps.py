"""Tests of the walking parameters (planners/steps.py)."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from planners.errors import InfeasibleStep, PlanningError
from planners.pattern import FootPose, StepCommand
from planners.steps import StepLimits, plan_steps, sole_points
from planners.terrain import Terrain, TerrainBox

WIDTH = 0.18


def _feet(x: float = 0.0, z: float = 0.0, yaw: float = 0.0) -> dict[str, FootPose]:
    c, s = np.cos(yaw), np.sin(yaw)
    return {
        side: FootPose(np.array([x - sign * s * WIDTH / 2, sign * c * WIDTH / 2, z]), yaw)
        for side, sign in (("left", 1.0), ("right", -1.0))
    }


def test_footholds_alternate_and_advance_by_the_step_length(robot):
    cmds = [StepCommand(length=0.3)] * 3
    steps = plan_steps(cmds, Terrain(), robot, _feet(), "right", WIDTH)
    assert [s.swing_side for s in steps] == ["right", "left", "right", "left"]
    assert [s.index for s in steps] == [0, 1, 2, 3]
    xs = [s.target.position[0] for s in steps]
    np.testing.assert_allclose(xs, [0.3, 0.6, 0.9, 0.9])
    for s in steps:
        sign = 1.0 if s.swing_side == "left" else -1.0
        np.testing.assert_allclose(s.target.position[1], sign * WIDTH / 2)
    # each step stands on the foot the step before placed (the first on the initial left foot)
    np.testing.assert_allclose(steps[0].start["left"].position, _feet()["left"].position)
    for before, s in itertools.pairwise(steps):
        assert s.stance_side == before.swing_side
        np.testing.assert_allclose(s.start[s.stance_side].position, before.target.position)


def test_timing_runs_mid_double_support_to_mid_double_support(robot):
    cmds = [StepCommand(length=0.2, duration=0.8, double_support_share=0.25)] * 2
    steps = plan_steps(
        cmds, Terrain(), robot, _feet(), "left", WIDTH, t0=1.0, start_shift_time=0.7, settle_time=0.5
    )
    first, second, closing = steps
    assert first.t_start == 1.0
    np.testing.assert_allclose(first.t_liftoff - first.t_start, 0.7)
    np.testing.assert_allclose(first.t_touchdown - first.t_liftoff, 0.6)
    np.testing.assert_allclose(first.t_end - first.t_touchdown, 0.1)
    np.testing.assert_allclose(second.t_liftoff - second.t_start, 0.1)
    assert second.t_start == first.t_end and closing.t_start == second.t_end
    np.testing.assert_allclose(closing.t_end - closing.t_touchdown, 0.1 + 0.5)
    assert closing.settle_time == 0.5 and first.settle_time == 0.0


def test_closing_step_puts_trailing_foot_beside_leading_foot(robot):
    cmds = [StepCommand(length=0.3, turn=0.2), StepCommand(length=0.3, clearance=0.08, duration=1.0)]
    steps = plan_steps(cmds, Terrain(), robot, _feet(), "left", WIDTH)
    closing = steps[-1]
    lead = closing.start[closing.stance_side]
    forward = np.array([np.cos(lead.yaw), np.sin(lead.yaw)])
    delta = closing.target.position[:2] - lead.position[:2]
    np.testing.assert_allclose(delta @ forward, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(delta), WIDTH, atol=1e-12)
    assert closing.target.yaw == pytest.approx(lead.yaw)
    assert closing.clearance == 0.08 and closing.duration == pytest.approx(1.0 + 1.0)


def test_no_commands_gives_only_the_closing_step(robot):
    steps = plan_steps([], Terrain(), robot, _feet(), "right", WIDTH, settle_time=0.0)
    assert len(steps) == 1
    np.testing.assert_allclose(steps[0].target.position, [0.0, -WIDTH / 2, 0.0])


def test_foothold_height_comes_from_the_terrain(robot):
    terrain = Terrain((TerrainBox("platform", (0.65, 0.0), (0.5, 1.0), 0.125),))
    cmds = [StepCommand(length=0.55), StepCommand(length=0.0)]
    steps = plan_steps(cmds, terrain, robot, _feet(), "right", WIDTH)
    assert steps[0].target.position[2] == pytest.approx(0.125)
    assert steps[0].height_change == pytest.approx(0.125)
    assert steps[1].target.position[2] == pytest.approx(0.125)


def test_sole_straddling_an_edge_is_infeasible_with_step_time_and_heights(robot):
    terrain = Terrain((TerrainBox("platform", (0.8, 0.0), (0.5, 1.0), 0.1),))  # edge at x = 0.55
    cmds = [StepCommand(length=0.3), StepCommand(length=0.3)]  # second foothold spans x 0.54 .. 0.80
    with pytest.raises(InfeasibleStep) as info:
        plan_steps(cmds, terrain, robot, _feet(), "right", WIDTH)
    err = info.value
    assert err.step == 1
    assert err.values == {"z_min": 0.0, "z_max": 0.1}
    assert "straddles" in str(err)
    steps = plan_steps(cmds[:1], terrain, robot, _feet(), "right", WIDTH)
    assert err.t == pytest.approx(steps[0].t_end + 0.08 + 0.64)


def test_step_longer_than_reach_is_infeasible(robot):
    limit = 0.65 * robot.leg_length_max
    plan_steps([StepCommand(length=limit - 1e-3)], Terrain(), robot, _feet(), "right", WIDTH)
    with pytest.raises(InfeasibleStep, match="longer") as info:
        plan_steps(
            [StepCommand(length=0.1), StepCommand(length=limit + 1e-3)],
            Terrain(),
            robot,
            _feet(),
            "right",
            WIDTH,
        )
    assert info.value.step == 1


def test_step_higher_than_reach_is_infeasible(robot):
    terrain = Terrain((TerrainBox("wall", (1.0, 0.0), (1.2, 1.0), 0.25),))
    with pytest.raises(InfeasibleStep, match="higher") as info:
        plan_steps([StepCommand(length=0.5)], terrain, robot, _feet(), "right", WIDTH)
    assert info.value.step == 0
    assert info.value.values["height_change"] == pytest.approx(0.25)


@pytest.mark.parametrize(
    ("field", "value"),
    [("duration", 0.0), ("double_support_share", 1.0), ("clearance", -0.01), ("turn", 1.0)],
)
def test_bad_command_values_are_infeasible(robot, field, value):
    cmd = StepCommand(length=0.2, **{field: value})
    with pytest.raises(InfeasibleStep):
        plan_steps([cmd], Terrain(), robot, _feet(), "left", WIDTH)


def test_crossing_lateral_command_is_infeasible(robot):
    with pytest.raises(InfeasibleStep, match="cross"):
        plan_steps([StepCommand(length=0.2, lateral=-0.1)], Terrain(), robot, _feet(), "left", WIDTH)


def test_bad_side_and_missing_foot_raise_planning_error(robot):
    with pytest.raises(PlanningError, match="first_swing"):
        plan_steps([], Terrain(), robot, _feet(), "middle", WIDTH)
    with pytest.raises(PlanningError, match="right"):
        plan_steps([], Terrain(), robot, {"left": _feet()["left"]}, "left", WIDTH)


def test_initial_foot_off_the_terrain_is_infeasible(robot):
    with pytest.raises(InfeasibleStep, match="initial"):
        plan_steps([], Terrain(), robot, _feet(z=0.05), "left", WIDTH)


def _min_lateral_gap(step, robot) -> float:
    """Gap between the stance sole's inner edge and the nearest corner of the landed swing sole [m]."""
    stance = step.start[step.stance_side]
    c, s = np.cos(stance.yaw), np.sin(stance.yaw)
    corners = sole_points(robot, 2, 2)
    cy, sy = np.cos(step.target.yaw), np.sin(step.target.yaw)
    world = step.target.position[:2] + corners @ np.array([[cy, sy], [-sy, cy]])
    lateral = (world - stance.position[:2]) @ np.array([-s, c])
    sign = 1.0 if step.swing_side == "left" else -1.0
    return float(np.min(sign * lateral)) - robot.foot_width / 2


@pytest.mark.parametrize("first_swing", ["left", "right"])
def test_turning_steps_keep_the_feet_apart(robot, first_swing):
    limits = StepLimits.from_robot(robot)
    turn = 0.9 * limits.max_turn
    steps = plan_steps(
        [StepCommand(length=0.1, turn=turn)] * 6, Terrain(), robot, _feet(), first_swing, WIDTH
    )
    gaps = [_min_lateral_gap(s, robot) for s in steps]
    assert len(gaps) == 7
    assert min(gaps) >= limits.min_foot_gap - 1e-12
    # The outer (right) foot turning in gets widened; the inner (left) foot opening keeps the nominal width.
    widened = [s for s in steps[:-1] if s.swing_side == "right"]
    assert widened and all(abs(_min_lateral_gap(s, robot) - limits.min_foot_gap) < 1e-9 for s in widened)
    total_turn = steps[-1].target.yaw
    assert total_turn == pytest.approx(6 * turn)


def test_limits_derive_from_the_robot(robot):
    limits = StepLimits.from_robot(robot)
    assert limits.max_length == pytest.approx(0.65 * 0.88)
    assert 0.2 <= limits.max_height_change <= 0.21
    assert 0.3 < limits.max_turn < 0.5


def test_the_cached_sole_grid_equals_a_fresh_one_and_follows_the_foot(robot):
    """sole_points is cached by the foot's dimensions (the swing checks ask for it every time)."""
    for n_x, n_y, inflate in ((9, 5, 0.0), (2, 2, 0.0), (9, 5, 0.01)):
        grid = sole_points(robot, n_x, n_y, inflate)
        x = np.linspace(-robot.heel_length - inflate, robot.toe_axis_x + robot.toe_length + inflate, n_x)
        y = np.linspace(-0.5 * robot.foot_width - inflate, 0.5 * robot.foot_width + inflate, n_y)
        gx, gy = np.meshgrid(x, y, indexing="ij")
        np.testing.assert_array_equal(grid, np.stack([gx.ravel(), gy.ravel()], axis=-1))
        assert not grid.flags.writeable
    longer = dataclasses.replace(robot, heel_length=robot.heel_length + 0.05)
    assert sole_points(longer)[:, 0].min() == pytest.approx(sole_points(robot)[:, 0].min() - 0.05)

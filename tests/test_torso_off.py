"""The "off" method: quintic per step to H, H searched on the full 3-D model (whole-body IK on the CoM)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from torso_contexts import NOMINAL_HEIGHT, walk_context

from lola_sim.simulation.planner_only import plan_walk
from lola_sim.world.scenario import load_scenario
from planners.errors import ConfigError
from planners.evaluation import sample_weights
from planners.generator import stand_torso_height
from planners.ik import WholeBodyIK
from planners.torso import make_strategy
from planners.torso.off import FinalHeightCost, OffConfig, OffStrategy
from planners.torso.on import OnConfig

FLAT = ([0.0, 0.0, 0.35, 0.7, 1.05, 1.4], [0.0] * 6)
UP = ([0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.0, 0.0, 0.125, 0.125, 0.125, 0.125])


@pytest.fixture(scope="module")
def strategy() -> OffStrategy:
    return OffStrategy()


@pytest.fixture(params=["flat", "up"])
def context(request, robot):
    xs, zs = {"flat": FLAT, "up": UP}[request.param]
    z0 = 0.5 * (zs[1] + zs[2]) + NOMINAL_HEIGHT - 0.04  # start reachable (below z_max)
    return walk_context(robot, xs, zs, first=1, heel_off=0.2, z0=z0)


def test_each_step_ends_at_its_final_height_at_rest(strategy, context):
    plan = strategy.plan(context)
    finals = plan.diagnostics["final_heights"]
    assert finals.size == len(context.steps)
    for step, height in zip(context.steps, finals, strict=True):
        assert plan.z_b(step.t_end) == pytest.approx(height, abs=1e-9)
        assert plan.z_b(step.t_end, 1) == pytest.approx(0.0, abs=1e-9)
        assert plan.z_b(step.t_end, 2) == pytest.approx(0.0, abs=1e-9)


def test_plan_joins_the_initial_state_c2(strategy, context):
    moved = dataclasses.replace(
        context,
        initial=dataclasses.replace(
            context.initial,
            velocity=context.initial.velocity + np.array([0.0, 0.0, 0.05]),
            acceleration=context.initial.acceleration + np.array([0.0, 0.0, 0.4]),
        ),
    )
    z_b = strategy.plan(moved).z_b
    state = (moved.initial.position[2], moved.initial.velocity[2], moved.initial.acceleration[2])
    for nu in range(3):
        assert z_b(moved.t_start, nu) == pytest.approx(state[nu], abs=1e-9)


def test_chosen_height_is_the_best_candidate_and_beats_both_ends_of_the_range(strategy, context, robot):
    plan = strategy.plan(context)
    d, r = plan.diagnostics, plan.report
    low, top = d["search_range"]
    height = d["final_heights"][0]
    assert low <= height <= top
    assert r.cost_final == pytest.approx(d["candidates"][:, 1].min())
    assert r.evaluations >= 3 and r.ik_residual_max < 1e-3
    floor = (d["t"], d["z_floor"])
    cost = FinalHeightCost(context, WholeBodyIK(robot), _state(context), strategy.config, floor)
    best = cost(height)
    assert best == pytest.approx(r.cost_final, rel=1e-3)
    assert best <= cost(low) and best <= cost(top)


def _state(context) -> tuple[float, float, float]:
    i = context.initial
    return float(i.position[2]), float(i.velocity[2]), float(i.acceleration[2])


def test_ik_on_the_three_mass_com_puts_the_torso_point_near_the_candidate_height(context, robot):
    """The IK tracks the superposed CoM; the full model's torso point then lands near z_b (a few cm)."""
    ik = WholeBodyIK(robot)
    cost = FinalHeightCost(context, ik, _state(context), OffConfig())
    height = float(context.initial.position[2])
    cost(height)
    z_torso = np.array([ik.kinematics.torso_point(q)[2] for q in cost.configurations])
    assert np.max(np.abs(z_torso - cost.z_b(height))) < 0.03


def test_a_given_final_torso_height_is_used_without_search(strategy, context):
    first = dataclasses.replace(context.steps[0], final_torso_height=NOMINAL_HEIGHT - 0.02)
    given = dataclasses.replace(context, steps=(first, *context.steps[1:]))
    plan = strategy.plan(given)
    assert plan.report.status == "given" and plan.report.evaluations == 0
    assert plan.z_b(first.t_end) == pytest.approx(NOMINAL_HEIGHT - 0.02, abs=1e-9)


def test_in_real_time_mode_a_spent_time_budget_keeps_the_best_candidate_so_far(robot):
    context = dataclasses.replace(walk_context(robot, *FLAT, first=1), real_time=True)
    plan = OffStrategy(OffConfig(max_time=1e-6)).plan(context)
    d = plan.diagnostics
    assert plan.report.status == "max_time" and plan.report.evaluations == 1
    assert d["final_heights"][0] == pytest.approx(d["candidates"][0, 0])


def test_outside_real_time_mode_only_the_candidate_budget_stops_the_search(robot):
    context = walk_context(robot, *FLAT, first=1)
    plan = OffStrategy(OffConfig(max_time=1e-6, max_candidates=3)).plan(context)
    assert plan.report.status == "max_candidates" and plan.report.evaluations == 3
    assert plan.report.cost_final == min(plan.diagnostics["candidates"][:, 1])


def test_diagnostics_carry_the_2d_bounds_and_angles_for_the_recording(strategy, context):
    plan = strategy.plan(context)
    d = plan.diagnostics
    assert d["z_min"].shape == d["z_max"].shape == d["t"].shape
    assert len(d["q_2d"]) == 6 and plan.method == "off" and plan.solve_time > 0.0


def test_options_become_the_config_and_bad_values_raise_config_error():
    assert make_strategy("off", dt=0.05).config.dt == 0.05
    with pytest.raises(ConfigError, match="max_candidates"):
        OffConfig(max_candidates=0)
    with pytest.raises(ConfigError, match="w_floor"):
        OffConfig(w_floor=-1.0)
    with pytest.raises(ConfigError, match="unknown option"):
        make_strategy("off", height=1.0)


def test_the_floor_term_adds_exactly_its_weighted_squared_distance_below_the_floor(context, robot):
    cfg = OffConfig(w_floor=OnConfig().w_floor)
    state = _state(context)
    floor_t = np.linspace(context.t_start, context.t_end, 50)
    floor_z = np.full(floor_t.size, float(context.initial.position[2]) + 0.02)
    plain = FinalHeightCost(context, WholeBodyIK(robot), state, cfg)
    floored = FinalHeightCost(context, WholeBodyIK(robot), state, cfg, (floor_t, floor_z))
    checked = 0
    for height in (floor_z[0] - 0.05, floor_z[0] + 0.01):
        below = np.maximum(np.interp(plain.t, floor_t, floor_z) - plain.z_b(height), 0.0)
        expected = cfg.w_floor * float(sample_weights(plain.t) @ below**2)
        assert floored(height) - plain(height) == pytest.approx(expected, rel=1e-6, abs=1e-9)
        checked += int(expected > 0.0)
    assert checked >= 1


def _steady_height_offsets(walk, robot) -> np.ndarray:
    """Mean z_b above the mean foothold height minus the standing height, per steady 0.3 m step [m]."""
    nominal = stand_torso_height(robot)
    means = []
    for pattern in walk.patterns[2:-2]:  # the steady 0.3 m steps
        step = pattern.steps[0]
        t = np.linspace(step.t_start, step.t_end, 50)
        feet = 0.5 * (step.start[step.stance_side].position[2] + step.target.position[2])
        means.append(float(np.mean(np.asarray(pattern.torso_point(t))[:, 2] - feet - nominal)))
    return np.array(means)


@pytest.fixture(scope="module")
def floored_flat_offsets(robot) -> np.ndarray:
    """:func:`_steady_height_offsets` of flat_walk planned with off and on's height floor."""
    walk = plan_walk(load_scenario("flat_walk"), "off", torso_options={"w_floor": OnConfig().w_floor})
    return _steady_height_offsets(walk, robot)


def test_with_the_height_floor_a_flat_walk_with_off_stays_near_the_nominal_height(floored_flat_offsets):
    means = floored_flat_offsets
    assert means.size >= 6 and abs(means.mean()) < 0.04, means  # a few cm
    assert abs(means[-3:].mean() - means[:3].mean()) < 0.005, means


def test_without_the_floor_off_sinks_below_the_floored_height_as_the_papers_former_method(
    robot, floored_flat_offsets
):
    assert OffConfig().w_floor == 0.0
    plain = _steady_height_offsets(plan_walk(load_scenario("flat_walk"), "off"), robot)
    floored = floored_flat_offsets
    assert plain.size == floored.size >= 6
    assert plain.mean() < floored.mean() - 0.02, (plain, floored)  # the joint-velocity cost pulls z_b down


def test_options_given_as_text_take_the_field_types_and_bad_ones_name_the_type_allowed():
    config = make_strategy("off", w_floor="1e4", max_candidates="3").config
    assert config.w_floor == 1e4 and isinstance(config.w_floor, float)
    assert config.max_candidates == 3 and isinstance(config.max_candidates, int)
    assert make_strategy("off", w_floor=2).config.w_floor == 2.0
    cases = (
        ({"w_floor": True}, "a finite number"),
        ({"max_candidates": 2.5}, "an integer"),
        ({"w_floor": "inf"}, "a finite number"),
    )
    for options, allowed in cases:
        with pytest.raises(ConfigError, match=f"allowed: {allowed}"):
            make_strategy("off", **options)

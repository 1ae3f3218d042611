"""The "on" method: initial solution (eqs. 4-6), cost gradient (eq. 7), SLSQP result, C2 join, options."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from torso_contexts import NOMINAL_HEIGHT, walk_context

from lola_sim.simulation.planner_only import plan_walk
from lola_sim.world.scenario import load_scenario
from planners.errors import ConfigError, PlanningError
from planners.generator import stand_torso_height
from planners.robot import describe_robot
from planners.torso import make_strategy
from planners.torso.on import (
    OnConfig,
    OnStrategy,
    height_floor,
    landing_weight,
    nominal_reference,
    top_knee_reserve,
)

FLAT = ([0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.0] * 6)
LONG = ([0.0, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5], [0.0] * 7)
UP = ([0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.0, 0.0, 0.125, 0.125, 0.125, 0.125])
DOWN = ([0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.125, 0.125, 0.0, 0.0, 0.0, 0.0])
CASES = {
    "flat": (FLAT, 0, 0.0),
    "long": (LONG, 1, 0.25),
    "up": (UP, 0, 0.25),
    "up_trailing": (UP, 1, 0.0),
    "down": (DOWN, 0, 0.25),
    "down_trailing": (DOWN, 1, 0.0),
}


def _deep_context(robot, drop=0.2, lower=0.0):
    """A step down by ``drop`` [m] with 0.35 m steps, then level (the landing weight's case)."""
    zs = [drop, drop, 0.0, 0.0, 0.0, 0.0]
    z0 = drop + NOMINAL_HEIGHT - lower
    return walk_context(robot, [0.0, 0.0, 0.35, 0.7, 1.0, 1.3], zs, heel_off=0.25, z0=z0)


def _context(robot, name, lower=0.0):
    (xs, zs), first, heel = CASES[name]
    z0 = 0.5 * (zs[first] + zs[first + 1]) + NOMINAL_HEIGHT - lower
    return walk_context(robot, xs, zs, first=first, heel_off=heel, z0=z0)


@pytest.mark.parametrize("name", ["flat", "up", "down"])
def test_initial_solution_satisfies_eqs_4_to_6(robot, name):
    strategy = OnStrategy()
    context = _context(robot, name)
    problem = strategy.setup(context)
    z = problem.spline.ppoly(problem.p_init)
    t = problem.inputs.t
    cfg = strategy.config
    # The first step starts next to the stance foot (previous length 0): eq. (6) "else" branch;
    # the second repeats the first's length and height on the flat walk: eq. (6) "same" branch.
    same = {"flat": [False, True], "up": [False, False], "down": [False, False]}[name]
    for step, t1, repeat in zip(context.steps, problem.t1, same, strict=True):
        i0, i3 = np.searchsorted(t, [step.t_start, step.t_end])
        dz_max = problem.z_max[i3] - problem.z_max[i0]
        p_tune = cfg.p_tune_down if step.height_change < -cfg.level_tolerance else cfg.p_tune_up
        assert z(t1, 1) == pytest.approx(dz_max / step.duration * p_tune, abs=1e-9)  # eq. (4)
        assert z(step.t_end) - z(step.t_start) == pytest.approx(dz_max, abs=1e-9)  # eq. (5)
        expected_slope = z(step.t_start, 1) if repeat else 0.0
        assert z(step.t_end, 1) == pytest.approx(expected_slope, abs=1e-9)  # eq. (6)


def _check_gradient(problem, shift: float, rng) -> tuple[int, int]:
    """Compare the cost gradient with central differences at random points ``p_init + shift + noise``.

    Only where the cost is smooth: no sample within 2 mm of a leg's stretched height (there q1 ~ sqrt).
    Returns (points checked, points with H_zm active).
    """
    stretched = problem.model.hip_height_bounds(problem.inputs)[0] + problem.model.hip_drop
    eps, checked, above = 1e-6, 0, 0
    for _ in range(20):
        p = problem.p_init + shift + 0.01 * rng.standard_normal(problem.p_init.size)
        z = problem.z_map(p)
        if np.min(np.abs(z - stretched)) < 2e-3:
            continue
        _, gradient = problem.cost(p)
        numeric = np.array(
            [
                (problem.cost(p + eps * e)[0] - problem.cost(p - eps * e)[0]) / (2 * eps)
                for e in np.eye(p.size)
            ]
        )
        np.testing.assert_allclose(gradient, numeric, rtol=1e-4, atol=1e-5 * np.abs(numeric).max())
        checked += 1
        above += bool(np.any(z > problem.z_max))
    return checked, above


@pytest.mark.parametrize("name", list(CASES))
def test_cost_gradient_matches_finite_differences(robot, name):
    problem = OnStrategy().setup(_context(robot, name, lower=0.05))
    checked, _ = _check_gradient(problem, -0.03, np.random.default_rng(7))
    assert checked >= 3


@pytest.mark.parametrize("name", ["flat", "up", "down"])
def test_cost_gradient_matches_finite_differences_above_z_max(robot, name):
    """z_b above z_max throughout: the limiting leg is clipped stretched and H_zm is active."""
    problem = OnStrategy().setup(_context(robot, name, lower=-0.25))
    checked, above = _check_gradient(problem, 0.3, np.random.default_rng(8))
    assert checked >= 3 and above == checked


@pytest.mark.parametrize("name", list(CASES))
def test_optimized_cost_never_exceeds_the_initial_solution(robot, name):
    context = _context(robot, name)
    plan = OnStrategy().plan(context)
    r = plan.report
    assert r.evaluations > 1 and plan.solve_time > 0.0
    # Re-evaluate eq. (7) independently of the optimizer's bookkeeping: on a fresh problem, at the parameters
    # that reproduce the returned z_b and at the initial solution of eqs. (4)-(6).
    problem = OnStrategy().setup(context)
    z_map = problem.z_map
    returned = plan.z_b(problem.inputs.t)
    params, *_ = np.linalg.lstsq(z_map.matrix, returned - z_map.offset, rcond=None)
    assert np.abs(z_map(params) - returned).max() < 1e-9  # the returned z_b is a point of the spline space
    cost_returned, cost_initial = problem.cost(params)[0], problem.cost(problem.p_init)[0]
    assert cost_returned == pytest.approx(r.cost_final, rel=1e-9)
    assert cost_initial == pytest.approx(r.cost_initial, rel=1e-9)
    assert cost_returned <= cost_initial


def test_in_real_time_mode_a_spent_time_budget_still_returns_a_plan_no_worse_than_the_start(robot):
    context = dataclasses.replace(_context(robot, "up"), real_time=True)
    plan = OnStrategy(OnConfig(max_time=1e-6)).plan(context)
    r = plan.report
    assert r.status == "maxtime_reached"
    assert r.cost_final <= r.cost_initial
    assert np.all(np.isfinite(plan.z_b(plan.diagnostics["t"])))


def test_outside_real_time_mode_the_time_cap_does_not_stop_the_optimization(robot):
    context = _context(robot, "up")
    capped = OnStrategy(OnConfig(max_time=1e-6)).plan(context).report
    free = OnStrategy().plan(context).report
    assert capped.status == free.status != "maxtime_reached"
    assert capped.evaluations == free.evaluations > 1
    assert capped.cost_final == free.cost_final  # bit for bit: the cap is not consulted


def test_a_spent_evaluation_budget_returns_the_best_point_no_worse_than_the_start(robot):
    r = OnStrategy(OnConfig(max_evaluations=3)).plan(_context(robot, "up")).report
    assert r.status == "maxeval_reached" and r.evaluations == 1 + 3  # the initial solution, then 3
    assert r.cost_final <= r.cost_initial


def test_optimization_lowers_the_cost_of_stepping_up(robot):
    r = OnStrategy().plan(_context(robot, "up")).report
    assert r.cost_final < 0.9 * r.cost_initial


@pytest.mark.parametrize("name", ["flat", "down_trailing"])
def test_plan_joins_the_initial_state_c2(robot, name):
    context = _context(robot, name)
    context = dataclasses.replace(
        context,
        initial=dataclasses.replace(
            context.initial,
            velocity=context.initial.velocity + np.array([0.0, 0.0, 0.04]),
            acceleration=context.initial.acceleration + np.array([0.0, 0.0, -0.3]),
        ),
    )
    z_b = OnStrategy().plan(context).z_b
    for nu in range(3):
        expected = [context.initial.position, context.initial.velocity, context.initial.acceleration][nu][2]
        assert z_b(context.t_start, nu) == pytest.approx(expected, abs=1e-9)


def test_stepping_down_where_the_bounds_cross_gives_a_finite_plan(robot):
    """A long step down from a 12.5 cm platform: no height satisfies the 2-D limits for a while."""
    xs, zs = [0.0, 0.0, 0.55, 1.1, 1.65, 2.2], [0.125, 0.125, 0.0, 0.0, 0.0, 0.0]
    context = walk_context(robot, xs, zs, first=1)
    plan = OnStrategy().plan(context)
    d = plan.diagnostics
    assert np.any(d["z_min"] > d["z_max"])
    assert np.all(np.isfinite(plan.z_b(d["t"])))
    assert all(np.all(np.isfinite(v)) for v in d["q_2d"].values())
    r = plan.report
    assert np.isfinite(r.cost_final) and r.cost_final <= r.cost_initial


def test_control_points_follow_the_z_max_minimum_near_lift_off_up_and_touch_down_down(robot):
    strategy = OnStrategy()
    for name, after_mid in (("up", False), ("down", True)):
        problem = strategy.setup(_context(robot, name))
        step = _context(robot, name).steps[0]
        t1 = problem.t1[0]
        assert (t1 > step.mid_single_support) is after_mid
        event = step.t_touchdown if after_mid else step.t_liftoff
        assert abs(t1 - event) < 0.25 * step.duration
        knots = problem.spline.knots
        assert knots.size == 3 * len(_context(robot, name).steps) + 1 and np.all(np.diff(knots) > 0)


def test_flat_walking_is_highest_in_single_support(robot):
    """The paper's fast-walking result: the optimized height resembles the human cosine oscillation."""
    context = _context(robot, "long")
    z_b = OnStrategy().plan(context).z_b
    rise = [z_b(s.mid_single_support) - 0.5 * (z_b(s.t_start) + z_b(s.t_end)) for s in context.steps]
    assert min(rise) > 0.002, rise


def test_diagnostics_and_report_hold_what_the_recorder_and_benchmarks_read(robot):
    plan = make_strategy("on").plan(_context(robot, "flat"))
    d = plan.diagnostics
    for key in ("t", "z_min", "z_max", "q_2d", "z_init"):
        assert key in d, key
    row = plan.report.row()  # one cycle of the result's torso_height_cycles: on's five numbers, in order
    assert list(row) == ["cost_initial", "cost_final", "status", "evaluations", "optimize_time"]
    assert isinstance(row["status"], str) and row["evaluations"] > 1
    assert 0.0 < row["optimize_time"] <= plan.solve_time
    n = d["t"].size
    assert d["z_min"].shape == d["z_max"].shape == d["z_init"].shape == (n,)
    assert set(d["q_2d"]) == {
        f"{s}_{j}" for s in ("left", "right") for j in ("hip_pitch", "knee", "ankle_pitch")
    }
    assert plan.method == "on"


def test_options_become_the_config_and_unknown_options_raise_config_error():
    strategy = make_strategy("on", max_time=0.1, p_tune_up=2.0)
    assert strategy.config.max_time == 0.1 and strategy.config.p_tune_up == 2.0
    with pytest.raises(ConfigError, match="p_tune_up"):
        make_strategy("on", ptune=1.0)
    with pytest.raises(ConfigError, match="dt"):
        OnConfig(dt=0.0)


def test_an_initial_state_off_the_horizon_start_raises_planning_error(robot):
    context = _context(robot, "flat")
    moved = dataclasses.replace(
        context, initial=dataclasses.replace(context.initial, t=context.t_start + 0.1)
    )
    with pytest.raises(PlanningError, match="initial state"):
        OnStrategy().plan(moved)


def test_a_huge_initial_cost_is_still_optimized(robot):
    """NLopt's bounded SLSQP stops after one evaluation on gradients ~1e6 unless the cost is scaled."""
    cfg = OnConfig(max_acceleration=0.2, w_acceleration_limit=1e8)
    r = OnStrategy(cfg).plan(_context(robot, "up")).report
    assert r.cost_initial > 1e5
    assert r.evaluations > 5 and r.cost_final < 0.2 * r.cost_initial


@pytest.mark.parametrize("name", ["up", "down"])
def test_cost_gradient_matches_finite_differences_with_every_extra_term(robot, name):
    cfg = OnConfig(w_acceleration=0.5, max_acceleration=0.3)
    problem = OnStrategy(cfg).setup(_context(robot, name, lower=0.05))
    acc = problem.cost.acceleration_map(problem.p_init)
    assert np.abs(acc).max() > cfg.max_acceleration  # the soft bound is active at the check points
    assert np.any(problem.z_map(problem.p_init - 0.03) < problem.z_floor)  # and so is the floor
    checked, _ = _check_gradient(problem, -0.03, np.random.default_rng(9))
    assert checked >= 3


@pytest.mark.parametrize("name", list(CASES))
def test_vertical_acceleration_stays_near_its_soft_bound(robot, name):
    cfg = OnConfig()
    plan = OnStrategy(cfg).plan(_context(robot, name))
    t = np.linspace(plan.diagnostics["t"][0], plan.diagnostics["t"][-1], 500)
    assert np.abs(plan.z_b(t, 2)).max() < cfg.max_acceleration + 0.5
    assert np.all(plan.z_b(t, 2) > -9.81)  # the feet stay loaded


def test_height_floor_is_the_nominal_capped_by_the_knee_reserve(robot):
    context = _context(robot, "up")
    cfg = OnConfig()
    problem = OnStrategy(cfg).setup(context)
    t = problem.inputs.t
    nominal = nominal_reference(context.steps, t, context.nominal_height)
    reserve = problem.model.z_at_knee(problem.inputs, cfg.floor_knee)
    np.testing.assert_allclose(problem.z_floor, np.minimum(nominal, reserve), atol=1e-12)
    np.testing.assert_allclose(
        problem.z_floor,
        height_floor(problem.model, problem.inputs, context.steps, context.nominal_height, cfg.floor_knee),
    )
    assert np.all(problem.z_floor < problem.z_max)


def test_floor_weight_holds_the_height_up_where_eq_7_alone_sinks(robot):
    context = _context(robot, "long")
    t = np.linspace(context.t_start, context.t_end, 200)

    def below_floor(w: float) -> float:
        plan = OnStrategy(OnConfig(w_floor=w)).plan(context)
        d = plan.diagnostics
        return float(np.mean(np.maximum(np.interp(t, d["t"], d["z_floor"]) - plan.z_b(t), 0.0)))

    alone, held = below_floor(0.0), below_floor(OnConfig().w_floor)
    assert alone > 0.01  # eq. (7) alone: more than 1 cm below the floor on average
    assert held < 0.3 * alone


def problem_steps(robot):
    return _context(robot, "flat").steps


def test_stance_leg_in_single_support_keeps_the_larger_knee_reserve(robot):
    cfg = OnConfig()
    steps = problem_steps(robot)
    t = np.linspace(steps[0].t_start, steps[-1].t_end, 401)
    knee = top_knee_reserve(steps, t, cfg)
    for step in steps:
        alone = (t >= step.t_liftoff) & (t <= step.t_touchdown)
        stance, swing = ("left", "right").index(step.stance_side), ("left", "right").index(step.swing_side)
        assert np.all(knee[stance, alone] == cfg.top_knee_single_support)
        assert np.all(knee[swing, alone] == cfg.top_knee)
    both = np.ones(t.shape, bool)
    for step in steps:
        both &= ~((t >= step.t_liftoff) & (t <= step.t_touchdown))
    assert both.any() and np.all(knee[:, both] == cfg.top_knee)
    # The larger reserve lowers the bound where it acts and nowhere else.
    problem = OnStrategy(cfg).setup(_context(robot, "flat"))
    z_single = problem.model.z_at_knee(problem.inputs, top_knee_reserve(steps, problem.inputs.t, cfg))
    z_plain = problem.model.z_at_knee(problem.inputs, cfg.top_knee)
    assert np.all(z_single <= z_plain + 1e-12) and np.any(z_single < z_plain - 1e-3)


def test_z_max_penalty_starts_at_the_knee_reserve_below_the_stretched_leg(robot):
    cfg = OnConfig(w_velocity=0.0, w_joint_limit=0.0, w_floor=0.0, w_acceleration_limit=0.0)
    problem = OnStrategy(cfg).setup(_context(robot, "flat"))
    z_top = problem.model.z_at_knee(
        problem.inputs, top_knee_reserve(problem_steps(robot), problem.inputs.t, cfg)
    )
    weights, between = problem.cost.weights, 0
    for shift in np.linspace(-0.02, 0.06, 9):
        p = problem.p_init + shift
        z = problem.z_map(p)
        expected = cfg.w_z_max * np.sum(weights * np.maximum(z - z_top, 0.0) ** 2)
        assert problem.cost(p)[0] == pytest.approx(expected, rel=1e-9, abs=1e-12)
        between += int(np.any((z > z_top) & (z < problem.z_max)))
    assert between >= 2


def test_a_ten_step_flat_walk_stays_near_the_nominal_height_without_drifting(robot):
    step_means = _steady_step_heights("flat_walk", "on")
    assert abs(np.mean(step_means)) < 0.04, step_means  # a few cm (eq. 7 alone: 8 cm)
    assert abs(step_means[-3:].mean() - step_means[:3].mean()) < 0.005, step_means


def test_the_podium_plan_keeps_the_2d_joints_inside_their_limits_on_the_stairs(robot):
    """Stepping down the podium leaves a few mm between the back ankle's and the front knee's limits."""
    walk = plan_walk(load_scenario("podium"), "on")
    checked = 0
    for pattern in walk.patterns:
        d, step = pattern.torso_height.diagnostics, pattern.steps[0]
        executed = (d["t"] >= step.t_start) & (d["t"] <= step.t_end)
        z = np.asarray(pattern.torso_height.z_b(d["t"]))[executed]
        assert np.all(z >= d["z_min"][executed]) and np.all(z <= d["z_max"][executed])
        for side in ("left", "right"):
            ankle = d["q_2d"][f"{side}_ankle_pitch"][executed]
            knee = d["q_2d"][f"{side}_knee"][executed]
            lower = robot.software_limits.lower[robot.joint_index(f"{side}_ankle_pitch")]
            assert ankle.min() > lower - np.deg2rad(0.5), (step.index, side)
            assert knee.min() > np.deg2rad(5.0), (step.index, side)
        checked += 1
    assert walk.failure is None and checked == len(walk.patterns) >= 12


def _steady_step_heights(scenario: str, method: str) -> np.ndarray:
    """Per steady step (all but the first two and the last two cycles): mean of z_b minus the nominal
    height above the mean foothold height [m], over the executed step."""
    walk = plan_walk(load_scenario(scenario), method)
    nominal = stand_torso_height(describe_robot())
    means = []
    for pattern in walk.patterns[2:-2]:
        step = pattern.steps[0]
        t = np.linspace(step.t_start, step.t_end, 50)
        feet = 0.5 * (step.start[step.stance_side].position[2] + step.target.position[2])
        means.append(float(np.mean(np.asarray(pattern.torso_point(t))[:, 2] - feet - nominal)))
    return np.array(means)


def test_nominal_reference_follows_the_footholds_up_a_platform(robot):
    context = _context(robot, "up_trailing")  # one foot up, the trailing foot steps up
    first, second = context.steps
    t = np.array([first.t_start, first.t_touchdown, second.t_touchdown])
    up = CASES["up_trailing"][0][1][2]
    expected = NOMINAL_HEIGHT + np.array([0.5 * up, 0.5 * up + 0.5 * first.height_change, up])
    np.testing.assert_allclose(nominal_reference(context.steps, t, NOMINAL_HEIGHT), expected, atol=1e-12)


def test_a_call_at_the_previous_point_returns_the_previous_result(robot):
    """SLSQP asks for the same point twice in a row; the cost answers from its last result, unchanged."""
    problem = OnStrategy().setup(_context(robot, "up"))
    p = problem.p_init
    first = problem.cost(p)
    again = problem.cost(p.copy())
    other = problem.cost(p + 0.01)
    back = problem.cost(p)
    assert problem.cost.evaluations == 4 and other[0] != first[0]
    for f, g in (again, back):
        assert f == first[0]
        np.testing.assert_array_equal(g, first[1])
    again[1][:] = 0.0  # a caller that writes into its gradient does not change the remembered one
    np.testing.assert_array_equal(problem.cost(p)[1], first[1])


@pytest.mark.parametrize(("drop", "share"), [(0.125, 0.0), (0.18, 0.0), (0.19, 0.5), (0.2, 1.0), (0.25, 1.0)])
def test_the_landing_weight_acts_before_a_deep_touch_down_only_growing_with_the_drop(robot, drop, share):
    """w_zm is w_z_max but over ``landing_window`` before the touch-down of a step down deeper than 18 cm,
    linearly with the drop up to ``w_z_max_landing`` at 20 cm (DESIGN_NOTES, "Stairs: the landing of a
    20 cm step down")."""
    cfg = OnConfig()
    context = _deep_context(robot, drop)
    t = np.arange(0.0, 1.6, 0.004)
    weight = landing_weight(context.steps, t, cfg)
    # The leading foot lands ``drop`` below the stance foot; the trailing one then lands beside it (level).
    down, beside = context.steps
    assert down.height_change == beside.height_change == pytest.approx(-drop)
    window = (t >= down.t_touchdown - cfg.landing_window) & (t <= down.t_touchdown)
    assert np.all(weight[~window] == cfg.w_z_max)
    expected = cfg.w_z_max + share * (cfg.w_z_max_landing - cfg.w_z_max)
    np.testing.assert_allclose(weight[window], expected, rtol=1e-4)
    # The problem carries it only where it differs (otherwise the arithmetic of a uniform w_zm).
    problem = OnStrategy(cfg).setup(context)
    assert (problem.cost.z_max_weight is None) == (share == 0.0)


def test_the_landing_weight_enters_the_cost_and_its_gradient(robot):
    cfg = OnConfig(w_velocity=0.0, w_joint_limit=0.0, w_floor=0.0, w_acceleration_limit=0.0)
    context = _deep_context(robot)
    problem = OnStrategy(cfg).setup(context)
    t, weights = problem.inputs.t, problem.cost.weights
    weight = landing_weight(context.steps, t, cfg)
    assert weight.max() == cfg.w_z_max_landing
    z_top = problem.cost.z_max
    for shift in (0.0, 0.02, 0.05):
        p = problem.p_init + shift
        expected = np.sum(weight * weights * np.maximum(problem.z_map(p) - z_top, 0.0) ** 2)
        assert problem.cost(p)[0] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    above_everywhere = OnStrategy().setup(_deep_context(robot, lower=-0.25))
    checked, above = _check_gradient(above_everywhere, 0.3, np.random.default_rng(9))
    assert checked >= 3 and above == checked


def test_the_landing_weight_fields_are_checked():
    with pytest.raises(ConfigError, match="landing_drop"):
        OnConfig(landing_drop=0.2, landing_drop_full=0.18)
    with pytest.raises(ConfigError, match="w_z_max_landing"):
        OnConfig(w_z_max_landing=-1.0)

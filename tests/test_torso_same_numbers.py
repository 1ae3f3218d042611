"""The shortcuts of the "on" torso stage (session 8) give the numbers of the straightforward code, to the bit.

Each reference below is the code the shortcut replaced (main at 90bdec5), kept here so that a later change
to either side that changes a last bit fails: the 2-D IK and its slopes, the cost of eq. (7) with every
term evaluated, z_min with both limit sets, the conditions of the initial solution one time at a time, the
2-D inputs leg by leg, the generator's torso yaw sampled again, and the diagnostics' joint angles solved
again at the best point (docs/DESIGN_NOTES.md, "Planning cycle: where the time goes (session 8)").
"""

from __future__ import annotations

import numpy as np
import pytest
from torso_contexts import NOMINAL_HEIGHT, walk_context

from lola_sim.simulation.planner_only import plan_walk
from lola_sim.world.scenario import load_scenario
from planners.pattern_tables import MeanYaw
from planners.robot import SIDES
from planners.torso.inputs2d import SagittalInputs, headings, sample_inputs
from planners.torso.model2d import Model2D
from planners.torso.on import OnStrategy, TorsoCost, _same_as_previous, initial_solution

FLAT = ([0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.0] * 6)
UP = ([0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.0, 0.0, 0.125, 0.125, 0.125, 0.125])
DOWN = ([0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.2, 0.2, 0.0, 0.0, 0.0, 0.0])
CASES = {"flat": (FLAT, 0.0), "up": (UP, 0.25), "down": (DOWN, 0.25)}
_EPS = 1e-9


def _context(robot, name, lower=0.0):
    (xs, zs), heel = CASES[name]
    return walk_context(robot, xs, zs, heel_off=heel, z0=0.5 * (zs[0] + zs[1]) + NOMINAL_HEIGHT - lower)


def _reference_solve(model: Model2D, inputs: SagittalInputs, z_b: np.ndarray):
    """Model2D._solve at 90bdec5: joint angles (3, 2, n) and slopes d q / d z_b."""
    l1, l2 = model.l1, model.l2
    h_x = inputs.h_x
    h_z = np.asarray(z_b)[None, :] - model.hip_drop - inputs.z_ankle
    h2 = h_x * h_x + h_z * h_z
    h = np.sqrt(h2)
    cosines = np.empty((2, *h.shape))
    c_alpha, c_gamma2 = cosines
    np.divide(l1 * l1 + l2 * l2 - h2, 2.0 * l1 * l2, out=c_alpha)
    np.divide(l1 * l1 + h2 - l2 * l2, 2.0 * l1 * h, out=c_gamma2)
    alpha, gamma2 = np.arccos(np.minimum(np.maximum(cosines, -1.0), 1.0))
    psi = np.arctan2(h_x, h_z)
    q = np.empty((3, *h.shape))
    q[0] = -gamma2 - psi
    q[1] = np.pi - alpha
    q[2] = inputs.foot_pitch - q[0] - q[1]
    inside_alpha, inside_gamma2 = np.abs(cosines) < 1.0
    sin_alpha, sin_gamma2 = np.sqrt(np.maximum(1.0 - cosines * cosines, _EPS))
    dh_dz = h_z / h
    dq1_dh = np.where(inside_alpha, -h / (l1 * l2 * sin_alpha), 0.0)
    dc_gamma2_dh = 1.0 / (2.0 * l1) - (l1 * l1 - l2 * l2) / (2.0 * l1 * h2)
    dgamma2_dh = np.where(inside_gamma2, -dc_gamma2_dh / sin_gamma2, 0.0)
    dq = np.empty_like(q)
    dq[0] = -dgamma2_dh * dh_dz + h_x / h2
    dq[1] = dq1_dh * dh_dz
    dq[2] = -dq[0] - dq[1]
    return q, dq


def _reference_evaluate(cost: TorsoCost, params: np.ndarray) -> tuple[float, np.ndarray]:
    """TorsoCost._evaluate at 90bdec5: every term evaluated, with Python-float operands."""
    cfg, weights, add = cost.cfg, cost.weights, np.add.reduce
    z = cost.z_map(params)
    q, dq_dz = _reference_solve(cost.model, cost.inputs, z)
    rate = (q[..., 1:] - q[..., :-1]) * cost.inv_dt
    f = cfg.w_velocity * add(rate * rate / cost.inv_dt, axis=None)
    g_rate = cost._rate_gain * rate
    g_q = np.empty_like(q)
    g_q[..., -1] = 0.0
    np.negative(g_rate, out=g_q[..., :-1])
    g_q[..., 1:] += g_rate
    over = np.maximum(q - cost._upper, 0.0) - np.maximum(cost._lower - q, 0.0)
    f += add(cost.limit_weight * over * over, axis=None)
    g_q += cost._limit_gain * over
    above = np.maximum(z - cost.z_max, 0.0)
    if cost.z_max_weight is None:
        f += cfg.w_z_max * add(weights * above * above)
    else:
        f += add(cost._z_max_weights * above * above)
    g_z = add(g_q * dq_dz, axis=(0, 1)) + cost._z_max_gain * above
    if cfg.w_floor > 0.0:
        below = np.maximum(cost.z_floor - z, 0.0)
        f += cfg.w_floor * add(weights * below * below)
        g_z -= cost._floor_gain * below
    gradient = cost._matrix_t @ g_z
    acc = cost.acceleration_map(params)
    excess = np.maximum(acc - cfg.max_acceleration, 0.0) + np.minimum(acc + cfg.max_acceleration, 0.0)
    g_acc = 2.0 * weights * (cfg.w_acceleration_limit * excess)
    f += cfg.w_acceleration_limit * add(weights * excess * excess)
    gradient += cost._acceleration_t @ g_acc
    return float(f), gradient


def _points(problem, rng):
    """The initial solution and points around it, up and down far enough for every term to act."""
    p = problem.p_init
    return [p, *(p + shift + 0.02 * rng.standard_normal(p.size) for shift in (-0.12, -0.03, 0.0, 0.03, 0.3))]


@pytest.mark.parametrize("name", list(CASES))
def test_the_joint_solver_gives_the_textbook_angles_and_slopes_to_the_bit(robot, name):
    problem = OnStrategy().setup(_context(robot, name))
    model, inputs = problem.model, problem.inputs
    solver = model.solver(inputs)
    clipped = 0
    for p in _points(problem, np.random.default_rng(3)):
        z = problem.z_map(p)
        q_ref, dq_ref = _reference_solve(model, inputs, z)
        q, dq = solver.angles_and_slopes(z)
        np.testing.assert_array_equal(q, q_ref)
        np.testing.assert_array_equal(dq, dq_ref)
        np.testing.assert_array_equal(solver.angles(z), q_ref)
        np.testing.assert_array_equal(model.joint_angles(inputs, z), q_ref)
        clipped += int(np.any(model.joint_angles(inputs, z)[1] == 0.0))  # a leg stretched: masked slopes
    assert clipped >= 1  # the masked path is covered too


def test_the_cost_without_its_zero_terms_is_the_full_cost_to_the_bit(robot):
    active = {"limits": set(), "z_max": set(), "acceleration": set()}
    for name in CASES:
        problem = OnStrategy().setup(_context(robot, name))
        cost = problem.cost
        for p in _points(problem, np.random.default_rng(4)):
            f_ref, g_ref = _reference_evaluate(cost, p)
            f, g = cost._evaluate(p)
            assert f == f_ref
            np.testing.assert_array_equal(g, g_ref)
            q = problem.model.joint_angles(problem.inputs, problem.z_map(p))
            z, acc = problem.z_map(p), cost.acceleration_map(p)
            active["limits"].add(bool(np.any(q > cost._upper) or np.any(q < cost._lower)))
            active["z_max"].add(bool(np.any(z > cost.z_max)))
            active["acceleration"].add(bool(np.any(np.abs(acc) > cost.cfg.max_acceleration)))
    assert all(seen == {True, False} for seen in active.values()), active  # each term left out and not


def test_the_best_evaluation_keeps_its_joint_angles_for_the_diagnostics(robot):
    strategy = OnStrategy()
    problem = strategy.setup(_context(robot, "up"))
    cost = problem.cost
    f_init = cost(problem.p_init)[0]
    assert cost.best[0] == f_init and np.array_equal(cost.best[1], problem.p_init)
    p_kept, f_kept, _ = strategy._optimize(cost, problem.p_init, f_init, -5.0, 5.0, False)
    assert f_kept < f_init and cost.best[0] == f_kept
    angles = strategy._best_angles(problem, p_kept)
    assert angles is cost.best[2]  # taken from the evaluation, not solved again
    np.testing.assert_array_equal(angles, problem.model.joint_angles(problem.inputs, problem.z_map(p_kept)))
    # Another point than the cost's best is solved again.
    other = strategy._best_angles(problem, problem.p_init)
    np.testing.assert_array_equal(
        other, problem.model.joint_angles(problem.inputs, problem.z_map(problem.p_init))
    )


@pytest.mark.parametrize("name", list(CASES))
def test_z_min_of_both_limit_sets_from_one_pass_equals_two_passes(robot, name):
    problem = OnStrategy().setup(_context(robot, name))
    model, inputs = problem.model, problem.inputs
    z_min, z_max, z_min_software = model.z_bounds_and_software_z_min(inputs)
    hardware, software = model.z_bounds(inputs), model.z_bounds(inputs, software=True)
    np.testing.assert_array_equal(z_min, hardware[0])
    np.testing.assert_array_equal(z_max, hardware[1])
    np.testing.assert_array_equal(z_min_software, software[0])
    np.testing.assert_array_equal(problem.z_min_software, software[0])


def _reference_initial_solution(spline, steps, t1, t, z_max, cfg):
    """initial_solution at 90bdec5: one linear map per condition and time."""
    rows, rhs = [], []

    def condition(time_a, nu, time_b=None, value=0.0):
        a = spline.linear_map(np.array([time_a]), nu)
        row, offset = a.matrix[0], a.offset[0]
        if time_b is not None:
            b = spline.linear_map(np.array([time_b]), nu)
            row, offset = row - b.matrix[0], offset - b.offset[0]
        rows.append(row)
        rhs.append(value - offset)

    for step, time1 in zip(steps, t1, strict=True):
        i0, i3 = np.searchsorted(t, [step.t_start, step.t_end])
        dz_max = float(z_max[i3] - z_max[i0])
        down = step.height_change < -cfg.level_tolerance
        p_tune = cfg.p_tune_down if down else cfg.p_tune_up
        condition(time1, 1, value=dz_max / step.duration * p_tune)
        condition(step.t_end, 0, step.t_start, value=dz_max)
        if _same_as_previous(step, cfg.same_step_tolerance):
            condition(step.t_end, 1, step.t_start)
        else:
            condition(step.t_end, 1)
    return spline.solve_conditions(np.array(rows), np.array(rhs))


@pytest.mark.parametrize("name", list(CASES))
def test_the_initial_solution_from_one_basis_evaluation_equals_one_per_condition(robot, name):
    strategy = OnStrategy()
    problem = strategy.setup(_context(robot, name))
    spline, steps = problem.spline, _context(robot, name).steps
    args = (spline, steps, problem.t1, problem.inputs.t, problem.z_max, strategy.config)
    np.testing.assert_array_equal(problem.p_init, _reference_initial_solution(*args))
    np.testing.assert_array_equal(initial_solution(*args), problem.p_init)
    times = spline.knots
    for nu, each in enumerate(spline.linear_maps_each(times, (0, 1))):
        for k, x in enumerate(times):
            one = spline.linear_map(np.array([x]), nu)
            np.testing.assert_array_equal(each.matrix[k], one.matrix[0])
            assert each.offset[k] == one.offset[0]
    # The knot heights: the rows of one time each, so within a rounding of the 6-row map's product.
    p = problem.p_init + 0.01
    np.testing.assert_allclose(problem.knot_map(p), spline.knot_heights(p), rtol=0.0, atol=1e-15)


def _reference_inputs(model, t, torso_xy, foot_position, foot_pitch, toe_angle, torso_yaw, foot_yaw):
    """sample_inputs at 90bdec5: leg by leg."""
    xy = np.asarray(torso_xy(t))[:, :2]
    c, s = np.cos(torso_yaw), np.sin(torso_yaw)
    h_x, z_ankle, pitch, toe = [], [], [], []
    for k, side in enumerate(SIDES):
        off = model._hip_xy[k]
        hip = xy + np.stack([c * off[0] - s * off[1], s * off[0] + c * off[1]], axis=-1)
        sole = np.asarray(foot_position[side](t))
        phi = np.asarray(foot_pitch[side](t), dtype=float).reshape(t.shape)
        yaw = np.asarray(foot_yaw[side], dtype=float)
        heading = np.stack([np.cos(yaw), np.sin(yaw)], axis=-1)
        ankle_xy = sole[:, :2] + (model.ankle_height * np.sin(phi))[:, None] * heading
        h_x.append(np.sum((ankle_xy - hip) * heading, axis=-1))
        z_ankle.append(sole[:, 2] + model.ankle_height * np.cos(phi))
        pitch.append(phi)
        toe.append(np.asarray(toe_angle[side](t), dtype=float).reshape(t.shape))
    return np.array(h_x), np.array(z_ankle), np.array(pitch), np.array(toe)


def test_the_generator_contexts_inputs_equal_the_leg_by_leg_sampling_and_the_torso_yaw_sampled_again():
    scenario = load_scenario("turn")
    contexts = []
    original = OnStrategy.plan

    def record(self, context):
        contexts.append(context)
        return original(self, context)

    OnStrategy.plan = record
    try:
        plan_walk(scenario, "on")
    finally:
        OnStrategy.plan = original
    assert len(contexts) >= 3
    for context in contexts[::3]:
        assert isinstance(context.torso_yaw, MeanYaw)  # the shortcut is taken on the generator's contexts
        model = Model2D(context.robot)
        t = OnStrategy().setup(context).inputs.t
        foot_yaw, torso_yaw = headings(context, t)
        np.testing.assert_array_equal(torso_yaw, np.asarray(context.torso_yaw(t)).reshape(t.shape))
        fields = (context.horizontal_estimate, context.foot_position, context.foot_pitch, context.toe_angle)
        inputs = sample_inputs(model._hip_xy, model.ankle_height, t, *fields, torso_yaw, foot_yaw)
        expected = _reference_inputs(model, t, *fields, torso_yaw, foot_yaw)
        for got, want in zip(
            (inputs.h_x, inputs.z_ankle, inputs.foot_pitch, inputs.toe_angle), expected, strict=True
        ):
            np.testing.assert_array_equal(got, want)

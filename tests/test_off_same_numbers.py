"""The shortcuts of the "off" torso stage (session 8) give the numbers of the code they replaced, to the bit.

Each reference below is the code a shortcut replaced (main at c0dc300), kept here so that a later change to
either side that changes a last bit fails: the candidate cost with its targets built per sample and
``np.gradient`` (FinalHeightCost.__call__), the finite differences, the CoM targets of all samples at once,
``IKTargets.with_com`` (docs/DESIGN_NOTES.md, "Planning cycle: where the time goes (session 8)",
"off and nishiwaki (session 8)"). The bound LAPACK solve is tested in tests/test_lapack.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from torso_contexts import NOMINAL_HEIGHT, walk_context

from planners.errors import ConfigError
from planners.evaluation import (
    FiniteDifference,
    finite_difference_velocities,
    joint_limit_penalty,
    joint_velocity_cost,
)
from planners.ik import WholeBodyIK
from planners.robot import SIDES
from planners.torso.off import FinalHeightCost, OffConfig, _fixed_targets, _targets

FLAT = ([0.0, 0.0, 0.35, 0.7, 1.05, 1.4], [0.0] * 6)
UP = ([0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.0, 0.0, 0.125, 0.125, 0.125, 0.125])


@pytest.fixture(params=["flat", "up"])
def context(request, robot):
    xs, zs = {"flat": FLAT, "up": UP}[request.param]
    z0 = 0.5 * (zs[1] + zs[2]) + NOMINAL_HEIGHT - 0.04
    return walk_context(robot, xs, zs, first=1, heel_off=0.2, z0=z0)


def _state(context) -> tuple[float, float, float]:
    i = context.initial
    return float(i.position[2]), float(i.velocity[2]), float(i.acceleration[2])


def _reference_call(cost: FinalHeightCost, fixed: dict, warm: list, height: float) -> tuple[float, object]:
    """FinalHeightCost.__call__ at c0dc300: IKTargets built per sample (_targets), np.gradient."""
    cfg, ik, e = cost.config, cost.ik, cost.config.evaluation
    z = cost.z_b(height)
    residual = np.empty(cost.t.size)
    configurations = np.empty_like(cost.configurations)
    q_prev = None
    for k in range(cost.t.size):
        targets = _targets(fixed, k, z[k])
        q0 = warm[k] if warm[k] is not None else q_prev
        q0 = ik.initial_guess(targets) if q0 is None else q0
        result = ik.solve(targets, q0, max_iterations=cfg.ik_max_iterations, tolerance=cfg.ik_tolerance)
        configurations[k], residual[k] = result.q, result.residual
        q_prev = warm[k] = result.q
    angles = ik.kinematics.joint_angles(configurations)
    velocity = joint_velocity_cost(cost.t, finite_difference_velocities(cost.t, angles))
    band = e.joint_limit_band
    limits = float(cost._weights @ joint_limit_penalty(angles, cost.context.robot.software_limits, band))
    unreachable = float(cost._weights @ (residual / e.residual_scale) ** 2)
    f = e.w_velocity * velocity + e.w_joint_limit * limits + e.w_z_max * unreachable
    below = np.maximum(cost._floor - z, 0.0)
    f += cfg.w_floor * float(cost._weights @ (below * below))
    return f, configurations


@pytest.mark.parametrize("w_floor", [0.0, 1e4])
def test_candidate_costs_equal_the_per_sample_code_to_the_bit(context, robot, w_floor):
    """Three candidates in a row (the warm starts carried from one to the next), both ways."""
    cfg = OffConfig(w_floor=w_floor)
    t_floor = np.linspace(context.t_start, context.t_end, 50)
    floor = (t_floor, np.full(50, float(context.initial.position[2]) - 0.01)) if w_floor else None
    cost = FinalHeightCost(context, WholeBodyIK(robot), _state(context), cfg, floor)
    reference = FinalHeightCost(context, WholeBodyIK(robot), _state(context), cfg, floor)
    fixed, warm = _fixed_targets(context, reference.t), [None] * reference.t.size
    z0 = float(context.initial.position[2])
    for height in (z0, z0 - 0.03, z0 - 0.011):
        f_ref, q_ref = _reference_call(reference, fixed, warm, height)
        assert cost(height) == f_ref
        assert np.array_equal(cost.configurations, q_ref)
    assert all(np.array_equal(a, b) for a, b in zip(cost._warm, warm, strict=True))


def test_com_targets_of_all_samples_equal_the_per_sample_sum(context, robot):
    cost = FinalHeightCost(context, WholeBodyIK(robot), _state(context), OffConfig())
    fixed = _fixed_targets(context, cost.t)
    z = cost.z_b(float(context.initial.position[2]) - 0.02)
    com = cost.com(z)
    for k in range(cost.t.size):
        reference = _targets(fixed, k, z[k])
        targets = cost._samples[k].with_com(com[k])
        assert np.array_equal(targets.com, reference.com)
        assert np.array_equal(targets.torso_rotation, reference.torso_rotation)
        for s in SIDES:
            assert np.array_equal(targets.foot_position[s], reference.foot_position[s])
            assert np.array_equal(targets.foot_rotation[s], reference.foot_rotation[s])
            assert targets.toe_angle[s] == reference.toe_angle[s]
        assert targets.posture is reference.posture is None


def test_with_com_replaces_only_the_com_and_checks_its_shape(context, robot):
    cost = FinalHeightCost(context, WholeBodyIK(robot), _state(context), OffConfig())
    base = cost._samples[0]
    moved = base.with_com(np.array([1.0, 2.0, 3.0]))
    assert moved.com.tolist() == [1.0, 2.0, 3.0] and base.com.tolist() != [1.0, 2.0, 3.0]
    assert moved.foot_position is base.foot_position and moved.torso_rotation is base.torso_rotation
    with pytest.raises(ConfigError, match="with_com"):
        base.with_com(np.zeros(2))


@pytest.mark.parametrize(
    "times",
    [
        np.linspace(0.3, 1.1, 21),  # bit-equal steps or not, as linspace makes them
        np.linspace(0.0, 0.8, 3),
        np.linspace(2.0, 2.5, 11),
        np.array([0.0, 0.5, 1.0, 1.5]),  # bit-equal steps: the uniform formulas
        np.array([0.0, 0.01, 0.03, 0.07, 0.08, 0.1]),
    ],
)
@pytest.mark.parametrize("shape", [(), (24,), (2, 3)])
def test_finite_differences_equal_np_gradient_to_the_bit(times, shape):
    values = np.random.default_rng(len(times)).normal(size=(len(times), *shape))
    got = FiniteDifference(times)(values)
    assert got.shape == values.shape
    assert np.array_equal(got, finite_difference_velocities(times, values))


def test_finite_differences_at_off_sample_times(context, robot):
    """A candidate's samples are a linspace; whichever branch its steps pick, the bits are np.gradient's."""
    cost = FinalHeightCost(context, WholeBodyIK(robot), _state(context), OffConfig())
    values = np.random.default_rng(0).normal(size=(cost.t.size, 24))
    assert np.array_equal(cost._velocities(values), finite_difference_velocities(cost.t, values))
    assert FiniteDifference(np.array([0.0, 0.5, 1.0, 1.5])).uniform  # the uniform formulas are tested too


def test_finite_differences_need_three_samples():
    with pytest.raises(ConfigError, match="at least 3"):
        FiniteDifference(np.array([0.0, 1.0]))

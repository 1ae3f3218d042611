"""The "nishiwaki" baseline: below z_max - margin, within rate bounds, as high as allowed, C2-joined."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from torso_contexts import NOMINAL_HEIGHT, walk_context

from planners.errors import ConfigError
from planners.torso import make_strategy
from planners.torso.nishiwaki import NishiwakiConfig, NishiwakiStrategy, constraint_matrix

UP = ([0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.0, 0.0, 0.125, 0.125, 0.125, 0.125])
FLAT = ([0.0, 0.0, 0.4, 0.8, 1.2, 1.6], [0.0] * 6)


@pytest.fixture(params=["flat", "up"])
def context(request, robot):
    xs, zs = {"flat": FLAT, "up": UP}[request.param]
    return walk_context(robot, xs, zs, heel_off=0.2, z0=NOMINAL_HEIGHT - 0.05)


def test_height_stays_below_z_max_minus_the_margin(context):
    strategy = NishiwakiStrategy()
    plan = strategy.plan(context)
    d = plan.diagnostics
    assert plan.report.max_slack < 1e-9 and plan.report.row() == {
        "status": "optimal",
        "max_slack": plan.report.max_slack,
    }
    np.testing.assert_array_less(plan.z_b(d["t"]), d["z_max"] - strategy.config.margin + 1e-7)


def test_height_keeps_the_velocity_and_acceleration_bounds(context):
    cfg = NishiwakiConfig()
    plan = NishiwakiStrategy(cfg).plan(context)
    t = plan.diagnostics["t"]
    assert np.max(np.abs(plan.z_b(t, 1))) <= cfg.max_velocity + 1e-7
    assert np.max(np.abs(plan.z_b(t, 2))) <= cfg.max_acceleration + 1e-7


def test_height_is_as_high_as_the_bounds_allow(context):
    plan = NishiwakiStrategy().plan(context)
    d = plan.diagnostics
    gap = d["z_max"] - plan.z_b(d["t"])
    assert np.median(gap) < 0.03  # hugs the upper limit
    # A tighter margin raises it: the LP really pushes up against the limit.
    higher = NishiwakiStrategy(NishiwakiConfig(margin=0.0)).plan(context)
    assert np.mean(higher.z_b(d["t"])) > np.mean(plan.z_b(d["t"])) + 0.005


def test_lower_limit_is_ignored_as_in_the_baseline(robot):
    """Stepping down a long step: the upper limit drops below z_min and the baseline follows it down."""
    xs, zs = [0.0, 0.0, 0.55, 1.1, 1.65, 2.2], [0.125, 0.125, 0.0, 0.0, 0.0, 0.0]
    plan = NishiwakiStrategy().plan(walk_context(robot, xs, zs, first=1))
    d = plan.diagnostics
    assert np.any(plan.z_b(d["t"]) < d["z_min"])
    assert np.all(np.isfinite(plan.z_b(d["t"])))


def test_plan_joins_the_initial_state_c2(context):
    moved = dataclasses.replace(
        context,
        initial=dataclasses.replace(
            context.initial,
            velocity=context.initial.velocity + np.array([0.0, 0.0, 0.1]),
            acceleration=context.initial.acceleration + np.array([0.0, 0.0, -0.5]),
        ),
    )
    z_b = NishiwakiStrategy().plan(moved).z_b
    state = (moved.initial.position[2], moved.initial.velocity[2], moved.initial.acceleration[2])
    for nu in range(3):
        assert z_b(moved.t_start, nu) == pytest.approx(state[nu], abs=1e-9)


def test_a_start_above_the_limit_still_gives_the_closest_plan(robot):
    context = walk_context(robot, *UP, z0=NOMINAL_HEIGHT + 0.1)
    plan = NishiwakiStrategy().plan(context)
    d = plan.diagnostics
    assert plan.report.max_slack > 0.01
    assert plan.z_b(context.t_end) < d["z_max"][-1]  # it comes down below the limit
    assert "q_2d" in d and "z_min" in d


def test_options_become_the_config_and_bad_values_raise_config_error():
    assert make_strategy("nishiwaki", margin=0.02).config.margin == 0.02
    with pytest.raises(ConfigError, match="max_velocity"):
        NishiwakiConfig(max_velocity=0.0)
    with pytest.raises(ConfigError, match="unknown option"):
        make_strategy("nishiwaki", speed=1.0)


def _reference_constraints(blocks, m):
    """NishiwakiStrategy._solve's rows at c0dc300: sparse blocks hstacked per row block, then vstacked."""
    from scipy import sparse

    eye, zero = sparse.identity(m, format="csr"), sparse.csr_matrix((m, m))

    def block(matrix, sign, slack):
        cols = [zero, zero, zero]
        cols[slack] = -eye
        return sparse.hstack([sparse.csr_matrix(sign * matrix), *cols], format="csr")

    return sparse.vstack([block(*b) for b in blocks])


@pytest.mark.parametrize("density", [0.3, 1.0])
def test_constraint_matrix_is_the_stacked_sparse_blocks_to_the_bit(density):
    """The CSR arrays built directly equal those of the sparse stacking they replaced (session 8): data,
    column indices, row pointers, their types; zeros (also -0.0 from a sign) are left out alike."""
    rng = np.random.default_rng(int(density * 10))
    m, n = 37, 11
    mats = [rng.normal(size=(m, n)) * (rng.random((m, n)) < density) for _ in range(3)]
    mats[1][0, :] = 0.0  # a row of zeros: only its slack
    blocks = [(mats[0], 1.0, 0), (mats[1], 1.0, 1), (mats[1], -1.0, 1), (mats[2], 1.0, 2), (mats[2], -1.0, 2)]
    got, ref = constraint_matrix(blocks, m), _reference_constraints(blocks, m)
    assert got.shape == ref.shape and got.format == ref.format == "csr"
    for name in ("data", "indices", "indptr"):
        assert getattr(got, name).dtype == getattr(ref, name).dtype
        assert np.array_equal(getattr(got, name), getattr(ref, name))
    assert np.array_equal(np.signbit(got.data), np.signbit(ref.data))


def test_constraint_matrix_of_a_plan_is_the_stacked_sparse_blocks(robot):
    """On a walk context's own linear maps (the spline's basis rows, with their exact zeros)."""
    context = walk_context(robot, [0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.0] * 6, z0=NOMINAL_HEIGHT)
    strategy = NishiwakiStrategy()
    from planners.torso.inputs2d import horizon_samples
    from planners.torso.spline import TorsoSpline

    cfg = strategy.config
    t = horizon_samples(context.steps, cfg.dt)
    n_knots = max(2, int(np.ceil((context.t_end - context.t_start) / cfg.knot_spacing)) + 1)
    spline = TorsoSpline(np.linspace(context.t_start, context.t_end, n_knots), [NOMINAL_HEIGHT, 0.0, 0.0])
    maps = [spline.linear_map(t, nu).matrix for nu in range(3)]
    blocks = [(maps[0], 1.0, 0), (maps[1], 1.0, 1), (maps[1], -1.0, 1), (maps[2], 1.0, 2), (maps[2], -1.0, 2)]
    got, ref = constraint_matrix(blocks, t.size), _reference_constraints(blocks, t.size)
    for name in ("data", "indices", "indptr"):
        assert np.array_equal(getattr(got, name), getattr(ref, name))


def test_the_three_maps_of_one_recursion_are_those_of_one_order_each(robot):
    """nishiwaki takes z, z_dot, z_ddot from one linear_maps call (session 8): linear_map(t, nu)'s bits."""
    from planners.torso.inputs2d import horizon_samples
    from planners.torso.spline import TorsoSpline

    for lower in (0.0, 0.05):
        context = walk_context(robot, [0.0, 0.0, 0.3, 0.6, 0.9, 1.2], [0.0, 0.0, 0.1, 0.1, 0.0, 0.0],
                               z0=NOMINAL_HEIGHT - lower, z_rate=(0.05, -0.3))  # fmt: skip
        t = horizon_samples(context.steps, NishiwakiConfig().dt)
        knots = np.linspace(context.t_start, context.t_end, 13)
        spline = TorsoSpline(knots, [NOMINAL_HEIGHT - lower, 0.05, -0.3])
        for nu, both in enumerate(spline.linear_maps(t, (0, 1, 2))):
            alone = spline.linear_map(t, nu)
            assert np.array_equal(both.matrix, alone.matrix) and np.array_equal(both.offset, alone.offset)

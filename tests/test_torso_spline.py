"""The torso spline: C2 continuity, initial conditions, the linear map, conditions, errors."""

from __future__ import annotations

import numpy as np
import pytest

from planners.errors import PlanningError
from planners.torso.spline import TorsoSpline

KNOTS = np.array([0.0, 0.08, 0.4, 0.8, 0.88, 1.2, 1.6])  # two steps, four control points each
INITIAL = (1.1, 0.05, -0.4)


@pytest.fixture
def spline() -> TorsoSpline:
    return TorsoSpline(KNOTS, INITIAL)


def test_has_one_free_parameter_per_knot_after_the_first(spline):
    assert spline.n_params == KNOTS.size - 1  # N - 1: 3 per step


def test_ppoly_is_c2_at_every_knot_and_jumps_in_the_third_derivative(spline):
    rng = np.random.default_rng(0)
    pp = spline.ppoly(1.1 + 0.03 * rng.standard_normal(spline.n_params))
    eps = 1e-9
    inner = KNOTS[1:-1]
    for nu in range(3):
        left, right = pp(inner - eps, nu), pp(inner + eps, nu)
        np.testing.assert_allclose(left, right, atol=1e-6 * 10**nu)
    jumps = np.abs(pp(inner - eps, 3) - pp(inner + eps, 3))
    assert np.all(jumps > 1e-3)  # a cubic spline, not one polynomial: continuity above is not trivial


@pytest.mark.parametrize("nu", [0, 1, 2])
def test_ppoly_starts_at_the_initial_state_for_any_parameters(spline, nu):
    rng = np.random.default_rng(nu)
    for _ in range(5):
        pp = spline.ppoly(1.0 + 0.1 * rng.standard_normal(spline.n_params))
        assert pp(KNOTS[0], nu) == pytest.approx(INITIAL[nu], abs=1e-9)


@pytest.mark.parametrize("nu", [0, 1, 2])
def test_linear_map_equals_the_ppoly_inside_and_beyond_the_knots(spline, nu):
    rng = np.random.default_rng(10 + nu)
    params = 1.1 + 0.05 * rng.standard_normal(spline.n_params)
    t = np.linspace(-0.1, 1.7, 91)
    np.testing.assert_allclose(spline.linear_map(t, nu)(params), spline.ppoly(params)(t, nu), atol=1e-9)


def test_linear_map_is_affine_in_the_parameters(spline):
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((2, spline.n_params))
    m = spline.linear_map(np.linspace(0.0, 1.6, 40))
    np.testing.assert_allclose(m(a + b) - m(b), m.matrix @ a, atol=1e-12)


def test_knot_heights_are_the_spline_at_the_knots(spline):
    params = np.linspace(1.0, 1.2, spline.n_params)
    np.testing.assert_allclose(spline.knot_heights(params), spline.ppoly(params)(KNOTS[1:]), atol=1e-12)


def test_solve_conditions_meets_height_and_slope_conditions(spline):
    # Heights at knots 1..5 and a zero slope at the end: N - 1 = 6 conditions.
    heights = np.array([1.12, 1.15, 1.10, 1.09, 1.16])
    h = spline.linear_map(KNOTS[1:6])
    s = spline.linear_map(KNOTS[-1:], 1)
    rows = np.vstack([h.matrix, s.matrix])
    rhs = np.concatenate([heights - h.offset, -s.offset])
    pp = spline.ppoly(spline.solve_conditions(rows, rhs))
    np.testing.assert_allclose(pp(KNOTS[1:6]), heights, atol=1e-10)
    assert pp(KNOTS[-1], 1) == pytest.approx(0.0, abs=1e-9)


def test_solve_conditions_rejects_conditions_that_do_not_fix_the_spline(spline):
    row = spline.linear_map(KNOTS[1:2]).matrix
    with pytest.raises(PlanningError, match="do not determine"):
        spline.solve_conditions(np.repeat(row, spline.n_params, axis=0), np.zeros(spline.n_params))
    with pytest.raises(PlanningError, match="need 6 conditions"):
        spline.solve_conditions(np.eye(3), np.zeros(3))


@pytest.mark.parametrize(
    ("knots", "initial", "match"),
    [
        ([0.0], INITIAL, "at least two knots"),
        ([0.0, 0.5, 0.5, 1.0], INITIAL, "increase strictly"),
        ([0.0, 1.0], (1.0, np.nan, 0.0), "3 finite numbers"),
    ],
)
def test_bad_knots_or_initial_state_raise_planning_error(knots, initial, match):
    with pytest.raises(PlanningError, match=match):
        TorsoSpline(knots, initial)


def test_derivative_order_above_two_raises_planning_error(spline):
    with pytest.raises(PlanningError, match="0, 1 or 2"):
        spline.linear_map(np.array([0.5]), 3)


def test_parameters_are_well_conditioned_compared_with_knot_heights(spline):
    """Why the B-spline coefficients: their sample map is far better conditioned than the knot heights'."""
    t = np.linspace(0.0, 1.6, 134)
    coefficients = spline.linear_map(t).matrix
    to_heights = spline.linear_map(KNOTS[1:]).matrix  # heights = H @ params (+ offset)
    by_heights = coefficients @ np.linalg.inv(to_heights)
    assert np.linalg.cond(coefficients) < 20.0
    assert np.linalg.cond(by_heights) > 100.0 * np.linalg.cond(coefficients)

"""Tests of the B-spline basis (planners/bspline.py): SciPy's values to the bit, without SciPy."""

from __future__ import annotations

import numpy as np
import pytest

from planners.bspline import BSplineBasis


def _clamped(rng, k: int, m: int, multiple: bool) -> np.ndarray:
    inner = np.sort(rng.uniform(0.0, 3.0, size=m + 1))
    if multiple and m > 3 and k > 0:  # an inner knot of multiplicity up to k + 1 (the collocation's breaks)
        inner = np.insert(inner, 2, [inner[2]] * int(rng.integers(1, k + 1)))
    return np.concatenate([[inner[0]] * k, inner, [inner[-1]] * k])


@pytest.mark.parametrize("extrapolate", [True, False])
def test_basis_and_spline_equal_scipy_to_the_bit(extrapolate):
    from scipy.interpolate import BSpline

    rng = np.random.default_rng(11)
    checked = 0
    for trial in range(300):
        k, m = int(rng.integers(0, 6)), int(rng.integers(1, 10))
        knots = _clamped(rng, k, m, trial % 3 == 0)
        try:
            basis = BSplineBasis(knots, k, extrapolate)
        except ValueError:  # an empty end interval (rare random knots)
            continue
        n = basis.n
        coefficients = rng.normal(size=n)
        eye, spline = BSpline(knots, np.eye(n), k, extrapolate), BSpline(knots, coefficients, k, extrapolate)
        t = np.concatenate([rng.uniform(knots[0] - 0.5, knots[-1] + 0.5, 25), knots, [np.nan]])
        orders = tuple(range(k + 1))
        for times in (t, t[4], t[:6].reshape(2, 3)):
            for nu, matrix in zip(orders, basis.derivatives(times, orders), strict=True):
                assert np.array_equal(matrix, eye(times, nu), equal_nan=True), (trial, nu)
            if np.ndim(times):
                for nu, values in zip(orders, basis.combine(coefficients, times, orders), strict=True):
                    assert np.array_equal(values, spline(times, nu), equal_nan=True), (trial, nu)
        checked += 1
    assert checked > 200


def test_bad_knots_and_orders_raise_value_error():
    with pytest.raises(ValueError, match="too few"):
        BSplineBasis(np.zeros(3), 3)
    with pytest.raises(ValueError, match="empty end interval"):
        BSplineBasis(np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0]), 1)  # clamped too far: empty end pieces
    basis = BSplineBasis(np.r_[[0.0] * 3, np.linspace(0.0, 1.0, 5), [1.0] * 3], 3)
    with pytest.raises(ValueError, match="derivative order 4"):
        basis(0.5, 4)

"""Tests of the piecewise-polynomial helpers (planners/polynomial.py)."""

from __future__ import annotations

import numpy as np
import pytest
from footstep_walks import piece_jumps

from planners.errors import ConfigError
from planners.polynomial import blend, blend3, quintic_hermite, rest_to_rest, smoothstep, step_function


def test_smoothstep_derivatives_match_finite_differences():
    tau = np.linspace(0.05, 0.95, 19)
    eps = 1e-6
    for nu in range(3):
        numeric = (smoothstep(tau + eps, nu) - smoothstep(tau - eps, nu)) / (2 * eps)
        np.testing.assert_allclose(numeric, smoothstep(tau, nu + 1), atol=1e-5)
    assert smoothstep(-1.0) == 0.0 and smoothstep(2.0) == 1.0 and smoothstep(2.0, 1) == 0.0
    with pytest.raises(ConfigError, match="nu=4"):
        smoothstep(0.5, 4)


@pytest.mark.parametrize("t0, t1", [(0.1, 0.7), (0.3, 0.3), (0.5, 0.2), (1e-3, 1.0000001)])
def test_blend3_is_the_three_blends_to_the_bit(t0, t1):
    """The swing's motions take value, rate and acceleration of a blend from one call (shared clip)."""
    t = np.r_[np.random.default_rng(0).uniform(-0.5, 1.5, 500), t0, t1]
    both = blend3(t, t0, t1)
    for nu in range(3):
        np.testing.assert_array_equal(both[nu], blend(t, t0, t1, nu))
        assert np.array_equal(np.signbit(both[nu]), np.signbit(blend(t, t0, t1, nu)))


def test_blend_scales_time():
    assert blend(1.5, 1.0, 2.0) == pytest.approx(0.5)
    assert blend(1.5, 1.0, 2.0, 1) == pytest.approx(smoothstep(0.5, 1))
    assert blend(0.5, 1.0, 2.0) == 0.0 and blend(2.5, 1.0, 2.0) == 1.0


def test_quintic_hermite_reproduces_a_quintic_and_extends_c2():
    rng = np.random.default_rng(0)
    coeffs = rng.normal(size=(6, 2))
    t = np.array([0.0, 0.3, 0.5, 1.2])
    values = [np.stack([np.polyval(np.polyder(c, nu), t) for c in coeffs.T], axis=-1) for nu in range(3)]
    curve = quintic_hermite(t, *values)
    s = np.linspace(0.0, 1.2, 50)
    expected = np.stack([np.polyval(c, s) for c in coeffs.T], axis=-1)
    np.testing.assert_allclose(curve(s), expected, atol=1e-10)
    for nu in range(3):
        assert piece_jumps(curve, nu).max() < 1e-9
    # Beyond the ends: the second-order Taylor polynomial.
    dt = 0.7
    taylor = values[0][-1] + values[1][-1] * dt + 0.5 * values[2][-1] * dt**2
    np.testing.assert_allclose(curve(t[-1] + dt), taylor, atol=1e-10)


def _term_by_term_hermite(t, p, v, a, pad):
    """quintic_hermite's coefficients as first written: every term spelled out, pieces stacked."""

    def taylor(p, v, a, shift):
        zero = np.zeros_like(p)
        return np.stack([zero, zero, zero, 0.5 * a, v + a * shift, p + v * shift + 0.5 * a * shift**2])[
            :, None
        ]

    h = np.diff(t).reshape(-1, *([1] * (p.ndim - 1)))
    p0, v0, a0, p1, v1, a1 = p[:-1], v[:-1], a[:-1], p[1:], v[1:], a[1:]
    dp = p1 - p0 - v0 * h - 0.5 * a0 * h**2
    dv = v1 - v0 - a0 * h
    da = a1 - a0
    c3 = (10.0 * dp - 4.0 * dv * h + 0.5 * da * h**2) / h**3
    c4 = (-15.0 * dp + 7.0 * dv * h - da * h**2) / h**4
    c5 = (6.0 * dp - 3.0 * dv * h + 0.5 * da * h**2) / h**5
    inner = np.stack([c5, c4, c3, 0.5 * a0, v0, p0])
    c = np.concatenate([taylor(p[0], v[0], a[0], -pad), inner, taylor(p[-1], v[-1], a[-1], 0.0)], axis=1)
    return c, np.concatenate([[t[0] - pad], t, [t[-1] + pad]])


@pytest.mark.parametrize("columns", [(), (3,), (6,)])
def test_quintic_hermite_is_the_term_by_term_formula_to_the_bit(columns):
    """The shared h^2 and the pieces written in place (planners/polynomial.py) change no operation."""
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.01, 0.3, 12))
    p, v, a = (rng.normal(size=(12, *columns)) for _ in range(3))
    v[3], a[5] = -0.0, 0.0
    curve = quintic_hermite(t, p, v, a, pad=0.7)
    c, x = _term_by_term_hermite(t, p, v, a, 0.7)
    np.testing.assert_array_equal(curve.c, c)
    assert np.array_equal(np.signbit(curve.c), np.signbit(c))
    np.testing.assert_array_equal(curve.x, x)


def test_rest_to_rest_stops_at_every_waypoint():
    points = np.array([[0.0, 0.0], [1.0, 2.0], [1.0, -1.0]])
    path = rest_to_rest(np.array([0.0, 1.0, 3.0]), points)
    for t, p in zip([0.0, 1.0, 3.0], points, strict=True):
        np.testing.assert_allclose(path(t), p, atol=1e-12)
        np.testing.assert_allclose(path(t, 1), 0.0, atol=1e-12)
    np.testing.assert_allclose(path(-5.0), points[0])
    np.testing.assert_allclose(path(9.0), points[-1])


def test_quintic_hermite_rejects_bad_knots():
    with pytest.raises(ConfigError, match="increasing"):
        quintic_hermite(np.array([0.0, 0.0]), np.zeros(2))
    with pytest.raises(ConfigError, match="knots"):
        quintic_hermite(np.array([0.0, 1.0]), np.zeros(3))


def test_step_function_switches_values():
    f = step_function(np.array([1.0, 2.0]), np.array([1.0, 0.0, 1.0]))
    np.testing.assert_array_equal(f(np.array([0.5, 1.5, 2.5])), [1.0, 0.0, 1.0])
    np.testing.assert_array_equal(f(np.array([0.5, 1.5]), 1), [0.0, 0.0])
    with pytest.raises(ConfigError, match="switching"):
        step_function(np.array([1.0]), np.array([1.0]))


# ---- PPoly: SciPy's representation and arithmetic in NumPy (the plans depend on every bit of it).


def _random_ppoly(rng, k: int, m: int, values: tuple[int, ...], repeated: bool):
    x = np.sort(rng.normal(size=m + 1))
    if repeated and m > 2:
        x[2] = x[1]  # an empty piece, as where two knots of one event coincide
    c = rng.normal(size=(k, m, *values)) * 10.0 ** rng.integers(-4, 4)
    return c, x


@pytest.mark.parametrize("extrapolate", [True, False])
def test_ppoly_equals_scipy_to_the_bit(extrapolate):
    """Values, every derivative order, scalar and array times, extrapolation and NaN as scipy's PPoly."""
    from scipy.interpolate import PPoly as ScipyPPoly

    from planners.polynomial import PPoly

    rng = np.random.default_rng(7)
    for trial in range(300):
        k, m = int(rng.integers(1, 7)), int(rng.integers(1, 8))
        c, x = _random_ppoly(rng, k, m, [(), (2,), (3,), (2, 3)][trial % 4], trial % 3 == 0)
        mine, scipy_pp = PPoly(c, x, extrapolate), ScipyPPoly(c, x, extrapolate)
        t = np.concatenate([rng.uniform(x[0] - 1.0, x[-1] + 1.0, 30), x, [np.nan]])
        many = rng.uniform(x[0] - 1.0, x[-1] + 1.0, 1500)  # the tables' sizes: summed power by power
        for times in (t, t[3], t[:12].reshape(3, 4), many):
            orders = tuple(range(k + 2))
            for nu, value in zip(orders, mine.derivatives(times, orders), strict=True):
                expected = scipy_pp(times, nu)
                assert value.shape == expected.shape
                assert np.array_equal(value, expected, equal_nan=True), (trial, nu)
                assert np.array_equal(np.signbit(value), np.signbit(expected))
                assert np.array_equal(mine(times, nu), expected, equal_nan=True)


def test_ppoly_rejects_coefficients_that_do_not_fit_the_breakpoints():
    from planners.polynomial import PPoly

    with pytest.raises(ValueError, match="does not fit"):
        PPoly(np.zeros((2, 3)), np.arange(3.0))
    with pytest.raises(ValueError, match="non-decreasing breakpoints"):
        PPoly(np.zeros((2, 2)), np.array([0.0, 2.0, 1.0]))

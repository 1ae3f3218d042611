"""planners/lapack.py: the banded and dense Cholesky solves give SciPy's answers to the bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solveh_banded
from scipy.linalg.lapack import dposv

from planners import lapack


def _band(rng: np.random.Generator, n: int, kd: int) -> np.ndarray:
    """The upper band (kd + 1, n) of N = L^T L + I for a random banded L: symmetric positive definite."""
    lhs = np.zeros((n + kd, n))
    for j in range(n):
        lhs[j : j + kd + 1, j] = rng.normal(size=kd + 1)
    normal = lhs.T @ lhs + np.eye(n)
    band = np.zeros((kd + 1, n))
    for d in range(kd + 1):
        band[kd - d, d:] = np.diagonal(normal, d)
    return band


def test_scipys_lapack_library_is_the_one_called():
    assert lapack._ROUTINES is not None, "no libscipy_openblas found: the planner falls back to scipy.linalg"


@pytest.mark.parametrize("kd, n, k", [(2, 7, None), (5, 40, None), (5, 40, 2), (9, 120, 3)])
def test_banded_solve_equals_scipys_solveh_banded_to_the_bit(kd, n, k):
    rng = np.random.default_rng(kd * 100 + n)
    band = _band(rng, n, kd)
    b = rng.normal(size=n if k is None else (n, k))
    band_before, b_before = band.copy(), b.copy()
    x = lapack.solveh_banded_upper(band, b)
    assert np.array_equal(x, solveh_banded(band, b))
    assert np.array_equal(band, band_before) and np.array_equal(b, b_before)  # inputs untouched
    assert np.allclose(x, np.linalg.solve(_dense(band), b))


def _dense(band: np.ndarray) -> np.ndarray:
    kd, n = band.shape[0] - 1, band.shape[1]
    a = np.zeros((n, n))
    for d in range(kd + 1):
        a += np.diag(band[kd - d, d:], d) + (np.diag(band[kd - d, d:], -d) if d else 0.0)
    return a


def test_banded_solve_refuses_what_scipy_refuses():
    rng = np.random.default_rng(3)
    band = _band(rng, 10, 3)
    band[-1, 4] = -50.0  # a negative diagonal: not positive definite
    with pytest.raises(np.linalg.LinAlgError, match="leading minor not positive definite"):
        lapack.solveh_banded_upper(band, np.ones(10))
    band[-1, 4] = np.nan
    with pytest.raises(ValueError, match="infs or NaNs"):
        lapack.solveh_banded_upper(band, np.ones(10))
    with pytest.raises(ValueError, match="not compatible"):
        lapack.solveh_banded_upper(_band(rng, 10, 3), np.ones(9))


def test_dense_solve_equals_scipys_dposv_in_place_to_the_bit():
    rng = np.random.default_rng(7)
    j = rng.normal(size=(60, 36))
    a_c = j.T @ j + 1e-3 * np.eye(36)  # C-ordered; its transpose is the Fortran view the IK step passes
    b = rng.normal(size=36)
    a_ours, b_ours = a_c.copy(), b.copy()
    info = lapack.posv_lower_in_place(a_ours.T, b_ours)
    a_scipy, b_scipy = a_c.copy(), b.copy()
    _, x, info_scipy = dposv(a_scipy.T, b_scipy, lower=1, overwrite_a=1, overwrite_b=1)
    assert info == info_scipy == 0
    assert np.array_equal(b_ours, x) and np.array_equal(a_ours, a_scipy)  # the solution and the factor
    assert np.allclose(a_c @ b_ours, b)


def test_dense_solve_reports_a_matrix_that_is_not_positive_definite():
    a = -np.eye(4)
    assert lapack.posv_lower_in_place(a.T, np.ones(4)) == 1
    with pytest.raises(ValueError, match="Fortran-contiguous"):
        lapack.posv_lower_in_place(np.eye(4)[:, ::2], np.ones(4))


def test_bound_dense_solve_equals_the_unbound_one_to_the_bit_call_after_call():
    """posv_lower_bound (the IK step's solve, its ctypes arguments built once) against posv_lower_in_place
    on the same contents, refilled between calls as the IK step refills its work arrays."""
    rng = np.random.default_rng(11)
    a_work, b_work = np.empty((30, 30)), np.empty(30)
    solve = lapack.posv_lower_bound(a_work.T, b_work)
    for _ in range(5):
        j = rng.normal(size=(30, 30))
        a_c, b = j.T @ j + 1e-6 * np.eye(30), rng.normal(size=30)
        a_work[:], b_work[:] = a_c, b  # in place: the bound pointers stay valid
        a_ref, b_ref = a_c.copy(), b.copy()
        assert solve() == lapack.posv_lower_in_place(a_ref.T, b_ref) == 0
        assert np.array_equal(b_work, b_ref) and np.array_equal(a_work, a_ref)
    a_work[:] = -np.eye(30)
    assert solve() == 1  # not positive definite: LAPACK's info, as unbound
    with pytest.raises(ValueError, match="Fortran-contiguous"):
        lapack.posv_lower_bound(np.eye(4)[:, ::2], np.ones(4))

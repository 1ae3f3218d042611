"""B-spline basis functions and their derivatives at given times (Cox-de Boor), in NumPy.

The collocation of the three-mass model (planners/collocation.py) and the torso spline of ``on`` and
``nishiwaki`` (planners/torso/spline.py) need the basis matrix of a clamped knot vector at sample times. The
recursion, the interval search and the order of every operation are those of ``scipy.interpolate.BSpline``
(its ``_deBoor_D``, ``_find_interval`` and ``evaluate_spline``), so the values agree to the bit
(tests/test_bspline.py) without importing SciPy's interpolation package.
"""

from __future__ import annotations

import numpy as np


class BSplineBasis:
    """The n = len(knots) - degree - 1 B-splines of ``degree`` on ``knots``, evaluated at times.

    Args:
        knots: non-decreasing knot vector [s]; the first and the last interval of the support
            (knots[degree] < knots[degree + 1], knots[n - 1] < knots[n]) must not be empty.
        degree: polynomial degree k >= 0.
        extrapolate: times outside [knots[k], knots[n]] use the end intervals' polynomials (otherwise NaN).

    Raises:
        ValueError: too few knots, decreasing knots or an empty end interval.
    """

    def __init__(self, knots: np.ndarray, degree: int, extrapolate: bool = True):
        self.t = np.ascontiguousarray(knots, dtype=float)
        self.k = int(degree)
        self.extrapolate = bool(extrapolate)
        k, t = self.k, self.t
        self.n = t.size - k - 1
        if k < 0 or t.ndim != 1 or self.n < 1:
            raise ValueError(f"B-spline basis: {t.size} knots are too few for degree {degree}")
        if not np.all(t[1:] >= t[:-1]) or not (t[k] < t[k + 1] and t[self.n - 1] < t[self.n]):
            raise ValueError("B-spline basis: knots must be non-decreasing with non-empty end intervals")

    def _nonzero(self, x: np.ndarray, nu: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The k + 1 B-splines (their ``nu``-th derivatives) nonzero at each time: (interval l per time,
        values (times, k + 1) of B_{l-k} .. B_l, mask of times that give NaN)."""
        k, t, n = self.k, self.t, self.n
        if not 0 <= nu <= k:
            raise ValueError(f"B-spline basis: derivative order {nu} not in 0 .. {k}")
        interval = np.searchsorted(t, x, side="right")
        interval -= 1
        np.clip(interval, k, n - 1, out=interval)
        nan = np.isnan(x) if self.extrapolate else ~((x >= t[k]) & (x <= t[n]))
        # Knots around each time: window[:, k - 1 + d] = t[l + d] for d = -k + 1 .. k.
        window = t[interval[:, None] + np.arange(-k + 1, k + 1)]
        xc = x[:, None]
        h = np.ones((x.size, 1))
        for j in range(1, k + 1):  # h holds the j nonzero splines of degree j - 1 (derivatives at the end)
            xb = window[:, k : k + j]  # t[l + 1 .. l + j]
            xa = window[:, k - j : k]  # t[l + 1 - j .. l]
            new = np.zeros((x.size, j + 1))
            if j <= k - nu:
                w = h / (xb - xa)
                new[:, 1:] = w * (xc - xa)
                new[:, :j] += w * (xb - xc)
            else:
                w = j * h / (xb - xa)
                new[:, 1:] = w
                new[:, :j] -= w
            h = new
        return interval, h, nan

    def __call__(self, x: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """The basis matrix: the ``nu``-th derivative of every B-spline at ``x``, shape ``x.shape + (n,)``."""
        x = np.asarray(x, dtype=float)
        flat = x.reshape(-1)
        interval, h, nan = self._nonzero(flat, nu)
        out = np.zeros((flat.size, self.n))
        rows = np.arange(flat.size)[:, None]
        out[rows, interval[:, None] + np.arange(-self.k, 1)] = h + 0.0  # SciPy's 0.0 + sum: no -0.0
        if nan.any():
            out[nan] = np.nan
        return out.reshape(x.shape + (self.n,))

    def combine(self, coefficients: np.ndarray, x: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """The spline sum_i coefficients[i] B_i (its ``nu``-th derivative) at ``x``: shape ``x.shape``
        (``coefficients`` (n,))."""
        x = np.asarray(x, dtype=float)
        flat = x.reshape(-1)
        interval, h, nan = self._nonzero(flat, nu)
        c = np.asarray(coefficients, dtype=float)
        out = np.zeros(flat.size)
        for a in range(self.k + 1):
            out = out + c[interval + a - self.k] * h[:, a]
        out[nan] = np.nan
        return out.reshape(x.shape)

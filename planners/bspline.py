"""B-spline basis functions and their derivatives at given times (Cox-de Boor), in NumPy.

The collocation of the three-mass model (planners/collocation.py) and the torso spline of ``on`` and
``nishiwaki`` (planners/torso/spline.py) need the basis matrix of a clamped knot vector at sample times. The
recursion, the interval search and the order of every operation are those of ``scipy.interpolate.BSpline``
(its ``_deBoor_D``, ``_find_interval`` and ``evaluate_spline``), so the values agree to the bit
(tests/test_bspline.py) without importing SciPy's interpolation package.
"""

from __future__ import annotations

import bisect

import numpy as np

from .errors import ConfigError


class BSplineBasis:
    """The n = len(knots) - degree - 1 B-splines of ``degree`` on ``knots``, evaluated at times.

    Args:
        knots: non-decreasing knot vector [s]; the first and the last interval of the support
            (knots[degree] < knots[degree + 1], knots[n - 1] < knots[n]) must not be empty.
        degree: polynomial degree k >= 0.
        extrapolate: times outside [knots[k], knots[n]] use the end intervals' polynomials (otherwise NaN).

    Raises:
        ConfigError: too few knots, decreasing knots or an empty end interval.
    """

    def __init__(self, knots: np.ndarray, degree: int, extrapolate: bool = True):
        self.t = np.ascontiguousarray(knots, dtype=float)
        self.k = int(degree)
        self.extrapolate = bool(extrapolate)
        self._knots: list[float] | None = None  # t as Python floats, for single times (built on first use)
        self._offsets = np.arange(-int(degree) + 1, int(degree) + 1)[:, None]
        self._columns = np.arange(-int(degree), 1)  # B_{l-k} .. B_l
        k, t = self.k, self.t
        self.n = t.size - k - 1
        self._inner = t[k + 1 : self.n]  # searched for the interval l: k + number of these <= x
        if k < 0 or t.ndim != 1 or self.n < 1:
            raise ConfigError("BSplineBasis", "knots", f"{t.size} are too few for degree {degree}")
        if not np.all(t[1:] >= t[:-1]) or not (t[k] < t[k + 1] and t[self.n - 1] < t[self.n]):
            raise ConfigError(
                "BSplineBasis",
                "knots",
                "decreasing or an empty end interval",
                "non-decreasing knots with non-empty end intervals",
            )

    def _check(self, orders: tuple[int, ...]) -> None:
        for nu in orders:
            if not 0 <= nu <= self.k:
                raise ConfigError("BSplineBasis", "nu", f"derivative order {nu}", f"0 .. {self.k}")

    def _nonzero(
        self, x: np.ndarray, orders: tuple[int, ...]
    ) -> tuple[np.ndarray, dict[int, np.ndarray], np.ndarray]:
        """The k + 1 B-splines (their ``nu``-th derivatives) nonzero at each time: (interval l per time,
        per order the values (k + 1, times) of B_{l-k} .. B_l, mask of times that give NaN). The value
        recursion up to degree k - nu is shared by all orders."""
        k, t, n = self.k, self.t, self.n
        self._check(orders)
        interval = self._inner.searchsorted(x, "right")  # the last knot <= x, clamped to [k, n - 1]
        interval += k
        nan = np.isnan(x) if self.extrapolate else ~((x >= t[k]) & (x <= t[n]))
        # Knots around each time: window[k - 1 + d] = t[l + d] for d = -k + 1 .. k, shape (2k, times).
        window = t[interval + self._offsets]
        after, before = window - x, x - window  # t[l + d] - x and x - t[l + d]
        widths = [window[k : k + j] - window[k - j : k] for j in range(k + 1)]  # t[l+1..l+j] - t[l+1-j..l]
        results: dict[int, np.ndarray] = {}
        h = np.ones((1, x.size))  # the j nonzero splines of degree j - 1
        for j in range(1, k + 2):
            for nu in orders:  # values of degree k - nu done: the derivative recursion from here
                if k - nu == j - 1 and nu not in results:
                    d = h
                    for jd in range(j, k + 1):
                        w = jd * d / widths[jd]
                        d = np.empty((jd + 1, x.size))
                        d[0] = 0.0
                        d[1:] = w
                        d[:jd] -= w
                    results[nu] = d
            if j > k:
                break
            new = np.empty((j + 1, x.size))
            new[0] = 0.0
            w = h / widths[j]
            np.multiply(w, before[k - j : k], out=new[1:])
            new[:j] += w * after[k : k + j]
            h = new
        return interval, results, nan

    def _nonzero_at(self, x: float, orders: tuple[int, ...]) -> tuple[int, dict[int, list[float]]]:
        """:meth:`_nonzero` at one time in Python floats (the same operations in the same order): (l, per
        order the k + 1 values); l = -1 where the basis is NaN."""
        k, n = self.k, self.n
        self._check(orders)
        t = self._knots
        if t is None:
            t = self._knots = self.t.tolist()
        if x != x or (not self.extrapolate and not t[k] <= x <= t[n]):
            return -1, {}
        ell = min(max(bisect.bisect_right(t, x) - 1, k), n - 1)
        results: dict[int, list[float]] = {}
        h = [1.0]
        for j in range(1, k + 2):
            for nu in orders:
                if k - nu == j - 1 and nu not in results:
                    d = h
                    for jd in range(j, k + 1):
                        new = [0.0] * (jd + 1)
                        for m in range(1, jd + 1):
                            w = jd * d[m - 1] / (t[ell + m] - t[ell + m - jd])
                            new[m - 1] -= w
                            new[m] = w
                        d = new
                    results[nu] = d
            if j > k:
                break
            new = [0.0] * (j + 1)
            for m in range(1, j + 1):
                xb, xa = t[ell + m], t[ell + m - j]
                w = h[m - 1] / (xb - xa)
                new[m - 1] += w * (xb - x)
                new[m] = w * (x - xa)
            h = new
        return ell, results

    def __call__(self, x: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """The basis matrix: the ``nu``-th derivative of every B-spline at ``x``, shape ``x.shape + (n,)``."""
        return self.derivatives(x, (nu,))[0]

    def derivatives(self, x: np.ndarray | float, orders: tuple[int, ...]) -> list[np.ndarray]:
        """``[self(x, nu) for nu in orders]``, sharing the recursion."""
        x = np.asarray(x, dtype=float)
        if x.size == 1:  # one time (scalar or not): in Python floats, about ten times faster than arrays
            ell, values = self._nonzero_at(float(x.reshape(())), orders)
            out = []
            for nu in orders:
                row = np.zeros(self.n)
                if ell < 0:
                    row[:] = np.nan
                else:
                    row[ell - self.k : ell + 1] = values[nu]
                    row += 0.0  # SciPy's 0.0 + sum: no -0.0
                out.append(row.reshape((*x.shape, self.n)))
            return out
        flat = x.reshape(-1)
        interval, basis, nan = self._nonzero(flat, orders)
        rows = np.arange(flat.size)[:, None]
        columns = interval[:, None] + self._columns
        out = []
        for nu in orders:
            matrix = np.zeros((flat.size, self.n))
            matrix[rows, columns] = basis[nu].T + 0.0  # SciPy's 0.0 + sum: no -0.0
            if nan.any():
                matrix[nan] = np.nan
            out.append(matrix.reshape((*x.shape, self.n)))
        return out

    def combine(self, coefficients: np.ndarray, x: np.ndarray | float, orders: tuple[int, ...]) -> list:
        """The spline sum_i coefficients[i] B_i at ``x``, its ``nu``-th derivative for each of ``orders``:
        arrays of shape ``x.shape`` (``coefficients`` (n,))."""
        x = np.asarray(x, dtype=float)
        flat = x.reshape(-1)
        interval, values, nan = self._nonzero(flat, orders)
        c = np.asarray(coefficients, dtype=float)
        out = []
        for nu in orders:
            h = values[nu]
            spline = np.zeros(flat.size)
            for a in range(self.k + 1):
                spline = spline + c[interval + a - self.k] * h[a]
            spline[nan] = np.nan
            out.append(spline.reshape(x.shape))
        return out

"""Piecewise polynomials: the :class:`PPoly` every trajectory of the pattern is, quintic smoothsteps and C2
quintic Hermite curves."""

from __future__ import annotations

import bisect
import functools

import numpy as np

from .errors import ConfigError


class PPoly:
    """A piecewise polynomial in the power basis, vector-valued: on [x[i], x[i+1]) its value is
    ``sum_m c[m, i] (t - x[i])^(k - 1 - m)`` (k = ``c.shape[0]``, highest power first), with trailing
    dimensions of ``c`` as the value's shape; times outside [x[0], x[-1]] extrapolate the first or last
    piece (or give NaN with ``extrapolate=False``).

    The representation, the interval search and the arithmetic are those of ``scipy.interpolate.PPoly``
    (ascending breakpoints; each value is the sum over the powers, lowest first, of c * s^j * (derivative
    factor), the powers of s = t - x[i] by repeated multiplication), so values agree to the bit
    (tests/test_polynomial.py); this one needs NumPy only (SciPy's interpolation package took 0.2 s of
    CPU and 25 MiB to import) and evaluates with about a tenth of SciPy's Python overhead.

    Args:
        c: coefficients, shape (k, m, ...), highest power first.
        x: breakpoints, shape (m + 1,), non-decreasing.
        extrapolate: evaluate outside [x[0], x[-1]] with the end pieces (otherwise NaN).

    Raises:
        ConfigError: shapes that disagree, fewer than two breakpoints, or breakpoints that decrease.
    """

    __slots__ = ("_breaks", "_inner", "_last", "_pieces", "c", "extrapolate", "x")

    def __init__(self, c: np.ndarray, x: np.ndarray, extrapolate: bool = True):
        self.c = np.ascontiguousarray(c, dtype=float)
        self.x = np.ascontiguousarray(x, dtype=float)
        self.extrapolate = bool(extrapolate)
        if self.c.ndim < 2 or self.x.ndim != 1 or self.x.size < 2 or self.c.shape[1] != self.x.size - 1:
            raise ConfigError("PPoly", "c", f"shape {self.c.shape} does not fit breakpoints {self.x.shape}")
        if not np.all(self.x[1:] >= self.x[:-1]):
            raise ConfigError("PPoly", "x", "decreasing", "non-decreasing breakpoints")
        k, m = self.c.shape[:2]
        # Per power, (values, m): gathered by interval, the sample axis comes last (NumPy's fast inner loop).
        self._pieces = np.ascontiguousarray(self.c.reshape(k, m, -1).transpose(0, 2, 1))
        self._last = m - 1
        self._inner = self.x[1:-1]  # searched for the interval: index = number of inner breakpoints <= t
        self._breaks: list[float] | None = None  # x as Python floats, for scalar times (built on first use)

    def __call__(self, t: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """The ``nu``-th derivative at ``t``, shape ``t.shape + c.shape[2:]``."""
        return self.derivatives(t, (nu,))[0]

    def derivatives(self, t: np.ndarray | float, orders: tuple[int, ...]) -> list[np.ndarray]:
        """``[self(t, nu) for nu in orders]``, the interval search and the powers of s shared."""
        t = np.asarray(t, dtype=float)
        x, pieces = self.x, self._pieces
        k = pieces.shape[0]
        if t.size == 1:  # one time (scalar or not): in Python floats, about ten times faster than arrays
            shape = t.shape + self.c.shape[2:]
            return [self._at_scalar(float(t.reshape(())), nu, k - nu).reshape(shape) for nu in orders]
        flat = t.reshape(-1)
        # The interval: the last breakpoint <= t, the end pieces beyond the ends (NaN: the last piece).
        i = self._inner.searchsorted(flat, "right")
        # 0.0 + c_0 + c_1 s + c_2 s^2 + ... (times the derivative factors), s^j by repeated multiplication:
        # SciPy's loop, term by term (NumPy sums fewer than 8 terms along the first axis in order).
        lowest = min(orders)
        most = k - lowest  # the most powers any order needs
        if most < 1:
            return [self._constant(np.zeros((pieces.shape[1], flat.size)), flat, t) for _ in orders]
        if flat.size * pieces.shape[1] > _LARGE:
            return self._large(flat, t, i, orders, most)
        # coefficients[j] multiplies s^(j - (nu - lowest)) in the ``nu``-th derivative
        coefficients = np.take(pieces[most - 1 :: -1] if most < k else pieces[::-1], i, axis=2)
        powers = np.empty((max(most - 1, 1), 1, flat.size))
        s = powers[0, 0]
        np.subtract(flat, x[i], out=s)
        for j in range(1, most - 1):
            np.multiply(powers[j - 1, 0], s, out=powers[j, 0])
        results = []
        for nu in orders:
            count = k - nu  # powers of s that remain after ``nu`` derivatives
            if count < 1:
                results.append(self._constant(np.zeros((pieces.shape[1], flat.size)), flat, t))
                continue
            terms = coefficients[nu - lowest :]
            if count > 1:
                if len(orders) > 1:
                    terms = terms.copy()
                terms[1:] *= powers[: count - 1]
            if nu > 0:
                terms = terms * _derivative_factors(k, nu)
            if count < 8:
                values = np.add.reduce(terms, axis=0, initial=0.0)
            else:
                values = terms[0] + 0.0
                for term in terms[1:]:
                    values += term
            if count == 1 or not self.extrapolate:
                values = self._nan_where_undefined(values, flat)
            results.append(self._finish(values, t))
        return results

    def _large(
        self, flat: np.ndarray, t: np.ndarray, i: np.ndarray, orders: tuple[int, ...], most: int
    ) -> list[np.ndarray]:
        """:meth:`derivatives` for many samples: the same sums power by power, each term gathered, scaled
        and added while it is in cache (about three times faster than the stacked terms at 1750 samples)."""
        pieces = self._pieces
        k = pieces.shape[0]
        s = flat - self.x[i]
        powers = [s]  # powers[j - 1] = s^j, by repeated multiplication
        for _ in range(2, most):
            powers.append(powers[-1] * s)
        # Coefficient row m gathered at the samples once for all the orders that use it; its last use may
        # change it in place (as a row used once always was).
        single = len(orders) == 1
        uses = [] if single else [sum(1 for nu in orders if m < k - nu) for m in range(k)]  # single: unused
        gathered: dict[int, np.ndarray] = {}

        def row(m: int) -> tuple[np.ndarray, bool]:
            """Row m at the samples and whether the caller may change it (its last use)."""
            if single:
                return np.take(pieces[m], i, axis=1), True
            uses[m] -= 1
            values = gathered.pop(m) if uses[m] == 0 and m in gathered else gathered.get(m)
            if values is None:
                values = np.take(pieces[m], i, axis=1)
            if uses[m] > 0:
                gathered[m] = values
            return values, uses[m] == 0

        results = []
        for nu in orders:
            count = k - nu
            if count < 1:
                results.append(self._constant(np.zeros((pieces.shape[1], flat.size)), flat, t))
                continue
            factors = _derivative_factors(k, nu).ravel().tolist() if nu > 0 else None
            values, own = row(count - 1)
            if not own:
                values = values.copy()
            if factors:
                values *= factors[0]
            values += 0.0
            for j in range(1, count):
                term, own = row(count - 1 - j)
                if own:
                    term *= powers[j - 1]
                else:
                    term = term * powers[j - 1]
                if factors:
                    term *= factors[j]
                values += term
            if count == 1 or not self.extrapolate:
                values = self._nan_where_undefined(values, flat)
            results.append(self._finish(values, t))
        return results

    def _constant(self, values: np.ndarray, flat: np.ndarray, t: np.ndarray) -> np.ndarray:
        return self._finish(self._nan_where_undefined(values, flat), t)

    def _at_scalar(self, t: float, nu: int, count: int) -> np.ndarray:
        """:meth:`__call__` at one time, in Python floats (the same operations in the same order)."""
        breaks = self._breaks
        if breaks is None:
            breaks = self._breaks = self.x.tolist()
        if t != t or (not self.extrapolate and not breaks[0] <= t <= breaks[-1]):
            return np.full(self.c.shape[2:], np.nan)
        i = min(max(bisect.bisect_right(breaks, t) - 1, 0), self._last)
        s = t - breaks[i]
        k = self._pieces.shape[0]
        factors = _derivative_factors(k, nu).ravel().tolist() if nu > 0 else None
        values = []
        for column in self._pieces[:, :, i].T.tolist():  # per value: its k coefficients
            value, z = 0.0, 1.0
            for j in range(count):
                term = column[count - 1 - j] * z
                value = value + (term * factors[j] if factors else term)
                z *= s
            values.append(value)
        return np.array(values).reshape(self.c.shape[2:])

    def _finish(self, values: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(values, samples) to the shape ``t.shape + c.shape[2:]``."""
        return values.T.reshape(t.shape + self.c.shape[2:])

    def _nan_where_undefined(self, values: np.ndarray, t: np.ndarray) -> np.ndarray:
        """NaN at NaN times and, without extrapolation, outside the breakpoints (as SciPy)."""
        t = t.reshape(-1)
        undefined = np.isnan(t) if self.extrapolate else ~((t >= self.x[0]) & (t <= self.x[-1]))
        if undefined.any():
            values[:, undefined] = np.nan
        return values


_LARGE = 4096
"""Samples times values above which :meth:`PPoly.derivatives` sums power by power (:meth:`PPoly._large`)."""


def sorted_unique(values) -> np.ndarray:
    """The distinct values of ``values`` (flattened), ascending: ``np.unique(values)`` for the finite times
    and knots the planner merges, without NumPy's masked-array module, which ``np.unique`` imports on its
    first call (18 ms of a run's first planning cycle). Equal values merge to the first in sorted order."""
    ordered = np.sort(np.ravel(np.asarray(values)))
    keep = np.empty(ordered.shape, dtype=bool)
    keep[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
    return ordered[keep]


@functools.cache
def _derivative_factors(k: int, nu: int) -> np.ndarray:
    """The factors j (j - 1) ... (j - nu + 1) of the ``nu``-th derivative of s^j, j = nu .. k - 1, shape
    (k - nu, 1, 1) (each a product of integers from 1.0 on, as SciPy's)."""
    factors = []
    for kp in range(nu, k):
        factor = 1.0
        for j in range(kp, kp - nu, -1):
            factor *= j
        factors.append(factor)
    return np.array(factors)[:, None, None]


def derivatives(f, t: np.ndarray | float, orders: tuple[int, ...]) -> list[np.ndarray]:
    """``[f(t, nu) for nu in orders]`` for a :class:`~planners.pattern.Trajectory` ``f``, in one evaluation
    where ``f`` offers it (a :class:`PPoly`, ``f.derivatives``)."""
    several = getattr(f, "derivatives", None)
    if several is not None:
        return several(t, orders)
    return [np.asarray(f(t, nu)) for nu in orders]


def smoothstep(tau: np.ndarray | float, nu: int = 0) -> np.ndarray:
    """The rest-to-rest quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its derivatives d^nu s / dtau^nu.

    ``tau`` is clipped to [0, 1]: s = 0 before, 1 after, derivatives 0 outside. s' and s'' vanish at both
    ends, so joining pieces of it at rest is C2.

    Raises:
        ConfigError: ``nu`` is not 0, 1, 2 or 3.
    """
    tau = np.asarray(tau, dtype=float)
    x = np.clip(tau, 0.0, 1.0)
    inside = (tau >= 0.0) & (tau <= 1.0)
    if nu == 0:
        return x**3 * (10.0 + x * (-15.0 + 6.0 * x))
    if nu == 1:
        return np.where(inside, 30.0 * x**2 * (1.0 - x) ** 2, 0.0)
    if nu == 2:
        return np.where(inside, 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x), 0.0)
    if nu == 3:
        return np.where(inside, 60.0 * (1.0 - 6.0 * x + 6.0 * x**2), 0.0)
    raise ConfigError("smoothstep", "nu", f"derivative order nu={nu}", "0, 1, 2, 3")


def blend(t: np.ndarray | float, t0: float, t1: float, nu: int = 0) -> np.ndarray:
    """``nu``-th time derivative of the smoothstep from 0 at ``t0`` to 1 at ``t1`` [s] (clamped outside).

    ``t1 <= t0`` is a jump at ``t0`` (0 before, 1 from ``t0`` on, derivatives 0).
    """
    t = np.asarray(t, dtype=float)
    if t1 <= t0:
        return np.where(t >= t0, 1.0, 0.0) if nu == 0 else np.zeros_like(t)
    duration = t1 - t0
    return smoothstep((t - t0) / duration, nu) / duration**nu


def blend3(t: np.ndarray | float, t0: float, t1: float) -> np.ndarray:
    """``[blend(t, t0, t1, nu) for nu in (0, 1, 2)]`` stacked, shape ``(3,) + t.shape``: the clipped time,
    the inside mask and 1 - x computed once for the three (the same operations per value, so each row
    equals its :func:`blend` to the bit)."""
    t = np.asarray(t, dtype=float)
    out = np.empty((3, *t.shape))
    if t1 <= t0:
        out[0] = np.where(t >= t0, 1.0, 0.0)
        out[1:] = 0.0
        return out
    duration = t1 - t0
    tau = (t - t0) / duration
    x = np.clip(tau, 0.0, 1.0)
    inside = (tau >= 0.0) & (tau <= 1.0)
    one_minus = 1.0 - x
    out[0] = x**3 * (10.0 + x * (-15.0 + 6.0 * x))
    out[1] = np.where(inside, 30.0 * x**2 * one_minus**2, 0.0) / duration
    out[2] = np.where(inside, 60.0 * x * one_minus * (1.0 - 2.0 * x), 0.0) / duration**2
    return out


def _quintic_coefficients(h: np.ndarray, p0, v0, a0, p1, v1, a1, out: np.ndarray) -> None:
    """Power-basis coefficients, highest degree first, of the quintics on intervals of length h, written to
    ``out`` (6, m, ...); h^2 and da h^2 / 2, which several coefficients share, computed once (the same
    operations per value as written out term by term)."""
    h = h.reshape(h.shape + (1,) * (np.ndim(p0) - 1))
    h2 = h**2
    dp = p1 - p0 - v0 * h - 0.5 * a0 * h2
    dv = v1 - v0 - a0 * h
    da = a1 - a0
    half_da_h2 = 0.5 * da * h2
    out[2] = (10.0 * dp - 4.0 * dv * h + half_da_h2) / h**3
    out[1] = (-15.0 * dp + 7.0 * dv * h - da * h2) / h**4
    out[0] = (6.0 * dp - 3.0 * dv * h + half_da_h2) / h**5
    out[3] = 0.5 * a0
    out[4] = v0
    out[5] = p0


def _taylor_piece(p: np.ndarray, v: np.ndarray, a: np.ndarray, shift: float, out: np.ndarray) -> None:
    """Coefficients (6, ...) of p + v (t - t_k) + a/2 (t - t_k)^2 on a piece that starts at t_k + shift,
    written to ``out`` (its three highest rows stay zero)."""
    out[3] = 0.5 * a
    out[4] = v + a * shift
    out[5] = p + v * shift + 0.5 * a * shift**2


def quintic_hermite(
    t: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray | None = None,
    acceleration: np.ndarray | None = None,
    pad: float = 1.0,
) -> PPoly:
    """C2 piecewise quintic through knots with given position, velocity and acceleration.

    Each interval [t_k, t_k+1] holds the unique quintic matching the three values at both knots, so any
    polynomial of degree <= 5 between knots is reproduced exactly. Beyond the first and last knot the curve
    continues C2 as its second-order Taylor polynomial (a constant when the curve ends at rest); ``pad`` [s]
    is the length of those extra pieces (the PPoly extrapolates them further).

    Args:
        t: strictly increasing knot times (m + 1,) [s].
        position: values at the knots (m + 1, ...) in any unit u.
        velocity: first derivatives (m + 1, ...) [u/s]; ``None``: zero.
        acceleration: second derivatives (m + 1, ...) [u/s^2]; ``None``: zero.
        pad: length of the extrapolation pieces [s] (> 0).

    Raises:
        ConfigError: fewer than one knot, knots not strictly increasing, or shapes that disagree.
    """
    t = np.asarray(t, dtype=float)
    p = np.asarray(position, dtype=float)
    v = np.zeros_like(p) if velocity is None else np.asarray(velocity, dtype=float)
    a = np.zeros_like(p) if acceleration is None else np.asarray(acceleration, dtype=float)
    if t.ndim != 1 or t.size < 1:
        raise ConfigError("quintic_hermite", "knots", f"shape {t.shape}", "a 1-D array of knot times")
    if p.shape[0] != t.size or v.shape != p.shape or a.shape != p.shape:
        raise ConfigError(
            "quintic_hermite",
            "position, velocity, acceleration",
            f"{t.size} knots but shapes {p.shape}, {v.shape}, {a.shape}",
            "one row per knot, the same shapes",
        )
    h = np.diff(t)
    if np.any(h <= 0.0):
        raise ConfigError("quintic_hermite", "knots", "not increasing", "strictly increasing knot times")
    coefficients = np.zeros((6, t.size + 1, *p.shape[1:]))  # the pad pieces, the quintics, the pad piece
    _taylor_piece(p[0], v[0], a[0], -pad, coefficients[:, 0])
    if t.size > 1:
        _quintic_coefficients(h, p[:-1], v[:-1], a[:-1], p[1:], v[1:], a[1:], coefficients[:, 1:-1])
    _taylor_piece(p[-1], v[-1], a[-1], 0.0, coefficients[:, -1])
    breaks = np.empty(t.size + 2)
    breaks[0], breaks[1:-1], breaks[-1] = t[0] - pad, t, t[-1] + pad
    return PPoly(coefficients, breaks, extrapolate=True)


def rest_to_rest(t: np.ndarray, points: np.ndarray, pad: float = 1.0) -> PPoly:
    """C2 path through ``points`` (m + 1, ...) at knot times ``t`` [s], at rest (v = a = 0) at every knot.

    Between knots the path moves along the straight segment with the smoothstep profile; it is constant
    before the first and after the last knot.
    """
    return quintic_hermite(t, points, pad=pad)


def step_function(t_switch: np.ndarray, values: np.ndarray) -> PPoly:
    """Piecewise-constant PPoly: ``values[0]`` before ``t_switch[0]``, ``values[k+1]`` from ``t_switch[k]``.

    Args:
        t_switch: strictly increasing switching times (m,) [s].
        values: the m + 1 values.

    Raises:
        ConfigError: the number of values is not one more than the number of switching times.
    """
    t_switch = np.asarray(t_switch, dtype=float)
    values = np.asarray(values, dtype=float)
    if values.shape[0] != t_switch.size + 1:
        raise ConfigError(
            "step_function",
            "values",
            f"{values.shape[0]} for {t_switch.size} switching times",
            f"{t_switch.size + 1}",
        )
    start = (t_switch[0] if t_switch.size else 0.0) - 1.0
    breaks = np.concatenate([[start], t_switch, [(t_switch[-1] if t_switch.size else 0.0) + 1.0]])
    return PPoly(values[None, ...], breaks, extrapolate=True)

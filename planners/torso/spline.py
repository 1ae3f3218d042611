"""The torso-height cubic spline of the "on" method: C2, initial state fixed, N - 1 free parameters.

With knots t_0 < ... < t_{N-1} (four per step, the step ends shared), the C2 cubic spline has 4(N - 1)
coefficients, 3(N - 2) continuity conditions and 3 initial conditions (z, z_dot, z_ddot at t_0), so
N - 1 free parameters (paper, "Parameterization" and "Optimization"). The paper names them by the knot
heights z_k; this module spans the same space with the clamped cubic B-spline basis on the same knots,
whose first three coefficients the initial state fixes. Both are minimal, but the knot-height map is
badly conditioned without an end condition (a height change grows about 3.7x per knot downstream:
condition number ~7e3 for two steps against ~5 for the B-spline coefficients), which slows SLSQP.
:meth:`TorsoSpline.knot_heights` gives the paper's z_k.

Everything is linear in the parameters, so values and derivatives at fixed times are a precomputed
``B @ params + b0`` (TOOLCHAIN_NOTES: never rebuild a spline inside a cost).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..bspline import BSplineBasis
from ..errors import PlanningError
from ..polynomial import PPoly

_DEGREE = 3


@dataclass(frozen=True)
class LinearMap:
    """Values ``B @ params + b0`` of the spline (or of one derivative) at fixed sample times."""

    matrix: np.ndarray
    """B, shape (n_samples, n_params)."""
    offset: np.ndarray
    """b0, the part the initial state sets, shape (n_samples,)."""

    def __call__(self, params: np.ndarray) -> np.ndarray:
        return self.matrix @ params + self.offset


class TorsoSpline:
    """Cubic spline z_b(t) [m] on ``knots`` [s], C2, with z, z_dot, z_ddot fixed at ``knots[0]``.

    Args:
        knots: strictly increasing knot times [s], at least two.
        initial: (z [m], z_dot [m/s], z_ddot [m/s^2]) at ``knots[0]``.

    Raises:
        PlanningError: fewer than two knots, knots not strictly increasing, or a non-finite initial state.
    """

    def __init__(self, knots: Sequence[float] | np.ndarray, initial: Sequence[float] | np.ndarray):
        self.knots = np.asarray(knots, dtype=float)
        self.initial = np.asarray(initial, dtype=float)
        if self.knots.ndim != 1 or self.knots.size < 2:
            raise PlanningError(f"torso spline: need at least two knots, got {self.knots.size}")
        if not np.all(np.diff(self.knots) > 0.0):
            raise PlanningError(f"torso spline: knots must increase strictly, got {self.knots.tolist()}")
        if self.initial.shape != (3,) or not np.all(np.isfinite(self.initial)):
            raise PlanningError(
                f"torso spline: initial (z, z_dot, z_ddot) must be 3 finite numbers: {initial}"
            )
        k0, k1 = self.knots[:1], self.knots[-1:]
        full = np.concatenate([np.repeat(k0, _DEGREE), self.knots, np.repeat(k1, _DEGREE)])
        self._basis = BSplineBasis(full, _DEGREE)
        # Only the first three basis functions (and their first two derivatives) are nonzero at t_0.
        at_start = np.array([row[:3] for row in self._basis.derivatives(self.knots[0], (0, 1, 2))])
        self._fixed = np.linalg.solve(at_start, self.initial)

    @property
    def n_params(self) -> int:
        """Number of free parameters, N - 1."""
        return self.knots.size - 1

    def linear_map(self, t: np.ndarray, nu: int = 0) -> LinearMap:
        """The ``nu``-th time derivative (0, 1, 2) at times ``t`` [s] as ``B @ params + b0``.

        Times outside the knots extrapolate the first or last polynomial piece (as the PPoly does).

        Raises:
            PlanningError: ``nu`` is not 0, 1 or 2.
        """
        return self.linear_maps(t, (nu,))[0]

    def linear_maps(self, t: np.ndarray, orders: tuple[int, ...]) -> list[LinearMap]:
        """:meth:`linear_map` for each derivative order of ``orders`` at the same times (one recursion).

        Raises:
            PlanningError: an order is not 0, 1 or 2.
        """
        phis = self._basis_rows(t, orders)
        return [LinearMap(matrix=phi[:, 3:], offset=phi[:, :3] @ self._fixed) for phi in phis]

    def _basis_rows(self, t: np.ndarray, orders: tuple[int, ...]) -> list[np.ndarray]:
        """The basis and its derivatives of ``orders`` at ``t`` [s] (one recursion), each (n, n_basis).

        Raises:
            PlanningError: an order is not 0, 1 or 2.
        """
        for nu in orders:
            if nu not in (0, 1, 2):
                raise PlanningError(f"torso spline: derivative order must be 0, 1 or 2, got {nu}")
        return self._basis.derivatives(np.atleast_1d(np.asarray(t, dtype=float)), orders)

    def linear_maps_each(self, t: np.ndarray, orders: tuple[int, ...]) -> list[LinearMap]:
        """:meth:`linear_maps` whose rows are, to the bit, ``linear_map(np.array([t_k]), nu)`` for each
        time ``t_k`` alone (the conditions of an initial solution, one at a time in the paper).

        The basis rows of one recursion over all times are those of one time (planners/bspline.py: the
        same operations); b0 is taken row by row, as for one time, because a matrix-vector product over
        several rows may add its three terms in another order than one row's.

        Raises:
            PlanningError: an order is not 0, 1 or 2.
        """
        phis = self._basis_rows(t, orders)
        return [
            LinearMap(
                matrix=phi[:, 3:],
                offset=np.array([(phi[k : k + 1, :3] @ self._fixed)[0] for k in range(phi.shape[0])]),
            )
            for phi in phis
        ]

    def solve_conditions(self, rows: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Parameters that satisfy N - 1 linear conditions ``rows @ params = rhs`` (an initial solution).

        Raises:
            PlanningError: the conditions do not determine the parameters (singular or non-finite).
        """
        rows = np.asarray(rows, dtype=float)
        rhs = np.asarray(rhs, dtype=float)
        if rows.shape != (self.n_params, self.n_params) or rhs.shape != (self.n_params,):
            raise PlanningError(f"torso spline: need {self.n_params} conditions, got {rows.shape[0]}")
        if not (np.isfinite(rows).all() and np.isfinite(rhs).all()) or np.linalg.cond(rows) > 1e12:
            raise PlanningError(
                f"torso spline: the conditions at knots {np.round(self.knots, 3).tolist()} "
                "do not determine the spline"
            )
        return np.linalg.solve(rows, rhs)

    def knot_heights(self, params: np.ndarray) -> np.ndarray:
        """The paper's z_k: heights [m] at knots 1 .. N-1 for ``params``."""
        return self.linear_map(self.knots[1:])(params)

    def ppoly(self, params: np.ndarray) -> PPoly:
        """The spline for ``params`` as a :class:`~planners.polynomial.PPoly` on the knots (extrapolates)."""
        coefficients = np.concatenate([self._fixed, np.asarray(params, dtype=float)])
        left, width = self.knots[:-1], np.diff(self.knots)
        mid = left + 0.5 * width
        # Taylor coefficients at each piece's midpoint, shifted to its left knot (exact for cubics).
        d = (
            np.array(self._basis.combine(coefficients, mid, (0, 1, 2, 3)))
            / np.array([1.0, 1.0, 2.0, 6.0])[:, None]
        )
        h = -0.5 * width
        c = np.empty((4, mid.size))  # highest power first, in s = t - left
        c[0] = d[3]
        c[1] = d[2] + 3.0 * d[3] * h
        c[2] = d[1] + 2.0 * d[2] * h + 3.0 * d[3] * h * h
        c[3] = d[0] + d[1] * h + d[2] * h * h + d[3] * h**3
        return PPoly(c, self.knots)

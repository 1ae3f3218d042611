"""The three-mass model's horizontal CoM solution by B-spline collocation (planning stage 5, paper eq. 1).

Given z_b(t), the feet and the reference ZMP, eq. (1) and its sagittal twin are one linear time-variant ODE
per coordinate (planners/three_mass.py); :func:`solve_horizontal` solves both by least-squares collocation
with the boundary conditions of its docstring.
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .bspline import BSplineBasis
from .errors import ConfigError, PlanningError
from .lapack import solveh_banded_upper
from .pattern import PlannedState, Trajectory
from .polynomial import PPoly, derivatives, sorted_unique
from .three_mass import GRAVITY, ThreeMassModel


@dataclass(frozen=True)
class CollocationConfig:
    """Discretization of the horizontal CoM problem (Buschmann et al. 2007)."""

    degree: int = 5
    """Degree of the B-spline x_b(t), y_b(t) [-] (quintic: C4 inside the horizon)."""
    knot_spacing: float = 0.1
    """Longest knot interval [s]; each segment (step) is split into equal intervals no longer than this."""
    min_intervals: int = 4
    """Fewest knot intervals per segment [-]: short segments (double-support halves) get finer knots."""
    points_per_interval: int = 2
    """Gauss-Legendre collocation points per knot interval [-] (more after a multiple knot)."""
    deviation_time_constant: float = 0.2
    """tau [s] of the least-squares cost, the integral of r^2 + tau^2 (dr/dt)^2 over the horizon with r the
    ZMP deviation from the reference: tau > 0 spreads unavoidable deviations (a start from rest) in time."""
    break_continuity: int = 2
    """Continuity of x_b, y_b at the segment boundaries (phase changes) [-]: C^k there, C^(degree-1)
    between; C2 lets the body acceleration kink where the feet start or stop abruptly."""

    def __post_init__(self) -> None:
        checks = (
            ("degree", self.degree >= 3, ">= 3 (C2 joins)"),
            ("knot_spacing", self.knot_spacing > 0.0, "> 0 s"),
            ("min_intervals", self.min_intervals >= 1, ">= 1"),
            ("points_per_interval", self.points_per_interval >= 2, ">= 2"),
            ("break_continuity", 2 <= self.break_continuity <= self.degree - 1, "2 .. degree - 1"),
            ("deviation_time_constant", self.deviation_time_constant >= 0.0, ">= 0 s"),
        )
        for name, ok, allowed in checks:
            if not ok:
                raise ConfigError("CollocationConfig", name, f"{getattr(self, name)} out of range", allowed)


@dataclass(frozen=True)
class HorizontalSolution:
    """Result of :func:`solve_horizontal`: (x_b, y_b)(t) and how well it meets the reference ZMP."""

    torso_xy: PPoly
    """(x_b, y_b)(t) [m] on [t_start, t_end] (piecewise polynomial, vector-valued)."""
    t_collocation: np.ndarray
    """Collocation times [s]."""
    zmp_residual: np.ndarray
    """ZMP of the solution minus the reference at the collocation points (n, 2) [m]."""
    terminal: str
    """``"capture"`` or ``"rest"`` (see :func:`solve_horizontal`)."""
    solve_time: float
    """Wall-clock time of the solve [s]."""

    @property
    def max_residual(self) -> float:
        """Largest ZMP deviation from the reference at the collocation points [m]."""
        return float(np.max(np.abs(self.zmp_residual)))


def _knots(breaks: np.ndarray, kinks: np.ndarray, config: CollocationConfig) -> tuple[np.ndarray, np.ndarray]:
    """Distinct knots (each segment split evenly, the nearest inner knot moved onto each kink) and a mask of
    the knots where the spline is only C^break_continuity (breaks and kinks)."""
    parts, reduced = [], []
    for a, b in itertools.pairwise(breaks):
        n = max(config.min_intervals, int(np.ceil((b - a) / config.knot_spacing - 1e-9)))
        grid = np.linspace(a, b, n + 1)
        mark = np.zeros(n + 1, dtype=bool)
        mark[0] = True
        spacing = (b - a) / n
        for kink in kinks[(kinks > a + 0.25 * spacing) & (kinks < b - 0.25 * spacing)]:
            inner = np.abs(grid[1:-1] - kink)
            i = 1 + int(np.argmin(inner)) if inner.size else 0
            if i == 0 or mark[i] or inner[i - 1] > 0.5 * spacing:  # no free knot near: add one
                i = int(np.searchsorted(grid, kink))
                grid, mark = np.insert(grid, i, kink), np.insert(mark, i, False)
            grid[i], mark[i] = kink, True
        parts.append(grid[:-1])
        reduced.append(mark[:-1])
    x, mask = np.concatenate([*parts, breaks[-1:]]), np.concatenate([*reduced, [True]])
    return x, mask


def _banded_least_squares(lhs: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """argmin ||lhs x - rhs|| for a banded ``lhs`` (each row's nonzeros in a few consecutive columns, as
    for B-spline collocation): the normal equations in symmetric band storage, solved by banded Cholesky.

    Raises:
        PlanningError: the normal matrix is not positive definite (too few collocation rows).
    """
    nonzero = lhs != 0.0
    first, last = np.argmax(nonzero, axis=1), lhs.shape[1] - 1 - np.argmax(nonzero[:, ::-1], axis=1)
    width = int(np.max(last - first))
    n = lhs.shape[1]
    band = np.zeros((width + 1, n))  # upper form: band[width + i - j, j] = N[i, j]
    for d in range(width + 1):
        band[width - d, d:] = np.einsum("ri,ri->i", lhs[:, : n - d], lhs[:, d:])
    try:
        return solveh_banded_upper(band, lhs.T @ rhs)
    except np.linalg.LinAlgError as exc:
        raise PlanningError(f"three-mass collocation: singular normal equations ({exc})") from None


@functools.cache
def _factorials(degree: int) -> np.ndarray:
    """m! for m = degree .. 0 (the Taylor coefficients' divisors of the piecewise-polynomial form)."""
    factorials = np.array([float(np.prod(np.arange(1, m + 1))) for m in range(degree, -1, -1)])
    factorials.flags.writeable = False
    return factorials


@functools.cache
def _gauss_legendre(count: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1] (cached: numpy computes them by an eigenproblem)."""
    return np.polynomial.legendre.leggauss(count)


def _collocation_points(
    x: np.ndarray, repeat: np.ndarray, per_interval: int
) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points in each knot interval and the square roots of their quadrature weights.

    An interval gains ``multiplicity - 1`` free coefficients at a multiple knot on its left (the start: the
    three pinned ones aside), so it gets as many extra points: every interval stays over-determined and the
    spline cannot swing between the points."""
    h = np.diff(x)
    extra = repeat[:-1] - 1
    extra[0] = repeat[0] - 4
    counts = per_interval + extra
    t, w = np.empty(0), np.empty(0)
    for count in sorted_unique(counts):
        nodes, weights = _gauss_legendre(int(count))
        sel = counts == count
        t = np.r_[t, (x[:-1][sel, None] + 0.5 * h[sel, None] * (nodes[None, :] + 1.0)).ravel()]
        w = np.r_[w, (0.5 * h[sel, None] * weights[None, :]).ravel()]
    order = np.argsort(t)
    return t[order], np.sqrt(w[order])


def solve_horizontal(
    model: ThreeMassModel,
    z_b: Trajectory,
    zmp_reference: Trajectory,
    initial: PlannedState,
    breaks: np.ndarray,
    terminal: str = "capture",
    config: CollocationConfig = CollocationConfig(),
    terminal_point: np.ndarray | None = None,
    kinks: Sequence[float] = (),
) -> HorizontalSolution:
    """Solve the three-mass model (eq. 1 and its sagittal twin) for x_b(t), y_b(t) by spline collocation.

    x_b and y_b are one clamped B-spline each (degree ``config.degree``) on knots that split every segment
    of ``breaks`` (the phase changes) into at least ``min_intervals`` intervals of at most ``knot_spacing``,
    with a knot moved onto each of ``kinks``; at breaks and kinks the spline is only C^break_continuity.
    Both coordinates share the ODE operator, so one least-squares system with two right-hand sides gives
    both. The collocation residual r(t) is the ZMP of the motion minus the reference ZMP [m], taken at
    ``points_per_interval`` Gauss points per interval (about twice as many as free coefficients); the cost
    is the integral of r^2 + tau^2 (dr/dt)^2 (Gauss quadrature; dr/dt by differences of consecutive
    points, starting from the start, where the initial state fixes r). Hard boundary conditions are
    eliminated exactly from the least squares:

    * start: r_b's (x, y) position, velocity and acceleration equal ``initial`` (a C2 join with the
      previous plan). The clamped basis makes these three rows involve only the first three coefficients.
    * end, ``"capture"``: the divergent component of the superposed CoM, xi = c + c'/omega with
      omega^2 = (z_b'' + g)/(z_b - p_z), at T = ``breaks[-1]`` equals ``terminal_point`` (feet at rest at T,
      so xi = point  <=>  u + u'/omega = :meth:`ThreeMassModel.rest_position` of the point): the value for
      a robot coming to rest over that point, or, given the footholds beyond the horizon, the value that
      lets it walk on (``planners.capture`` computes it for the generator). ``"rest"``: at rest at T over
      the point (position there, zero velocity and acceleration) and constant afterwards: the walk's end,
      after settling.
      ``terminal_point`` defaults to the reference ZMP at T.

    Why it stays bounded: the unstable mode e^(omega t) is fixed by the terminal condition and the stable
    mode e^(-omega t) by the start, so no free homogeneous solution is left; where start, end and
    reference disagree (a start from rest, a horizon that grew by one step) the least squares bends the
    ZMP slightly (``zmp_residual``), mostly early in the horizon, instead of letting the CoM drift.

    Args:
        model: masses, foot mass points and support height p_z(t).
        z_b: torso height z_b(t) [m].
        zmp_reference: reference ZMP (x, y)(t) [m] (stage 3).
        initial: r_b state at ``breaks[0]``.
        breaks: increasing segment boundaries [s], ``breaks[0] == initial.t``.
        terminal: ``"capture"`` or ``"rest"``.
        config: spline degree, knot spacing and collocation density.
        terminal_point: (x, y) [m] of the terminal condition; ``None``: the reference ZMP at T.
        kinks: times [s] where the feet's accelerations change abruptly (swing sub-phases): knots there
            get the break continuity too, so that the body can follow.

    Raises:
        ConfigError: ``terminal`` unknown, or ``breaks`` not increasing / not starting at ``initial.t``.
        PlanningError: z_b is not above the support, F_z <= 0, or the solution is not finite.
    """
    return HorizontalProblem(
        model, zmp_reference, initial, breaks, terminal, config, terminal_point, kinks
    ).solve(z_b)


class HorizontalProblem:
    """:func:`solve_horizontal`'s problem without z_b: the knots, the basis at the collocation points, the
    feet terms and the boundary rows, built once per planning cycle and solved for each z_b the cycle
    tries (the estimate with z_b,est, then the strategy's z_b).

    Raises:
        ConfigError: ``terminal`` unknown, or ``breaks`` not increasing / not starting at ``initial.t``.
    """

    def __init__(
        self,
        model: ThreeMassModel,
        zmp_reference: Trajectory,
        initial: PlannedState,
        breaks: np.ndarray,
        terminal: str = "capture",
        config: CollocationConfig = CollocationConfig(),
        terminal_point: np.ndarray | None = None,
        kinks: Sequence[float] = (),
    ):
        breaks = np.asarray(breaks, dtype=float)
        if terminal not in ("capture", "rest"):
            raise ConfigError("solve_horizontal", "terminal", f"got {terminal!r}", "capture, rest")
        if breaks.size < 2 or np.any(np.diff(breaks) <= 0.0) or abs(breaks[0] - initial.t) > 1e-9:
            raise ConfigError(
                "solve_horizontal",
                "breaks",
                f"got {breaks}",
                f"at least two, increasing from initial.t={initial.t}",
            )
        self.model, self.terminal, self.config, self.breaks = model, terminal, config, breaks
        k = config.degree
        x, reduced = _knots(breaks, np.sort(np.asarray(kinks, dtype=float)), config)
        repeat = np.where(reduced, k - config.break_continuity, 1)
        repeat[0] = repeat[-1] = k + 1
        knots = np.repeat(x, repeat)
        n = len(knots) - k - 1
        basis = BSplineBasis(knots, k, extrapolate=False)
        tc, self.quad_w = _collocation_points(x, repeat, config.points_per_interval)
        self.x, self.n, self.tc = x, n, tc
        # Rows: ZMP(u)(tc) - p_ref(tc) = A c - b, ZMP(u) = [m_b (z''+g) u - m_b (z-p_z) u'' + S] / F_z.
        self.ts = ts = np.r_[
            breaks[0], tc
        ]  # the start too: the deviation there is fixed by the initial state
        self.fz_f, self.s, self.p_z = model._feet_terms(ts)
        self.basis_ts, self.basis_ts_dd = basis.derivatives(ts, (0, 2))
        self.zmp_ref_ts = np.asarray(zmp_reference(ts))
        # Boundary conditions C c = d with the pinned coefficients P (first three, last one or three).
        t_a, t_e = breaks[0], breaks[-1]
        self.start = np.vstack(basis.derivatives(t_a, (0, 1, 2)))
        self.d_start = np.vstack([initial.position[:2], initial.velocity[:2], initial.acceleration[:2]])
        point = np.asarray(zmp_reference(t_e) if terminal_point is None else terminal_point, dtype=float)
        self.end_rest = model.rest_position(point, t_e)
        self.b_end = basis.derivatives(t_e, (0, 1, 2))
        self.support_end = float(model.support_height(t_e))
        # Piecewise-polynomial form: local Taylor coefficients at each knot.
        self.basis_knots = basis.derivatives(x[:-1], tuple(range(k, -1, -1)))
        self.fact = _factorials(k)
        self.sqrt_dt = np.sqrt(np.diff(ts)[:, None])
        pinned_end = [n - 1] if terminal == "capture" else [n - 3, n - 2, n - 1]
        self.pinned = np.array([0, 1, 2, *pinned_end])
        free = np.ones(n, dtype=bool)
        free[self.pinned] = False
        self.free = np.flatnonzero(free)  # np.setdiff1d(arange(n), pinned): ascending, the same indices

    def solve(self, z_b: Trajectory) -> HorizontalSolution:
        """x_b(t), y_b(t) for the torso height ``z_b`` [m] (see :func:`solve_horizontal`).

        Raises:
            PlanningError: z_b is not above the support, F_z <= 0, or the solution is not finite.
        """
        t0_wall = time.perf_counter()
        config, model, terminal, ts, n = self.config, self.model, self.terminal, self.ts, self.n
        k = config.degree
        fz_f, s, p_z = self.fz_f, self.s, self.p_z
        zb, zb_dd = (np.asarray(v) for v in derivatives(z_b, ts, (0, 2)))
        m_b = model.body_mass
        lift = m_b * (zb_dd + GRAVITY)
        arm = zb - p_z
        if np.any(arm <= 0.0) or np.any(fz_f + lift <= 0.0):
            i = int(np.argmin(np.minimum(arm, fz_f + lift)))
            raise PlanningError(
                f"three-mass model at t={ts[i]:.3f} s: z_b - p_z = {arm[i]:.3f} m and "
                f"F_z = {fz_f[i] + lift[i]:.1f} N must be > 0"
            )
        f_z = fz_f + lift
        a = (
            np.nan_to_num(lift[:, None] * self.basis_ts - (m_b * arm)[:, None] * self.basis_ts_dd)
            / f_z[:, None]
        )
        b = self.zmp_ref_ts - s / f_z[:, None]

        t_a, t_e = self.breaks[0], self.breaks[-1]
        start, d_start, end_rest, b_end = self.start, self.d_start, self.end_rest, self.b_end
        if terminal == "capture":
            z_e, z_e_dd = (float(v) for v in derivatives(z_b, t_e, (0, 2)))
            omega = np.sqrt((z_e_dd + GRAVITY) / (z_e - self.support_end))
            end, d_end = (b_end[0] + b_end[1] / omega)[None, :], end_rest[None, :]
        else:
            end, d_end = np.vstack(b_end), np.vstack([end_rest, np.zeros(2), np.zeros(2)])
        c_mat, d = np.vstack([start, end]), np.vstack([d_start, d_end])
        pinned, free = self.pinned, self.free
        c_p_inv = np.linalg.inv(c_mat[:, pinned])
        e, hmat = c_p_inv @ d, c_p_inv @ c_mat[:, free]
        a_red = a[:, free] - a[:, pinned] @ hmat
        b_red = b - a[:, pinned] @ e
        # Cost: integral of r^2 + tau^2 r'^2 dt over the horizon (r = ZMP deviation; r' by differences).
        sqrt_dt, quad_w = self.sqrt_dt, self.quad_w
        tau = config.deviation_time_constant
        lhs = np.vstack([quad_w[:, None] * a_red[1:], tau * np.diff(a_red, axis=0) / sqrt_dt])
        rhs = np.vstack([quad_w[:, None] * b_red[1:], tau * np.diff(b_red, axis=0) / sqrt_dt])
        c_free = _banded_least_squares(lhs, rhs)
        coef = np.empty((n, 2))
        coef[free], coef[pinned] = c_free, e - hmat @ c_free
        if not np.all(np.isfinite(coef)):
            raise PlanningError(
                f"three-mass collocation on [{t_a:.3f}, {t_e:.3f}] s gave a non-finite solution"
            )

        ders = np.stack([basis @ coef for basis in self.basis_knots])  # (k+1, n_int, 2)
        coefficients, x_pp = ders / self.fact[:, None, None], self.x
        if terminal == "rest":  # hold the rest position after T
            hold = np.zeros((k + 1, 1, 2))
            hold[-1, 0] = end_rest
            coefficients, x_pp = np.concatenate([coefficients, hold], axis=1), np.r_[self.x, self.x[-1] + 1.0]
        torso_xy = PPoly(coefficients, x_pp)
        return HorizontalSolution(
            torso_xy, self.tc, (a @ coef - b)[1:], terminal, time.perf_counter() - t0_wall
        )

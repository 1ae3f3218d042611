"""Three-mass model (paper eq. 1) and its horizontal CoM solution by B-spline collocation (stage 5).

The model: the upper-body mass m_b at r_b = (x_b, y_b, z_b) and one mass m_f per leg at the foot mass
point r_fi (``RobotDescription.foot_mass_point``, offset from the sole point and turned with the foot yaw).

Moment balance about the ZMP p = (p_x, p_y, p_z), p_z the height of the support surface (so that the
equation holds on platforms as on flat ground): the ground's moment about p has no horizontal part, so

    sum_j m_j [ (z_j - p_z) y''_j - (y_j - p_y)(z''_j + g) ] = 0    (frontal plane, paper eq. 1)
    sum_j m_j [ (z_j - p_z) x''_j - (x_j - p_x)(z''_j + g) ] = 0    (sagittal twin)

With p_z = 0 these are eq. (1) with T_x = p_y F_z and T_y = -p_x F_z, F_z = sum_j m_j (z''_j + g); in
general the contact moments about the world origin are T = p x F (``contact_moments``). Given z_b(t),
the feet and the reference ZMP, each equation is a linear time-variant ODE in x_b (resp. y_b) with the
same operator  m_b (z_b - p_z) u'' - m_b (z_b'' + g) u.
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline, PPoly
from scipy.linalg import solveh_banded

from .errors import ConfigError, PlanningError
from .pattern import PlannedState, Trajectory
from .robot import RobotDescription

GRAVITY = 9.81
"""Gravitational acceleration [m/s^2] (MJCF default option)."""


@dataclass(frozen=True)
class FootMassPoint:
    """r_fi(t): the sole point plus the foot mass point offset turned by the foot yaw (world, [m])."""

    position: Trajectory
    """Sole point [m] (stage 2)."""
    yaw: Trajectory
    """Foot heading [rad] (stage 2)."""
    offset: np.ndarray
    """Foot mass point relative to the sole point in the sole frame [m]."""

    def __call__(self, t: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """The ``nu``-th derivative (0, 1 or 2) of r_fi at ``t`` [s]; shape ``t.shape + (3,)``.

        Raises:
            ValueError: ``nu`` is not 0, 1 or 2.
        """
        if nu not in (0, 1, 2):
            raise ValueError(f"FootMassPoint: derivative order nu={nu} not available (allowed: 0, 1, 2)")
        psi = np.asarray(self.yaw(t))
        turned = turned_offset(self.offset, psi)
        if nu == 0:
            return np.asarray(self.position(t)) + turned
        w = turned[..., :2]  # the horizontal offset turned by psi; its derivatives turn with psi'
        perp = np.stack([-w[..., 1], w[..., 0]], axis=-1)
        if nu == 1:
            d_xy = np.asarray(self.yaw(t, 1))[..., None] * perp
            d = np.concatenate([d_xy, np.zeros((*psi.shape, 1))], axis=-1)
        else:
            d_xy = (
                np.asarray(self.yaw(t, 2))[..., None] * perp - np.asarray(self.yaw(t, 1))[..., None] ** 2 * w
            )
            d = np.concatenate([d_xy, np.zeros((*psi.shape, 1))], axis=-1)
        return np.asarray(self.position(t, nu)) + d


def turned_offset(offset: np.ndarray, yaw: np.ndarray | float) -> np.ndarray:
    """The foot mass point offset (sole frame, [m]) in world axes for the foot heading ``yaw`` [rad]: the
    horizontal part turned by the yaw, the height kept; shape ``yaw.shape + (3,)``."""
    psi = np.asarray(yaw, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    ox, oy, oz = offset
    return np.stack([c * ox - s * oy, s * ox + c * oy, np.full(psi.shape, float(oz))], axis=-1)


@dataclass(frozen=True)
class ThreeMassModel:
    """Masses and the given motions of the three-mass model over one horizon."""

    body_mass: float
    """m_b [kg]."""
    foot_mass: float
    """m_f [kg] (each leg)."""
    foot_points: Mapping[str, Trajectory]
    """r_fi(t) per side [m] (see :class:`FootMassPoint`)."""
    support_height: Trajectory
    """p_z(t): height of the ZMP, i.e. of the support surface [m]."""

    @classmethod
    def from_feet(
        cls,
        robot: RobotDescription,
        foot_position: Mapping[str, Trajectory],
        foot_yaw: Mapping[str, Trajectory],
        support_height: Trajectory,
    ) -> ThreeMassModel:
        """Build the model from the sole trajectories (stage 2) and the robot's masses."""
        points = {
            s: FootMassPoint(foot_position[s], foot_yaw[s], robot.foot_mass_point) for s in foot_position
        }
        return cls(robot.upper_body_mass, robot.foot_mass, points, support_height)

    @property
    def total_mass(self) -> float:
        """M = m_b + 2 m_f [kg]."""
        return self.body_mass + self.foot_mass * len(self.foot_points)

    def _feet_terms(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Feet sums at ``t`` (n,): F_z,f = sum m_f (z''+g) [N]; S = sum m_f [r (z''+g) - (z-p_z) r''] (n, 2).

        Also returns p_z(t) [m]."""
        p_z = np.asarray(self.support_height(t))
        fz = np.zeros(t.shape)
        s = np.zeros((*t.shape, 2))
        for point in self.foot_points.values():
            r, a = np.asarray(point(t)), np.asarray(point(t, 2))
            lift = a[..., 2] + GRAVITY
            fz += self.foot_mass * lift
            s += self.foot_mass * (r[..., :2] * lift[..., None] - (r[..., 2] - p_z)[..., None] * a[..., :2])
        return fz, s, p_z

    def zmp(self, torso_point: Trajectory, t: np.ndarray | float) -> np.ndarray:
        """ZMP (x, y) [m] of r_b = ``torso_point`` and these feet at ``t`` (eq. 1 solved for p)."""
        t = np.asarray(t, dtype=float)
        fz_f, s, p_z = self._feet_terms(t)
        r, a = np.asarray(torso_point(t)), np.asarray(torso_point(t, 2))
        lift = self.body_mass * (a[..., 2] + GRAVITY)
        num = s + lift[..., None] * r[..., :2] - self.body_mass * (r[..., 2] - p_z)[..., None] * a[..., :2]
        return num / (fz_f + lift)[..., None]

    def contact_forces(self, torso_point: Trajectory, t: np.ndarray | float) -> np.ndarray:
        """F = sum_j m_j (r''_j + g e_z) [N] (``t.shape + (3,)``): the total contact force of the motion."""
        f = self.body_mass * np.array(torso_point(t, 2), dtype=float)
        for point in self.foot_points.values():
            f = f + self.foot_mass * np.asarray(point(t, 2))
        f[..., 2] += self.total_mass * GRAVITY
        return f

    def contact_moments(
        self, torso_point: Trajectory, t: np.ndarray | float, zmp: np.ndarray | None = None
    ) -> np.ndarray:
        """(T_x, T_y) [N m] about the world origin: T = p x F with p the ZMP at height p_z (eq. 1).

        ``zmp``: :meth:`zmp` at ``t`` if already computed."""
        t = np.asarray(t, dtype=float)
        p = self.zmp(torso_point, t) if zmp is None else zmp
        p_z = np.asarray(self.support_height(t))
        f = self.contact_forces(torso_point, t)
        t_x = p[..., 1] * f[..., 2] - p_z * f[..., 1]
        t_y = p_z * f[..., 0] - p[..., 0] * f[..., 2]
        return np.stack([t_x, t_y], axis=-1)

    def com(self, torso_point: Trajectory, t: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """Superposed CoM (m_b r_b + m_f r_f1 + m_f r_f2) / M [m] (its ``nu``-th derivative, nu <= 2)."""
        c = self.body_mass * np.asarray(torso_point(t, nu))
        for point in self.foot_points.values():
            c = c + self.foot_mass * np.asarray(point(t, nu))
        return c / self.total_mass

    def rest_position(self, zmp_xy: np.ndarray, t: float) -> np.ndarray:
        """(x_b, y_b) [m] that puts the robot at rest over ``zmp_xy``: the superposed CoM above it."""
        feet = sum(np.asarray(p(t))[:2] for p in self.foot_points.values())
        return (self.total_mass * np.asarray(zmp_xy) - self.foot_mass * feet) / self.body_mass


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
        return solveh_banded(band, lhs.T @ rhs)
    except np.linalg.LinAlgError as exc:
        raise PlanningError(f"three-mass collocation: singular normal equations ({exc})") from None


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
    for count in np.unique(counts):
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
      lets it walk on (``planners.generator`` does that). ``"rest"``: at rest at T over the point (position
      there, zero velocity and acceleration) and constant afterwards: the walk's end, after settling.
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
        ValueError: ``terminal`` unknown, or ``breaks`` not increasing / not starting at ``initial.t``.
        PlanningError: z_b is not above the support, F_z <= 0, or the solution is not finite.
    """
    t0_wall = time.perf_counter()
    breaks = np.asarray(breaks, dtype=float)
    if terminal not in ("capture", "rest"):
        raise ValueError(f"solve_horizontal: terminal '{terminal}' unknown (allowed: capture, rest)")
    if breaks.size < 2 or np.any(np.diff(breaks) <= 0.0) or abs(breaks[0] - initial.t) > 1e-9:
        raise ValueError(f"solve_horizontal: breaks {breaks} must increase from initial.t={initial.t}")
    k = config.degree
    x, reduced = _knots(breaks, np.sort(np.asarray(kinks, dtype=float)), config)
    repeat = np.where(reduced, k - config.break_continuity, 1)
    repeat[0] = repeat[-1] = k + 1
    knots = np.repeat(x, repeat)
    n = len(knots) - k - 1
    basis = BSpline(knots, np.eye(n), k, extrapolate=False)
    tc, quad_w = _collocation_points(x, repeat, config.points_per_interval)

    # Rows: ZMP(u)(tc) - p_ref(tc) = A c - b, ZMP(u) = [m_b (z''+g) u - m_b (z-p_z) u'' + S] / F_z.
    ts = np.r_[breaks[0], tc]  # the start too: the deviation there is fixed by the initial state
    fz_f, s, p_z = model._feet_terms(ts)
    zb, zb_dd = np.asarray(z_b(ts)), np.asarray(z_b(ts, 2))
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
    a = np.nan_to_num(lift[:, None] * basis(ts) - (m_b * arm)[:, None] * basis(ts, 2)) / f_z[:, None]
    b = np.asarray(zmp_reference(ts)) - s / f_z[:, None]

    # Boundary conditions C c = d with the pinned coefficients P (first three, last one or three).
    t_a, t_e = breaks[0], breaks[-1]
    start = np.vstack([basis(t_a, nu) for nu in range(3)])
    d_start = np.vstack([initial.position[:2], initial.velocity[:2], initial.acceleration[:2]])
    point = np.asarray(zmp_reference(t_e) if terminal_point is None else terminal_point, dtype=float)
    end_rest = model.rest_position(point, t_e)
    b_end = [basis(t_e, nu) for nu in range(3)]
    if terminal == "capture":
        omega = np.sqrt((float(z_b(t_e, 2)) + GRAVITY) / (float(z_b(t_e)) - float(model.support_height(t_e))))
        end, d_end, pinned_end = (b_end[0] + b_end[1] / omega)[None, :], end_rest[None, :], [n - 1]
    else:
        end, d_end, pinned_end = (
            np.vstack(b_end),
            np.vstack([end_rest, np.zeros(2), np.zeros(2)]),
            [n - 3, n - 2, n - 1],
        )
    c_mat, d = np.vstack([start, end]), np.vstack([d_start, d_end])
    pinned = np.array([0, 1, 2, *pinned_end])
    free = np.setdiff1d(np.arange(n), pinned)
    c_p_inv = np.linalg.inv(c_mat[:, pinned])
    e, hmat = c_p_inv @ d, c_p_inv @ c_mat[:, free]
    a_red = a[:, free] - a[:, pinned] @ hmat
    b_red = b - a[:, pinned] @ e
    # Cost: integral of r^2 + tau^2 r'^2 dt over the horizon (r = ZMP deviation; r' by differences).
    dt = np.diff(ts)[:, None]
    tau = config.deviation_time_constant
    lhs = np.vstack([quad_w[:, None] * a_red[1:], tau * np.diff(a_red, axis=0) / np.sqrt(dt)])
    rhs = np.vstack([quad_w[:, None] * b_red[1:], tau * np.diff(b_red, axis=0) / np.sqrt(dt)])
    c_free = _banded_least_squares(lhs, rhs)
    coef = np.empty((n, 2))
    coef[free], coef[pinned] = c_free, e - hmat @ c_free
    if not np.all(np.isfinite(coef)):
        raise PlanningError(f"three-mass collocation on [{t_a:.3f}, {t_e:.3f}] s gave a non-finite solution")

    # Piecewise-polynomial form: local Taylor coefficients at each knot.
    ders = np.stack([basis(x[:-1], nu) @ coef for nu in range(k, -1, -1)])  # (k+1, n_int, 2)
    fact = np.array([float(np.prod(np.arange(1, m + 1))) for m in range(k, -1, -1)])
    coefficients, x_pp = ders / fact[:, None, None], x
    if terminal == "rest":  # hold the rest position after T
        hold = np.zeros((k + 1, 1, 2))
        hold[-1, 0] = end_rest
        coefficients, x_pp = np.concatenate([coefficients, hold], axis=1), np.r_[x, x[-1] + 1.0]
    torso_xy = PPoly(coefficients, x_pp)
    return HorizontalSolution(torso_xy, tc, (a @ coef - b)[1:], terminal, time.perf_counter() - t0_wall)

"""A cycle's motion as its Pattern holds it: r_b(t), the heading, and the CoM, ZMP and contact-moment tables.

The planning cycle (``planners.generator``) builds these from its solution: :class:`TorsoPoint` and
:class:`MeanYaw` evaluate the torso point and the upper-body heading; :func:`sample_grid` and
:func:`motion_tables` sample the three-mass model of the motion into PPolys the 1 kHz controller evaluates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from .pattern import Trajectory
from .polynomial import PPoly, derivatives, quintic_hermite, sorted_unique
from .robot import SIDES
from .three_mass import ThreeMassModel


@dataclass(frozen=True)
class TorsoPoint:
    """r_b(t) = (x_b, y_b, z_b); after ``t_hold`` (the walk's end, at rest) it holds its value."""

    xy: Trajectory
    z: Trajectory
    t_hold: float = np.inf

    def __call__(self, t: np.ndarray | float, nu: int = 0) -> np.ndarray:
        return self.derivatives(t, (nu,))[0]

    def derivatives(self, t: np.ndarray | float, orders: tuple[int, ...]) -> list[np.ndarray]:
        """``[self(t, nu) for nu in orders]`` with one evaluation of each coordinate."""
        t = np.asarray(t, dtype=float)
        holds = self.t_hold != np.inf  # else min(t, t_hold) is t and no derivative is held at zero
        tc = np.minimum(t, self.t_hold) if holds else t
        out = []
        for nu, xy, z in zip(
            orders, derivatives(self.xy, tc, orders), derivatives(self.z, tc, orders), strict=True
        ):
            xy, z = np.asarray(xy), np.asarray(z)
            r = np.empty((*z.shape, xy.shape[-1] + 1))
            r[..., :-1], r[..., -1] = xy, z
            out.append(r if nu == 0 or not holds else np.where((t > self.t_hold)[..., None], 0.0, r))
        return out


@dataclass(frozen=True)
class MeanYaw:
    """Upper-body heading [rad]: the mean of the two (unwrapped, C2) foot yaws."""

    foot_yaw: Mapping[str, Trajectory]

    def __call__(self, t: np.ndarray | float, nu: int = 0) -> np.ndarray:
        return cast(np.ndarray, 0.5 * sum(np.asarray(self.foot_yaw[s](t, nu)) for s in SIDES))


_STEP = 1e-4
"""Time step [s] of the one-sided differences that give the tables' slopes."""


_SAME_KNOT = 1e-9
"""Knots of the inputs closer than this [s] are one sample time of the tables (:func:`sample_grid`)."""


def sample_grid(inputs: Sequence[Trajectory], t0: float, t_end: float, spacing: float) -> np.ndarray:
    """Sample times [s] of the tables over [t0, t_end]: every knot (``x`` of a PPoly) of the inputs (slopes
    of the ZMP jump there) and the ends, filled so that no two samples are more than ``spacing`` [s] apart.
    """
    knots = sorted_unique(np.concatenate([np.asarray(getattr(f, "x", [])) for f in inputs] + [[t0, t_end]]))
    knots = knots[(knots >= t0) & (knots <= t_end)]
    # One sample per event: the inputs' knots of one event (a phase change) differ by rounding, and a table
    # piece that short (4e-16 s) has coefficients of the order of rounding / length^5.
    keep = np.r_[True, np.diff(knots) > _SAME_KNOT]
    if not keep[-1]:  # the end stays exactly t_end, in place of the knot just before it
        keep[np.flatnonzero(keep)[-1]] = False
        keep[-1] = True
    knots = knots[keep]
    # Each interval [a, b] split into m = ceil((b - a) / spacing) equal parts, the samples after a: what
    # np.linspace(a, b, m + 1)[1:] gives (a + j (b - a) / m, the last exactly b), for all intervals at once.
    a, b = knots[:-1], knots[1:]
    delta = b - a
    parts = np.ceil(delta / spacing).astype(int)
    interval = np.repeat(np.arange(parts.size), parts)
    last = np.cumsum(parts) - 1
    j = (np.arange(interval.size) - (last - parts + 1)[interval] + 1).astype(float)
    fill = j * (delta / parts)[interval] + a[interval]
    fill[last] = b
    return np.concatenate([knots[:1], fill])


def _one_sided_table(grid: np.ndarray, samples: np.ndarray) -> PPoly:
    """Cubic Hermite pieces through the values at the grid times [s] and the one-sided slopes at each
    piece's ends (second-order differences), C1 where the sampled function is; constant after the last.

    ``samples`` (5, n, ...) holds the function at ``grid + k * _STEP`` for k = -2 .. 2. For the ZMP and the
    contact moments, whose slope jumps where a foot's or the CoM's jerk does (at the grid's knots)."""
    p = dict(zip((-2, -1, 0, 1, 2), samples, strict=True))
    right = (-3.0 * p[0] + 4.0 * p[1] - p[2]) / (2.0 * _STEP)  # slope at each sample, from its right
    left = (3.0 * p[0] - 4.0 * p[-1] + p[-2]) / (2.0 * _STEP)
    dt = np.diff(grid).reshape(-1, *([1] * (p[0].ndim - 1)))
    y0, y1, s0, s1 = p[0][:-1], p[0][1:], right[:-1], left[1:]
    c3 = (s0 + s1 - 2.0 * (y1 - y0) / dt) / dt**2
    c2 = (3.0 * (y1 - y0) / dt - 2.0 * s0 - s1) / dt
    last = np.zeros((4, 1, *p[0].shape[1:]))
    last[3, 0] = p[0][-1]  # the walk's end is at rest
    return PPoly(np.concatenate([np.stack([c3, c2, s0, y0]), last], axis=1), np.r_[grid, grid[-1] + 1.0])


def motion_tables(
    model: ThreeMassModel, torso_point: Trajectory, grid: np.ndarray
) -> tuple[PPoly, PPoly, PPoly]:
    """CoM (C2 quintic Hermite, exact derivatives), ZMP and contact moments (:func:`_one_sided_table`) of
    the motion at the grid times [s]: PPolys the 1 kHz controller evaluates in a few us (model: 100 us)."""
    t = (grid[None, :] + _STEP * np.arange(-2, 3)[:, None]).ravel()
    samples = model.sample(torso_point, t)  # row 2 of the five is the grid itself
    on_grid = slice(2 * grid.size, 3 * grid.size)
    position = (samples.torso[on_grid], [r[on_grid] for r, _ in samples.feet])
    acceleration = (samples.torso_acceleration[on_grid], [a[on_grid] for _, a in samples.feet])
    com = quintic_hermite(
        grid,
        model.com(torso_point, grid, 0, position),
        model.com(torso_point, grid, 1),
        model.com(torso_point, grid, 2, acceleration),
    )
    zmp = model.zmp(torso_point, t, samples)
    moments = model.contact_moments(torso_point, t, zmp, samples)
    shape = (5, grid.size, 2)
    return com, _one_sided_table(grid, zmp.reshape(shape)), _one_sided_table(grid, moments.reshape(shape))

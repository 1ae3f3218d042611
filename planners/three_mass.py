"""Three-mass model (paper eq. 1): masses, foot mass points, ZMP and contact forces of a given motion.

The model: the upper-body mass m_b at r_b = (x_b, y_b, z_b) and one mass m_f per leg at the foot mass
point r_fi (``RobotDescription.foot_mass_point``, offset from the sole point and turned with the foot yaw).

Moment balance about the ZMP p = (p_x, p_y, p_z), p_z the height of the support surface (so that the
equation holds on platforms as on flat ground): the ground's moment about p has no horizontal part, so

    sum_j m_j [ (z_j - p_z) y''_j - (y_j - p_y)(z''_j + g) ] = 0    (frontal plane, paper eq. 1)
    sum_j m_j [ (z_j - p_z) x''_j - (x_j - p_x)(z''_j + g) ] = 0    (sagittal twin)

With p_z = 0 these are eq. (1) with T_x = p_y F_z and T_y = -p_x F_z, F_z = sum_j m_j (z''_j + g); in
general the contact moments about the world origin are T = p x F (``contact_moments``). Given z_b(t),
the feet and the reference ZMP, each equation is a linear time-variant ODE in x_b (resp. y_b) with the
same operator  m_b (z_b - p_z) u'' - m_b (z_b'' + g) u, which planners/collocation.py solves.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .pattern import Trajectory
from .polynomial import derivatives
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
            ConfigError: ``nu`` is not 0, 1 or 2.
        """
        if nu not in (0, 1, 2):
            raise ConfigError("FootMassPoint", "nu", f"derivative order nu={nu}", "0, 1, 2")
        if nu == 0:
            psi = np.asarray(self.yaw(t))
            return np.asarray(self.position(t)) + turned_offset(self.offset, psi)
        psi, *yaw_rates = derivatives(self.yaw, t, tuple(range(nu + 1)))
        return self._derivative(nu, psi, turned_offset(self.offset, psi), yaw_rates, self.position(t, nu))

    def position_and_acceleration(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """``self(t)`` and ``self(t, 2)`` with one evaluation of the heading and one of the sole point."""
        psi, *yaw_rates = derivatives(self.yaw, t, (0, 1, 2))
        turned = turned_offset(self.offset, psi)
        position, acceleration = derivatives(self.position, t, (0, 2))
        return np.asarray(position) + turned, self._derivative(2, psi, turned, yaw_rates, acceleration)

    @staticmethod
    def _derivative(
        nu: int, psi: np.ndarray, turned: np.ndarray, yaw_rates: list[np.ndarray], sole: np.ndarray
    ) -> np.ndarray:
        """The ``nu``-th derivative (1 or 2) from the heading ``psi``, its :func:`turned_offset`, its
        derivatives psi' (and psi'') and the sole point's ``nu``-th derivative at t."""
        # The horizontal offset w turned by psi; its derivatives turn with psi': d/dt w = psi' perp(w),
        # perp(w) = (-w_y, w_x), and d^2/dt^2 w = psi'' perp(w) - psi'^2 w. Component by component, the
        # sole point's derivative plus that (plus 0.0 in z, as the stacked form added).
        w_x, w_y = turned[..., 0], turned[..., 1]
        rate = np.asarray(yaw_rates[0])
        out = np.array(sole, dtype=float)
        if nu == 1:
            out[..., 0] += rate * -w_y
            out[..., 1] += rate * w_x
        else:
            turn, spin = np.asarray(yaw_rates[1]), rate**2
            out[..., 0] += turn * -w_y - spin * w_x
            out[..., 1] += turn * w_x - spin * w_y
        out[..., 2] += 0.0
        return out


def _position_and_acceleration(point: Trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A foot mass point and its second derivative at ``t`` (one heading evaluation for a FootMassPoint)."""
    if isinstance(point, FootMassPoint):
        return point.position_and_acceleration(t)
    return np.asarray(point(t)), np.asarray(point(t, 2))


def turned_offset(offset: np.ndarray, yaw: np.ndarray | float) -> np.ndarray:
    """The foot mass point offset (sole frame, [m]) in world axes for the foot heading ``yaw`` [rad]: the
    horizontal part turned by the yaw, the height kept; shape ``yaw.shape + (3,)``."""
    psi = np.asarray(yaw, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    ox, oy, oz = offset
    out = np.empty((*psi.shape, 3))
    out[..., 0] = c * ox - s * oy
    out[..., 1] = s * ox + c * oy
    out[..., 2] = float(oz)
    return out


@dataclass(frozen=True)
class MotionSamples:
    """The model's trajectories at a set of times (:meth:`ThreeMassModel.sample`), for its ZMP, contact force
    and moments to share one evaluation."""

    p_z: np.ndarray
    """Support height p_z [m]."""
    feet: tuple[tuple[np.ndarray, np.ndarray], ...]
    """Per foot mass point (``foot_points`` order): r_fi [m] and r_fi'' [m/s^2]."""
    torso: np.ndarray
    """r_b [m]."""
    torso_acceleration: np.ndarray
    """r_b'' [m/s^2]."""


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

    def sample(self, torso_point: Trajectory, t: np.ndarray | float) -> MotionSamples:
        """Every trajectory the ZMP and the contact wrench need, evaluated once at ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        feet = tuple(_position_and_acceleration(p, t) for p in self.foot_points.values())
        torso, torso_acceleration = derivatives(torso_point, t, (0, 2))
        return MotionSamples(
            np.asarray(self.support_height(t)), feet, np.asarray(torso), np.asarray(torso_acceleration)
        )

    def _feet_terms(
        self, t: np.ndarray, feet: tuple[tuple[np.ndarray, np.ndarray], ...] | None = None, p_z=None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Feet sums at ``t`` (n,): F_z,f = sum m_f (z''+g) [N]; S = sum m_f [r (z''+g) - (z-p_z) r''] (n, 2).

        Also returns p_z(t) [m]. ``feet``, ``p_z``: :attr:`MotionSamples.feet` and ``.p_z`` at ``t``, if
        already evaluated."""
        p_z = np.asarray(self.support_height(t)) if p_z is None else p_z
        if feet is None:
            feet = tuple(_position_and_acceleration(p, t) for p in self.foot_points.values())
        fz = np.zeros(t.shape)
        s = np.zeros((*t.shape, 2))
        for r, a in feet:
            lift = a[..., 2] + GRAVITY
            fz += self.foot_mass * lift
            s += self.foot_mass * (r[..., :2] * lift[..., None] - (r[..., 2] - p_z)[..., None] * a[..., :2])
        return fz, s, p_z

    def zmp(
        self, torso_point: Trajectory, t: np.ndarray | float, samples: MotionSamples | None = None
    ) -> np.ndarray:
        """ZMP (x, y) [m] of r_b = ``torso_point`` and these feet at ``t`` (eq. 1 solved for p).

        ``samples``: :meth:`sample` at ``t`` if already evaluated."""
        t = np.asarray(t, dtype=float)
        m = self.sample(torso_point, t) if samples is None else samples
        fz_f, s, p_z = self._feet_terms(t, m.feet, m.p_z)
        r, a = m.torso, m.torso_acceleration
        lift = self.body_mass * (a[..., 2] + GRAVITY)
        num = s + lift[..., None] * r[..., :2] - self.body_mass * (r[..., 2] - p_z)[..., None] * a[..., :2]
        return num / (fz_f + lift)[..., None]

    def contact_forces(
        self, torso_point: Trajectory, t: np.ndarray | float, samples: MotionSamples | None = None
    ) -> np.ndarray:
        """F = sum_j m_j (r''_j + g e_z) [N] (``t.shape + (3,)``): the total contact force of the motion.

        ``samples``: :meth:`sample` at ``t`` if already evaluated."""
        if samples is None:
            f = self.body_mass * np.array(torso_point(t, 2), dtype=float)
            feet = (np.asarray(point(t, 2)) for point in self.foot_points.values())
        else:
            f = self.body_mass * np.array(samples.torso_acceleration, dtype=float)
            feet = (a for _, a in samples.feet)
        for a in feet:
            f = f + self.foot_mass * a
        f[..., 2] += self.total_mass * GRAVITY
        return f

    def contact_moments(
        self,
        torso_point: Trajectory,
        t: np.ndarray | float,
        zmp: np.ndarray | None = None,
        samples: MotionSamples | None = None,
    ) -> np.ndarray:
        """(T_x, T_y) [N m] about the world origin: T = p x F with p the ZMP at height p_z (eq. 1).

        ``zmp``: :meth:`zmp` at ``t`` if already computed; ``samples``: :meth:`sample` at ``t`` likewise."""
        t = np.asarray(t, dtype=float)
        p = self.zmp(torso_point, t, samples) if zmp is None else zmp
        p_z = np.asarray(self.support_height(t)) if samples is None else samples.p_z
        f = self.contact_forces(torso_point, t, samples)
        t_x = p[..., 1] * f[..., 2] - p_z * f[..., 1]
        t_y = p_z * f[..., 0] - p[..., 0] * f[..., 2]
        return np.stack([t_x, t_y], axis=-1)

    def com(
        self,
        torso_point: Trajectory,
        t: np.ndarray | float,
        nu: int = 0,
        values: tuple[np.ndarray, Sequence[np.ndarray]] | None = None,
    ) -> np.ndarray:
        """Superposed CoM (m_b r_b + m_f r_f1 + m_f r_f2) / M [m] (its ``nu``-th derivative, nu <= 2).

        ``values``: that derivative of r_b and of each foot mass point (``foot_points`` order) at ``t``, if
        already evaluated."""
        if values is None:
            values = (torso_point(t, nu), [point(t, nu) for point in self.foot_points.values()])
        c = self.body_mass * np.asarray(values[0])
        for foot in values[1]:
            c = c + self.foot_mass * np.asarray(foot)
        return c / self.total_mass

    def rest_position(self, zmp_xy: np.ndarray, t: float) -> np.ndarray:
        """(x_b, y_b) [m] that puts the robot at rest over ``zmp_xy``: the superposed CoM above it."""
        feet = sum(np.asarray(p(t))[:2] for p in self.foot_points.values())
        return (self.total_mass * np.asarray(zmp_xy) - self.foot_mass * feet) / self.body_mass

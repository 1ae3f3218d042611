"""Full 3-D evaluation of a pattern (the paper's Parameter Optimization): IK, margins, eq. (7), ZMP."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError
from .ik import WholeBodyIK
from .ik_targets import targets_from_pattern_samples
from .multibody import multibody_zmp
from .pattern import Pattern
from .robot import SIDES, JointLimits, RobotDescription

#: A joint within this distance of a hardware limit counts as "at the limit" (DESIGN.md result JSON) [rad].
AT_LIMIT_BAND = np.deg2rad(1.0)


@dataclass(frozen=True)
class EvaluationConfig:
    """Weights of eq. (7) on the full model and the IK settings of the evaluation. The weights have the
    names of ``planners.torso.on.OnConfig``'s (``w_velocity``, ``w_joint_limit``, ``w_z_max``: the paper's
    w, w_jl, w_zm); the terms they weigh are the full model's."""

    w_velocity: float = 1.0
    """w of eq. (7), on q_dot^T q_dot over all 24 joints [1/(rad/s)^2]."""
    w_joint_limit: float = 1.0
    """w_jl of eq. (7) [-]."""
    joint_limit_band: float = np.deg2rad(5.0)
    """Width of the band inside the software limits where H_jl grows [rad]."""
    w_z_max: float = 1.0
    """w_zm of eq. (7) on the full model: weight of H_zm, here the IK-residual penalty (the full model's
    "beyond reach") [-]."""
    residual_scale: float = 1e-3
    """IK residual at which H_zm reaches 1 [m or rad]."""
    ik_tolerance: float = 1e-6
    """Pattern-IK convergence bound on the max-norm task error [m or rad]."""
    ik_max_iterations: int = 50
    """Pattern-IK iterations per sample (warm-started sample to sample)."""

    def __post_init__(self) -> None:
        for name in ("joint_limit_band", "residual_scale", "ik_tolerance"):
            if not getattr(self, name) > 0.0:
                raise ConfigError("EvaluationConfig", name, f"got {getattr(self, name)!r}", "> 0")
        for name in ("w_velocity", "w_joint_limit", "w_z_max"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError("EvaluationConfig", name, f"got {getattr(self, name)!r}", ">= 0")
        if self.ik_max_iterations < 1:
            value = self.ik_max_iterations
            raise ConfigError("EvaluationConfig", "ik_max_iterations", f"got {value}", ">= 1")


@dataclass(frozen=True)
class PatternEvaluation:
    """A pattern sampled on [t0, t1] and solved by whole-body IK; arrays per sample, then per joint."""

    times: np.ndarray
    """Sample times [s], (n,)."""
    configurations: np.ndarray = field(repr=False)
    """Pinocchio configurations (n, nq)."""
    joint_names: tuple[str, ...]
    joint_angles: np.ndarray = field(repr=False)
    """q(t) [rad], (n, 24)."""
    joint_velocities: np.ndarray = field(repr=False)
    """q_dot(t) by finite differences [rad/s], (n, 24)."""
    hardware_margin: np.ndarray
    """Per joint, the smallest distance to a hardware limit over the samples [rad] (< 0: violated)."""
    software_margin: np.ndarray
    """Per joint, the smallest distance to a software limit over the samples [rad]."""
    nearest_hardware_joint: str
    """The joint with the smallest :attr:`hardware_margin`."""
    nearest_software_joint: str
    """The joint with the smallest :attr:`software_margin`."""
    time_at_hardware_limit: np.ndarray
    """Per joint, time spent within :data:`AT_LIMIT_BAND` of a hardware limit [s]."""
    joint_velocity_cost: float
    """Integral of q_dot^T q_dot over all 24 joints [rad^2/s]."""
    cost: float
    """Eq. (7) on the full model: integral of w q_dot^T q_dot + w_jl H_jl + w_zm H_zm [-]."""
    cost_terms: Mapping[str, float]
    """The three weighted integrals of :attr:`cost`: ``velocity``, ``joint_limit``, ``residual``."""
    ik_residual: np.ndarray
    """Max-norm IK task error per sample [m or rad]."""
    ik_iterations: np.ndarray
    """IK iterations per sample."""
    zmp: np.ndarray = field(repr=False)
    """ZMP from multibody inverse dynamics on the support plane (:func:`multibody_zmp`) [m], (n, 2); all NaN
    when some IK sample did not converge (the configurations are then no motion whose dynamics means much)."""
    zmp_planned: np.ndarray = field(repr=False)
    """The pattern's reference ZMP at the same times [m], (n, 2)."""
    support_height: np.ndarray = field(repr=False)
    """Height of the plane of :attr:`zmp`: mean sole height of the feet in contact [m], (n,)."""
    ik_tolerance: float = 1e-6
    """The tolerance the IK was asked for [m or rad]."""

    @property
    def ik_residual_max(self) -> float:
        """Largest IK residual over the samples [m or rad]."""
        return float(np.max(self.ik_residual))

    @property
    def converged(self) -> bool:
        """True when every sample reached the IK tolerance."""
        return bool(np.all(self.ik_residual <= self.ik_tolerance))

    def margin_by_joint(self, kind: str = "hardware") -> dict[str, float]:
        """Minimum margin [rad] per joint name, to the ``"hardware"`` or ``"software"`` limits.

        Raises:
            ConfigError: ``kind`` is neither.
        """
        if kind not in ("hardware", "software"):
            raise ConfigError(
                "PatternEvaluation.margin_by_joint", "kind", f"got {kind!r}", "hardware, software"
            )
        margin = self.hardware_margin if kind == "hardware" else self.software_margin
        return dict(zip(self.joint_names, margin.tolist(), strict=True))

    def time_at_limit_by_joint(self) -> dict[str, float]:
        """Seconds within 1 deg of a hardware limit, per joint name."""
        return dict(zip(self.joint_names, self.time_at_hardware_limit.tolist(), strict=True))


# ---------------------------------------------------------------------- per-joint measures (reusable)
def sample_weights(times: np.ndarray) -> np.ndarray:
    """Trapezoid quadrature weights [s] of sample times (n,); they sum to ``times[-1] - times[0]``."""
    h = np.diff(np.asarray(times, dtype=float))
    w = np.zeros(len(times))
    w[:-1] += h / 2.0
    w[1:] += h / 2.0
    return w


def joint_limit_margins(joint_angles: np.ndarray, limits: JointLimits) -> np.ndarray:
    """Per joint, the minimum over the samples (n, 24) of the distance to the nearer limit [rad]."""
    return np.min(limits.margin(np.atleast_2d(joint_angles)), axis=0)


def time_at_limit(
    times: np.ndarray, joint_angles: np.ndarray, limits: JointLimits, band: float = AT_LIMIT_BAND
) -> np.ndarray:
    """Per joint, the time [s] within ``band`` [rad] of (or past) a limit, by trapezoid weights."""
    at_limit = limits.margin(np.atleast_2d(joint_angles)) < band
    return sample_weights(times) @ at_limit


def joint_velocity_cost(times: np.ndarray, joint_velocities: np.ndarray) -> float:
    """Integral over time of q_dot^T q_dot [rad^2/s] (trapezoid)."""
    return float(sample_weights(times) @ np.sum(np.asarray(joint_velocities) ** 2, axis=1))


def joint_limit_penalty(joint_angles: np.ndarray, limits: JointLimits, band: float) -> np.ndarray:
    """H_jl(t) of eq. (7) on the full model, per sample (n,).

    Sum over the joints of ``(max(0, band - m) / band)^2``, with ``m`` the margin to the (software) limits:
    0 while every joint is more than ``band`` inside, 1 for a joint exactly at its limit, growing
    quadratically past it; continuously differentiable in the joint angles.
    """
    depth = np.maximum(0.0, band - limits.margin(np.atleast_2d(joint_angles))) / band
    return np.sum(depth**2, axis=1)


def finite_difference_velocities(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """d values / dt along axis 0 by second-order finite differences (central inside, one-sided at ends).

    Raises:
        ConfigError: fewer than 3 samples.
    """
    if len(times) < 3:
        raise ConfigError("finite_difference_velocities", "times", f"{len(times)} samples", "at least 3")
    return np.gradient(np.asarray(values, dtype=float), np.asarray(times, dtype=float), axis=0, edge_order=2)


class FiniteDifference:
    """:func:`finite_difference_velocities` at fixed sample times, its coefficients computed once.

    The formulas and their order of operations are ``np.gradient``'s (``edge_order=2``, axis 0; NumPy 2.x):
    one divided difference over the uniform spacing when every step is bit-equal, else the three-point
    weights of each sample; so the values are ``np.gradient``'s to the bit (tests/test_evaluation.py), without
    its per-call set-up (~0.1 ms of each off candidate, planners/torso/off.py).

    Raises:
        ConfigError: fewer than 3 samples.
    """

    def __init__(self, times: np.ndarray):
        times = np.asarray(times, dtype=float)
        if len(times) < 3:
            raise ConfigError("FiniteDifference", "times", f"{len(times)} samples", "at least 3")
        dx = np.diff(times)
        self.uniform = bool((dx == dx[0]).all())
        """Every step equal: ``np.gradient``'s uniform formulas."""
        if self.uniform:
            h = dx[0]
            self._twice_h = 2.0 * h
            self._first = (-1.5 / h, 2.0 / h, -0.5 / h)
            self._last = (0.5 / h, -2.0 / h, 1.5 / h)
        else:
            dx1, dx2 = dx[0:-1], dx[1:]
            self._inside = (
                -(dx2) / (dx1 * (dx1 + dx2)),
                (dx2 - dx1) / (dx1 * dx2),
                dx1 / (dx2 * (dx1 + dx2)),
            )
            dx1, dx2 = dx[0], dx[1]
            self._first = (
                -(2.0 * dx1 + dx2) / (dx1 * (dx1 + dx2)),
                (dx1 + dx2) / (dx1 * dx2),
                -dx1 / (dx2 * (dx1 + dx2)),
            )
            dx1, dx2 = dx[-2], dx[-1]
            self._last = (
                dx2 / (dx1 * (dx1 + dx2)),
                -(dx2 + dx1) / (dx1 * dx2),
                (2.0 * dx2 + dx1) / (dx2 * (dx1 + dx2)),
            )
        self.n = len(times)

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """d values / dt along axis 0 (values: (n, ...) at the times given)."""
        f = np.asarray(values, dtype=float)
        out = np.empty_like(f)
        if self.uniform:
            out[1:-1] = (f[2:] - f[:-2]) / self._twice_h
        else:
            column = (slice(None),) + (None,) * (f.ndim - 1)
            a, b, c = (w[column] for w in self._inside)
            out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
        a, b, c = self._first
        out[0] = a * f[0] + b * f[1] + c * f[2]
        a, b, c = self._last
        out[-1] = a * f[-3] + b * f[-2] + c * f[-1]
        return out


# ---------------------------------------------------------------------- the evaluation
def evaluate_pattern(
    pattern: Pattern,
    robot: RobotDescription,
    t0: float,
    t1: float,
    dt: float = 0.01,
    ik: WholeBodyIK | None = None,
    q_init: np.ndarray | None = None,
    config: EvaluationConfig | None = None,
) -> PatternEvaluation:
    """Sample ``pattern`` on [t0, t1] every ``dt`` [s], solve whole-body IK, and score it (eq. (7)).

    Eq. (7) on the full model: ``f = int w q_dot^T q_dot + w_jl H_jl + w_zm H_zm dt`` with q_dot over all
    24 joints, H_jl from :func:`joint_limit_penalty` (a band inside the software limits) and
    H_zm = (IK residual / residual_scale)^2: where the 2-D model penalizes z_b above z_max, the full model
    penalizes what the IK cannot reach (zero for a reachable pattern).

    Non-converged IK samples do not raise: they show in :attr:`PatternEvaluation.ik_residual` and in the cost,
    so that a parameter optimization can rank unreachable candidates; check ``converged`` before using q.

    Args:
        pattern: the pattern; it must be defined on [t0, t1].
        robot: its robot.
        t0, t1: the interval [s], t1 > t0; the samples include both ends.
        dt: nominal sample spacing [s] (the samples are evenly spaced, at most ``dt`` apart).
        ik: a solver to reuse (else one is built with the default :class:`IKConfig`).
        q_init: warm start of the first sample (else :meth:`WholeBodyIK.initial_guess`).
        config: weights and IK settings.

    Raises:
        ConfigError: ``t1 <= t0`` or ``dt <= 0``.
        NumericalError: a non-finite pattern sample, or (converged IK only) a sample whose motion needs a
            pulling ground force (no ZMP, see :func:`multibody_zmp`).
    """
    config = config if config is not None else EvaluationConfig()
    if not t1 > t0 or not dt > 0.0:
        raise ConfigError(
            "evaluate_pattern", "t0, t1, dt", f"got t0={t0}, t1={t1}, dt={dt}", "t1 > t0 and dt > 0"
        )
    ik = ik if ik is not None else WholeBodyIK(robot)
    kin = ik.kinematics
    n = max(3, int(np.ceil((t1 - t0) / dt - 1e-9)) + 1)
    times = np.linspace(t0, t1, n)
    targets = targets_from_pattern_samples(pattern, times, robot)
    q0 = q_init if q_init is not None else ik.initial_guess(targets[0])
    results = ik.solve_sequence(
        targets, q0, max_iterations=config.ik_max_iterations, tolerance=config.ik_tolerance
    )
    configurations = np.array([r.q for r in results])
    residual = np.array([r.residual for r in results])
    converged = all(r.converged for r in results)
    angles = kin.joint_angles(configurations)
    velocities = finite_difference_velocities(times, angles)
    hw, sw = robot.hardware_limits, robot.software_limits
    hw_margin, sw_margin = joint_limit_margins(angles, hw), joint_limit_margins(angles, sw)
    weights = sample_weights(times)
    terms = {
        "velocity": config.w_velocity * joint_velocity_cost(times, velocities),
        "joint_limit": config.w_joint_limit
        * float(weights @ joint_limit_penalty(angles, sw, config.joint_limit_band)),
        "residual": config.w_z_max * float(weights @ (residual / config.residual_scale) ** 2),
    }
    support = _support_height(pattern, times, targets)
    return PatternEvaluation(
        times=times,
        configurations=configurations,
        joint_names=robot.joint_names,
        joint_angles=angles,
        joint_velocities=velocities,
        hardware_margin=hw_margin,
        software_margin=sw_margin,
        nearest_hardware_joint=robot.joint_names[int(np.argmin(hw_margin))],
        nearest_software_joint=robot.joint_names[int(np.argmin(sw_margin))],
        time_at_hardware_limit=time_at_limit(times, angles, hw),
        joint_velocity_cost=joint_velocity_cost(times, velocities),
        cost=float(sum(terms.values())),
        cost_terms=terms,
        ik_residual=residual,
        ik_iterations=np.array([r.iterations for r in results]),
        zmp=multibody_zmp(times, configurations, robot, support, kinematics=kin)
        if converged
        else np.full((n, 2), np.nan),
        zmp_planned=np.asarray(pattern.zmp(times)).reshape(n, 2),
        support_height=support,
        ik_tolerance=config.ik_tolerance,
    )


def _support_height(pattern: Pattern, times: np.ndarray, targets: list) -> np.ndarray:
    """Mean sole height [m] of the feet in contact per sample (both feet when neither is)."""
    z = np.array([[t.foot_position[s][2] for s in SIDES] for t in targets])
    contact = np.stack([np.asarray(pattern.contact[s](times)).reshape(len(times)) > 0.5 for s in SIDES], 1)
    contact[~contact.any(axis=1)] = True
    return np.sum(z * contact, axis=1) / np.sum(contact, axis=1)

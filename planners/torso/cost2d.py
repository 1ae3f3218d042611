"""The cost of eq. (7) on the 2-D model, with its analytic gradient through the torso spline's linear map."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import PlanningError
from ..pattern import Step
from .inputs2d import SagittalInputs
from .model2d import Model2D
from .spline import LinearMap

if TYPE_CHECKING:
    from .on import OnConfig


def nominal_reference(steps: tuple[Step, ...], t: np.ndarray, nominal_height: float) -> np.ndarray:
    """The nominal height above the mean foothold height at ``t`` [m] (the floor of ``w_floor``).

    The swing foot counts with its start foothold until lift-off and its target from touch-down on,
    blended (smoothstep) in between; its lift above the ground does not raise the reference.
    """
    t = np.asarray(t, dtype=float)
    feet = 0.5 * (steps[0].start["left"].position[2] + steps[0].start["right"].position[2]) * np.ones(t.shape)
    for step in steps:
        stance = step.start[step.stance_side].position[2]
        swing = step.start[step.swing_side].position[2]
        s = np.clip((t - step.t_liftoff) / max(step.t_touchdown - step.t_liftoff, 1e-9), 0.0, 1.0)
        blend = swing + s * s * (3.0 - 2.0 * s) * (step.target.position[2] - swing)
        feet = np.where(t >= step.t_start, 0.5 * (stance + blend), feet)
    return feet + nominal_height


def height_floor(
    model: Model2D,
    inputs: SagittalInputs,
    steps: tuple[Step, ...],
    nominal_height: float,
    knee: float,
) -> np.ndarray:
    """z_floor(t) [m] at ``inputs.t``: the nominal height above the footholds, but never higher than the
    height at which the straighter leg keeps ``knee`` [rad] of flexion (:meth:`Model2D.z_at_knee`).

    The one-sided term ``w_floor`` of :class:`TorsoCost` penalizes z_b below it (see planners/torso/on.py).
    """
    nominal = nominal_reference(steps, inputs.t, nominal_height)
    return np.minimum(nominal, model.z_at_knee(inputs, knee))


def _sum(a: np.ndarray, axis: int | tuple[int, ...] | None = None) -> np.ndarray:
    """np.sum without its Python dispatch (the same pairwise reduction; about 6 calls per evaluation)."""
    return np.add.reduce(a, axis=axis)


class TorsoCost:
    """Eq. (7) on the 2-D model, f(params) and its analytic gradient through the spline's linear map.

    f = sum of w |dq|^2 / dt over sample intervals (the integral of w q_dot^T q_dot, both legs' hip, knee,
    ankle) + the trapezoidal integral of w_jl H_jl (squared excess over the software limits, the knees
    weighted by ``knee_limit_factor``) + w_zm H_zm (squared excess of z_b over z_max). Beyond the paper
    (see planners/torso/on.py): the one-sided height floor ``w_floor`` (squared distance of z_b below
    ``z_floor``), the soft bound on |z_b_ddot| and, when its weight is set, ``w_acceleration``.
    """

    def __init__(
        self,
        model: Model2D,
        inputs: SagittalInputs,
        z_map: LinearMap,
        z_max: np.ndarray,
        cfg: OnConfig,
        z_floor: np.ndarray | None = None,
        acceleration_map: LinearMap | None = None,
    ):
        self.model, self.inputs, self.z_map, self.z_max, self.cfg = model, inputs, z_map, z_max, cfg
        self.z_floor = np.full_like(z_max, -np.inf) if z_floor is None else np.asarray(z_floor, dtype=float)
        self.acceleration_map = acceleration_map
        if (cfg.w_acceleration > 0.0 or cfg.w_acceleration_limit > 0.0) and acceleration_map is None:
            raise PlanningError("on: the acceleration terms need the spline's acceleration map")
        dt = np.diff(inputs.t)
        self.inv_dt = 1.0 / dt
        self.weights = np.zeros(inputs.t.size)  # trapezoidal rule
        self.weights[:-1] += 0.5 * dt
        self.weights[1:] += 0.5 * dt
        factor = np.ones((3, 1, 1))
        factor[1] = cfg.knee_limit_factor
        self.limit_weight = cfg.w_joint_limit * factor * self.weights
        # Constant factors of the gradient, multiplied out once (the same products, in the same order).
        self._rate_gain = 2.0 * cfg.w_velocity
        self._limit_gain = 2.0 * self.limit_weight
        self._z_max_gain = 2.0 * cfg.w_z_max * self.weights
        self._floor_gain = 2.0 * cfg.w_floor * self.weights
        self._upper, self._lower = model.software_upper, model.software_lower
        self._matrix_t = z_map.matrix.T
        self._acceleration_t = None if acceleration_map is None else acceleration_map.matrix.T
        self.evaluations = 0
        """Calls so far (a call at the previous call's parameters included)."""
        self._last: tuple[bytes, float, np.ndarray] | None = None

    def __call__(self, params: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost and its gradient with respect to the spline parameters.

        A call at exactly the previous call's parameters returns that result again: NLopt's SLSQP asks for
        the same point twice in a row in about a quarter of its calls (and the first is the initial
        solution, whose cost ``OnStrategy`` has just taken)."""
        self.evaluations += 1
        key = np.asarray(params, dtype=float).tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1], self._last[2].copy()
        cost, gradient = self._evaluate(params)
        self._last = (key, cost, gradient.copy())
        return cost, gradient

    def _evaluate(self, params: np.ndarray) -> tuple[float, np.ndarray]:
        cfg, weights = self.cfg, self.weights
        z = self.z_map(params)
        q, dq_dz = self.model.joint_angles_and_slopes(self.inputs, z)
        rate = (q[..., 1:] - q[..., :-1]) * self.inv_dt  # joint velocities between samples
        cost = cfg.w_velocity * _sum(rate * rate / self.inv_dt)
        g_rate = self._rate_gain * rate
        g_q = np.empty_like(q)  # d cost / d q: the velocity term's two neighbours, then the limit term
        g_q[..., -1] = 0.0
        np.negative(g_rate, out=g_q[..., :-1])
        g_q[..., 1:] += g_rate
        over = np.maximum(q - self._upper, 0.0) - np.maximum(self._lower - q, 0.0)
        cost += _sum(self.limit_weight * over * over)
        g_q += self._limit_gain * over
        above = np.maximum(z - self.z_max, 0.0)
        cost += cfg.w_z_max * _sum(weights * above * above)
        g_z = _sum(g_q * dq_dz, axis=(0, 1)) + self._z_max_gain * above
        if cfg.w_floor > 0.0:
            below = np.maximum(self.z_floor - z, 0.0)
            cost += cfg.w_floor * _sum(weights * below * below)
            g_z -= self._floor_gain * below
        gradient = self._matrix_t @ g_z
        if self.acceleration_map is not None:
            acc = self.acceleration_map(params)
            excess = np.maximum(acc - cfg.max_acceleration, 0.0) + np.minimum(acc + cfg.max_acceleration, 0.0)
            if cfg.w_acceleration > 0.0:
                cost += cfg.w_acceleration * _sum(weights * acc * acc)
                g_acc = 2.0 * weights * (cfg.w_acceleration * acc + cfg.w_acceleration_limit * excess)
            else:  # the default: the same numbers without the zero-weight term
                g_acc = 2.0 * weights * (cfg.w_acceleration_limit * excess)
            cost += cfg.w_acceleration_limit * _sum(weights * excess * excess)
            gradient += self._acceleration_t @ g_acc
        return float(cost), gradient

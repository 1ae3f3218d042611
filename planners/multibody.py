"""The ZMP of a sampled configuration path from full multibody inverse dynamics (Pinocchio RNEA), in world."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .errors import ConfigError, NumericalError
from .kinematics import RobotKinematics
from .robot import RobotDescription


def _manifold_derivatives(
    model: pin.Model, times: np.ndarray, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations (n, nv) of a sampled configuration path, second-order accurate.

    At sample k the tangent displacements d_i = difference(q_k, q_i) to neighbours at signed time offsets
    s_i are fitted by d = v s + a s^2 / 2 (+ j s^3 / 6): central with 2 neighbours inside, one-sided with 3
    at the ends (so that the end accelerations stay second order too). Exact for paths of constant twist
    acceleration, such as a base translation with constant acceleration.
    """
    n = len(times)
    v = np.empty((n, model.nv))
    a = np.empty((n, model.nv))
    for k in range(n):
        neighbours: tuple[int, ...]
        if 0 < k < n - 1:
            neighbours = (k - 1, k + 1)
        else:
            neighbours = (1, 2, 3) if k == 0 else (n - 2, n - 3, n - 4)
            neighbours = neighbours[: min(3, n - 1)]
        s = np.array([times[i] - times[k] for i in neighbours])
        d = np.array([pin.difference(model, q[k], q[i]) for i in neighbours])
        powers = np.column_stack([s, s**2 / 2.0, s**3 / 6.0][: len(s)])
        coefficients = np.linalg.solve(powers, d)
        v[k], a[k] = coefficients[0], coefficients[1]
    return v, a


def multibody_zmp(
    times: np.ndarray,
    q: np.ndarray,
    robot: RobotDescription,
    support_height: float | np.ndarray = 0.0,
    kinematics: RobotKinematics | None = None,
) -> np.ndarray:
    """ZMP (x, y) [m] on the plane z = ``support_height`` from full multibody inverse dynamics.

    Velocities and accelerations come from second-order finite differences of the configurations on the
    manifold. ``pin.rnea`` (with gravity) gives the free-flyer wrench: with no other external force, it is
    the total ground reaction wrench, expressed in the base frame; moved to world (force f, moment n about
    the world origin), the ZMP on the plane z = h solves (n - p x f)_{x,y} = 0:
    ``x = (h f_x - n_y) / f_z``, ``y = (n_x + h f_y) / f_z``.

    Args:
        times: sample times [s], (n,), n >= 3, strictly increasing.
        q: Pinocchio configurations (n, nq).
        robot: the description of the model.
        support_height: ground plane height [m], scalar or (n,).
        kinematics: reuse an existing model and data (else one is built).

    Raises:
        ConfigError: shapes do not match, fewer than 3 samples, or times not increasing.
        NumericalError: f_z <= 0 (the robot would have to be pulled down: no ZMP).
    """
    kin = kinematics if kinematics is not None else RobotKinematics(robot)
    model, data = kin.model, kin.data
    times = np.asarray(times, dtype=float)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape != (len(times), model.nq):
        raise ConfigError("multibody_zmp", "q", f"shape {q.shape}", f"shape ({len(times)}, {model.nq})")
    if len(times) < 3 or np.any(np.diff(times) <= 0.0):
        raise ConfigError(
            "multibody_zmp", "times", f"{len(times)} samples", "at least 3, strictly increasing"
        )
    height = np.broadcast_to(np.asarray(support_height, dtype=float), times.shape)
    v, a = _manifold_derivatives(model, times, q)
    b, jid = kin.base_v_index, kin.base_joint_id
    zmp = np.empty((len(times), 2))
    for k in range(len(times)):
        tau = pin.rnea(model, data, q[k], v[k], a[k])
        pin.forwardKinematics(model, data, q[k])  # rnea leaves data.oMi stale (measured, pin 4.1)
        wrench = data.oMi[jid].act(pin.Force(tau[b : b + 6]))  # world axes, about the world origin
        f, n = wrench.linear, wrench.angular
        if f[2] <= 0.0:
            raise NumericalError(f"vertical ground force {f[2]:.3g} N <= 0 at t={times[k]:.3f} s: no ZMP")
        h = height[k]
        zmp[k] = ((h * f[0] - n[1]) / f[2], (n[0] + h * f[1]) / f[2])
    return zmp

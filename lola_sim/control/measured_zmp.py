"""The measured ZMP: the zero-moment point of the foot force/torque sensors' ground wrenches, in world."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


def measured_zmp(
    foot_position: Mapping[str, np.ndarray],
    foot_force: Mapping[str, np.ndarray],
    foot_torque: Mapping[str, np.ndarray],
    min_force: float,
) -> np.ndarray:
    """ZMP (x, y, z) [m] of the summed ground reaction wrenches, on the force-weighted sole plane height.

    The ground wrench of foot i (force f_i at p_i, torque tau_i about p_i) has zero horizontal moment about
    p = (x, y, z0) where x = sum(p_ix f_iz - (p_iz - z0) f_ix - tau_iy) / F_z and
    y = sum(p_iy f_iz - (p_iz - z0) f_iy + tau_ix) / F_z. Returns NaN when no foot carries ``min_force``.
    """
    feet = [(_floats(foot_position[s]), _floats(f), _floats(foot_torque[s])) for s, f in foot_force.items()]
    return zmp_of_foot_wrenches(feet, min_force)


def zmp_of_foot_wrenches(feet: Sequence[tuple[Sequence[float], ...]], min_force: float) -> np.ndarray:
    """:func:`measured_zmp` on (sole point [m], force [N], torque [N m]) per foot as floats, world axes.

    The scalar form the estimator calls every tick (no per-foot numpy arrays). Feet whose vertical force is
    at most ``min_force`` [N] are left out; NaN when none is left.
    """
    x = y = z = total = sum_fx = sum_fy = 0.0
    for (px, py, pz), (fx, fy, fz), (tx, ty, _) in feet:
        if fz <= min_force:
            continue
        total += fz
        sum_fx += fx
        sum_fy += fy
        z += pz * fz
        x += px * fz - pz * fx - ty
        y += py * fz - pz * fy + tx
    if total == 0.0:
        return np.full(3, np.nan)
    z0 = z / total
    return np.array([(x + z0 * sum_fx) / total, (y + z0 * sum_fy) / total, z0])


def _floats(v: np.ndarray | Sequence[float]) -> list[float] | Sequence[float]:
    return v.tolist() if isinstance(v, np.ndarray) else v

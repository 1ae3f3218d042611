"""The pre-sampled pattern (lola_sim.control.reference.ReferenceSamples) as contiguous arrays for compiled
code."""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from lola_sim.control.compiled.kernels import kernel
from lola_sim.control.reference import ReferenceSamples
from planners.robot import SIDES


class ReferenceArrays(NamedTuple):
    """One planning cycle's reference samples, built once per cycle; sample k is time ``t0 + k dt``.

    Everything is float64 and C-contiguous, world frame of the pattern. Per-side arrays have the side as
    their first axis (0 = ``SIDES[0]`` = left, 1 = right)."""

    t0: float
    """Time of the first sample [s]."""
    dt: float
    """Sampling period [s]."""
    n: int
    """Number of samples."""
    com: np.ndarray
    """Planned CoM [m], (n, 3)."""
    com_velocity: np.ndarray
    """Planned CoM velocity [m/s], (n, 3)."""
    zmp: np.ndarray
    """Reference ZMP (x, y) [m], (n, 2)."""
    omega: np.ndarray
    """LIPM frequency [1/s], (n,)."""
    torso_point: np.ndarray
    """Planned r_b [m], (n, 3)."""
    torso_rotation: np.ndarray
    """Upper-body orientation Rz(torso_yaw), (n, 3, 3)."""
    torso_cos: np.ndarray
    """cos of the torso heading, (n,)."""
    torso_sin: np.ndarray
    """sin of the torso heading, (n,)."""
    foot_position: np.ndarray
    """Sole points [m], (2, n, 3)."""
    foot_rotation: np.ndarray
    """Sole frames Rz(yaw) Ry(pitch), (2, n, 3, 3)."""
    foot_cos: np.ndarray
    """cos of each foot's heading, (2, n)."""
    foot_sin: np.ndarray
    """sin of each foot's heading, (2, n)."""
    toe_angle: np.ndarray
    """Toe joint angles [rad], (2, n)."""
    sole_x_cut: np.ndarray
    """The part (lo, hi) [m] of each sole on its tread along its heading, (2, n, 2); +-inf: not cut
    (``ReferenceSamples.sole_x_cut``)."""

    @classmethod
    def of(cls, ref: ReferenceSamples) -> ReferenceArrays:
        """Copy ``ref`` into contiguous float64 arrays (the same numbers, no resampling)."""

        def arr(x: object) -> np.ndarray:
            return np.ascontiguousarray(np.asarray(x, dtype=np.float64))

        def sides(per_side: Mapping[str, object]) -> np.ndarray:
            return arr(np.stack([np.asarray(per_side[s], dtype=np.float64) for s in SIDES]))

        return cls(
            t0=float(ref.t0),
            dt=float(ref.dt),
            n=len(ref),
            com=arr(ref.com),
            com_velocity=arr(ref.com_velocity),
            zmp=arr(ref.zmp),
            omega=arr(ref.omega),
            torso_point=arr(ref.torso_point),
            torso_rotation=arr(ref.torso_rotation),
            torso_cos=arr(ref.torso_cos),
            torso_sin=arr(ref.torso_sin),
            foot_position=sides(ref.foot_position),
            foot_rotation=sides(ref.foot_rotation),
            foot_cos=sides(ref.foot_cos),
            foot_sin=sides(ref.foot_sin),
            toe_angle=sides(ref.toe_angle),
            sole_x_cut=sides(ref.sole_x_cut)
            if ref.sole_x_cut
            else arr(np.tile([-np.inf, np.inf], (len(SIDES), len(ref), 1))),
        )

    @classmethod
    def zeros(cls, n: int = 1) -> ReferenceArrays:
        """``n`` samples of zeros from t0 = 0 at 1 ms: the argument types of the compiled tick, no pattern."""
        z = np.zeros
        return cls(0.0, 0.001, n, z((n, 3)), z((n, 3)), z((n, 2)), z(n), z((n, 3)), z((n, 3, 3)), z(n), z(n),
                   z((2, n, 3)), z((2, n, 3, 3)), z((2, n)), z((2, n)), z((2, n)), z((2, n, 2)))  # fmt: skip


@kernel
def reference_index(t: float, t0: float, dt: float, n: int) -> int:
    """Sample index of time ``t`` [s]: exactly ``ReferenceSamples.index`` (round half to even, clamped to
    [0, n - 1]). The clamp is done on the float, so times far out of range cannot overflow the int."""
    r = np.rint((t - t0) / dt)
    if r < 0.0:
        return 0
    if r > n - 1:
        return n - 1
    return int(r)

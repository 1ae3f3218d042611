"""The pattern pre-sampled at the controller tick once per planning cycle: each tick only indexes arrays."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from planners.errors import ConfigError, NumericalError
from planners.pattern import Pattern
from planners.robot import SIDES, RobotDescription
from planners.terrain import Terrain
from planners.three_mass import GRAVITY

#: Smallest CoM height above the support used for the LIPM frequency omega [m] (guards a bad pattern).
_MIN_PENDULUM_HEIGHT = 0.3


@dataclass(frozen=True)
class ReferenceSamples:
    """A pattern sampled every ``dt`` from ``t0``; sample k is time ``t0 + k dt``. Arrays have N rows."""

    t0: float
    """Time of the first sample [s]."""
    dt: float
    """Sampling period [s]."""
    com: np.ndarray
    """Planned CoM [m], (N, 3)."""
    com_velocity: np.ndarray
    """Planned CoM velocity [m/s], (N, 3)."""
    zmp: np.ndarray
    """Reference ZMP (x, y) [m], (N, 2)."""
    omega: list[float]
    """LIPM frequency sqrt(g / (c_z - z_support)) [1/s], per sample."""
    torso_point: np.ndarray
    """Planned r_b [m], (N, 3)."""
    torso_rotation: np.ndarray
    """Upper-body orientation Rz(torso_yaw), (N, 3, 3)."""
    torso_cos: list[float]
    """cos of the torso heading, per sample."""
    torso_sin: list[float]
    """sin of the torso heading, per sample."""
    foot_position: Mapping[str, np.ndarray] = field(default_factory=dict)
    """Sole points [m], (N, 3) per side."""
    foot_rotation: Mapping[str, np.ndarray] = field(default_factory=dict)
    """Sole frames Rz(yaw) Ry(pitch), (N, 3, 3) per side."""
    foot_cos: Mapping[str, list[float]] = field(default_factory=dict)
    """cos of each foot's heading, per sample."""
    foot_sin: Mapping[str, list[float]] = field(default_factory=dict)
    """sin of each foot's heading, per sample."""
    toe_angle: Mapping[str, np.ndarray] = field(default_factory=dict)
    """Toe joint angles [rad], (N,) per side."""
    contact: Mapping[str, np.ndarray] = field(default_factory=dict)
    """Planned contact, (N,) bool per side."""
    sole_x_cut: Mapping[str, np.ndarray] = field(default_factory=dict)
    """The part of each sole on its tread, (lo, hi) [m] along the foot's heading from the sole point, (N, 2)
    per side (``Terrain.sole_x_range`` of the foothold the foot stands on or swings to, from mid-swing on);
    +-inf where nothing is cut (a sole on one level). Empty: nothing cut anywhere."""

    def __len__(self) -> int:
        return len(self.omega)

    @property
    def t_last(self) -> float:
        """Time of the last sample [s]; later times read the last sample."""
        return self.t0 + (len(self) - 1) * self.dt

    def index(self, t: float) -> int:
        """Sample index of time ``t`` [s], clamped to the sampled span."""
        k = round((t - self.t0) / self.dt)
        return 0 if k < 0 else min(k, len(self.omega) - 1)


def _rot_z_many(yaw: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    r = np.zeros((len(yaw), 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 1, 0], r[:, 1, 1], r[:, 2, 2] = c, -s, s, c, 1.0
    return r


def _rot_zy_many(yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Rz(yaw) @ Ry(pitch), (N, 3, 3), multiplied out (the matrix product's entries; a batched 3 x 3 matmul
    took a third of the sampling)."""
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    r = np.zeros((len(yaw), 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 0, 2] = cy * cp, -sy, cy * sp
    r[:, 1, 0], r[:, 1, 1], r[:, 1, 2] = sy * cp, cy, sy * sp
    r[:, 2, 0], r[:, 2, 2] = -sp, cp
    return r


def sole_cuts(
    pattern: Pattern, t: np.ndarray, terrain: Terrain, robot: RobotDescription
) -> dict[str, np.ndarray]:
    """Per side (n, 2): the part (lo, hi) [m] of the sole on its tread at the times ``t`` [s] along its
    heading (``Terrain.sole_x_range``): the foothold of the first step's start, then each swing's target from
    mid-swing on (a foot that lands early is already on it). +-inf where nothing is cut."""
    back, front = -robot.heel_length, robot.toe_axis_x + robot.toe_length
    half_width = 0.5 * robot.foot_width
    cut = {s: np.tile([-np.inf, np.inf], (t.size, 1)) for s in SIDES}
    if not any(box.overhang > 0.0 for box in terrain.boxes) or not pattern.steps:
        return cut
    for s in SIDES:
        holds = [(-np.inf, pattern.steps[0].start[s])]
        holds += [
            (0.5 * (st.t_liftoff + st.t_touchdown), st.target) for st in pattern.steps if st.swing_side == s
        ]
        for t_on, pose in holds:
            cut[s][t >= t_on] = terrain.sole_x_range(pose.position, pose.yaw, back, front, half_width)
    return cut


def sample_pattern(
    pattern: Pattern,
    t_from: float,
    dt: float = 0.001,
    t_to: float | None = None,
    *,
    terrain: Terrain | None = None,
    robot: RobotDescription | None = None,
) -> ReferenceSamples:
    """Sample ``pattern`` every ``dt`` [s] on [t_from, t_to] (default: to ``pattern.t_end``), vectorized.

    With ``terrain`` and ``robot``, also where each sole is cut by a tread's nosing (:func:`sole_cuts`); else
    nothing is cut.

    Raises:
        ConfigError: the span is empty or not finite.
        NumericalError: the pattern gives a non-finite value in it.
    """
    t_to = pattern.t_end if t_to is None else t_to
    if not (np.isfinite(t_from) and np.isfinite(t_to)):
        raise ConfigError("sample_pattern", "t_from, t_to", f"[{t_from}, {t_to}] s", "a finite span")
    n = int(np.floor((t_to - t_from) / dt + 1e-9)) + 1
    if n < 1:
        raise ConfigError(
            "sample_pattern", "t_from, t_to", f"empty span [{t_from}, {t_to}] s", "t_to >= t_from"
        )
    t = t_from + dt * np.arange(n)
    com = np.asarray(pattern.com(t), dtype=float).reshape(n, 3)
    com_velocity = np.asarray(pattern.com(t, 1), dtype=float).reshape(n, 3)
    zmp = np.asarray(pattern.zmp(t), dtype=float).reshape(n, -1)[:, :2]
    torso_yaw = np.asarray(pattern.torso_yaw(t), dtype=float).reshape(n)
    feet = {s: np.asarray(pattern.foot_position[s](t), dtype=float).reshape(n, 3) for s in SIDES}
    yaw = {s: np.asarray(pattern.foot_yaw[s](t), dtype=float).reshape(n) for s in SIDES}
    pitch = {s: np.asarray(pattern.foot_pitch[s](t), dtype=float).reshape(n) for s in SIDES}
    toe = {s: np.asarray(pattern.toe_angle[s](t), dtype=float).reshape(n) for s in SIDES}
    contact = {s: np.asarray(pattern.contact[s](t)).reshape(n) > 0.5 for s in SIDES}
    torso_point = np.asarray(pattern.torso_point(t), dtype=float).reshape(n, 3)
    for name, arr in (("com", com), ("zmp", zmp), ("torso_point", torso_point), *feet.items()):
        if not np.all(np.isfinite(arr)):
            raise NumericalError(f"pattern gives a non-finite {name} in [{t_from:.3f}, {t_to:.3f}] s")
    # Support height: mean height of the planned contact feet (both feet when none is planned).
    in_contact = np.stack([contact[s] for s in SIDES], axis=1).astype(float)
    in_contact[in_contact.sum(axis=1) == 0.0] = 1.0
    z_feet = np.stack([feet[s][:, 2] for s in SIDES], axis=1)
    z_support = (in_contact * z_feet).sum(axis=1) / in_contact.sum(axis=1)
    omega = np.sqrt(GRAVITY / np.maximum(com[:, 2] - z_support, _MIN_PENDULUM_HEIGHT))
    return ReferenceSamples(
        t0=float(t_from),
        dt=dt,
        com=com,
        com_velocity=com_velocity,
        zmp=zmp,
        omega=omega.tolist(),
        torso_point=torso_point,
        torso_rotation=_rot_z_many(torso_yaw),
        torso_cos=np.cos(torso_yaw).tolist(),
        torso_sin=np.sin(torso_yaw).tolist(),
        foot_position=feet,
        foot_rotation={s: _rot_zy_many(yaw[s], pitch[s]) for s in SIDES},
        foot_cos={s: np.cos(yaw[s]).tolist() for s in SIDES},
        foot_sin={s: np.sin(yaw[s]).tolist() for s in SIDES},
        toe_angle=toe,
        contact=contact,
        sole_x_cut={} if terrain is None or robot is None else sole_cuts(pattern, t, terrain, robot),
    )

"""Whole-body IK targets (CoM, upper body, soles, toes, posture) and their samples from a pattern."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .frames import rot_y, rot_z
from .pattern import Pattern
from .robot import SIDES, RobotDescription


@dataclass(frozen=True)
class IKTargets:
    """Task targets of one instant, all in world coordinates."""

    com: np.ndarray
    """Whole-body CoM [m], (3,)."""
    torso_rotation: np.ndarray
    """Upper-body (floating base) orientation, (3, 3)."""
    foot_position: Mapping[str, np.ndarray]
    """Sole site [m], (3,) per side."""
    foot_rotation: Mapping[str, np.ndarray]
    """Sole frame orientation, (3, 3) per side."""
    toe_angle: Mapping[str, float]
    """Toe joint angle [rad] per side."""
    posture: np.ndarray | None = None
    """(24,) reference joint angles [rad] (``robot.joint_names`` order) for pelvis, arms and head; entries
    of leg joints are ignored. ``None``: the ``stand`` keyframe (pelvis yaw and roll 0)."""

    def __post_init__(self) -> None:
        if np.shape(self.com) != (3,) or np.shape(self.torso_rotation) != (3, 3):
            shapes = f"com {np.shape(self.com)}, torso_rotation {np.shape(self.torso_rotation)}"
            raise ConfigError("IKTargets", "com, torso_rotation", f"shape {shapes}", "(3,) and (3, 3)")
        for side in SIDES:
            if side not in self.foot_position or side not in self.foot_rotation or side not in self.toe_angle:
                raise ConfigError(
                    "IKTargets",
                    "foot_position, foot_rotation, toe_angle",
                    f"no {side!r}",
                    f"both sides {SIDES}",
                )
            if np.shape(self.foot_position[side]) != (3,) or np.shape(self.foot_rotation[side]) != (3, 3):
                raise ConfigError(
                    "IKTargets", f"foot_position/foot_rotation[{side!r}]", "wrong shape", "(3,) and (3, 3)"
                )
        if self.posture is not None and np.ndim(self.posture) != 1:
            raise ConfigError(
                "IKTargets", "posture", f"shape {np.shape(self.posture)}", "a (24,) vector or None"
            )

    def with_com(self, com: np.ndarray) -> IKTargets:
        """These targets with the CoM target ``com`` [m] (3,) instead, without checking the other fields
        again (they were when these were built): the off method's candidates change only the CoM
        (planners/torso/off.py). The other fields are shared, not copied.

        Raises:
            ConfigError: ``com`` is not a (3,) vector.
        """
        if np.shape(com) != (3,):
            raise ConfigError("IKTargets.with_com", "com", f"shape {np.shape(com)}", "(3,)")
        new = object.__new__(IKTargets)
        new.__dict__.update(self.__dict__, com=com)
        return new


def _foot_rotation(yaw: float, pitch: float) -> np.ndarray:
    """The pattern's foot frame R = Rz(yaw) Ry(pitch) (planners/pattern.py conventions)."""
    return rot_z(yaw) @ rot_y(pitch)


def targets_from_pattern(pattern: Pattern, t: float, robot: RobotDescription) -> IKTargets:
    """IK targets of a pattern sample: sole poses, toe angles, CoM and torso heading at ``t`` [s].

    ``robot`` is the description the pattern was planned for; the posture task keeps its ``stand`` posture.
    """
    return targets_from_pattern_samples(pattern, np.array([t], dtype=float), robot)[0]


def targets_from_pattern_samples(
    pattern: Pattern, times: np.ndarray, robot: RobotDescription
) -> list[IKTargets]:
    """:func:`targets_from_pattern` at many times [s], evaluating each trajectory once (vectorized)."""
    del robot  # part of the agreed signature; posture None already means this robot's stand posture
    times = np.asarray(times, dtype=float)
    com = np.asarray(pattern.com(times))
    torso_yaw = np.asarray(pattern.torso_yaw(times)).reshape(len(times))
    feet = {s: np.asarray(pattern.foot_position[s](times)).reshape(len(times), 3) for s in SIDES}
    yaw = {s: np.asarray(pattern.foot_yaw[s](times)).reshape(len(times)) for s in SIDES}
    pitch = {s: np.asarray(pattern.foot_pitch[s](times)).reshape(len(times)) for s in SIDES}
    toe = {s: np.asarray(pattern.toe_angle[s](times)).reshape(len(times)) for s in SIDES}
    return [
        IKTargets(
            com=com[k].copy(),
            torso_rotation=rot_z(torso_yaw[k]),
            foot_position={s: feet[s][k].copy() for s in SIDES},
            foot_rotation={s: _foot_rotation(yaw[s][k], pitch[s][k]) for s in SIDES},
            toe_angle={s: float(toe[s][k]) for s in SIDES},
        )
        for k in range(len(times))
    ]

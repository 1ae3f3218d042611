"""Configuration of the whole-body IK (IKConfig); its results (IKResult, IKStep) are in planners/ik.py."""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError


@dataclass(frozen=True)
class IKConfig:
    """Weights and numerics of :class:`~planners.ik.WholeBodyIK`.

    Every weight multiplies the squared task error in the least-squares cost. By default the tasks (CoM 3,
    upper-body orientation 3, two soles 6 each, two toes, the 10 posture joints) make a square 30 x 30
    system, so at a reachable target every weight only shapes the path, not the solution; near singular or
    unreachable targets (stretched knees) the weights choose what gives way first: the posture, then CoM and
    upper-body orientation, last the feet. With ``null_space`` the posture is no task but part of a
    secondary cost, and ``posture_weight``, ``pelvis_weight`` and ``limit_avoidance_weight`` decide the
    solution (the task weights still only shape the path).

    Raises (on construction):
        ConfigError: a weight or ``max_step`` is not > 0, or a damping is negative.
    """

    com_weight: float = 1.0
    """Whole-body CoM task [1/m^2]."""
    torso_weight: float = 1.0
    """Upper-body orientation task [1/rad^2]."""
    foot_position_weight: float = 10.0
    """Sole-site position tasks [1/m^2]."""
    foot_rotation_weight: float = 10.0
    """Sole-frame orientation tasks [1/rad^2]."""
    toe_weight: float = 1.0
    """Toe joint-angle tasks [1/rad^2]."""
    posture_weight: float = 1e-2
    """Posture task on pelvis, arms and head [1/rad^2] (weak)."""
    damping: float = 1e-10
    """Constant regularization of the step, added to the normal equations' diagonal [-]."""
    error_damping: float = 1e-3
    """Levenberg-Marquardt term: the diagonal also gets this times the weighted squared error [-]."""
    max_step: float = 0.3
    """Largest change of one coordinate per iteration [rad or m]; longer steps are scaled down."""
    null_space: bool = False
    """Redundancy resolution instead of the square system. The CoM, upper-body, sole and toe tasks (20 rows)
    become constraints; the 10 DoF they leave (pelvis, arms, head) minimize a secondary cost in their null
    space: the posture task (``posture_weight``, arms and head; ``pelvis_weight``, pelvis) plus joint-limit
    avoidance of the 12 leg joints below the toes, ``limit_avoidance_weight * ((q - q_mid) / range)^2``
    with the hardware ranges. Lola's IK resolves its redundancy the same way; the paper credits the hip and
    pelvis DoF for the gap between the 2-D model and the full kinematics. ``False``: pelvis, arms and head
    stay at the posture (the 1 kHz controller's choice)."""
    pelvis_weight: float = 1e-2
    """Posture weight of the two pelvis joints in the null-space cost [1/rad^2] (``null_space`` only)."""
    limit_avoidance_weight: float = 1e-2
    """Weight of the leg joints' limit-avoidance cost [-] (``null_space`` only)."""
    min_knee_flexion: float | None = None
    """Lower clamp of both knees [rad] where it is above their hardware limit; ``None``: the hardware limit.
    The knees' hardware limits are hyperextensions (-4.4/-4.5 deg). A step that clamps a knee there has
    left the leg's branch: near the stretched leg its length decreases *away* from 0 on both sides, so a
    warm-started IK whose knee crossed 0 shortens the leg by hyperextending it further, against the clamp,
    and stays stretched after the target is back in reach (docs/DESIGN_NOTES.md, "Stairs: the knee trap,
    ...").
    A small positive floor keeps the IK on the flexed branch (the 1 kHz controller's choice)."""

    def __post_init__(self) -> None:
        for name in (
            "com_weight",
            "torso_weight",
            "foot_position_weight",
            "foot_rotation_weight",
            "toe_weight",
            "posture_weight",
            "max_step",
            "pelvis_weight",
            "limit_avoidance_weight",
        ):
            if not getattr(self, name) > 0.0:
                raise ConfigError("IKConfig", name, f"got {getattr(self, name)!r}", "> 0")
        for name in ("damping", "error_damping"):
            if not getattr(self, name) >= 0.0:
                raise ConfigError("IKConfig", name, f"got {getattr(self, name)!r}", ">= 0")
        knee = self.min_knee_flexion
        if knee is not None and not (isinstance(knee, (int, float)) and 0.0 <= knee <= 0.5):
            raise ConfigError("IKConfig", "min_knee_flexion", f"got {knee!r}", "None or 0 to 0.5 rad")

    def clamp_limits(
        self,
        names: tuple[str, ...],
        lower: np.ndarray,
        upper: np.ndarray,
        knees: Collection[str] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The (lower, upper) joint clamp [rad] of the IK for joints ``names`` with hardware limits ``lower``,
        ``upper``: the hardware limits, the knees' lower one raised to :attr:`min_knee_flexion`. ``knees``:
        the knee joints' names (``RobotDescription.leg_joint(side, "knee")``); ``None``: the names ending in
        ``_knee`` (Lola's)."""
        lower = np.array(lower, dtype=float)
        if self.min_knee_flexion is not None:
            for i, name in enumerate(names):
                if name in knees if knees is not None else name.endswith("_knee"):
                    lower[i] = max(lower[i], float(self.min_knee_flexion))
        return lower, np.array(upper, dtype=float)

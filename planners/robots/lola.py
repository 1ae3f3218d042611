"""The Lola-like biped of ``models/lola/lola.xml``: its description through the robot contract.

Lola's declaration (:func:`planners.robot.mjcf_declaration`: joints named ``<side>_<role>``, the MJCF's
sole boxes, the 5 deg / 2 deg software-limit rule) stays in :mod:`planners.robot` for now, where every
MJCF-based caller of :func:`planners.robot.describe_robot` finds it.
"""

from __future__ import annotations

from planners.robot import (
    DEFAULT_MODEL_PATH,
    RobotDeclaration,
    RobotDescription,
    describe_robot,
    mjcf_declaration,
)

MODEL_PATH = DEFAULT_MODEL_PATH


def declaration() -> RobotDeclaration:
    """Lola's side of the robot contract."""
    return mjcf_declaration(MODEL_PATH)


def describe() -> RobotDescription:
    """Lola's :class:`~planners.robot.RobotDescription` (cached)."""
    return describe_robot(MODEL_PATH)

"""The registered robots and their descriptions, one module per robot (no MuJoCo here:
lola_sim.world.robots builds each robot's MuJoCo model from the same files)."""

from __future__ import annotations

from planners.errors import UnknownRobot
from planners.robot import RobotDescription

from . import lola, talos

#: Registered robot names; the first is the default.
ROBOTS = ("lola", "talos")
DEFAULT_ROBOT = ROBOTS[0]

_DESCRIBE = {"lola": lola.describe, "talos": talos.describe}


def describe(name: str = DEFAULT_ROBOT) -> RobotDescription:
    """The description of the registered robot ``name``.

    Raises:
        UnknownRobot: ``name`` is not registered.
        ModelError: the robot's files are missing (for Talos: the message says what to install).
    """
    if name not in _DESCRIBE:
        raise UnknownRobot(name, ROBOTS)
    return _DESCRIBE[name]()

"""The registered robots and their descriptions, one module per robot (no MuJoCo here:
lola_sim.world.robots builds each robot's MuJoCo model from the same files).

Importing this package is cheap (the command line's ``--robot`` choices come from here); a robot's module,
and Pinocchio with it, is imported by :func:`describe`.
"""

from __future__ import annotations

import importlib

from planners.errors import LolaSimError, UnknownRobot

#: Registered robot names, each the name of a module here with ``declaration()`` and ``describe()``; the
#: first is the default.
ROBOTS = ("lola", "talos")
DEFAULT_ROBOT = ROBOTS[0]


def describe(name: str = DEFAULT_ROBOT):
    """The :class:`~planners.robot.RobotDescription` of the registered robot ``name``.

    Raises:
        UnknownRobot: ``name`` is not registered.
        ModelError: the robot's files are missing (for Talos: the message says what to install).
    """
    if name not in ROBOTS:
        raise UnknownRobot(name, ROBOTS)
    return importlib.import_module(f".{name}", __name__).describe()


def leg_joint_names(name: str) -> frozenset[str]:
    """The names of the leg joints of the registered robot ``name`` (both sides); empty for a name that is
    not registered or a robot whose files are missing (for tables of results written elsewhere)."""
    try:
        roles = describe(name).leg_joints
    except LolaSimError:
        return frozenset()
    return frozenset(joint for side in roles.values() for joint in side.values())

"""MuJoCo models of the registered robots (:mod:`planners.robots`), one module per robot, each built from
the robot's own files."""

from __future__ import annotations

import mujoco

from lola_sim.world.model import load_mujoco_model
from planners.errors import UnknownRobot
from planners.robots import ROBOTS

from . import talos


def load_flat_scene(name: str) -> mujoco.MjModel:
    """The compiled flat-ground scene of the registered robot ``name`` (keyframes ``stand`` and ``zero``).

    Raises:
        UnknownRobot: ``name`` is not registered.
        ModelError: the robot's files are missing (for Talos: the message says what to install).
    """
    if name == "lola":
        return load_mujoco_model()
    if name == "talos":
        return talos.load_scene_model()
    raise UnknownRobot(name, ROBOTS)

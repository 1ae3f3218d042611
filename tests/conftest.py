"""Small shared session fixtures: the robot description, the compiled flat scene, the Pinocchio model."""

from __future__ import annotations

import os

# dm_control picks a rendering backend at import; without a display its default (glfw) warns. Tests never
# render on screen, so use the headless EGL backend unless the caller chose one (the Makefile sets it too).
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import pinocchio as pin
import pytest

from lola_sim.world.model import load_mujoco_model
from planners.robot import RobotDescription, describe_robot, load_pinocchio_model


@pytest.fixture(scope="session")
def robot() -> RobotDescription:
    """The robot description derived from models/lola/lola.xml."""
    return describe_robot()


@pytest.fixture(scope="session")
def scene_model() -> mujoco.MjModel:
    """The compiled flat-ground scene (models/lola/scene.xml). Tests make their own MjData."""
    return load_mujoco_model()


@pytest.fixture(scope="session")
def pin_model() -> pin.Model:
    """The Pinocchio model of models/lola/lola.xml (free flyer base)."""
    return load_pinocchio_model()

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


@pytest.fixture(scope="session", autouse=True)
def compiled_tick_built() -> None:
    """The compiled tick's extension built ahead of time (lola_sim.control.compiled.aot) before any test walks
    (a fresh clone builds it here, about 20-60 s of CPU, once per source digest): no test's own process pays
    for the build inside its timeout or prints the build's line into the output it checks."""
    from lola_sim.simulation.runner import RunConfig, _Run
    from lola_sim.world.scenario import load_scenario

    _Run(RunConfig(load_scenario("flat_walk")))  # the compiled loop gets its functions when it is made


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

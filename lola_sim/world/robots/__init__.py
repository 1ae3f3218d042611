"""MuJoCo models of the registered robots (:mod:`planners.robots`), one module per robot, each built from
the robot's own files (docs/BRING_YOUR_OWN_ROBOT.md)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco

from lola_sim.world.model import SCENE_PATH, load_mujoco_model
from planners.errors import ModelError, UnknownRobot
from planners.robots import ROBOTS

from . import talos

#: Each registered robot's flat-ground scene file and, for a robot built at run time, the builder that
#: attaches the robot to that file's ground (``None``: the file holds the robot, as Lola's ``scene.xml``).
SCENES: dict[str, tuple[Path, Callable[[Path], mujoco.MjSpec] | None]] = {
    "lola": (SCENE_PATH, None),
    "talos": (talos.SCENE_PATH, talos.build_scene_spec),
}


def flat_scene_spec(name: str, scene_path: str | Path | None = None) -> tuple[mujoco.MjSpec, Path]:
    """The flat-ground scene of the registered robot ``name`` as an ``MjSpec`` (not compiled), and the scene
    file it comes from; ``scene_path`` replaces the robot's own scene file.

    Raises:
        UnknownRobot: ``name`` is not registered.
        ModelError: the scene file does not exist or does not parse, or the robot's files are missing.
    """
    if name not in ROBOTS or name not in SCENES:
        raise UnknownRobot(name, ROBOTS)
    default, builder = SCENES[name]
    path = Path(default if scene_path is None else scene_path)
    if not path.is_file():
        raise ModelError(str(path), "file", path.name)
    try:
        return (mujoco.MjSpec.from_file(str(path)) if builder is None else builder(path)), path
    except ValueError as exc:  # MuJoCo's parse error: file, line and what is wrong
        raise ModelError(str(path), "", "", problem=str(exc).strip()) from None


def load_flat_scene(name: str) -> mujoco.MjModel:
    """The compiled flat-ground scene of the registered robot ``name`` (keyframes ``stand`` and ``zero``).

    Raises:
        UnknownRobot: ``name`` is not registered.
        ModelError: the robot's files are missing (for Talos: the message says what to install).
    """
    if name == "lola":
        return load_mujoco_model()
    return flat_scene_spec(name)[0].compile()

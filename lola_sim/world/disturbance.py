"""Disturbances for closed-loop runs: a push on the upper body through ``RunConfig(on_tick=...)``."""

from __future__ import annotations

from collections.abc import Callable

import mujoco

from lola_sim.world.scene import robot_root_body

#: Push directions: (component of MuJoCo's ``xfrc_applied`` force, sign), world frame.
DIRECTIONS = {"forward": (0, 1.0), "backward": (0, -1.0), "left": (1, 1.0), "right": (1, -1.0)}


def push(
    force: float, direction: str, at: float, duration: float
) -> Callable[[mujoco.MjModel, mujoco.MjData], bool]:
    """An ``on_tick`` hook that pushes the upper body with ``force`` [N] toward ``direction`` (a key of
    :data:`DIRECTIONS`) from ``at`` [s] for ``duration`` [s]; the controller sees only its sensors.

    Raises:
        KeyError: an unknown direction.
    """
    axis, sign = DIRECTIONS[direction]
    body: list[int] = []

    def hook(model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        if not body:
            body.append(robot_root_body(model))
        data.xfrc_applied[body[0], axis] = sign * force if at <= data.time < at + duration else 0.0
        return True  # never stops the run

    return hook

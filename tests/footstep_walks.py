"""Shared walks for the footstep tests: standing feet, terrains with their commands, PPoly knot checks."""

from __future__ import annotations

import numpy as np

from planners.pattern import FootPose, StepCommand
from planners.terrain import Terrain, TerrainBox

WIDTH = 0.18
"""Nominal lateral distance of the sole points [m]."""


def standing_feet() -> dict[str, FootPose]:
    """Both sole points at x = 0, WIDTH apart, heading +x, on the floor."""
    return {
        s: FootPose(np.array([0.0, sign * WIDTH / 2, 0.0]), 0.0) for s, sign in (("left", 1), ("right", -1))
    }


def stairs(n: int = 3, x0: float = 0.3, tread: float = 0.35, rise: float = 0.1) -> Terrain:
    """n stairs up, each box from its riser to a common far end (the highest box wins)."""
    far_end = x0 + n * tread + 1.0
    boxes = []
    for i in range(n):
        start = x0 + i * tread
        boxes.append(
            TerrainBox(f"stair{i}", ((start + far_end) / 2, 0.0), (far_end - start, 1.0), (i + 1) * rise)
        )
    return Terrain(tuple(boxes))


SCENARIOS = {
    "flat": (Terrain(), [StepCommand(0.4)] * 4 + [StepCommand(0.0)] * 2),
    "platform": (
        Terrain((TerrainBox("platform", (1.13, 0.0), (0.6, 1.0), 0.125),)),
        [StepCommand(0.3)] * 4 + [StepCommand(0.0), StepCommand(0.4), StepCommand(0.0)],
    ),
    "stairs": (
        stairs(),
        [StepCommand(0.405)] + [StepCommand(0.35)] * 2 + [StepCommand(0.35, clearance=0.05)],
    ),
    "turn": (Terrain(), [StepCommand(0.15, turn=0.3, duration=0.7)] * 4),
}


def piece_jumps(ppoly, nu: int) -> np.ndarray:
    """|left piece at its end - right piece at its start| of the nu-th derivative at every inner knot."""
    c, x = ppoly.c, ppoly.x
    order = c.shape[0] - 1
    h = np.diff(x)[:-1].reshape((-1,) + (1,) * (c.ndim - 2))
    left = np.zeros_like(c[0, :-1])
    for j in range(order + 1):
        power = order - j
        if power >= nu:
            factor = np.prod(np.arange(power - nu + 1, power + 1))
            left = left + c[j, :-1] * factor * h ** (power - nu)
    right = c[order - nu, 1:] * np.prod(np.arange(1, nu + 1))
    return np.abs(left - right)

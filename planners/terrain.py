"""Terrain as data: axis-aligned boxes on a flat floor, with the height query footholds use."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import TerrainError


@dataclass(frozen=True)
class TerrainBox:
    """A box standing on the floor (platform, stair tread) in world coordinates [m].

    ``center`` is the centre of the top face's footprint (x, y); the box spans
    [x - size_x/2, x + size_x/2] x [y - size_y/2, y + size_y/2] x [0, height].
    """

    name: str
    center_xy: tuple[float, float]
    size_xy: tuple[float, float]
    height: float

    def __post_init__(self) -> None:
        if self.height <= 0.0 or min(self.size_xy) <= 0.0:
            size, height = self.size_xy, self.height
            raise TerrainError(self.name, f"size {size} m and height {height} m must be positive")

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where the point (x, y) [m] lies on or above the box's footprint."""
        cx, cy = self.center_xy
        sx, sy = self.size_xy
        return (np.abs(np.asarray(x) - cx) <= sx / 2.0) & (np.abs(np.asarray(y) - cy) <= sy / 2.0)


@dataclass(frozen=True)
class Terrain:
    """The floor (z = 0) plus boxes. Overlapping boxes: the highest wins."""

    boxes: tuple[TerrainBox, ...] = ()

    def height_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Terrain height z [m] under the point (x, y) [m] (vectorized)."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        z = np.zeros(np.broadcast(x, y).shape)
        for box in self.boxes:
            z = np.where(box.contains(x, y), np.maximum(z, box.height), z)
        return z

    def height_range_under(self, corners_xy: np.ndarray) -> tuple[float, float]:
        """(min, max) terrain height [m] under a set of points (n, 2), e.g. a sole's corners."""
        z = self.height_at(corners_xy[:, 0], corners_xy[:, 1])
        return float(z.min()), float(z.max())

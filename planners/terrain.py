"""Terrain as data: axis-aligned boxes on a flat floor, with the height and footing queries footholds use."""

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
    overhang: float = 0.0
    """How far a sole standing on this box may reach past its edges over lower terrain [m] (a stair tread's
    nosing); 0: the whole sole on the box."""

    def __post_init__(self) -> None:
        if self.height <= 0.0 or min(self.size_xy) <= 0.0:
            size, height = self.size_xy, self.height
            raise TerrainError(self.name, f"size {size} m and height {height} m must be positive")
        if not self.overhang >= 0.0:
            raise TerrainError(self.name, f"overhang {self.overhang} m must be >= 0")

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where the point (x, y) [m] lies on or above the box's footprint."""
        cx, cy = self.center_xy
        sx, sy = self.size_xy
        return (np.abs(np.asarray(x) - cx) <= sx / 2.0) & (np.abs(np.asarray(y) - cy) <= sy / 2.0)

    def distance_outside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Horizontal distance [m] of the point (x, y) [m] from the box's footprint (0 on or above it)."""
        cx, cy = self.center_xy
        sx, sy = self.size_xy
        dx = np.maximum(np.abs(np.asarray(x) - cx) - sx / 2.0, 0.0)
        dy = np.maximum(np.abs(np.asarray(y) - cy) - sy / 2.0, 0.0)
        return np.hypot(dx, dy)

    def corners(self) -> np.ndarray:
        """Counter-clockwise corners (4, 2) [m] of the footprint."""
        (cx, cy), (hx, hy) = self.center_xy, (self.size_xy[0] / 2.0, self.size_xy[1] / 2.0)
        return np.array([[cx - hx, cy - hy], [cx + hx, cy - hy], [cx + hx, cy + hy], [cx - hx, cy + hy]])

    def clip(self, polygon: np.ndarray) -> np.ndarray:
        """The part (m, 2) [m] of a convex polygon (k, 2) [m], corners in order, over the footprint.

        Sutherland-Hodgman against the footprint's four sides; empty (0, 2) if they do not overlap."""
        (cx, cy), (hx, hy) = self.center_xy, (self.size_xy[0] / 2.0, self.size_xy[1] / 2.0)
        out = [np.asarray(p, dtype=float) for p in polygon]
        for axis, bound, sign in (
            (0, cx - hx, 1.0),
            (0, cx + hx, -1.0),
            (1, cy - hy, 1.0),
            (1, cy + hy, -1.0),
        ):
            inp, out = out, []
            for i, q in enumerate(inp):
                p = inp[i - 1]
                dp, dq = sign * (p[axis] - bound), sign * (q[axis] - bound)
                if dq >= 0.0:
                    if dp < 0.0:
                        out.append(p + (q - p) * dp / (dp - dq))
                    out.append(q)
                elif dp >= 0.0:
                    out.append(p + (q - p) * dp / (dp - dq))
            if not out:
                return np.zeros((0, 2))
        return np.array(out)


@dataclass(frozen=True)
class Footing:
    """Where a flat sole stands: the highest level under it and how far it reaches past that level's box."""

    height: float
    """The support level [m]: the highest terrain under the sole."""
    box: TerrainBox | None
    """The box of that level under most of the sole; ``None``: the floor."""
    overhang: float
    """Largest horizontal distance [m] of a sole point over lower terrain from ``box`` (0: none)."""

    @property
    def allowed(self) -> bool:
        """True if the sole lies on one level or overhangs ``box`` by no more than the box allows."""
        return self.overhang <= 1e-9 or (self.box is not None and self.overhang <= self.box.overhang + 1e-9)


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

    def height_near(self, x: np.ndarray, y: np.ndarray, margin: float) -> np.ndarray:
        """Highest terrain z [m] within the square of half side ``margin`` [m] about each point (x, y) [m].

        For boxes at least ``margin`` wide this equals the highest of ``height_at`` at the square's corners,
        edge midpoints and centre."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        z = np.zeros(np.broadcast(x, y).shape)
        for box in self.boxes:
            (cx, cy), (sx, sy) = box.center_xy, box.size_xy
            near = (np.abs(x - cx) <= sx / 2.0 + margin) & (np.abs(y - cy) <= sy / 2.0 + margin)
            z = np.where(near, np.maximum(z, box.height), z)
        return z

    def height_range_under(self, corners_xy: np.ndarray) -> tuple[float, float]:
        """(min, max) terrain height [m] under a set of points (n, 2), e.g. a sole's corners."""
        z = self.height_at(corners_xy[:, 0], corners_xy[:, 1])
        return float(z.min()), float(z.max())

    def support_box(self, points_xy: np.ndarray, height: float) -> TerrainBox | None:
        """The box of top ``height`` [m] under most of the points (n, 2) [m]; ``None``: none (the floor)."""
        counts = [
            (int(np.count_nonzero(box.contains(points_xy[:, 0], points_xy[:, 1]))), -i, box)
            for i, box in enumerate(self.boxes)
            if abs(box.height - height) <= 1e-9
        ]
        best = max(counts, default=(0, 0, None), key=lambda c: c[:2])
        return best[2] if best[0] > 0 else None

    def cut(self, polygon: np.ndarray, height: float) -> np.ndarray:
        """The part of a sole's contact polygon (k, 2) [m] (corners in order) on its footing at ``height``.

        Only a box with an ``overhang`` lets a sole reach past its edges, so the polygon is clipped to that
        box's footprint; on the floor or any other box it is returned whole."""
        box = self.support_box(np.asarray(polygon, dtype=float), height)
        if box is None or box.overhang <= 0.0 or len(polygon) < 3:
            return np.asarray(polygon, dtype=float)
        return box.clip(polygon)

    def sole_x_range(
        self, position: np.ndarray, yaw: float, back: float, front: float, half_width: float
    ) -> tuple[float, float]:
        """(lo, hi) [m] along the heading, from the sole point, of the part of a flat sole on its footing.

        The sole is the rectangle ``back .. front`` x ``-half_width .. half_width`` [m] in its heading frame
        at the sole point ``position`` (x, y, z: z the footing's height) [m] with heading ``yaw`` [rad]; it is
        cut as :meth:`cut` cuts it (only a tread with an ``overhang`` cuts). A side that is not cut is
        infinite: (-inf, inf) for a sole on one level.
        """
        c, s = float(np.cos(yaw)), float(np.sin(yaw))
        local = np.array([[back, -half_width], [front, -half_width], [front, half_width], [back, half_width]])
        corners = np.asarray(position, dtype=float)[:2] + local @ np.array([[c, s], [-s, c]])
        part = self.cut(corners, float(position[2]))
        if len(part) == 0:
            return -np.inf, np.inf
        x = (part - np.asarray(position, dtype=float)[:2]) @ np.array([c, s])
        lo, hi = float(x.min()), float(x.max())
        return (lo if lo > back + 1e-9 else -np.inf), (hi if hi < front - 1e-9 else np.inf)

    def footing(self, points_xy: np.ndarray) -> Footing:
        """The footing of a flat sole covered by the points (n, 2) [m] (e.g. a sole grid), world frame."""
        z = self.height_at(points_xy[:, 0], points_xy[:, 1])
        height = float(z.max())
        box = self.support_box(points_xy, height)
        low = z < height - 1e-9
        if not np.any(low):
            return Footing(height, box, 0.0)
        if box is None:
            return Footing(height, None, np.inf)
        overhang = float(box.distance_outside(points_xy[low, 0], points_xy[low, 1]).max())
        return Footing(height, box, max(overhang, 1e-12))

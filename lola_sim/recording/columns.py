"""The recorder's buffered rows (per-tick series, body poses) and how they are sent as Rerun columns."""

from __future__ import annotations

import numpy as np
import rerun as rr

import lola_sim.recording.layout as layout
from lola_sim.defaults import POSE_RATE as POSE_RATE
from lola_sim.recording.plans import send_scalars
from planners.robot import SIDES, RobotDescription

#: Spacing of the (constant) joint-limit samples [s].
LIMIT_PERIOD = 0.1


class Rows:
    """A growing (n, width) float array: amortized O(1) appends of one row."""

    def __init__(self, width: int, capacity: int = 4096):
        self._data = np.empty((capacity, width))
        self.n = 0

    def append(self, row: np.ndarray) -> None:
        self.new_row()[:] = row

    def new_row(self) -> np.ndarray:
        """The next row, to be filled in place (a view; one copy less than :meth:`append`)."""
        if self.n == len(self._data):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self.n += 1
        return self._data[self.n - 1]

    @property
    def data(self) -> np.ndarray:
        return self._data[: self.n]

    def extend(self, rows: np.ndarray) -> None:
        """Append the rows of ``rows`` (k, width) at once."""
        k = len(rows)
        while self.n + k > len(self._data):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self._data[self.n : self.n + k] = rows
        self.n += k


def send_ticks(
    rec: rr.RecordingStream, data: np.ndarray, c: dict[str, slice], robot: RobotDescription
) -> None:
    """The scalar series of the tick rows ``data`` (columns ``c``: t, q, q_planned, z, z_planned, com,
    com_planned, zmp, zmp_planned, one wrench per side) and the joint limits, as columns; the CoM as
    points at :data:`POSE_RATE`."""
    joints = robot.joint_names
    t = data[:, 0]
    for j, joint in enumerate(joints):
        send_scalars(rec, f"joints/{joint}/measured", t, data[:, c["q"]][:, j])
        send_scalars(rec, f"joints/{joint}/planned", t, data[:, c["q_planned"]][:, j])
    t_last = float(t[-1]) if len(t) else 0.0
    t_lim = np.unique(np.r_[np.arange(0.0, t_last, LIMIT_PERIOD), t_last])
    limits = {
        "lower": robot.hardware_limits.lower,
        "upper": robot.hardware_limits.upper,
        "soft_lower": robot.software_limits.lower,
        "soft_upper": robot.software_limits.upper,
    }
    for j, joint in enumerate(joints):
        for series, values in limits.items():
            send_scalars(rec, f"joints/{joint}/{series}", t_lim, np.full(len(t_lim), values[j]))
    send_scalars(rec, "torso_height/measured", t, data[:, c["z"]][:, 0])
    send_scalars(rec, "torso_height/planned", t, data[:, c["z_planned"]][:, 0])
    for series, width in (("com", 3), ("zmp", 2)):
        for k, axis in enumerate("xyz"[:width]):
            send_scalars(rec, f"{series}/{axis}/measured", t, data[:, c[series]][:, k])
            send_scalars(rec, f"{series}/{axis}/planned", t, data[:, c[f"{series}_planned"]][:, k])
    for side in SIDES:
        for k, comp in enumerate(("fx", "fy", "fz", "tx", "ty", "tz")):
            group = "forces" if k < 3 else "torques"
            send_scalars(rec, f"{group}/{side}/{comp}", t, data[:, c[side]][:, k])
    if len(t):
        _points(rec, "world/com/measured", t, data[:, c["com"]], (31, 119, 180))
        _points(rec, "world/com/planned", t, data[:, c["com_planned"]], (255, 127, 14))


def _points(
    rec: rr.RecordingStream, entity: str, t: np.ndarray, xyz: np.ndarray, color: tuple[int, int, int]
) -> None:
    # The grid's last point may lie up to 1e-9 s past t[-1]; it takes the last sample, never one past it.
    grid = np.arange(t[0], t[-1] + 1e-9, 1.0 / POSE_RATE)
    keep = np.unique(np.minimum(np.searchsorted(t, grid), len(t) - 1))
    rec.log(entity, rr.Points3D.from_fields(colors=color, radii=0.02), static=True)
    rec.send_columns(
        entity,
        indexes=[rr.TimeColumn(layout.TIMELINE, duration=t[keep])],
        columns=rr.Points3D.columns(positions=xyz[keep]),
    )


def send_poses(rec: rr.RecordingStream, data: np.ndarray, body_names: list[str]) -> None:
    """The pose rows ``data`` (t, then position and quaternion x, y, z, w per drawn body) as transforms."""
    if not len(data):
        return
    t = data[:, 0]
    per_body = data[:, 1:].reshape(len(t), len(body_names), 7)
    for b, name in enumerate(body_names):
        rec.send_columns(
            f"world/robot/{name}",
            indexes=[rr.TimeColumn(layout.TIMELINE, duration=t)],
            columns=rr.Transform3D.columns(translation=per_body[:, b, :3], quaternion=per_body[:, b, 3:]),
        )

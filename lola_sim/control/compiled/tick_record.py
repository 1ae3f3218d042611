"""What the recording needs of each compiled tick, kept by compiled code, handed to the Recorder in bulk."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lola_sim.control.compiled.kernels import kernel
from lola_sim.control.tick import TickLog, touched
from lola_sim.defaults import POSE_RATE

if TYPE_CHECKING:
    from lola_sim.control.tick import RecordingSink

#: Poses allocated at first; the buffer doubles when full (50 Hz: a minute needs 3000).
_INITIAL_POSES = 1024


class TickRecord:
    """Per tick the recorded quantities the run log does not keep: time [s], joint targets [rad], measured and
    planned torso height z_b [m], each foot's ground wrench (force [N], torque [N m], world axes); and the
    body poses (MuJoCo ``xpos`` [m], ``xquat`` w, x, y, z) sampled at
    :data:`~lola_sim.recording.recorder.POSE_RATE` by the Recorder's rule. Rows follow the :class:`TickLog`'s;
    :meth:`flush` sends what is new."""

    def __init__(self, n_joints: int, n_bodies: int, capacity: int):
        self._n_joints, self._n_bodies = n_joints, n_bodies
        self._allocate_ticks(capacity)
        self._allocate_poses(_INITIAL_POSES)
        self.pose_count = np.zeros(1, dtype=np.int64)
        """Poses kept so far (written by compiled code)."""
        self.pose_due = np.full(1, -np.inf)
        """The time [s] from which the next pose is kept (written by compiled code)."""
        self._sent_rows = self._sent_poses = 0

    def _allocate_ticks(self, capacity: int) -> None:
        self.t, self.q_planned = touched(capacity), touched((capacity, self._n_joints))
        self.torso, self.wrench = touched((capacity, 2)), touched((capacity, 2, 6))

    def _allocate_poses(self, capacity: int) -> None:
        self.pose_t = touched(capacity)
        self.xpos, self.xquat = touched((capacity, self._n_bodies, 3)), touched((capacity, self._n_bodies, 4))

    def arrays(self) -> tuple:
        """The tuple :func:`record_tick` writes into."""
        return (self.t, self.q_planned, self.torso, self.wrench, self.pose_t, self.xpos, self.xquat,
                self.pose_count, self.pose_due, 1.0 / POSE_RATE)  # fmt: skip

    def reserve(self, rows: int, ticks: int) -> None:
        """Room for ``rows`` tick rows in all and the poses of ``ticks`` more ticks (grown, rows kept)."""
        old: tuple[np.ndarray, ...]
        while rows > len(self.t):
            old = (self.t, self.q_planned, self.torso, self.wrench)
            self._allocate_ticks(2 * len(self.t))
            for new, previous in zip((self.t, self.q_planned, self.torso, self.wrench), old, strict=True):
                new[: len(previous)] = previous
        poses = int(self.pose_count[0]) + ticks // 20 + 2  # 1 kHz ticks, 50 Hz poses
        while poses > len(self.pose_t):
            old = (self.pose_t, self.xpos, self.xquat)
            self._allocate_poses(2 * len(self.pose_t))
            for new, previous in zip((self.pose_t, self.xpos, self.xquat), old, strict=True):
                new[: len(previous)] = previous

    def clear(self) -> None:
        """Forget every row and pose (a new run)."""
        self.pose_count[0], self.pose_due[0] = 0, -np.inf
        self._sent_rows = self._sent_poses = 0

    def flush(self, recorder: RecordingSink, log: TickLog) -> None:
        """Send the rows and poses kept since the last flush to ``recorder`` (its scalar rate picks rows)."""
        a, b = self._sent_rows, log.rows
        if b > a:
            recorder.log_ticks(
                self.t[a:b], q=log.q[a:b], q_planned=self.q_planned[a:b], torso_height=self.torso[a:b, 0],
                torso_height_planned=self.torso[a:b, 1], com=log.com[a:b], com_planned=log.com_planned[a:b],
                zmp=log.zmp[a:b], zmp_planned=log.zmp_planned[a:b], foot_wrench=self.wrench[a:b],
            )  # fmt: skip
        c, d = self._sent_poses, int(self.pose_count[0])
        if d > c:
            recorder.log_poses(self.pose_t[c:d], self.xpos[c:d], self.xquat[c:d])
        self._sent_rows, self._sent_poses = b, d


@kernel
def record_tick(record, row, t, k, targets, torso_site, torso_point, foot_force, foot_torque, xpos, xquat):
    """Row ``row`` of the :meth:`TickRecord.arrays` tuple ``record`` at time ``t`` [s]: the joint ``targets``,
    z_b measured (the ``torso_point`` site's world position ``torso_site``) and planned (row ``k`` of the
    reference's ``torso_point``), the feet's ground wrenches (2, 3) each; the body poses when one is due."""
    times, q_planned, torso, wrench, pose_t, pose_xpos, pose_xquat, count, due, period = record
    times[row] = t
    q_planned[row, :] = targets
    torso[row, 0], torso[row, 1] = torso_site[2], torso_point[k, 2]
    for s in range(2):
        wrench[row, s, :3] = foot_force[s]
        wrench[row, s, 3:] = foot_torque[s]
    if t >= due[0]:
        due[0] = t + period - 1e-9
        j = count[0]
        pose_t[j] = t
        pose_xpos[j] = xpos
        pose_xquat[j] = xquat
        count[0] = j + 1

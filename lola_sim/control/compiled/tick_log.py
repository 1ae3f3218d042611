"""The compiled loop's per-tick log: preallocated rows written by compiled code, handed to a RunLog."""

from __future__ import annotations

import numpy as np
from numba import njit

from lola_sim.control.run_metrics import COMPILED_TICK_SECTIONS, RunLog

#: Rows allocated at first; the log doubles when full (a 60 s walk needs 60 000).
_INITIAL_ROWS = 16_384


def touched(shape: int | tuple[int, ...]) -> np.ndarray:
    """Zeros whose memory pages are all mapped now: ``np.zeros`` maps them at the first write, and the first
    write into a fresh (huge) page took 10-12 ms inside one tick, once every 2 MB of log, on this VM."""
    a = np.empty(shape)
    a.fill(0.0)
    return a


class TickLog:
    """One row per tick of what :class:`~lola_sim.control.run_metrics.RunLog` keeps (same quantities and
    units): encoder angles [rad] and rates [rad/s], true and planned CoM [m], measured ZMP (x, y, z) and
    planned ZMP (x, y) [m], controller wall time [s], IK residual [m or rad]."""

    def __init__(self, n_joints: int):
        self._n_joints = n_joints
        self.rows = 0
        """Rows written so far."""
        self._allocate(_INITIAL_ROWS)

    def _allocate(self, capacity: int) -> None:
        n = self._n_joints
        self.q, self.q_dot = touched((capacity, n)), touched((capacity, n))
        self.com, self.com_planned = touched((capacity, 3)), touched((capacity, 3))
        self.zmp, self.zmp_planned = touched((capacity, 3)), touched((capacity, 2))
        self.tick_time, self.ik_residual = touched(capacity), touched(capacity)
        self.sections = touched((capacity, len(COMPILED_TICK_SECTIONS)))
        """Wall-clock time [s] of each tick's sections, ``run_metrics.COMPILED_TICK_SECTIONS`` order."""
        self.row_arrays = self.arrays()
        """:meth:`arrays`, kept (rebuilt when the log grows)."""

    @property
    def capacity(self) -> int:
        return len(self.tick_time)

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The row arrays in :func:`write_row`'s order (the tuple the compiled tick writes into)."""
        return (self.q, self.q_dot, self.com, self.com_planned, self.zmp, self.zmp_planned, self.ik_residual)

    def next_row(self) -> int:
        """The index of the next row, growing the arrays (doubling, rows kept) when they are full."""
        self.reserve(1)
        self.rows += 1
        return self.rows - 1

    def reserve(self, n: int) -> None:
        """Make room for ``n`` more rows (doubling the arrays, rows kept, as often as needed)."""
        while self.rows + n > self.capacity:
            old = [*self.arrays(), self.tick_time, self.sections]
            self._allocate(2 * self.capacity)
            for new, previous in zip([*self.arrays(), self.tick_time, self.sections], old, strict=True):
                new[: len(previous)] = previous

    def clear(self) -> None:
        """Forget every row (a new run)."""
        self.rows = 0

    def hand_over(self, log: RunLog) -> None:
        """Put the written rows into ``log`` (:meth:`RunLog.set_rows`; the arrays are copied)."""
        n = self.rows
        log.set_rows(
            q=self.q[:n].copy(),
            q_dot=self.q_dot[:n].copy(),
            com=self.com[:n].copy(),
            com_planned=self.com_planned[:n].copy(),
            zmp=self.zmp[:n].copy(),
            zmp_planned=self.zmp_planned[:n].copy(),
            tick_time=self.tick_time[:n].copy(),
            ik_residual=self.ik_residual[:n].copy(),
        )
        log.set_sections(self.sections[:n])


@njit(cache=True)
def write_row(log, row, q, q_dot, com, com_planned, zmp, zmp_planned, ik_residual) -> None:
    """Row ``row`` of the :meth:`TickLog.arrays` tuple ``log`` from one tick's values (tick time aside)."""
    log_q, log_q_dot, log_com, log_com_planned, log_zmp, log_zmp_planned, log_residual = log
    log_q[row, :] = q
    log_q_dot[row, :] = q_dot
    log_com[row, :] = com
    log_com_planned[row, :] = com_planned
    log_zmp[row, :] = zmp
    log_zmp_planned[row, :] = zmp_planned
    log_residual[row] = ik_residual

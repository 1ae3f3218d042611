"""The 1 kHz tick as an interface: what the simulation loop asks of a tick (:class:`Tick`), the rows a tick
logs (:class:`TickLog`), and the recorder's side of a tick (:class:`RecordingSink`).

Two classes implement :class:`Tick`: :class:`~lola_sim.control.python_tick.ClosedLoop`, the reference in
Python where ideas are tried first, and :class:`~lola_sim.control.compiled.loop.CompiledClosedLoop`, the same
control law compiled with Numba (tests/test_compiled_loop.py holds them to the same run). A tick imports
neither the recorder nor the run log (layer control; docs/DESIGN_NOTES.md, "Packages and layers"): the
simulation loop (lola_sim.simulation.runner) passes a sink to :meth:`Tick.advance` and reads :attr:`Tick.log`
at the end.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, ClassVar, Protocol

import numpy as np

if TYPE_CHECKING:
    import mujoco

    from lola_sim.control.reference import ReferenceSamples
    from lola_sim.world.scene import Scene
    from planners.pattern import FootPose
    from planners.robot import RobotDescription

#: Rows a log allocates when it is first written; it doubles when full (a 60 s walk needs 60 000).
INITIAL_ROWS = 16_384


def touched(shape: int | tuple[int, ...]) -> np.ndarray:
    """Zeros whose memory pages are all mapped now: ``np.zeros`` maps them at the first write, and the first
    write into a fresh (huge) page took 10-12 ms inside one tick, once every 2 MB of log, on this VM."""
    a = np.empty(shape)
    a.fill(0.0)
    return a


class TickLog:
    """One row per tick: encoder angles ``q`` [rad] and rates ``q_dot`` [rad/s], true and planned CoM [m],
    measured ZMP (x, y, z) and planned ZMP (x, y) [m], the tick's controller wall time [s], the IK residual
    [m or rad], and the wall-clock time [s] of each of the tick's ``sections`` (its :attr:`Tick.SECTIONS`).

    The arrays are preallocated (:meth:`reserve`; the compiled tick writes into them from compiled code,
    :meth:`arrays`), and only the first :attr:`rows` rows hold ticks."""

    def __init__(self, n_joints: int, sections: tuple[str, ...], capacity: int = 0):
        self._n_joints = n_joints
        self.section_names = tuple(sections)
        self.rows = 0
        """Rows written so far."""
        self._allocate(capacity)

    def _allocate(self, capacity: int) -> None:
        n = self._n_joints
        self.q, self.q_dot = touched((capacity, n)), touched((capacity, n))
        self.com, self.com_planned = touched((capacity, 3)), touched((capacity, 3))
        self.zmp, self.zmp_planned = touched((capacity, 3)), touched((capacity, 2))
        self.tick_time, self.ik_residual = touched(capacity), touched(capacity)
        self.sections = touched((capacity, len(self.section_names)))
        """Wall-clock time [s] of each tick's sections, in :attr:`section_names` order."""
        self.row_arrays = self.arrays()
        """:meth:`arrays`, kept (rebuilt when the log grows)."""

    @property
    def capacity(self) -> int:
        return len(self.tick_time)

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The row arrays in the compiled tick's ``write_row`` order (the tuple it writes into)."""
        return (self.q, self.q_dot, self.com, self.com_planned, self.zmp, self.zmp_planned, self.ik_residual)

    def next_row(self) -> int:
        """The index of the next row, growing the arrays (doubling, rows kept) when they are full."""
        self.reserve(1)
        self.rows += 1
        return self.rows - 1

    def reserve(self, n: int) -> None:
        """Make room for ``n`` more rows (at least :data:`INITIAL_ROWS`, then doubling, rows kept)."""
        while self.rows + n > self.capacity:
            old = [*self.arrays(), self.tick_time, self.sections]
            self._allocate(max(2 * self.capacity, INITIAL_ROWS))
            for new, previous in zip([*self.arrays(), self.tick_time, self.sections], old, strict=True):
                new[: len(previous)] = previous

    def clear(self) -> None:
        """Forget every row (a new run)."""
        self.rows = 0


class RecordingSink(Protocol):
    """The part of :class:`lola_sim.recording.recorder.Recorder` a tick uses (all times simulated [s])."""

    def due(self, t: float) -> bool:
        """Whether a sample at ``t`` would keep anything (a tick skips gathering its values otherwise)."""
        ...

    def log_tick(
        self,
        t: float,
        *,
        q: np.ndarray,
        q_planned: np.ndarray,
        torso_height: float,
        torso_height_planned: float,
        com: np.ndarray,
        com_planned: np.ndarray,
        zmp: np.ndarray,
        zmp_planned: np.ndarray,
        foot_wrench: Mapping[str, np.ndarray],
        xpos: np.ndarray,
        xquat: np.ndarray,
    ) -> None:
        """One tick's measured and planned series and body poses (the Python tick): joint angles [rad],
        torso-point heights, CoM [m], ZMP (x, y) [m], per foot (6,) force [N] and torque [N m], MuJoCo's
        xpos and xquat."""
        ...

    def log_ticks(
        self,
        t: np.ndarray,
        *,
        q: np.ndarray,
        q_planned: np.ndarray,
        torso_height: np.ndarray,
        torso_height_planned: np.ndarray,
        com: np.ndarray,
        com_planned: np.ndarray,
        zmp: np.ndarray,
        zmp_planned: np.ndarray,
        foot_wrench: np.ndarray,
    ) -> None:
        """Many ticks' series at once, a row per time in ``t`` (the compiled tick); the quantities of
        :meth:`log_tick` as arrays with a row per time (``foot_wrench`` (n, 2, 6) in ``SIDES`` order)."""
        ...

    def log_poses(self, t: np.ndarray, xpos: np.ndarray, xquat: np.ndarray) -> None:
        """Body poses sampled by the tick at the pose rate (the compiled tick)."""
        ...


class Tick(Protocol):
    """What the simulation loop asks of a 1 kHz tick, from a run's start to its end.

    A run is: :meth:`reset` at the first planning cycle's reference, then, from cycle to cycle,
    :meth:`set_reference` and :meth:`advance` until the walk ends or :meth:`advance` reports a fall; the
    run's numbers come from :attr:`log`, :meth:`feet_midpoint` and :attr:`time`.
    """

    SECTIONS: ClassVar[tuple[str, ...]]
    """The wall-clock sections of one tick, the columns of ``log.sections``."""
    RELEASES_GIL: ClassVar[bool]
    """Whether :meth:`advance` releases Python's GIL while it walks (so that a planning thread runs
    meanwhile)."""

    @property
    def tick_build(self) -> str:
        """How this tick's code runs: ``python`` (the reference), ``aot`` (the compiled tick's extension
        built ahead of time) or ``jit`` (the compiled tick by Numba's JIT); the result's
        ``extra["tick_build"]``."""
        ...

    scene: Scene
    robot: RobotDescription
    model: mujoco.MjModel
    data: mujoco.MjData
    """MuJoCo's model and data of the walk (the viewer and ``RunConfig.on_tick`` read them)."""

    @property
    def log(self) -> TickLog:
        """A row per tick walked since :meth:`reset`."""
        ...

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        ...

    def reset(self, qpos: np.ndarray, feet: Mapping[str, FootPose], reference: ReferenceSamples) -> None:
        """Start at rest in the IK solution of ``reference``'s first sample (from MuJoCo ``qpos``, whose soles
        are ``feet``), with an empty :attr:`log`."""
        ...

    def set_reference(self, reference: ReferenceSamples) -> None:
        """Track a new pre-sampled pattern from the next tick on (after a planning cycle)."""
        ...

    def advance(self, n: int, sink: RecordingSink | None = None) -> tuple[int, str | None]:
        """Walk up to ``n`` ticks, a row each into :attr:`log` and what ``sink`` wants of them into ``sink``;
        stop after a fall. Returns the ticks walked and why the robot fell (``None``: it did not).

        Raises:
            SimulationError: MuJoCo found the simulation unstable or failed.
        """
        ...

    def feet_midpoint(self) -> np.ndarray:
        """Midpoint (x, y) of the two sole sites from MuJoCo [m] (evaluation only)."""
        ...

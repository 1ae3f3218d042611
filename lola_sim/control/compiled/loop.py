"""The compiled tick: whole ticks in one compiled call, from planning cycle to cycle.

:class:`CompiledClosedLoop` is the compiled :class:`~lola_sim.control.tick.Tick`: the stabilizer, the IK
step, MuJoCo's step, the estimator, the log row and the recorded quantities run in
lola_sim.control.compiled.tick on the arrays of lola_sim.control.compiled.tick_arguments. What happens once
per run or once per fall alarm it takes from the Python tick it is built around (:attr:`python`, a
:class:`~lola_sim.control.python_tick.ClosedLoop` on the same MuJoCo data): the start pose and the converged
first IK (:meth:`reset`), the fall detector's verdict, the ground truth for the evaluation. Noisy sensors:
the compiled estimator draws its noise from the Python reader's generator in the reader's order
(lola_sim.control.compiled.sensor_noise), so a seed gives the Python tick's run.

The control law and its order are the Python tick's, so both walk the same run up to floating-point
rounding (tests/test_compiled_loop.py). The rows go to :attr:`log` (a :class:`~lola_sim.control.tick.TickLog`)
and the recorded quantities to a :class:`~lola_sim.control.compiled.tick_record.TickRecord`, which
:meth:`advance` hands to its sink.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, ClassVar

import mujoco
import numpy as np

from lola_sim.control.compiled.reference_arrays import ReferenceArrays
from lola_sim.control.compiled.snapshots import (
    CompiledFrame,
    CompiledOutput,
    CompiledState,
    frame_snapshot,
    output_snapshot,
    state_snapshot,
)
from lola_sim.control.compiled.tick import SECTIONS
from lola_sim.control.compiled.tick_arguments import TickArguments
from lola_sim.control.controller import ControllerConfig
from lola_sim.control.estimator import EstimatorConfig
from lola_sim.control.python_tick import ClosedLoop, FallDetection
from lola_sim.control.reference import ReferenceSamples
from lola_sim.control.sensors import SensorNoise
from lola_sim.control.tick import TickLog
from lola_sim.world.scene import Scene
from planners.errors import ConfigError, SimulationError, UsageError
from planners.pattern import FootPose
from planners.robot import SIDES, RobotDescription

if TYPE_CHECKING:
    from lola_sim.control.tick import RecordingSink


class CompiledClosedLoop:
    """The compiled tick of the module docstring (same constructor and use as :class:`ClosedLoop`).

    ``frame``, ``state`` and ``output`` are snapshots of the compiled arrays, built when read.
    """

    SECTIONS: ClassVar[tuple[str, ...]] = SECTIONS
    RELEASES_GIL: ClassVar[bool] = True  # walk_ticks is compiled with nogil=True

    def __init__(
        self,
        scene: Scene,
        robot: RobotDescription,
        controller: ControllerConfig | None = None,
        estimator: EstimatorConfig | None = None,
        noise: SensorNoise | None = None,
        fall: FallDetection | None = None,
    ):
        """Build the Python tick it starts from (start pose, noisy sensors, fall detector) and the compiled
        arrays, and compile (or load) the compiled code.

        Raises:
            ConfigError: ``controller.ik_iterations`` is not 1 or the IK uses its null space (the compiled
                tick takes one square IK step; ``RunConfig(tick="python")`` runs those).
            ModelError, ConfigError: as :class:`ClosedLoop`.
        """
        self.python = python = ClosedLoop(scene, robot, controller, estimator, noise, fall)
        """The Python tick on the same MuJoCo data: reset, fall verdict, ground truth."""
        self.scene, self.robot, self.model, self.data = scene, robot, python.model, python.data
        self.controller, self.sensors, self.fall = python.controller, python.sensors, python.fall
        cfg = self.controller.config
        if cfg.ik_iterations != 1:
            raise ConfigError(
                "ControllerConfig",
                "ik_iterations",
                f"{cfg.ik_iterations} with the compiled tick",
                "1 (RunConfig(tick='python') for more)",
            )
        if cfg.ik.null_space:
            raise ConfigError(
                "IKConfig",
                "null_space",
                "True with the compiled tick",
                "False (RunConfig(tick='python') for the null space)",
            )
        self.tick = TickArguments(
            scene, self.data, robot, python.joints, cfg, estimator, self.controller.ik.kinematics.model,
            sensors=self.sensors, min_upper_body_height=self.fall.min_upper_body_height,
        )  # fmt: skip
        self.tick.load_compiled_code()
        self._t, self._k, self._residual = 0.0, 0, 0.0
        self.tick_time = 0.0
        """Wall-clock time [s] of the last :meth:`step`'s control and sensing (not the physics)."""
        self.section_times = (0.0, 0.0, 0.0)
        """Wall-clock times [s] of the last :meth:`step`'s (control, physics, sensing and estimation)."""

    @property
    def tick_build(self) -> str:
        """``aot`` (the extension built ahead of time) or ``jit`` (Numba's JIT): which build runs."""
        functions = self.tick.functions
        return "jit" if functions is None else functions.build

    @property
    def log(self) -> TickLog:
        """A row per tick walked since :meth:`reset`."""
        return self.tick.log

    @property
    def time(self) -> float:
        return float(self.data.time)

    # -- the snapshots of the compiled arrays (what ClosedLoop keeps as frame, state and output) ------------
    @property
    def frame(self) -> CompiledFrame:
        return frame_snapshot(self._t, self.tick.estimate)

    @property
    def state(self) -> CompiledState:
        return state_snapshot(self._t, self.tick.estimate)

    @property
    def output(self) -> CompiledOutput:
        return output_snapshot(self.tick.targets, self.tick.out, self._residual, self._k)

    # -- the loop -------------------------------------------------------------------------------------------
    def set_reference(self, reference: ReferenceSamples) -> None:
        """Track a new pre-sampled pattern from the next tick on (after a planning cycle)."""
        self.python.set_reference(reference)
        self.tick.use_reference(ReferenceArrays.of(reference))

    def reset(self, qpos: np.ndarray, feet: Mapping[str, FootPose], reference: ReferenceSamples) -> None:
        """:meth:`ClosedLoop.reset` of :attr:`python` (start pose, converged first IK), then the compiled
        state: the IK warm start, zero feedback, and the estimator reset at ``feet`` (the Python reset's first
        estimate).

        Raises:
            IKNotConverged: as :meth:`ClosedLoop.reset`.
        """
        # The Python reset reads the sensors once; the compiled reset draws that same noise again.
        rng = self.sensors.rng
        state = None if rng is None else rng.bit_generator.state
        self.python.reset(qpos, feet, reference)
        if rng is not None and state is not None:  # (state is None exactly when rng is)
            rng.bit_generator.state = state
        tick = self.tick
        self.set_reference(reference)
        tick.q_ik[:] = self.controller.q_ik
        tick.targets[:] = self.controller.joint_targets_now()
        tick.stabilizer_state.reset()
        self._t = float(self.data.time)
        self._k, self._residual = 0, 0.0
        tick.log.clear()
        tick.record.clear()
        soles = np.array([feet[s].position for s in SIDES], dtype=float)
        tick.reset_estimator(self._t, soles, tick.noise(1)[0])

    def step(self) -> None:
        """One tick from Python: compiled control from the current estimate, MuJoCo's step, the estimate,
        the tick's log row and recorded quantities (section times as :meth:`ClosedLoop.step`)."""
        tick = self.tick
        if not tick.has_reference:
            raise UsageError("CompiledClosedLoop.step called before reset")
        clock = time.perf_counter
        t0 = clock()
        self._k, self._residual = tick.control(self._t)
        t1 = clock()
        try:
            mujoco.mj_step(self.model, self.data)
        except mujoco.FatalError as exc:  # mju_error, raised by the Python bindings (as ClosedLoop.step)
            raise SimulationError(self._t, f"MuJoCo error: {exc}") from None
        t2 = clock()
        self._t = t = float(self.data.time)
        row = tick.log.next_row()
        tick.sense(t, row, self._residual, tick.noise(1)[0])
        tick.record_row(row, t, self._k)
        t3 = clock()
        self.section_times = (t1 - t0, t2 - t1, t3 - t2)
        self.tick_time = (t1 - t0) + (t3 - t2)
        tick.log.tick_time[row] = self.tick_time
        tick.log.sections[row, :3] = self.section_times

    def advance(self, n: int, sink: RecordingSink | None = None) -> tuple[int, str | None]:
        """Walk up to ``n`` ticks compiled (MuJoCo's step included); Python runs only when the fall
        detector's quick check fires (then :meth:`fallen` decides) and after the ``n`` ticks. The rows go to
        :attr:`log`; the ticks walked, also when an error cut the walk short, to ``sink`` (its scalar rate
        and the pose rate pick what it keeps)."""
        if not self.tick.has_reference:
            raise UsageError("CompiledClosedLoop.advance called before reset")
        try:
            return self._walk(n)
        finally:
            if sink is not None:
                self.tick.record.flush(sink, self.tick.log)

    def _walk(self, n: int) -> tuple[int, str | None]:
        noise = self.tick.noise(n)  # drawn up front in the reader's order (a false fall alarm keeps the rest)
        done = 0
        while done < n:
            try:
                ran, self._k, self._residual, suspect = self.tick.walk(n - done, self._t, noise[done:])
            except SimulationError as exc:  # mju_error: the walk's time is the failed tick's start
                self._t = exc.t
                raise
            done += ran
            t_walked = self._t + ran * float(self.model.opt.timestep)  # MjData.time restarts after a reset
            self._t = float(self.data.time)
            if suspect:
                self.check_stable(t_walked)
                why = self.fallen()
                if why is not None:
                    return done, why
        return done, None

    # -- what the Python tick decides ---------------------------------------------------------------------
    def check_stable(self, t: float) -> None:
        """:meth:`ClosedLoop.check_stable`."""
        self.python.check_stable(t)

    def fallen(self) -> str | None:
        """:meth:`ClosedLoop.fallen` (the same MuJoCo data)."""
        return self.python.fallen()

    def feet_midpoint(self) -> np.ndarray:
        """Midpoint (x, y) of the two sole sites from MuJoCo [m] (evaluation only)."""
        return self.python.feet_midpoint()

    def ground_truth_com(self) -> np.ndarray:
        """Whole-body CoM from MuJoCo [m] (evaluation only, never fed to the controller)."""
        return self.python.ground_truth_com()

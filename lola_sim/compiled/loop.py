"""The closed loop with the compiled tick: two Numba calls per 1 ms (control + IK, then sensing + log).

:class:`CompiledClosedLoop` is a :class:`~lola_sim.closed_loop.ClosedLoop` whose :meth:`step` runs the
stabilizer (lola_sim.compiled.stabilizer), the IK step (ik_step) and the estimator (estimator) compiled,
on preallocated arrays. Everything else is the Python loop's: the start pose and the converged first IK
(:meth:`reset`), MuJoCo's step, the fall detector, the ground truth for the evaluation. With noisy sensors
the Python SensorReader and StateEstimator run instead of the compiled estimator (their noise generator
is the one the Python loop uses) and their estimate is copied into the compiled arrays.

The control law and its order are the Python loop's, so both walk the same run up to floating-point
rounding (tests/test_compiled_loop.py). Each tick's log row is written by the compiled code into a
:class:`~lola_sim.compiled.tick_log.TickLog`; :meth:`finish_log` hands it to the run's RunLog.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import mujoco
import numba
import numpy as np

from planners.errors import ConfigError, LolaSimError
from planners.pattern import FootPose
from planners.robot import SIDES, RobotDescription

from ..closed_loop import ClosedLoop, FallDetection
from ..controller_config import ControllerConfig
from ..estimator import EstimatedState, EstimatorConfig
from ..recording import Recorder
from ..reference import ReferenceSamples
from ..run_metrics import COMPILED_TICK_SECTIONS, RunLog
from ..scene import Scene
from ..sensors import SensorFrame, SensorNoise
from .c_calls import clock_buffer
from .estimator import estimate, reset as reset_estimator
from .estimator_arrays import EstimateArrays, estimator_arrays, run_reset
from .ik_step import ik_arrays
from .reference_arrays import ReferenceArrays
from .snapshots import (
    CompiledFrame,
    CompiledOutput,
    CompiledState,
    copy_estimate,
    frame_snapshot,
    output_snapshot,
    state_snapshot,
)
from .stabilizer import StabilizerOutput, StabilizerState, stabilizer_gains
from .tick import control_tick, log_tick, sense_tick, walk_ticks, write_ctrl
from .tick_log import TickLog
from .tick_record import TickRecord, record_tick


class CompiledClosedLoop(ClosedLoop):
    """The closed loop of the module docstring (same constructor and use as :class:`ClosedLoop`).

    ``frame``, ``state`` and ``output`` are snapshots built when read (the recorder reads them at 200 Hz).
    """

    TICK_SECTIONS = COMPILED_TICK_SECTIONS
    RECORDS_IN_BULK = True

    def __init__(
        self,
        scene: Scene,
        robot: RobotDescription,
        controller: ControllerConfig | None = None,
        estimator: EstimatorConfig | None = None,
        noise: SensorNoise | None = None,
        fall: FallDetection | None = None,
    ):
        """Build the Python loop (start pose, noisy sensors, fall detector) and the compiled arrays.

        Raises:
            ConfigError: ``controller.ik_iterations`` is not 1 or the IK uses its null space (the compiled
                tick takes one square IK step; ``RunConfig(tick="python")`` runs those).
            ModelError, LolaSimError: as :class:`ClosedLoop`.
        """
        super().__init__(scene, robot, controller, estimator, noise, fall)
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
        pin_model = self.controller.ik.kinematics.model
        nq, n_joints = pin_model.nq, len(robot.joint_names)
        self._noisy = not self.sensors.noise.is_ideal
        self._estimator = (
            None if self._noisy else estimator_arrays(self.model, self.joints, robot, estimator, pin_model)
        )
        self._estimator_args = None if self._estimator is None else tuple(self._estimator.call_args())
        self._estimate = e = EstimateArrays.allocate(n_joints, nq)
        self._estimate_tuple = tuple(e)
        self._estimate_in = (
            e.tilt,
            e.tilt_rate,
            e.com,
            e.com_velocity,
            e.contact,
            e.foot_position,
            e.foot_force,
            e.foot_torque,
        )
        self._stabilizer_state = StabilizerState.zeros()
        self._state_tuple = tuple(self._stabilizer_state)
        self._out = StabilizerOutput.zeros()
        self._out_tuple = tuple(self._out)
        self._gains = stabilizer_gains(cfg, robot)
        self._ik = tuple(ik_arrays(robot, cfg.ik))
        self._q_ik, self._q_next, self._targets = np.zeros(nq), np.zeros(nq), np.zeros(n_joints)
        self._ctrl = self.data.ctrl  # a view of MjData's buffer, written in place by write_ctrl
        self._sensordata = self.data.sensordata
        self._com_true = self.data.subtree_com[self._upper_body]  # a view (evaluation only)
        self._actuator_index = np.asarray(self.joints.mj_actuator, dtype=np.int64)
        self._reference: tuple | None = None
        self._torso_rotation: np.ndarray | None = None
        self._control: tuple = ()  # control_tick's arguments after the time (set with the reference)
        self._t, self._dt = 0.0, float(self.model.opt.timestep)
        self._model_address, self._data_address = self.model._address, self.data._address
        self._clock = clock_buffer()
        terrain = np.array(
            [(*b.center_xy, *b.size_xy, b.height) for b in scene.terrain.boxes], dtype=float
        ).reshape(-1, 5)
        self._fall = (scene.fall_sensor_addresses(), self.data.xpos, self._upper_body, terrain,
                      float(self.fall.min_upper_body_height))  # fmt: skip
        self._k, self._residual = 0, 0.0
        self.tick_log = TickLog(n_joints)
        self.tick_record = TickRecord(n_joints, self.model.nbody, self.tick_log.capacity)
        self._torso_site = self.data.site_xpos[self.torso_point_site]  # a view (evaluation only)
        self._load_compiled_code()

    # -- the snapshots a run reads (the parent's attributes of the same names) --------------------------
    @property
    def frame(self) -> CompiledFrame:
        return frame_snapshot(self._t, self._estimate)

    @frame.setter
    def frame(self, value: SensorFrame | None) -> None:  # ClosedLoop.__init__ and reset set it
        self._python_frame = value

    @property
    def state(self) -> CompiledState:
        return state_snapshot(self._t, self._estimate)

    @state.setter
    def state(self, value: EstimatedState | None) -> None:
        self._python_state = value

    @property
    def output(self) -> CompiledOutput:
        return output_snapshot(self._targets, self._out, self._residual, self._k)

    @output.setter
    def output(self, value: object) -> None:
        self._python_output = value

    # -- the loop -------------------------------------------------------------------------------------------
    def set_reference(self, reference: ReferenceSamples) -> None:
        """Track a new pre-sampled pattern from the next tick on (after a planning cycle)."""
        super().set_reference(reference)
        self._use_reference(ReferenceArrays.of(reference))

    def _use_reference(self, a: ReferenceArrays) -> None:
        """The compiled tick's arguments with the reference ``a``."""
        self._reference = (a.t0, a.dt, a.n, a.com, a.com_velocity, a.zmp, a.omega, a.torso_cos, a.torso_sin,
                           a.foot_position, a.foot_rotation, a.foot_cos, a.foot_sin, a.toe_angle)  # fmt: skip
        self._torso_rotation, self._torso_points = a.torso_rotation, a.torso_point
        self._control = (
            self._estimate_in, self._reference, self._torso_rotation, self._gains, self._state_tuple,
            self._out_tuple, self._ik, self._q_ik, self._q_next, self._targets,
        )  # fmt: skip

    def _load_compiled_code(self) -> None:
        """Compile every compiled function for this loop's argument types now, or load it from Numba's disk
        cache, so that no run pays for it inside its timed walk (about 20 s once after a clean install, well
        under a second from the cache). Runs nothing."""
        self._use_reference(ReferenceArrays.zeros())
        log, e = self.tick_log, self._estimate
        calls = [
            (control_tick, (0.0, *self._control)),
            (write_ctrl, (self._ctrl, self._actuator_index, self._targets)),
            (log_tick, (log.row_arrays, 0, self._estimate_tuple, self._com_true, self._out_tuple, 0.0)),
            (
                record_tick,
                (
                    self._record_args()[0],
                    0,
                    0.0,
                    0,
                    self._targets,
                    *self._record_args()[1:3],
                    e.foot_force,
                    e.foot_torque,
                    *self._record_args()[3:],
                ),
            ),
        ]
        if not self._noisy:
            walk = (0, 0.0, self._dt, self._model_address, self._data_address, self._clock, self._control,
                    self._ctrl, self._actuator_index, self._sensordata, self._estimator_args,
                    self._estimate_tuple, log.row_arrays, 0, self._com_true, log.tick_time, log.sections,
                    self._fall, self._record_args())  # fmt: skip
            sense = (self._sensordata, 0.0, self._estimator_args, self._estimate_tuple, log.row_arrays, 0,
                     self._com_true, self._out_tuple, 0.0)  # fmt: skip
            a = self._estimator
            odometry = (np.zeros((2, 3)), a.reset_soles, a.contact, a.loaded, a.previous, a.flags)
            calls += [
                (walk_ticks, walk),
                (sense_tick, sense),
                (estimate, (self._sensordata, 0.0, *self._estimator_args, *e)),
                (reset_estimator, odometry),
            ]
        for function, args in calls:
            function.compile(tuple(numba.typeof(arg) for arg in args))
        self._reference = None

    def reset(self, qpos: np.ndarray, feet: Mapping[str, FootPose], reference: ReferenceSamples) -> None:
        """:meth:`ClosedLoop.reset` (start pose, converged first IK), then the compiled state: the IK warm
        start, zero feedback, and the estimator reset at ``feet`` (the Python reset's first estimate).

        Raises:
            IKNotConverged: as :meth:`ClosedLoop.reset`.
        """
        super().reset(qpos, feet, reference)
        self.set_reference(reference)
        self._q_ik[:] = self.controller.q_ik
        self._targets[:] = self.controller.joint_targets_now()
        self._stabilizer_state.reset()
        self._t = float(self.data.time)
        self._k, self._residual = 0, 0.0
        self.tick_log.clear()
        self.tick_record.clear()
        if self._noisy:
            copy_estimate(self._python_frame, self._python_state, self._estimate)
        else:
            soles = np.array([feet[s].position for s in SIDES], dtype=float)
            run_reset(self._estimator, self._estimate, self._sensordata, self._t, soles)

    def step(self) -> None:
        """One tick: compiled control from the current estimate, MuJoCo's step (from Python), the estimate
        and the tick's log row (section times as :meth:`ClosedLoop.step`)."""
        if self._reference is None:
            raise LolaSimError("CompiledClosedLoop.step called before reset")
        clock = time.perf_counter
        t0 = clock()
        self._k, self._residual = control_tick(self._t, *self._control)
        write_ctrl(self._ctrl, self._actuator_index, self._targets)
        t1 = clock()
        mujoco.mj_step(self.model, self.data)
        t2 = clock()
        self._t = t = float(self.data.time)
        log = self.tick_log
        row = log.next_row()
        if self._noisy:
            frame = self.sensors.read(self.data)
            copy_estimate(frame, self.estimator.update(frame), self._estimate)
            log_tick(
                log.row_arrays, row, self._estimate_tuple, self._com_true, self._out_tuple, self._residual
            )
        else:
            sense_tick(self._sensordata, t, self._estimator_args, self._estimate_tuple, log.row_arrays, row,
                       self._com_true, self._out_tuple, self._residual)  # fmt: skip
        self.tick_record.reserve(row + 1, 1)
        record, site, points, xpos, xquat = self._record_args()
        e = self._estimate
        record_tick(
            record, row, t, self._k, self._targets, site, points, e.foot_force, e.foot_torque, xpos, xquat
        )
        t3 = clock()
        self.section_times = (t1 - t0, t2 - t1, t3 - t2)
        self.tick_time = (t1 - t0) + (t3 - t2)
        log.tick_time[row] = self.tick_time
        log.sections[row, :3] = self.section_times

    def advance(self, n: int, log: RunLog) -> tuple[int, str | None]:
        """:meth:`ClosedLoop.advance` with whole ticks compiled (MuJoCo's step included): Python runs only
        when the fall detector's quick check fires (then :meth:`fallen` decides) and after the ``n`` ticks.
        The rows go to :attr:`tick_log` (``log`` gets them at :meth:`finish_log`). Noisy sensors: tick by
        tick through :meth:`step` (the Python estimator adds the noise)."""
        if self._reference is None:
            raise LolaSimError("CompiledClosedLoop.advance called before reset")
        if self._noisy:
            return self._advance_by_step(n)
        done = 0
        tick_log = self.tick_log
        tick_log.reserve(n)
        self.tick_record.reserve(tick_log.rows + n, n)
        record = self._record_args()
        while done < n:
            ran, _, self._k, self._residual, suspect = walk_ticks(
                n - done, self._t, self._dt, self._model_address, self._data_address, self._clock,
                self._control, self._ctrl, self._actuator_index, self._sensordata, self._estimator_args,
                self._estimate_tuple, tick_log.row_arrays, tick_log.rows, self._com_true, tick_log.tick_time,
                tick_log.sections, self._fall, record,
            )  # fmt: skip
            tick_log.rows += ran
            done += ran
            self._t = float(self.data.time)
            if suspect:
                why = self.fallen()
                if why is not None:
                    return done, why
        return done, None

    def _advance_by_step(self, n: int) -> tuple[int, str | None]:
        clock = time.perf_counter
        for i in range(n):
            self.step()
            t0 = clock()
            why = self.fallen()
            self.tick_log.sections[self.tick_log.rows - 1, 3] = clock() - t0
            if why is not None:
                return i + 1, why
        return n, None

    def _record_args(self) -> tuple:
        """:func:`record_tick`'s arrays: its record tuple, the torso site, the reference's torso points,
        MuJoCo's body positions and orientations (rebuilt per walk: the record's arrays grow)."""
        return (
            self.tick_record.arrays(),
            self._torso_site,
            self._torso_points,
            self.data.xpos,
            self.data.xquat,
        )

    def record(self, recorder: Recorder) -> None:
        """Every tick walked since the last call into ``recorder`` (its scalar rate and the pose rate pick
        what it keeps)."""
        self.tick_record.flush(recorder, self.tick_log)

    def append_log(self, log: RunLog) -> None:
        """Nothing: :meth:`step` wrote the tick's row into :attr:`tick_log` already."""

    def finish_log(self, log: RunLog) -> None:
        """Hand the tick log's rows and section times to ``log``."""
        self.tick_log.hand_over(log)

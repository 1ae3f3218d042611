"""The compiled tick's arrays for one MuJoCo model and data, and the calls of its functions on them.

Every compiled function takes plain arrays and plain tuples of arrays (a NamedTuple argument costs about four
times as much to pass); :class:`TickArguments` builds those once and rebuilds the reference's part after each
planning cycle. The NamedTuples (``EstimateArrays``, ``StabilizerState``, ...) stay the named view of the
same arrays for Python code.

The functions come from one of two builds of the same kernels (:meth:`TickArguments.load_compiled_code`):
the ahead-of-time built extension (lola_sim.control.compiled.aot; no Numba in the process) or Numba's JIT
(:class:`JitTick`, lola_sim.control.compiled.kernels).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from lola_sim.control.compiled import aot
from lola_sim.control.compiled.c_calls import clock_buffer, mujoco_error_message
from lola_sim.control.compiled.estimator import EstimateArrays, EstimatorArrays, estimator_arrays
from lola_sim.control.compiled.ik_step import ik_arrays
from lola_sim.control.compiled.layout import STABILIZER_ESTIMATE, STABILIZER_REFERENCE, ControlArgs
from lola_sim.control.compiled.reference_arrays import ReferenceArrays
from lola_sim.control.compiled.sensor_noise import draw, draws_per_tick
from lola_sim.control.compiled.stabilizer import StabilizerOutput, StabilizerState, stabilizer_gains
from lola_sim.control.compiled.tick import IK_FAILED, MUJOCO_ERROR, SECTIONS
from lola_sim.control.compiled.tick_record import TickRecord
from lola_sim.control.controller import ControllerConfig
from lola_sim.control.estimator import EstimatorConfig
from lola_sim.control.python_tick import SIMULATION_WARNINGS
from lola_sim.control.sensors import SensorReader
from lola_sim.control.tick import INITIAL_ROWS, TickLog
from lola_sim.world.model import JointTable
from lola_sim.world.scene import Scene, robot_root_body
from planners.errors import ConfigError, NumericalError, SimulationError, UsageError
from planners.robot import RobotDescription

if TYPE_CHECKING:
    import pinocchio as pin


class JitTick(aot.TickFunctions):
    """The functions of :data:`~lola_sim.control.compiled.aot.EXPORTS` compiled by Numba's JIT in this
    process (kernels: Numba is imported, and each compiles or loads from its disk cache on first use)."""

    build = "jit"

    def __init__(self) -> None:
        import importlib

        for name, (module, attr) in aot.EXPORTS.items():
            setattr(self, name, getattr(importlib.import_module(f"lola_sim.control.compiled.{module}"), attr))

    def check(self, name: str, args: tuple) -> None:
        """Nothing to check: Numba compiles for whatever types come."""

    def error_message(self) -> str:
        return mujoco_error_message()


_FALLBACK: list[str] = []  # why the ahead-of-time build is not used in this process (said once)


def tick_functions(calls: dict[str, tuple]) -> aot.AotTick | JitTick:
    """The build :data:`~lola_sim.control.compiled.aot.BUILD_VARIABLE` asks for, for these arguments (export
    name -> arguments): ``auto`` the ahead-of-time extension, else (it cannot be built or loaded; one line on
    stderr says why, once per process) Numba's JIT.

    Raises:
        ConfigError: ``aot`` was asked for and cannot be had (the reason: no C compiler, the build failed,
            the extension does not load), naming the variable; or the variable has another value.
    """
    build = aot.requested_build()
    if build == "jit" or (build == "auto" and _FALLBACK):
        return JitTick()
    try:
        return aot.load(calls)
    except (RuntimeError, ImportError, OSError) as exc:
        if build == "aot":
            raise ConfigError(
                f"${aot.BUILD_VARIABLE}",
                "value",
                f"'aot', but the ahead-of-time tick cannot be had here: {exc}",
                "auto (Numba's JIT where the ahead-of-time tick cannot be built) or jit",
            ) from None
        _FALLBACK.append(str(exc))
        print(f"lola-sim: no ahead-of-time tick ({exc}); using Numba's JIT", file=sys.stderr)
        return JitTick()


class TickArguments:
    """The arrays of one compiled loop (estimate, stabilizer state and output, IK, joint targets, logs) and
    the views of MuJoCo's data the tick reads and writes (sensordata, ctrl, the ground truth it logs)."""

    def __init__(
        self,
        scene: Scene,
        data: mujoco.MjData,
        robot: RobotDescription,
        joints: JointTable,
        controller: ControllerConfig,
        estimator: EstimatorConfig | None,
        pin_model: pin.Model,
        sensors: SensorReader,
        min_upper_body_height: float,
    ):
        """Allocate everything. The sensor noise is ``sensors``' (its generator draws the noise of the
        compiled estimator in the order the reader would, so both give the same run)."""
        model = scene.model
        nq, n_joints = pin_model.nq, len(robot.joint_names)
        self.estimator: EstimatorArrays = estimator_arrays(
            model, joints, robot, estimator, pin_model, sensors.noise
        )
        self._estimator_args = tuple(self.estimator.call_args())
        self._rng = sensors.rng
        self._draws = 0 if self._rng is None else draws_per_tick(sensors.noise, n_joints)
        self.estimate = e = EstimateArrays.allocate(n_joints, nq)
        self._estimate = tuple(e)
        self._estimate_in = tuple(getattr(e, name) for name in STABILIZER_ESTIMATE)
        self.stabilizer_state = StabilizerState.zeros()
        self.out = StabilizerOutput.zeros()
        self._gains = stabilizer_gains(controller, robot)
        self._ik = tuple(ik_arrays(robot, controller.ik))
        self.q_ik, self._q_next, self.targets = np.zeros(nq), np.zeros(nq), np.zeros(n_joints)
        self._ctrl = data.ctrl  # views of MjData's buffers (they never move)
        self.sensordata = data.sensordata
        upper_body = robot_root_body(model)
        self._com_true = data.subtree_com[upper_body]  # ground truth, logged for the evaluation only
        self._torso_site = data.site_xpos[model.site("torso_point").id]
        self._xpos, self._xquat = data.xpos, data.xquat
        self._actuators = np.asarray(joints.mj_actuator, dtype=np.int64)
        self._addresses = (model._address, data._address)
        self._dt, self._clock = float(model.opt.timestep), clock_buffer()
        boxes = [(*b.center_xy, *b.size_xy, b.height) for b in scene.terrain.boxes]
        terrain = np.array(boxes, dtype=float).reshape(-1, 5)
        self._fall = (
            scene.fall_sensor_addresses(),
            data.xpos,
            upper_body,
            terrain,
            float(min_upper_body_height),
            scene.clock_sensor_address(),
            self._dt,
            data.warning.number,  # a view of MjData's warning counters
            np.array(SIMULATION_WARNINGS, dtype=np.int64),
        )
        self.log = TickLog(n_joints, SECTIONS, capacity=INITIAL_ROWS)  # allocated now, not inside a walk
        self.record = TickRecord(n_joints, model.nbody, self.log.capacity)
        self._control: tuple = ()
        self._torso_points = np.zeros((1, 3))
        self.has_reference = False
        self.functions: aot.AotTick | JitTick | None = None
        """The compiled functions (:meth:`load_compiled_code`): ``functions.build`` is ``aot`` or ``jit``."""
        self._checked = False  # the one-tick calls' argument types checked since the last reference

    def use_reference(self, a: ReferenceArrays) -> None:
        """Track the reference ``a`` from the next tick on."""
        reference = tuple(getattr(a, name) for name in STABILIZER_REFERENCE)
        self._torso_points = a.torso_point
        self._control = tuple(
            ControlArgs(
                estimate_in=self._estimate_in,
                reference=reference,
                torso_rotation=a.torso_rotation,
                gains=self._gains,
                state=tuple(self.stabilizer_state),
                out=tuple(self.out),
                ik=self._ik,
                q_ik=self.q_ik,
                q_next=self._q_next,
                targets=self.targets,
            )
        )
        self.has_reference = True
        self._checked = False

    def _functions(self) -> aot.AotTick | JitTick:
        if self.functions is None:
            raise UsageError("TickArguments used before load_compiled_code")
        return self.functions

    def _check_single_ticks(self) -> None:
        """The argument types of the one-tick calls, once per reference (the ahead-of-time build's exports
        take fixed types)."""
        if not self._checked:
            f = self._functions()
            for name, args in self._single_tick_calls().items():
                f.check(name, args)
            self._checked = True

    def reset_estimator(self, t: float, foot_position: np.ndarray, noise: np.ndarray) -> None:
        """``StateEstimator.reset``: the estimator's reset at the world sole positions ``foot_position``
        (2, 3) [m], then the first estimate of ``sensordata`` at ``t`` [s] with the noise row ``noise``
        (lola_sim.control.compiled.estimator ``run_reset``, with this build's functions)."""
        f, a = self._functions(), self.estimator
        soles = np.array(foot_position, dtype=float)
        reset = (soles, a.reset_soles, a.contact, a.loaded, a.previous, a.flags)
        f.check("reset", reset)
        f.reset(*reset)
        estimate = (self.sensordata, float(t), noise, *self._estimator_args, *self.estimate)
        f.check("estimate", estimate)
        f.estimate(*estimate)

    # -- one tick from Python (around mujoco.mj_step) ----------------------------------------------------
    def control(self, t: float) -> tuple[int, float]:
        """Stabilizer and IK step at ``t`` [s], the targets into ``ctrl``: (reference index, IK residual)."""
        self._check_single_ticks()
        f = self._functions()
        k, residual = f.control_tick(t, *self._control)
        f.write_ctrl(self._ctrl, self._actuators, self.targets)
        return k, residual

    def noise(self, ticks: int) -> np.ndarray:
        """The sensor noise of the next ``ticks`` ticks (ticks, m), drawn now (m = 0: ideal sensors)."""
        return np.empty((ticks, 0)) if self._rng is None else draw(self._rng, ticks, self._draws)

    def sense(self, t: float, row: int, residual: float, noise: np.ndarray) -> None:
        """The compiled estimate of ``sensordata`` at ``t`` [s] with noise row ``noise``; log row ``row``."""
        self._check_single_ticks()
        self._functions().sense_tick(*self._sense_arguments(t, row, residual, noise))

    def _sense_arguments(self, t: float, row: int, residual: float, noise: np.ndarray) -> tuple:
        return (self.sensordata, t, noise, self._estimator_args, self._estimate, self.log.row_arrays, row,
                self._com_true, tuple(self.out), residual)  # fmt: skip

    def record_row(self, row: int, t: float, k: int) -> None:
        """The recorded quantities of tick row ``row`` at ``t`` [s], reference index ``k``."""
        self.record.reserve(row + 1, 1)
        self._check_single_ticks()
        self._functions().record_tick(*self._record_arguments(row, t, k))

    def _record_arguments(self, row: int, t: float, k: int) -> tuple:
        e = self.estimate
        return (self.record.arrays(), row, t, k, self.targets, self._torso_site, self._torso_points,
                e.foot_force, e.foot_torque, self._xpos, self._xquat)  # fmt: skip

    # -- whole ticks --------------------------------------------------------------------------------------
    def walk(self, n: int, t: float, noise: np.ndarray) -> tuple[int, int, float, bool]:
        """Up to ``n`` whole ticks from time ``t`` [s] (:func:`~lola_sim.control.compiled.tick.walk_ticks`)
        with the sensor noise ``noise`` (:meth:`noise`, a row per tick), rows appended to :attr:`log` and
        :attr:`record`: (ticks, reference index, IK residual, fall suspected).

        Raises:
            NumericalError: the IK's task error became non-finite (the ticks before are kept).
            SimulationError: MuJoCo's step raised a fatal error (``mju_error``; its time is the failed
                tick's start, the ticks before are kept).
        """
        log, f = self.log, self._functions()
        log.reserve(n)
        self.record.reserve(log.rows + n, n)
        args = (n, t, *self._walk_arguments(log.rows), noise)
        f.check("walk_ticks", args)
        ran, t_end, k, residual, suspect, failed = f.walk_ticks(*args)
        log.rows += ran
        if failed == IK_FAILED:
            raise NumericalError(f"IK targets at t={t_end:.3f} s give a non-finite task error")
        if failed == MUJOCO_ERROR:
            raise SimulationError(t_end, f"MuJoCo error: {f.error_message()}")
        return ran, k, residual, suspect

    def _walk_arguments(self, row: int) -> tuple:
        log = self.log
        record = (self.record.arrays(), self._torso_site, self._torso_points, self._xpos, self._xquat)
        return (
            self._dt,
            *self._addresses,
            self._clock,
            self._control,
            self._ctrl,
            self._actuators,
            self.sensordata,
            self._estimator_args,
            self._estimate,
            log.row_arrays,
            row,
            self._com_true,
            log.tick_time,
            log.sections,
            self._fall,
            record,
        )

    def _single_tick_calls(self) -> dict[str, tuple]:
        """The one-tick calls of :meth:`control`, :meth:`sense` and :meth:`record_row` on these arrays."""
        row = np.zeros((1, self._draws))[0]  # the noise's array type (1-D per tick)
        return {
            "control_tick": (0.0, *self._control),
            "write_ctrl": (self._ctrl, self._actuators, self.targets),
            "record_tick": self._record_arguments(0, 0.0, 0),
            "sense_tick": self._sense_arguments(0.0, 0, 0.0, row),
        }

    def compiled_calls(self) -> dict[str, tuple]:
        """Every compiled call of a run on these arrays, export name -> arguments (their types are what
        matters: :meth:`load_compiled_code`). Needs a reference (:meth:`use_reference`)."""
        e, a = self.estimate, self.estimator
        block = np.zeros((1, self._draws))  # the noise's array types, not drawn (2-D per walk, 1-D per tick)
        return {
            "walk_ticks": (0, 0.0, *self._walk_arguments(0), block),
            "estimate": (self.sensordata, 0.0, block[0], *self._estimator_args, *e),
            "reset": (np.zeros((2, 3)), a.reset_soles, a.contact, a.loaded, a.previous, a.flags),
            **self._single_tick_calls(),
        }

    def load_compiled_code(self, single_ticks: bool = False) -> None:
        """Get the compiled functions for these argument types now (:func:`tick_functions`), so that no
        run pays for it inside its timed walk. Runs nothing.

        The ahead-of-time extension holds every function (built once per source digest and argument types,
        about 20 s of CPU in a child process; loaded in about 10 ms). Numba's JIT compiles, or loads from its
        disk cache, the functions a walk calls (:meth:`walk`, the estimator's reset; about 20 s once after a
        clean install, well under a second from the cache); the one-tick functions of :meth:`control`,
        :meth:`sense` and :meth:`record_row` (``step()``, tests) load on their first call unless
        ``single_ticks``: a walk never calls them, and each costs 20-50 ms of CPU and a few MiB to load."""
        self.use_reference(ReferenceArrays.zeros())
        calls = self.compiled_calls()
        self.functions = f = tick_functions(calls)
        if isinstance(f, JitTick):
            import numba

            wanted = set(calls) if single_ticks else {"walk_ticks", "estimate", "reset"}
            for name in wanted:
                getattr(f, name).compile(tuple(numba.typeof(arg) for arg in calls[name]))
        self.has_reference = False

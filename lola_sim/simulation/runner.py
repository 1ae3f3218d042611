"""One closed-loop run: a scenario planned cycle by cycle and walked in MuJoCo with the 1 kHz controller."""

from __future__ import annotations

import dataclasses
import gc
import math
import os
import time
import traceback
from collections.abc import Callable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

import lola_sim.simulation.interrupts as interrupts
from lola_sim.control.compiled.loop import CompiledClosedLoop
from lola_sim.control.controller import ControllerConfig
from lola_sim.control.estimator import EstimatorConfig
from lola_sim.control.python_tick import ClosedLoop, FallDetection, stand_at
from lola_sim.control.reference import ReferenceSamples, sample_pattern
from lola_sim.control.sensors import SensorNoise
from lola_sim.control.tick import Tick
from lola_sim.defaults import (
    DEFAULT_METHOD,
    MAX_SIM_TIME_RANGE,
    MAX_STEPS_RANGE,
    N_STEPS_RANGE,
    SCALAR_RATE,
    TICKS,
)
from lola_sim.output_paths import check_output_file
from lola_sim.result import Outcome, RunResult
from lola_sim.simulation.run_metrics import RunLog, timing_stats
from lola_sim.world.scenario import Scenario
from lola_sim.world.scene import build_scene
from planners.errors import ConfigError, LolaSimError, SimulationError, WriteError
from planners.generator import PatternGenerator, PlannerConfig
from planners.pattern import Pattern
from planners.robot import RobotDescription
from planners.robots import DEFAULT_ROBOT, ROBOTS, describe
from planners.torso.base import make_strategy
from planners.validate import check_fields

#: Torso-height search statuses that mean "stopped by the wall-clock cap" (real-time mode): ``on``, ``off``.
WALL_CLOCK_STATUSES = ("maxtime_reached", "max_time")

if TYPE_CHECKING:  # Rerun is imported only by runs that record (_Run._open_recorder)
    from lola_sim.recording.recorder import Recorder


@dataclass(frozen=True)
class RunConfig:
    """One run: scenario x torso-height method x settings."""

    scenario: Scenario
    torso_height: str = DEFAULT_METHOD
    """A name from ``planners.torso.available_strategies()``; default: the paper's method, ``on``."""
    torso_options: Mapping[str, object] = field(default_factory=dict)
    """Options of the torso-height strategy (its config fields; text such as ``"1e4"`` is parsed per field,
    and the run keeps the parsed values)."""
    n_steps: int = 2
    """Planning horizon [steps]."""
    record_path: Path | None = None
    """Where to write the Rerun recording (.rrd); ``None``: no recording."""
    max_steps: int | None = None
    """Walk only the first N commanded steps (short CI versions); ``None``: all."""
    max_sim_time: float | None = None
    """Stop the run at this simulation time [s]; ``None``: when the pattern ends (``t_final``)."""
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    """Gains of the stabilizer."""
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    """Contact detection and filters of the state estimator."""
    sensor_noise: SensorNoise = field(default_factory=SensorNoise)
    """Noise on the simulated sensors (default: ideal sensors)."""
    fall: FallDetection | None = None
    """When the robot counts as fallen; ``None``: at the robot's own threshold
    (``RobotDescription.min_base_height``, 0.6 m for Lola and Talos)."""
    real_time: bool = False
    """Real-time mode: the torso-height search also stops at its wall-clock cap (``on``: the paper's
    T_opt = 400 ms, ``OnConfig.max_time``; ``off``: ``OffConfig.max_time``), as onboard; the result says
    so (``wall_clock_bounded``, ``capped_cycles``) and may then depend on the machine's load. ``False``
    (default): counted budgets only, the result is the same on every repeat."""
    tick: str = "compiled"
    """The 1 kHz tick's implementation, one of :data:`TICKS`: ``compiled`` (lola_sim.control.compiled, Numba)
    or ``python`` (lola_sim.control.python_tick, the reference implementation); the same control law, results
    equal to floating-point rounding."""
    robot: str = DEFAULT_ROBOT
    """The robot, one of :data:`planners.robots.ROBOTS` (``lola``, ``talos``)."""
    on_tick: Callable[[mujoco.MjModel, mujoco.MjData], bool] | None = field(default=None, compare=False)
    """Called after every 1 ms tick with the simulation's model and data (the viewer syncs its window
    here); returning ``False`` stops the run with the outcome ``interrupted``. Not part of the result."""

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, Scenario):
            raise ConfigError(
                "RunConfig",
                "scenario",
                f"got {self.scenario!r}",
                "a Scenario, e.g. load_scenario('flat_walk')",
            )
        if not isinstance(self.torso_options, Mapping) or not all(
            isinstance(k, str) for k in self.torso_options
        ):
            raise ConfigError(
                "RunConfig", "torso_options", f"got {self.torso_options!r}", "a dict of option names"
            )
        if isinstance(self.record_path, str | os.PathLike) and not isinstance(self.record_path, Path):
            if not str(self.record_path):
                raise ConfigError("RunConfig", "record_path", "an empty path", "None or a file path (.rrd)")
            object.__setattr__(self, "record_path", Path(self.record_path))
        if self.on_tick is not None and not callable(self.on_tick):
            raise ConfigError("RunConfig", "on_tick", f"got {self.on_tick!r}", "None or a callable")
        # Types and ranges of the rest; the horizon bounds a planning cycle's time.
        ranges = {"n_steps": N_STEPS_RANGE, "max_steps": MAX_STEPS_RANGE, "max_sim_time": MAX_SIM_TIME_RANGE}
        check_fields(self, ranges)
        if self.tick not in TICKS:
            raise ConfigError("RunConfig", "tick", f"got {self.tick!r}", " or ".join(TICKS))
        if self.robot not in ROBOTS:
            raise ConfigError("RunConfig", "robot", f"got {self.robot!r}", " or ".join(ROBOTS))
        # UnknownMethod for a bad name, ConfigError for an option the strategy does not know or a bad value.
        options = dict(self.torso_options)
        config = getattr(make_strategy(self.torso_height, **options), "config", None)
        if config is not None:  # the values as the method's config holds them ("1e4" -> 10000.0)
            object.__setattr__(self, "torso_options", {k: getattr(config, k) for k in options})

    def resolved(self) -> dict[str, object]:
        """The configuration as plain data, for the result file."""
        out: dict[str, object] = {
            "scenario": self.scenario.name,
            "scenario_path": str(self.scenario.path),
            "torso_height": self.torso_height,
            "torso_options": dict(self.torso_options),
            "n_steps": self.n_steps,
            "record_path": None if self.record_path is None else str(self.record_path),
            "max_steps": self.max_steps,
            "max_sim_time": self.max_sim_time,
            "tick": self.tick,
            "real_time": self.real_time,
            "robot": self.robot,
        }
        for name in ("controller", "estimator", "sensor_noise"):
            out[name] = dataclasses.asdict(getattr(self, name))
        fall = self.fall or FallDetection(min_upper_body_height=describe(self.robot).min_base_height)
        out["fall"] = dataclasses.asdict(fall)
        return out


def run(config: RunConfig) -> RunResult:
    """Plan and walk ``config.scenario`` in closed loop; the outcome is data, not an exception.

    A fall, a planning failure (any ``LolaSimError`` from the planner) and Ctrl-C or SIGTERM (with
    :func:`lola_sim.simulation.interrupts.install`) end the run with the outcomes "fell", "plan_failed" and
    "interrupted"; an unstable simulation or a MuJoCo error
    (:class:`~lola_sim.control.python_tick.SimulationError`), and any other exception during the walk (a bug,
    a non-finite IK error), end it with the outcome "error", its time and message, and the traceback in
    ``result.extra["traceback"]``. The recording is written in every case; signals while it is closed are
    counted, not raised (:func:`lola_sim.simulation.interrupts.shielded`), and make the outcome "interrupted".

    Raises:
        OutputPathError: ``config.record_path`` cannot be written (checked before anything starts).
        WriteError: the recording could not be written (full disk); ``exc.result`` holds the run's result.
        KeyboardInterrupt: a signal before the walk started (nothing was written).
        LolaSimError: the scene or the model cannot be built (bad configuration raises in RunConfig).
    """
    check_output_file("record_path", config.record_path)
    state = _Run(config)
    try:
        return state.execute()
    except BaseException:
        if state.recorder is not None:
            state.recorder.abandon()  # no-op once closed
        raise


#: Ticks of reference sampled past a pattern's ``t_replan`` (:meth:`_Run._sample`): the pattern is replaced
#: at the tick nearest ``t_replan``, so one would do; the margin covers a tick's time rounding.
REFERENCE_MARGIN = 5


class _Run:
    """The state of one run: the closed loop, the planner, the recorder and what the result needs."""

    def __init__(self, config: RunConfig):
        self.config = config
        self.robot: RobotDescription = describe(config.robot)
        scenario = config.scenario
        self.scene = build_scene(scenario.terrain, robot=config.robot)
        loop_class = CompiledClosedLoop if config.tick == "compiled" else ClosedLoop
        self.loop: Tick = loop_class(
            self.scene, self.robot, config.controller, config.estimator, config.sensor_noise, config.fall
        )
        ground = float(scenario.terrain.height_at(scenario.start[0], scenario.start[1]))
        self.qpos, self.feet = stand_at(self.scene.model, self.robot, scenario.start, ground)
        self.log = RunLog(self.robot, config.controller.dt, self.loop.SECTIONS)
        self.planning: list[float] = []
        self.planning_cpu: list[float] = []
        self.torso_time: list[float] = []
        self.torso_cycles: list[dict[str, object]] = []
        self.generator: PatternGenerator | None = None
        self.recorder: Recorder | None = None

    def _open_recorder(self) -> None:
        if self.config.record_path is not None:
            from lola_sim.recording.recorder import Recorder

            self.recorder = Recorder(
                self.config.record_path,
                self.scene.model,
                self.robot,
                self.scene.terrain,
                scalar_rate=SCALAR_RATE,
            )

    def execute(self) -> RunResult:
        outcome, message, fall_time, trace = Outcome.INTERRUPTED, "", None, ""
        self._open_recorder()  # a signal before this line leaves nothing behind (run() abandons the file)
        signals = len(interrupts.received())
        # The objects alive now (models, scene, planner, imported modules: ~150k) stay alive for the whole
        # walk; a full garbage collection mid-walk would rescan all of them (~60 ms, 5 us per tick of
        # flat_walk). gc.freeze() keeps them out of the collections until gc.unfreeze() in the finally.
        # Only when nothing is frozen yet: gc.unfreeze() would also thaw what a caller froze.
        freeze = gc.get_freeze_count() == 0
        if freeze:
            gc.freeze()
        wall0 = time.perf_counter()
        try:
            outcome, message, fall_time = self._plan_and_walk()
        except KeyboardInterrupt as exc:
            why = f" by {exc.args[0]}" if exc.args else ""
            message = f"interrupted{why} at t={self.loop.time:.3f} s"
        except SimulationError as exc:  # unstable or a MuJoCo error: the time and MuJoCo's message
            outcome, message = Outcome.ERROR, f"simulation error at t={exc.t:.3f} s: {exc}"
            trace = traceback.format_exc()
        except Exception as exc:  # a bug or a numerical failure mid-run: keep the result and the recording
            outcome, message = Outcome.ERROR, f"{type(exc).__name__} at t={self.loop.time:.3f} s: {exc}"
            trace = traceback.format_exc()
        finally:
            with interrupts.shielded():  # a second signal waits: the result and the recording get written
                wall = time.perf_counter() - wall0
                if freeze:
                    gc.unfreeze()
                result = self._result(outcome, message, fall_time, wall)
                if outcome == Outcome.ERROR:
                    result.extra["traceback"] = trace
                failure = self._close_recording(result)
                if interrupts.interrupted_since(signals) and result.outcome != Outcome.INTERRUPTED:
                    late = ", ".join(interrupts.received()[signals:])
                    result.outcome = Outcome.INTERRUPTED
                    result.message = f"interrupted by {late} while the run was closing ({result.message})"
        if failure is not None:
            raise failure
        return result

    def _close_recording(self, result: RunResult) -> WriteError | None:
        """Write what the last walk kept into the recording and close it; the write error, if any."""
        if self.recorder is None:
            return None
        t0 = time.perf_counter()
        try:
            self.recorder.close(result)
        except WriteError as exc:
            exc.result = result
            return exc
        result.extra["recording_close_time"] = time.perf_counter() - t0
        return None

    def _sample(self, pattern: Pattern, t: float, dt: float) -> ReferenceSamples:
        """The pattern sampled for the tick from ``t`` [s], with each sole's part on its tread (a nosing it
        overhangs cuts the controller's CoP region as it cuts the planner's support polygon).

        Up to :data:`REFERENCE_MARGIN` ticks past the next planning cycle (``t_replan``), where the next
        pattern takes over (the last pattern: to its end): a tick reads the sample at its own time, so the
        window's later steps would be sampled (and copied into the compiled tick) for nothing, about half of
        the samples.
        """
        t_to = None
        if math.isfinite(pattern.t_replan):
            t_to = min(pattern.t_end, pattern.t_replan + REFERENCE_MARGIN * dt)
        terrain = self.config.scenario.terrain
        return sample_pattern(pattern, t, dt=dt, t_to=t_to, terrain=terrain, robot=self.robot)

    def _next(self, previous: Pattern | None) -> tuple[Pattern, float, float]:
        """The planning cycle after ``previous`` (the first one: ``None``), its wall-clock time and the CPU
        time of the thread that planned it [s]. Reads only ``previous`` and the generator, so it may run in
        the planning thread (:meth:`_plan_and_walk`)."""
        t0, c0 = time.perf_counter(), time.thread_time()
        generator = self.generator
        assert generator is not None  # built before the first cycle (_plan_and_walk)
        pattern = generator.first_pattern() if previous is None else generator.next_pattern(previous)
        return pattern, time.perf_counter() - t0, time.thread_time() - c0

    def _take(self, pattern: Pattern, seconds: float, cpu_seconds: float) -> Pattern:
        """Keep a planning cycle's timings and report, and log its plan, in the order of the cycles."""
        self.planning.append(seconds)
        self.planning_cpu.append(cpu_seconds)
        self.torso_time.append(float(pattern.torso_height.solve_time))
        report = {k: _plain(v) for k, v in pattern.torso_height.report.row().items()}
        self.torso_cycles.append({"t": float(pattern.t_start), **report})
        if self.recorder is not None:
            self.recorder.log_plan(pattern)
        return pattern

    def _plan_and_walk(self) -> tuple[Outcome, str, float | None]:
        cfg, scenario, loop = self.config, self.config.scenario, self.loop
        commands = scenario.steps if cfg.max_steps is None else scenario.steps[: cfg.max_steps]
        planner = PlannerConfig(
            n_steps=cfg.n_steps,
            torso_height=cfg.torso_height,
            torso_options=dict(cfg.torso_options),
            step_width=scenario.step_width,
            real_time=cfg.real_time,
        )
        try:
            t0 = time.perf_counter()
            self.generator = PatternGenerator(
                self.robot, scenario.terrain, commands, self.feet, scenario.first_swing, planner,
                settle_time=scenario.settle_time,
            )  # fmt: skip
            setup = time.perf_counter() - t0
            pattern = self._take(*self._next(None))
            self.planning[0] += setup
            loop.reset(self.qpos, self.feet, self._sample(pattern, 0.0, cfg.controller.dt))
        except LolaSimError as exc:
            return Outcome.PLAN_FAILED, f"first planning cycle: {exc}", None
        t_end = (
            self.generator.t_final
            if cfg.max_sim_time is None
            else min(self.generator.t_final, cfg.max_sim_time)
        )
        dt = cfg.controller.dt
        n_ticks, done = math.floor(t_end / dt + 1e-9), 0
        # The next planning cycle depends on the current pattern alone (never on the measured state), so it
        # is planned while the ticks walk, in a thread, where the tick releases the GIL (the compiled one);
        # it is taken at the same simulated time as when planned in line, so the run is the same
        # (docs/DESIGN_NOTES.md "Planning alongside the walk").
        with ThreadPoolExecutor(1, thread_name_prefix="lola-sim-planning") as planning:
            upcoming = self._ahead(planning, pattern)
            while done < n_ticks:
                t = loop.time
                if t >= pattern.t_replan - 0.5 * dt:
                    try:
                        pattern = self._take(*(upcoming.result() if upcoming else self._next(pattern)))
                    except LolaSimError as exc:
                        return Outcome.PLAN_FAILED, f"planning cycle at t={t:.3f} s: {exc}", None
                    loop.set_reference(self._sample(pattern, t, dt))
                    upcoming = self._ahead(planning, pattern)
                ran, why = loop.advance(self._chunk(t, pattern.t_replan, n_ticks - done), self.recorder)
                done += ran
                if why is not None:
                    return Outcome.FELL, why, loop.time
                if cfg.on_tick is not None and not cfg.on_tick(loop.model, loop.data):
                    return Outcome.INTERRUPTED, f"stopped at t={loop.time:.3f} s (on_tick)", None
        return Outcome.COMPLETED, f"walked to t={loop.time:.3f} s without falling", None

    def _ahead(self, planning: ThreadPoolExecutor, pattern: Pattern) -> Future | None:
        """The next planning cycle started in the planning thread, where it pays (the tick releases the GIL
        and the run is not in real-time mode, whose wall-clock caps would then see two busy threads); else
        ``None``: it is planned in line when due. Also ``None`` after the last cycle."""
        if not math.isfinite(pattern.t_replan) or not self.loop.RELEASES_GIL or self.config.real_time:
            return None
        return planning.submit(self._next, pattern)

    def _chunk(self, t: float, t_replan: float, ticks_left: int) -> int:
        """How many ticks the loop may walk from time ``t`` [s] before Python is needed again: the next
        planning cycle (at the tick nearest ``t_replan``), the end; one tick when ``on_tick`` wants to see
        every tick."""
        if self.config.on_tick is not None:
            return 1
        dt = self.config.controller.dt
        n = ticks_left if math.isinf(t_replan) else min(ticks_left, round((t_replan - t) / dt))
        return max(1, n)

    def _result(self, outcome: Outcome, message: str, fall_time: float | None, wall: float) -> RunResult:
        self.log.take(self.loop.log)
        fields = self.log.result_fields()
        sim_time = self.loop.time
        final = self.loop.feet_midpoint()
        planned = (
            None if self.generator is None else np.asarray(self.generator.final_feet_midpoint(), float)[:2]
        )
        fall = {}  # what went wrong first, for a run that fell (RunLog.fall_signs)
        if outcome == Outcome.FELL and fall_time is not None and self.generator is not None:
            fall["fall"] = self.log.fall_signs(self.generator.steps, fall_time)
        return RunResult(
            scenario=self.config.scenario.name,
            method=self.config.torso_height,
            outcome=outcome,
            message=message,
            fall_time=fall_time,
            sim_time=sim_time,
            wall_time=wall,
            real_time_factor=sim_time / wall if wall > 0.0 else 0.0,
            planning_time=timing_stats(self.planning, with_cycles=True),
            torso_optimization_time=timing_stats(self.torso_time, with_cycles=True),
            controller_tick_time=fields["controller_tick_time"],
            joint_limit_margin=fields["joint_limit_margin"],
            time_at_limit=fields["time_at_limit"],
            joint_velocity_cost=fields["joint_velocity_cost"],
            com_tracking_error=fields["com_tracking_error"],
            zmp_tracking_error=fields["zmp_tracking_error"],
            final_position=[float(v) for v in final],
            planned_final_position=[] if planned is None else [float(v) for v in planned],
            final_position_error=float("nan") if planned is None else float(np.linalg.norm(final - planned)),
            config=self.config.resolved(),
            wall_clock_bounded=self.config.real_time,
            capped_cycles=sum(c.get("status") in WALL_CLOCK_STATUSES for c in self.torso_cycles),
            extra={
                "torso_height_cycles": self.torso_cycles,
                "ik_residual_max": float(np.max(self.log.ik_residual, initial=0.0)),
                "tick_sections": self.log.section_stats(),
                "planning_cpu_time": timing_stats(self.planning_cpu),
                "ticks": len(self.log),
                "tick_build": self.loop.tick_build,
                **fall,
            },
        )


def _plain(value: object) -> object:
    return value.item() if isinstance(value, np.generic) else value

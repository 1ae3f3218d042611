"""The 1 kHz tick in Python, the reference implementation of :class:`~lola_sim.control.tick.Tick` (sense,
estimate, control, step), with the start pose and the fall detector both ticks use."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import mujoco
import numpy as np
import pinocchio as pin

from lola_sim.control.controller import ControllerConfig, ControllerOutput, WalkingController
from lola_sim.control.estimator import EstimatedState, EstimatorConfig, StateEstimator
from lola_sim.control.reference import ReferenceSamples
from lola_sim.control.sensors import SensorFrame, SensorNoise, SensorReader
from lola_sim.control.tick import TickLog
from lola_sim.world.model import as_block, build_joint_table
from lola_sim.world.scene import Scene
from planners.errors import ConfigError, SimulationError
from planners.frames import mujoco_qpos_to_pinocchio, pinocchio_q_to_mujoco, rot_z
from planners.pattern import FootPose
from planners.robot import SIDES, RobotDescription
from planners.validate import check_fields

if TYPE_CHECKING:
    from lola_sim.control.tick import RecordingSink

STAND_KEYFRAME = "stand"
TORSO_POINT = "torso_point"


#: MuJoCo's warnings of an unstable simulation (it resets the data after each).
_UNSTABLE = tuple(
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_BADQPOS,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQACC,
    )
)

#: MuJoCo's warnings of a step it could not take as modelled: contacts or constraints left out (the arena,
#: ``<size memory>``, too small for them), controls it set to zero (not finite).
_INCOMPLETE = tuple(
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_CONTACTFULL,
        mujoco.mjtWarning.mjWARN_CNSTRFULL,
        mujoco.mjtWarning.mjWARN_BADCTRL,
    )
)

#: Every warning :meth:`ClosedLoop.check_stable` turns into a :class:`SimulationError` (the compiled tick's
#: quick check watches the same counters, ``MjData.warning.number``).
SIMULATION_WARNINGS = _UNSTABLE + _INCOMPLETE


@dataclass(frozen=True)
class FallDetection:
    """When the simulation counts the robot as fallen."""

    min_upper_body_height: float = 0.6
    """The upper-body origin must stay this high above the terrain under it [m] (``stand``: 1.03 m)."""

    def __post_init__(self) -> None:
        check_fields(self, {"min_upper_body_height": (0.05, 2.0)})


def stand_at(
    mj_model: mujoco.MjModel, robot: RobotDescription, start: tuple[float, float, float], ground_height: float
) -> tuple[np.ndarray, dict[str, FootPose]]:
    """The ``stand`` keyframe moved so that its feet midpoint is at ``start`` (x, y [m], yaw [rad]).

    Returns:
        MuJoCo ``qpos`` and the two sole poses (world) of that configuration.

    Raises:
        ModelError: the model has no ``stand`` keyframe.
    """
    qpos = np.array(mj_model.key(STAND_KEYFRAME).qpos, dtype=float)
    model = robot.pinocchio_model()
    data = model.createData()
    pin.framesForwardKinematics(model, data, mujoco_qpos_to_pinocchio(qpos))
    soles = [data.oMf[model.getFrameId(f"{s}_sole")].translation.copy() for s in SIDES]
    mid = 0.5 * (soles[0] + soles[1])
    x, y, yaw = start
    rz = rot_z(yaw)
    offset = np.array([x, y, ground_height]) - rz @ np.array([mid[0], mid[1], 0.0])
    qpos[0:3] = rz @ qpos[0:3] + offset
    turned = np.zeros(4)
    mujoco.mju_mulQuat(turned, np.array([math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]), qpos[3:7])
    qpos[3:7] = turned
    feet = {s: FootPose(position=rz @ p + offset, yaw=float(yaw)) for s, p in zip(SIDES, soles, strict=True)}
    return qpos, feet


class ClosedLoop:
    """MuJoCo data plus the sensor reader, estimator and controller that run on it at 1 ms: the Python
    :class:`~lola_sim.control.tick.Tick`.

    The controller side sees only :class:`SensorFrame`s. The loop itself reads ground truth for two things
    that are not control: the fall detector and the evaluation quantities of :meth:`ground_truth_com`.
    """

    def __init__(
        self,
        scene: Scene,
        robot: RobotDescription,
        controller: ControllerConfig | None = None,
        estimator: EstimatorConfig | None = None,
        noise: SensorNoise | None = None,
        fall: FallDetection | None = None,
    ):
        """Build the sensor reader, estimator and controller for ``scene`` (default configurations).

        Raises:
            ModelError: the scene lacks a sensor, joint or body the loop needs.
            ConfigError: the model's time step differs from the controller tick.
        """
        controller = ControllerConfig() if controller is None else controller
        estimator = EstimatorConfig() if estimator is None else estimator
        noise = SensorNoise() if noise is None else noise
        self.scene, self.robot, self.model = scene, robot, scene.model
        if abs(self.model.opt.timestep - controller.dt) > 1e-12:
            step = self.model.opt.timestep
            raise ConfigError(
                "ControllerConfig", "dt", f"{controller.dt} s", f"the model's time step, {step} s"
            )
        self.data = mujoco.MjData(self.model)
        self.joints = joints = build_joint_table(self.model, robot.pinocchio_model())
        self.actuators = as_block(joints.mj_actuator)
        self.sensors = SensorReader(self.model, joints, noise)
        self.controller = WalkingController(robot, controller)
        # The estimator reads the IK's Pinocchio model (each has its own data): one model in the caches.
        self.estimator = StateEstimator(robot, joints, estimator, model=self.controller.ik.kinematics.model)
        # None: the robot's own threshold (its declaration's min_base_height; 0.6 m for Lola and Talos)
        self.fall = FallDetection(min_upper_body_height=robot.min_base_height) if fall is None else fall
        self._upper_body = self.model.body(robot.base_frame).id
        self.torso_point_site = self.model.site(TORSO_POINT).id
        self._sole_sites = [self.model.site(f"{s}_sole").id for s in SIDES]
        self._bad_geom = np.zeros(self.model.ngeom, dtype=bool)  # the robot geoms that may not touch
        self._bad_geom[[self.model.geom(name).id for name in scene.fall_geoms]] = True
        self._terrain_top = max((b.height for b in scene.terrain.boxes), default=0.0)
        self.frame: SensorFrame | None = None
        self.state: EstimatedState | None = None
        self.output: ControllerOutput | None = None
        self.tick_time = 0.0
        """Wall-clock time [s] of the last tick's sensing, estimation and control (not the physics)."""
        self.section_times = (0.0, 0.0, 0.0)
        """Wall-clock times [s] of the last tick's (control, physics, sensing and estimation)."""
        self._log = TickLog(len(robot.joint_names), self.SECTIONS)  # allocated at the first row

    #: The wall-clock sections of a tick: the controller without its IK, the whole-body IK, the MuJoCo step,
    #: sensor read plus state estimation, the log row (and the recording's, when one is due), the fall check.
    SECTIONS: ClassVar[tuple[str, ...]] = (
        "control",
        "ik",
        "physics",
        "sensing_estimation",
        "logging",
        "fall_check",
    )
    RELEASES_GIL: ClassVar[bool] = False  # Python code throughout
    tick_build = "python"

    @property
    def log(self) -> TickLog:
        """A row per tick walked since :meth:`reset`."""
        return self._log

    @property
    def time(self) -> float:
        return float(self.data.time)

    def set_reference(self, reference: ReferenceSamples) -> None:
        """Track a new pre-sampled pattern from the next tick on (after a planning cycle)."""
        self.controller.set_reference(reference)

    def section_row(self) -> tuple[float, ...]:
        """The last tick's section times [s] in :attr:`SECTIONS` order, up to logging and fall check."""
        control, physics, sensing = self.section_times
        ik = self.controller.ik_time
        return control - ik, ik, physics, sensing

    def _log_row(self) -> int:
        """The last tick's row of :attr:`log` (measured and planned quantities, tick time, IK residual)."""
        out, frame, state, log = self.output, self.frame, self.state, self._log
        assert out is not None and frame is not None and state is not None  # a tick has run (step)
        row = log.next_row()
        log.q[row] = frame.q
        log.q_dot[row] = frame.q_dot
        log.com[row] = self.ground_truth_com()
        log.com_planned[row] = out.com_reference
        log.zmp[row] = state.zmp
        log.zmp_planned[row] = out.zmp_reference
        log.tick_time[row] = self.tick_time
        log.ik_residual[row] = out.ik_residual
        return row

    def advance(self, n: int, sink: RecordingSink | None = None) -> tuple[int, str | None]:
        """Walk up to ``n`` ticks, each one's row and section times into :attr:`log`, each tick ``sink``
        wants (:meth:`RecordingSink.due`) into ``sink``; stop after a fall.

        Returns:
            The ticks walked and, when the last one ended in a fall, why (:meth:`fallen`), else ``None``.
        """
        clock, t_start, dt = time.perf_counter, self.data.time, self.model.opt.timestep
        for i in range(n):
            self.step()
            self.check_stable(t_start + (i + 1) * dt)
            t0 = clock()
            row = self._log_row()
            if sink is not None and sink.due(self.data.time):
                self._record(sink, self._log.com[row])
            t1 = clock()
            why = self.fallen()
            t2 = clock()
            sections = self._log.sections  # read after the row: the log may have grown
            sections[row, :4] = self.section_row()
            sections[row, 4], sections[row, 5] = t1 - t0, t2 - t1
            if why is not None:
                return i + 1, why
        return n, None

    def _record(self, sink: RecordingSink, com: np.ndarray) -> None:
        """The last tick into ``sink``: measured and planned series, wrenches, body poses (``com``: the
        ground-truth CoM [m] its log row holds)."""
        d = self.data
        out, frame, state = self.output, self.frame, self.state
        ref = self.controller.reference  # the sample the controller tracked, as for the other planned series
        assert out is not None and frame is not None and state is not None and ref is not None  # after step
        sink.log_tick(
            d.time,
            q=frame.q,
            q_planned=out.joint_targets,
            torso_height=float(d.site_xpos[self.torso_point_site][2]),
            torso_height_planned=float(ref.torso_point[out.reference_index][2]),
            com=com,
            com_planned=out.com_reference,
            zmp=state.zmp[:2],
            zmp_planned=out.zmp_reference,
            foot_wrench={s: np.concatenate([state.foot_force[s], state.foot_torque[s]]) for s in SIDES},
            xpos=d.xpos,
            xquat=d.xquat,
        )

    def reset(self, qpos: np.ndarray, feet: Mapping[str, FootPose], reference: ReferenceSamples) -> None:
        """Put the robot at rest in the IK solution of the reference's first sample (solved to convergence
        from ``qpos``, whose soles are ``feet``), start the odometry at ``feet`` and the IK there.

        Raises:
            IKNotConverged: the reference's first sample is out of reach from ``qpos``.
        """
        d = self.data
        mujoco.mj_resetData(self.model, d)
        self._log.clear()
        self.controller.set_reference(reference)
        q_ik = self.controller.converged_ik(mujoco_qpos_to_pinocchio(qpos), reference.t0)
        self.controller.reset(q_ik)
        # Start on the plan: at rest in the IK solution of its first sample (same soles as ``qpos``, the CoM
        # where the plan has it), so that the first ticks' targets are no step away from the robot.
        d.qpos[:] = pinocchio_q_to_mujoco(q_ik)
        mujoco.mj_forward(self.model, d)
        self.frame = frame = self.sensors.read(d)
        self.state = self.estimator.reset(frame, {s: f.position for s, f in feet.items()})
        d.ctrl[self.actuators] = self.controller.joint_targets_now()

    def step(self) -> None:
        """One tick: control from the current sensors, then one MuJoCo step, then read the sensors."""
        clock = time.perf_counter
        t0 = clock()
        assert self.state is not None  # reset() estimated the first state
        self.output = self.controller.update(self.state)
        self.data.ctrl[self.actuators] = self.output.joint_targets
        t1 = clock()
        try:
            mujoco.mj_step(self.model, self.data)
        except mujoco.FatalError as exc:  # mju_error: the Python bindings raise it
            raise SimulationError(self.data.time, f"MuJoCo error: {exc}") from None
        t2 = clock()
        self.frame = self.sensors.read(self.data)
        self.state = self.estimator.update(self.frame)
        t3 = clock()
        self.section_times = (t1 - t0, t2 - t1, t3 - t2)
        self.tick_time = (t1 - t0) + (t3 - t2)

    def check_stable(self, t: float) -> None:
        """Raise :class:`SimulationError` when MuJoCo found the simulation unstable since :meth:`reset` (a
        NaN, infinite or huge position, velocity or acceleration: MuJoCo then warns and resets the data), or
        could not step it as modelled (contacts or constraints left out for want of arena memory, controls
        that were not finite); ``t`` [s]: the walk's time to report (``MjData.time`` restarts at a reset)."""
        warnings = self.data.warning
        for w in _UNSTABLE:
            if warnings[w].number:
                text = mujoco.mju_warningText(w, warnings[w].lastinfo)
                raise SimulationError(t, f"MuJoCo: {text} (MuJoCo reset the simulation)")
        for w in _INCOMPLETE:
            if warnings[w].number:
                text = mujoco.mju_warningText(w, warnings[w].lastinfo)
                raise SimulationError(t, f"MuJoCo: {text}")

    def fallen(self) -> str | None:
        """Why the robot counts as fallen now, or ``None``."""
        d = self.data
        if d.ncon:
            geoms = d.contact.geom  # (ncon, 2): the contact list holds the active contacts only
            bad = self._bad_geom.take(geoms)  # take: the same as indexing, with less overhead
            if np.count_nonzero(bad):  # cheaper than bad.any() on a few elements
                k = int(np.argmax(bad.any(axis=1)))
                g = int(geoms[k][0] if bad[k][0] else geoms[k][1])
                return f"robot geom '{self.model.geom(g).name or g}' touched the ground at t={d.time:.3f} s"
        z = float(d.xpos[self._upper_body, 2])
        if z < self.fall.min_upper_body_height + self._terrain_top:  # else: high enough over any terrain
            x, y = d.xpos[self._upper_body, :2].tolist()
            height = z - float(self.scene.terrain.height_at(x, y))
            if height < self.fall.min_upper_body_height:
                return (
                    f"upper body {height:.3f} m above the terrain at t={d.time:.3f} s "
                    f"(threshold {self.fall.min_upper_body_height} m)"
                )
        return None

    def feet_midpoint(self) -> np.ndarray:
        """Midpoint (x, y) of the two sole sites from MuJoCo [m] (evaluation only)."""
        return self.data.site_xpos[self._sole_sites, :2].mean(axis=0)

    def ground_truth_com(self) -> np.ndarray:
        """Whole-body CoM from MuJoCo [m] (evaluation only, never fed to the controller)."""
        return self.data.subtree_com[self._upper_body].copy()

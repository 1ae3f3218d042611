"""The run's Rerun recorder: per-tick series and body poses buffered in numpy, sent as columns at close().

The entity layout and the blueprint are in :mod:`lola_sim.recording.layout`; the planning cycles (footsteps,
planned paths, 2-D diagnostics) are kept and sent by :mod:`lola_sim.recording.plans`. The file is written
headless (a ``RecordingStream`` saving to disk, no viewer) under a temporary name and renamed at
:meth:`close`, which the simulation calls in a ``finally``: a fall, a planning failure or Ctrl-C still leave
a complete file.

Rates: a run's recording keeps the scalar series at :data:`SCALAR_RATE` (200 Hz) and the 3-D poses at
:data:`POSE_RATE` (50 Hz); nothing is recorded at the 1 kHz tick (the result's metrics use the 1 kHz
``RunLog``). The loop asks :meth:`Recorder.due` before gathering a tick's values.
"""

from __future__ import annotations

import math
import os
import uuid
from collections.abc import Mapping
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

import lola_sim.recording.layout as layout
from lola_sim.defaults import SCALAR_RATE as SCALAR_RATE
from lola_sim.output_paths import temporary_name, write_failure
from lola_sim.recording.columns import POSE_RATE, Rows, send_poses, send_ticks
from lola_sim.recording.plans import PlanHistory
from lola_sim.result import RunResult
from planners.errors import ConfigError, WriteError
from planners.frames import WXYZ_TO_XYZW
from planners.pattern import Pattern
from planners.robot import RobotDescription
from planners.terrain import Terrain


class Recorder:
    """Buffers one run and writes it to an .rrd file at :meth:`close` (idempotent)."""

    def __init__(
        self,
        path: str | Path,
        mj_model: mujoco.MjModel,
        robot: RobotDescription,
        terrain: Terrain,
        *,
        scalar_rate: float | None = None,
    ):
        """Open the recording and log the static content (terrain, robot shapes, series styles).

        Args:
            path: the .rrd file to write (its folder is created).
            mj_model: the compiled scene; its visual geoms (group 2) draw the robot.
            robot: joint names and limits.
            terrain: the boxes to draw (the same the scene was built from).
            scalar_rate: keep ticks at this rate [Hz] for the scalar series; ``None``: every tick.

        Raises:
            ConfigError: ``scalar_rate`` is not positive.
            WriteError: the file cannot be started (its folder cannot be created or written).
        """
        if scalar_rate is not None and not scalar_rate > 0.0:
            raise ConfigError("Recorder", "scalar_rate", f"got {scalar_rate}", "> 0 Hz or None")
        self._scalar_period = 0.0 if scalar_rate is None else 1.0 / scalar_rate
        self._next_tick_t = -math.inf
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._partial = temporary_name(self.path)  # this writer's own: concurrent runs never share one
        self.robot, self.terrain = robot, terrain
        self._joints = robot.joint_names
        self._leg_joints = robot.leg_joints or None
        self._bodies = [b for b in range(1, mj_model.nbody) if layout.body_shapes(mj_model, b)]
        # (body, component) indices that gather the drawn bodies' quaternions in Pinocchio/Rerun order
        # (x, y, z, w) from MuJoCo's xquat (w, x, y, z) in one indexing operation.
        self._body_index = np.array(self._bodies)
        self._quat_index = (self._body_index[:, None], np.array(WXYZ_TO_XYZW)[None, :])
        self._body_names = [layout.body_name(mj_model, b) for b in self._bodies]
        n = len(self._joints)
        # Columns of one tick row: t, q, q_planned, z_b, z_b planned, com, com planned, zmp, zmp planned,
        # left wrench, right wrench.
        widths = dict(t=1, q=n, q_planned=n, z=1, z_planned=1, com=3, com_planned=3, zmp=2, zmp_planned=2)
        widths.update(left=6, right=6)
        self._cols, start = {}, 0
        for name, width in widths.items():
            self._cols[name] = slice(start, start + width)
            start += width
        self._ticks = Rows(start)
        self._poses = Rows(1 + 7 * len(self._bodies), capacity=512)
        self._next_pose_t = -math.inf
        self._plans = PlanHistory()
        self._closed = False
        self._rec = rr.RecordingStream("lola-sim", recording_id=str(uuid.uuid4()))
        self._rec.set_log_time_enabled(False)  # one timeline only: sim_time
        self._rec.set_log_tick_enabled(False)
        try:
            self._rec.save(self._partial, default_blueprint=layout.blueprint(self._joints, self._leg_joints))
            self._log_static(mj_model)
        except BaseException as exc:  # Ctrl-C or an error while opening: no half-started file stays behind
            self._closed = True
            reason = write_failure(self._partial, exc) if isinstance(exc, RuntimeError | OSError) else ""
            self._rec.disconnect()
            self._partial.unlink(missing_ok=True)
            if reason:  # Rerun's "Failed to encode LogMsg: ... No space left on device" (a full disk)
                raise WriteError(str(self.path), reason) from None
            raise

    # -- during the run -------------------------------------------------------------------------------------

    def log_plan(self, pattern: Pattern) -> None:
        """Keep one planning cycle (footsteps, planned paths, 2-D diagnostics): :meth:`PlanHistory.add`."""
        self._plans.add(pattern)

    @property
    def next_due(self) -> float:
        """The earliest time [s] at which :meth:`due` is true (``-inf`` before the first sample)."""
        return min(self._next_tick_t, self._next_pose_t)

    def due(self, t: float) -> bool:
        """Whether :meth:`log_tick` at simulated time ``t`` [s] would keep anything (scalars or poses): the
        caller can skip gathering a tick's values otherwise."""
        return t >= self._next_tick_t or t >= self._next_pose_t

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
        """Keep one controller tick.

        Args:
            t: simulated time [s].
            q: measured joint angles [rad], in ``robot.joint_names`` order.
            q_planned: the controller's joint targets [rad], same order.
            torso_height: measured z_b [m] (site ``torso_point``).
            torso_height_planned: planned z_b [m].
            com: measured CoM, world [m] (3,).
            com_planned: planned CoM, world [m] (3,).
            zmp: measured ZMP (x, y), world [m].
            zmp_planned: planned ZMP (x, y), world [m].
            foot_wrench: per side, (6,) force [N] and torque [N m] at the sole site, world frame.
            xpos: MuJoCo body positions (nbody, 3) [m]; kept at :data:`POSE_RATE`.
            xquat: MuJoCo body orientations (nbody, 4), quaternion (w, x, y, z).

        Raises:
            ConfigError: an array of the wrong length (the joint vectors must follow ``robot.joint_names``).
        """
        n = len(self._joints)
        q, q_planned = np.asarray(q, float).ravel(), np.asarray(q_planned, float).ravel()
        if q.size != n or q_planned.size != n:
            raise ConfigError(
                "Recorder.log_tick",
                "q, q_planned",
                f"{q.size}, {q_planned.size} angles",
                f"{n} joint angles each",
            )
        parts: list[np.ndarray | list[float]] = [
            [t],
            q,
            q_planned,
            [torso_height, torso_height_planned],
            np.asarray(com, float)[:3],
            np.asarray(com_planned, float)[:3],
            np.asarray(zmp, float)[:2],
            np.asarray(zmp_planned, float)[:2],
            np.asarray(foot_wrench["left"], float)[:6],
            np.asarray(foot_wrench["right"], float)[:6],
        ]
        if sum(map(len, parts)) != self._ticks.data.shape[1]:
            raise ConfigError(
                "Recorder.log_tick",
                "com, zmp, foot_wrench",
                "wrong sizes",
                "com/com_planned 3, zmp 2, each foot wrench 6",
            )
        if t >= self._next_tick_t:
            self._next_tick_t = t + self._scalar_period - 1e-9
            np.concatenate(parts, out=self._ticks.new_row())  # straight into the buffer
        if t >= self._next_pose_t:
            self._next_pose_t = t + 1.0 / POSE_RATE - 1e-9
            row = self._poses.new_row()
            row[0] = t
            per_body = row[1:].reshape(len(self._bodies), 7)  # a view: position, quaternion (x, y, z, w)
            per_body[:, :3] = np.asarray(xpos, float)[self._body_index]
            per_body[:, 3:] = np.asarray(xquat, float)[self._quat_index]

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
        """Many ticks at once (the compiled loop's log): the quantities of :meth:`log_tick` as arrays with one
        row per tick, times ``t`` (n,) [s] increasing, ``foot_wrench`` (n, 2, 6) in ``SIDES`` order. The
        scalar rate keeps the rows :meth:`log_tick` would keep; the poses come by :meth:`log_poses`."""
        keep, next_t, period = [], self._next_tick_t, self._scalar_period
        for i, ti in enumerate(np.asarray(t, float).tolist()):
            if ti >= next_t:
                next_t = ti + period - 1e-9
                keep.append(i)
        self._next_tick_t = next_t
        if keep:
            parts = (t, q, q_planned, torso_height, torso_height_planned, com, com_planned, zmp, zmp_planned)
            columns = [np.asarray(p, float)[keep].reshape(len(keep), -1) for p in parts]
            columns[7], columns[8] = columns[7][:, :2], columns[8][:, :2]
            columns.append(np.asarray(foot_wrench, float)[keep].reshape(len(keep), 12))
            self._ticks.extend(np.concatenate(columns, axis=1))

    def log_poses(self, t: np.ndarray, xpos: np.ndarray, xquat: np.ndarray) -> None:
        """Body poses sampled by the caller at :data:`POSE_RATE`: times ``t`` (m,) [s], MuJoCo's ``xpos``
        (m, nbody, 3) [m] and ``xquat`` (m, nbody, 4) (w, x, y, z) at those times."""
        m = len(t)
        if m:
            rows = np.empty((m, 1 + 7 * len(self._bodies)))
            rows[:, 0] = t
            per_body = rows[:, 1:].reshape(m, len(self._bodies), 7)
            per_body[:, :, :3] = np.asarray(xpos, float)[:, self._body_index]
            per_body[:, :, 3:] = np.asarray(xquat, float)[:, self._body_index][:, :, list(WXYZ_TO_XYZW)]
            self._poses.extend(rows)

    # -- at the end -----------------------------------------------------------------------------------------

    def close(self, result: RunResult | None = None) -> None:
        """Send everything buffered (and the result table), finish the file and move it to :attr:`path`.

        Idempotent; the file is finished and renamed even when sending fails (the error still propagates).

        Raises:
            WriteError: the file could not be written (full disk, I/O error); the unfinished temporary file
                is removed, ``result`` travels with the error.
        """
        if self._closed:
            return
        self._closed = True
        failure: BaseException | None = None
        try:
            send_ticks(self._rec, self._ticks.data, self._cols, self.robot)
            send_poses(self._rec, self._poses.data, self._body_names)
            self._plans.send(self._rec, self.robot, self._joints)
            if result is not None:
                self._rec.log(
                    "result", rr.TextDocument(result.summary(), media_type="text/markdown"), static=True
                )
        finally:
            try:
                self._rec.flush()
            except (OSError, RuntimeError) as exc:  # Rerun's file writer stopped: a full disk, an I/O error
                failure = exc
            self._rec.disconnect()
            if failure is None:
                try:
                    os.replace(self._partial, self.path)
                except OSError as exc:
                    failure = exc
            if failure is not None:
                reason = write_failure(self._partial, failure)  # before the unlink frees the space
                self._partial.unlink(missing_ok=True)  # an unfinished file, useless to a reader
                raise WriteError(str(self.path), reason, result=result) from None

    def abandon(self) -> None:
        """Stop without writing the file (the run never started): the temporary file is removed."""
        if not self._closed:
            self._closed = True
            self._rec.disconnect()
            self._partial.unlink(missing_ok=True)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- helpers --------------------------------------------------------------------------------------------

    def _log_static(self, mj_model: mujoco.MjModel) -> None:
        for entity, style in layout.series_styles(self._joints).items():
            self._rec.log(entity, style, static=True)
        for entity, archetype in layout.world_statics(mj_model, self._bodies, self.terrain).items():
            self._rec.log(entity, archetype, static=True)

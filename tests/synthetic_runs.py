"""Synthetic bench runs for the figure and render tests: .rrd files of known series (the Recorder layout)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

from lola_sim.recording.layout import TIMELINE
from planners.frames import quat_wxyz_to_xyzw

DT = 0.001
"""Tick of the synthetic series [s]."""


def _scalars(rec: rr.RecordingStream, entity: str, t: np.ndarray, values: np.ndarray) -> None:
    rec.send_columns(
        entity,
        indexes=[rr.TimeColumn(TIMELINE, duration=t)],
        columns=rr.Scalars.columns(scalars=np.asarray(values, float)),
    )


def write_run(
    path: Path,
    model: mujoco.MjModel,
    robot,
    *,
    duration: float = 1.0,
    z_b: float = 1.10,
    z_max_excess: float = 0.0,
    knee_2d_offset: float = 0.0,
    velocity_amplitude: float = 0.0,
    ankle_offset: float = 0.0,
) -> None:
    """A recording of the ``stand`` keyframe with known deviations.

    Args:
        path: the .rrd file.
        model: the compiled scene (for the keyframe and the root body).
        robot: the robot description (joint names and limits).
        duration: simulated time [s].
        z_b: planned torso height [m]; z_max = z_b - ``z_max_excess``, z_min = z_b - 0.2 m.
        z_max_excess: how far z_b rises above z_max [m].
        knee_2d_offset: 2-D model knee angle minus the 3-D one [rad] (a constant).
        velocity_amplitude: every joint measured as stand + a sin(2 pi t) [rad].
        ankle_offset: added to both ankle pitch angles [rad].
    """
    rec = rr.RecordingStream("lola-sim-test", recording_id=str(path))
    rec.save(path)
    t = np.arange(1, round(duration / DT) + 1) * DT
    t_2d = np.arange(0.0, duration + 1e-9, 0.012)
    key = model.key("stand").qpos
    for j, joint in enumerate(robot.joint_names):
        q0 = key[model.joint(joint).qposadr[0]]
        q = q0 + velocity_amplitude * np.sin(2.0 * np.pi * t)
        if joint.endswith("ankle_pitch"):
            q = q + ankle_offset
        _scalars(rec, f"joints/{joint}/measured", t, q)
        _scalars(rec, f"joints/{joint}/planned", t, q)
        t_lim = np.array([0.0, duration])
        for series, limits in (
            ("lower", robot.hardware_limits.lower),
            ("upper", robot.hardware_limits.upper),
            ("soft_lower", robot.software_limits.lower),
            ("soft_upper", robot.software_limits.upper),
        ):
            _scalars(rec, f"joints/{joint}/{series}", t_lim, np.full(2, limits[j]))
        if joint.endswith("knee") or joint.endswith("hip_pitch") or joint.endswith("ankle_pitch"):
            offset = knee_2d_offset if joint.endswith("knee") else 0.0
            _scalars(rec, f"joints/{joint}/planned_2d", t_2d, np.full(t_2d.size, q0 + offset))
    _scalars(rec, "torso_height/planned", t, np.full(t.size, z_b))
    _scalars(rec, "torso_height/measured", t, np.full(t.size, z_b))
    _scalars(rec, "torso_height/z_max", t_2d, np.full(t_2d.size, z_b - z_max_excess))
    _scalars(rec, "torso_height/z_min", t_2d, np.full(t_2d.size, z_b - 0.2))
    free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
    root = model.body(model.jnt_bodyid[free]).name
    t_pose = np.arange(0.0, duration + 1e-9, 0.02)
    quat = quat_wxyz_to_xyzw(np.asarray(key[3:7], float))
    rec.send_columns(
        f"world/robot/{root}",
        indexes=[rr.TimeColumn(TIMELINE, duration=t_pose)],
        columns=rr.Transform3D.columns(
            translation=np.tile(key[0:3], (t_pose.size, 1)), quaternion=np.tile(quat, (t_pose.size, 1))
        ),
    )
    rec.flush()
    rec.disconnect()

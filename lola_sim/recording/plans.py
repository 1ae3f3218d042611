"""The planning cycles in a run's recording: footsteps, planned paths and 2-D model diagnostics per cycle.

:class:`PlanHistory` keeps what each planning cycle adds (the footholds known so far, the planned CoM and
feet paths of the horizon, the 2-D model's z_min/z_max and joint angles over the executed part) as numpy
arrays during the run; :meth:`PlanHistory.send` writes them once, when the recorder
(:class:`lola_sim.recording.recorder.Recorder`) closes. Entity paths are :mod:`lola_sim.recording.layout`'s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import rerun as rr

import lola_sim.recording.layout as layout
from planners.pattern import Pattern
from planners.robot import SIDES, RobotDescription

PATH_SAMPLES = 60
"""Samples per planned path (CoM, feet) drawn per planning cycle."""


def send_scalars(rec: rr.RecordingStream, entity: str, t: np.ndarray, values: np.ndarray) -> None:
    """Send one scalar series as a column on the ``sim_time`` timeline (``t`` [s]); nothing if empty."""
    if len(t):
        rec.send_columns(
            entity,
            indexes=[rr.TimeColumn(layout.TIMELINE, duration=t)],
            columns=rr.Scalars.columns(scalars=values),
        )


class PlanHistory:
    """The planning cycles of one run, kept until :meth:`send`."""

    def __init__(self) -> None:
        self._plans: list[dict] = []
        self._footholds: dict[tuple[int, str], tuple[np.ndarray, float]] = {}

    def add(self, pattern: Pattern) -> None:
        """Keep one planning cycle: footholds, planned paths, z_min/z_max and 2-D joint angles when present.

        Only the samples before ``pattern.t_replan`` (the part of the plan that is executed) are drawn, so
        that the cycles join into one curve.
        """
        t0, t_replan, t_end = float(pattern.t_start), float(pattern.t_replan), float(pattern.t_end)
        if not self._footholds:  # the initial stance, drawn as "start"
            for side, pose in pattern.steps[0].start.items():
                self._footholds[(-1, side)] = (np.asarray(pose.position, float), float(pose.yaw))
        for step in pattern.steps:
            target = step.target
            self._footholds[(step.index, step.swing_side)] = (
                np.asarray(target.position, float),
                float(target.yaw),
            )
        ts = np.linspace(t0, t_end, PATH_SAMPLES)
        plan = {
            "t": t0,
            "footholds": dict(self._footholds),
            "horizon": {(s.index, s.swing_side) for s in pattern.steps[1:]},
            "com": np.asarray(pattern.com(ts), float),
            "feet": {side: np.asarray(pattern.foot_position[side](ts), float) for side in SIDES},
        }
        diag = pattern.torso_height.diagnostics
        if "t" in diag:
            t = np.asarray(diag["t"], float)
            keep = (t >= t0) & ((t < t_replan) if math.isfinite(t_replan) else (t <= t_end))
            plan["diag_t"] = t[keep]
            for key in ("z_min", "z_max"):
                if key in diag:
                    plan[key] = np.asarray(diag[key], float)[keep]
            q_2d = diag.get("q_2d")
            if isinstance(q_2d, Mapping):
                plan["q_2d"] = {j: np.asarray(v, float)[keep] for j, v in q_2d.items()}
        self._plans.append(plan)

    def send(self, rec: rr.RecordingStream, robot: RobotDescription, joint_names: tuple[str, ...]) -> None:
        """Log every kept cycle at its start time, then the 2-D diagnostics as scalar series.

        Args:
            rec: the open recording stream.
            robot: the sole dimensions of the footstep boxes.
            joint_names: the recorded joints; a 2-D joint angle of one of them goes under
                ``joints/<joint>/planned_2d``, any other under ``joints_2d/<joint>``.
        """
        for plan in self._plans:
            rec.set_time(layout.TIMELINE, duration=plan["t"])
            rec.log("world/footsteps", layout.footstep_boxes(robot, plan["footholds"], plan["horizon"]))
            rec.log("world/plan/com", rr.LineStrips3D([plan["com"]], colors=(255, 127, 14), radii=0.005))
            for side in SIDES:
                rec.log(
                    f"world/plan/feet/{side}",
                    rr.LineStrips3D([plan["feet"][side]], colors=layout.SIDE_COLORS[side], radii=0.004),
                )
        rec.reset_time()
        diag = [p for p in self._plans if "diag_t" in p]
        if diag:
            t = np.concatenate([p["diag_t"] for p in diag])
            order = np.argsort(t, kind="stable")
            for key in ("z_min", "z_max"):
                if all(key in p for p in diag):
                    send_scalars(
                        rec, f"torso_height/{key}", t[order], np.concatenate([p[key] for p in diag])[order]
                    )
            joints_2d = set.intersection(*[set(p.get("q_2d", {})) for p in diag])
            for joint in sorted(joints_2d):
                entity = f"joints/{joint}/planned_2d" if joint in joint_names else f"joints_2d/{joint}"
                send_scalars(rec, entity, t[order], np.concatenate([p["q_2d"][joint] for p in diag])[order])

"""Finding (a): the back leg's ankle pitch margin while stepping down, `off` against `on` (closed loop)."""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import lola_sim.simulation.interrupts as interrupts
from lola_sim.recording.reader import read_recording
from lola_sim.simulation.planner_only import plan_walk
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.studies.findings import FindingError, planned_steps, step_window
from lola_sim.world.scenario import load_scenario
from planners.evaluation import AT_LIMIT_BAND
from planners.robot import SIDES, describe_robot


@dataclass(frozen=True)
class AnkleMargin:
    """Finding (a), one method: the ankle pitch closest to its limit while stepping down (closed loop)."""

    method: str
    outcome: str
    joint: str
    back_leg: bool
    """Whether ``joint`` is the trailing leg's (the stance foot of the first step down, on the platform)."""
    t: float
    """When the margin is smallest [s]."""
    hardware_margin: float
    """Smallest measured distance to the hardware limit in the window [rad]."""
    software_margin: float
    """Same to the software limit [rad] (negative: beyond it)."""
    time_at_limit: float
    """Time within 1 deg of the hardware limit [s]."""
    time_beyond_software: float
    """Time beyond the software limit [s]."""


def ankle_step_down(
    scenario: str = "platform_12_5", methods: Sequence[str] = ("on", "off")
) -> dict[str, AnkleMargin]:
    """Finding (a): per method, the measured ankle pitch nearest its limit during the step down.

    Returns:
        {method: :class:`AnkleMargin`}.

    Raises:
        FindingError: the scenario has no step down, or a run ended before it.
    """
    robot = describe_robot()
    sc = load_scenario(scenario)
    t0, t1, down = step_window(planned_steps(plan_walk(sc, "constant")), -1.0)
    back = robot.leg_joint(down[0].stance_side, "ankle_pitch")
    out: dict[str, AnkleMargin] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for method in methods:
            path = Path(tmp) / f"{method}.rrd"
            result = run(RunConfig(sc, method, record_path=path))
            interrupts.stop_if_interrupted(result.outcome)
            rec = read_recording(path)
            best: AnkleMargin | None = None
            for side in SIDES:
                joint = robot.leg_joint(side, "ankle_pitch")
                t, q = rec.series(f"joints/{joint}/measured")
                keep = (t >= t0) & (t <= t1)
                if keep.sum() < 2:
                    raise FindingError(f"findings: '{method}' ended before the step down: {result.message}")
                t, q = t[keep], q[keep]
                dt = np.gradient(t)
                i = robot.joint_index(joint)
                hw = np.minimum(q - robot.hardware_limits.lower[i], robot.hardware_limits.upper[i] - q)
                sw = np.minimum(q - robot.software_limits.lower[i], robot.software_limits.upper[i] - q)
                k = int(np.argmin(hw))
                row = AnkleMargin(
                    method, result.outcome, joint, joint == back, float(t[k]), float(hw[k]), float(sw.min()),
                    float(dt[hw < AT_LIMIT_BAND].sum()), float(dt[sw < 0.0].sum()),
                )  # fmt: skip
                if best is None or row.hardware_margin < best.hardware_margin:
                    best = row
            assert best is not None  # a row per side of SIDES (or FindingError)
            out[method] = best
    return out

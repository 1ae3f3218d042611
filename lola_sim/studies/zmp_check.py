"""Cross-check of the three-mass ZMP against the ZMP of full multibody inverse dynamics (Pinocchio).

The planner's CoM comes from the three-mass model (paper eq. 1); the robot is a 30-DoF multibody system. This
module plans a scenario without MuJoCo, solves whole-body IK of every executed pattern part (the joint
trajectories the controller would command), runs Pinocchio's inverse dynamics on them
(:func:`planners.multibody.multibody_zmp` via :func:`planners.evaluation.evaluate_pattern`) and compares
the resulting ZMP with the pattern's planned (three-mass) ZMP. ``python -m lola_sim.studies.zmp_check
[SCENARIO]``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lola_sim.arguments import bounded
from lola_sim.defaults import DEFAULT_METHOD
from lola_sim.simulation.planner_only import plan_walk
from lola_sim.world.scenario import load_scenario
from planners.evaluation import evaluate_pattern
from planners.ik import WholeBodyIK
from planners.robot import describe_robot


@dataclass(frozen=True)
class ZmpCrossCheck:
    """|ZMP_multibody - ZMP_three_mass| over the executed parts of a planned walk [m]."""

    scenario: str
    method: str
    samples: int
    rms: float
    p95: float
    max: float
    t_max: float
    """When the largest deviation occurs [s]."""
    rms_outside_heel_off: float
    """rms over the samples outside the heel-off phases (step start to lift-off) [m]."""
    max_outside_heel_off: float
    max_step_bias: float
    """Largest |mean of (ZMP_multibody - ZMP_three_mass)| over one executed step [m]: the part of the model
    error that moves the CoM (the heel-off spikes average out within a step)."""
    unconverged: int
    """IK samples that did not converge (left out of the statistics)."""


def zmp_cross_check(
    scenario: str = "flat_walk", method: str = DEFAULT_METHOD, dt: float = 0.005, max_steps: int | None = None
) -> ZmpCrossCheck:
    """Plan ``scenario`` with ``method`` and compare multibody and three-mass ZMP every ``dt`` [s].

    Raises:
        UnknownScenario: no such scenario.
        PlanningError: the walk cannot be planned.
    """
    robot = describe_robot()
    walk = plan_walk(load_scenario(scenario), method, max_steps=max_steps)
    ik = WholeBodyIK(robot)
    times, deviation, heel_off, bias, bad = [], [], [], [], 0
    q = None
    for pattern in walk.patterns:
        t1 = min(pattern.t_replan, walk.t_final)
        if not math.isfinite(t1) or t1 - pattern.t_start < 4 * dt:
            continue
        evaluation = evaluate_pattern(pattern, robot, pattern.t_start, t1, dt=dt, ik=ik, q_init=q)
        q = evaluation.configurations[-1]
        error = evaluation.zmp - evaluation.zmp_planned
        d = np.linalg.norm(error, axis=1)
        ok = np.isfinite(d)
        bad += int((~ok).sum())
        # Interior samples only: the finite-difference accelerations at a pattern's ends are one-sided.
        ok[[0, -1]] = False
        bias.append(float(np.linalg.norm(error[ok].mean(axis=0))))
        times.append(evaluation.times[ok])
        deviation.append(d[ok])
        step = pattern.steps[0]
        heel_off.append((evaluation.times[ok] >= step.t_start) & (evaluation.times[ok] <= step.t_liftoff))
    t = np.concatenate(times)
    d = np.concatenate(deviation)
    i = int(np.argmax(d))
    rest = d[~np.concatenate(heel_off)]
    return ZmpCrossCheck(
        scenario=scenario,
        method=method,
        samples=int(d.size),
        rms=float(np.sqrt(np.mean(d**2))),
        p95=float(np.percentile(d, 95)),
        max=float(d[i]),
        t_max=float(t[i]),
        unconverged=bad,
        rms_outside_heel_off=float(np.sqrt(np.mean(rest**2))),
        max_outside_heel_off=float(rest.max()),
        max_step_bias=max(bias),
    )


def main(argv: Sequence[str] | None = None, prog: str = "python -m lola_sim.studies.zmp_check") -> int:
    """``lola-sim zmp-check [SCENARIO] [--method M] [--dt S]``: the cross-check as a Markdown table."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="flat_walk")
    parser.add_argument(
        "--method", default=DEFAULT_METHOD, help=f"torso-height method (default: {DEFAULT_METHOD})"
    )
    spacing = bounded(float, lambda v: 1e-3 <= v <= 0.1, "a sample spacing in [0.001, 0.1] s")
    parser.add_argument("--dt", type=spacing, default=0.005, help="sample spacing [s] (0.005)")
    args = parser.parse_args(argv)
    c = zmp_cross_check(args.scenario, args.method, args.dt)
    print(
        "| scenario | method | samples | rms [mm] | p95 [mm] | max [mm] (t [s]) | "
        "rms / max outside heel-off [mm] | largest per-step mean [mm] | IK unconverged |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    print(
        f"| {c.scenario} | {c.method} | {c.samples} | {1e3 * c.rms:.1f} | {1e3 * c.p95:.1f} | "
        f"{1e3 * c.max:.1f} ({c.t_max:.2f}) | {1e3 * c.rms_outside_heel_off:.1f} / "
        f"{1e3 * c.max_outside_heel_off:.1f} | {1e3 * c.max_step_bias:.1f} | {c.unconverged} |"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

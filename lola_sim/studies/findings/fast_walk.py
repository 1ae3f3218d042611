"""Finding (c): the fast walk's full 3-D joint-velocity cost, `on` against `off`, and z_b like a cosine."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import lola_sim.simulation.interrupts as interrupts
from lola_sim.simulation.planner_only import plan_walk
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.studies.findings import planned_steps
from lola_sim.world.scenario import load_scenario
from planners.evaluation import evaluate_pattern
from planners.ik import WholeBodyIK
from planners.robot import describe_robot
from planners.torso.on import OnConfig

#: The methods finding (c) compares: label -> (torso-height method, its options). "off" is the paper's former
#: method (no height floor); "off+floor" gets the height floor of "on", a comparison on equal terms.
FAST_WALK_VARIANTS: dict[str, tuple[str, dict[str, object]]] = {
    "on": ("on", {}),
    "off": ("off", {}),
    "off+floor": ("off", {"w_floor": OnConfig().w_floor}),
}


@dataclass(frozen=True)
class FastWalkCost:
    """Finding (c): the full-model joint-velocity cost of "on" against "off", and the cosine of z_b.

    Every dict is keyed by the labels of :data:`FAST_WALK_VARIANTS`.
    """

    cost: dict
    """Closed loop, all joints, the whole walk: {label: integral of q_dot^T q_dot [rad^2/s]}."""
    outcome: dict
    ratio: dict
    """{label: cost["on"] / cost[label]} for the labels other than "on" [-]."""
    planned_cost: dict
    """Planned patterns' full 3-D IK over the steady steps: {label: [rad^2/s]}."""
    planned_ratio: dict
    """{label: planned_cost["on"] / planned_cost[label]} [-]."""
    cosine_r2: dict
    """{label: R^2 of a + b cos(2 pi t / T_step + c) fitted to the planned z_b over the steady steps}."""
    cosine_amplitude: dict
    """{label: |b| [m]}."""
    mean_height: dict
    """{label: mean planned z_b over the steady steps [m]} (the former method sinks without the floor)."""
    window: tuple[float, float]
    """The steady steps [s]: all steps of the longest length but the first and the last."""


def cosine_fit(t: np.ndarray, z: np.ndarray, period: float) -> tuple[float, float]:
    """R^2 [-] and amplitude |b| [m] of the least-squares fit z ~ a + b cos(2 pi t / period + c)."""
    w = 2.0 * np.pi / period
    basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    coef, *_ = np.linalg.lstsq(basis, z, rcond=None)
    residual = z - basis @ coef
    total = float(np.sum((z - z.mean()) ** 2))
    return (1.0 - float(residual @ residual) / total if total > 0.0 else 0.0), float(np.hypot(*coef[1:]))


def fast_walk_cost(scenario: str = "fast_walk", closed_loop: bool = True) -> FastWalkCost:
    """Finding (c): cost ratios on / off (closed loop and planned) and the cosine R^2 of z_b, for each of
    :data:`FAST_WALK_VARIANTS`."""
    robot, sc = describe_robot(), load_scenario(scenario)
    walks = {label: plan_walk(sc, m, options) for label, (m, options) in FAST_WALK_VARIANTS.items()}
    steps = planned_steps(walks["on"])
    lengths = np.array(
        [np.linalg.norm((s.target.position - s.start[s.stance_side].position)[:2]) for s in steps]
    )
    steady = [s for s, n in zip(steps, lengths, strict=True) if n > lengths.max() - 0.01][1:-1]
    indices = {s.index for s in steady}
    t0, t1 = steady[0].t_start, steady[-1].t_end
    period = float(np.mean([s.duration for s in steady]))
    planned, r2, amp, mean = {}, {}, {}, {}
    ik = WholeBodyIK(robot)
    for label, walk in walks.items():
        t, z = walk.executed(lambda p, t: np.asarray(p.torso_point(t))[..., 2], dt=0.005)
        keep = (t >= t0) & (t < t1)
        r2[label], amp[label] = cosine_fit(t[keep], z[keep], period)
        mean[label] = float(z[keep].mean())
        planned[label] = sum(
            evaluate_pattern(p, robot, p.steps[0].t_start, p.steps[0].t_end, ik=ik).joint_velocity_cost
            for p in walk.patterns
            if p.steps[0].index in indices
        )
    cost, outcome = {}, {}
    if closed_loop:
        for label, (m, options) in FAST_WALK_VARIANTS.items():
            result = run(RunConfig(sc, m, torso_options=options))
            interrupts.stop_if_interrupted(result.outcome)
            cost[label], outcome[label] = result.joint_velocity_cost, result.outcome
    others = [label for label in FAST_WALK_VARIANTS if label != "on"]
    ratio = {label: cost["on"] / cost[label] for label in others} if cost else {}
    planned_ratio = {label: planned["on"] / planned[label] for label in others}
    return FastWalkCost(cost, outcome, ratio, planned, planned_ratio, r2, amp, mean, (t0, t1))

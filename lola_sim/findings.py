"""The paper's findings measured on lola-sim: ankle margins, 2-D vs 3-D knee, fast-walk cost, dt_exp, budget.

Each function runs what it needs (closed-loop runs via :func:`lola_sim.simulation.run`, or the planner alone
via :func:`lola_sim.planner_only.plan_walk` and :func:`planners.evaluation.evaluate_pattern`) and returns
numbers in a frozen dataclass; ``python -m lola_sim.findings`` prints them as Markdown tables. Windows come
from the planned steps: "stepping up/down" are the steps whose swing foot lands more than 2 cm higher/lower.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from planners.errors import LolaSimError, PlanningError
from planners.evaluation import AT_LIMIT_BAND, evaluate_pattern
from planners.ik import IKConfig, WholeBodyIK
from planners.pattern import Step
from planners.robot import SIDES, describe_robot
from planners.torso.on import OnConfig

from .planner_only import PlannedWalk, plan_walk
from .recording_reader import read_recording
from .scenario import load_scenario, shipped_names
from .simulation import RunConfig, run

LEVEL = 0.02
"""|Height change| of a step above which it counts as stepping up or down [m]."""


def _steps(walk: PlannedWalk) -> list[Step]:
    return [p.steps[0] for p in walk.patterns]


def _window(steps: Sequence[Step], sign: float) -> tuple[float, float, list[Step]]:
    """[start, end] [s] of the steps going up (``sign`` > 0) or down, and those steps."""
    chosen = [s for s in steps if sign * s.height_change > LEVEL]
    if not chosen:
        raise LolaSimError(f"findings: no step goes {'up' if sign > 0 else 'down'} by more than {LEVEL} m")
    return chosen[0].t_start, chosen[-1].t_end, chosen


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
        LolaSimError: the scenario has no step down, or a run ended before it.
    """
    robot = describe_robot()
    sc = load_scenario(scenario)
    t0, t1, down = _window(_steps(plan_walk(sc, "constant")), -1.0)
    back = f"{down[0].stance_side}_ankle_pitch"
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for method in methods:
            path = Path(tmp) / f"{method}.rrd"
            result = run(RunConfig(sc, method, record_path=path))
            rec = read_recording(path)
            best = None
            for side in SIDES:
                joint = f"{side}_ankle_pitch"
                t, q = rec.series(f"joints/{joint}/measured")
                keep = (t >= t0) & (t <= t1)
                if keep.sum() < 2:
                    raise LolaSimError(f"findings: '{method}' ended before the step down: {result.message}")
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
            out[method] = best
    return out


@dataclass(frozen=True)
class KneeModelGap:
    """Finding (b): 2-D model knee against the full 3-D IK of the planned pattern while stepping up."""

    joint: str
    t: float
    max_abs_difference: float
    """max |q_2d - q_3d| over both knees in the window [rad]."""
    difference: float
    """q_2d - q_3d there [rad]; < 0: the 2-D knee nearer its lower (stretched) limit (paper: conservative)."""
    share_2d_below: float
    """Share of the window's samples (both knees) with q_2d < q_3d [-]."""
    pelvis_roll_max: float
    """Largest |pelvis_roll| of the 3-D IK [rad] (the paper credits hip and pelvis DoF for the gap)."""
    pelvis_yaw_max: float
    """Largest |pelvis_yaw| of the 3-D IK [rad]."""
    hip_roll_max: float
    """Largest |hip_roll| of the 3-D IK, both legs [rad]."""
    torso_height_error_max: float
    """Largest |z of the 3-D torso point - z_b| [m] (the IK tracks the three-mass CoM, not r_b)."""
    converged: bool


#: The 3-D models finding (b) compares the 2-D model with: label -> whole-body IK settings.
#: "null space": the redundancy resolved as Lola's IK does (pelvis free, leg joint-limit avoidance);
#: "posture held": the 1 kHz controller's square IK (pelvis, arms and head held at the stand posture).
KNEE_IK_VARIANTS: dict[str, IKConfig] = {
    "null space": IKConfig(null_space=True),
    "posture held": IKConfig(),
}


def knee_model_gap(
    scenario: str = "platform_12_5", method: str = "on", dt: float = 0.01, ik_config: IKConfig | None = None
) -> KneeModelGap:
    """Finding (b): max |q_2d - q_3d| of the knees stepping up, on the planned patterns (planner only).

    Args:
        ik_config: the 3-D IK (default: ``KNEE_IK_VARIANTS["null space"]``).

    Raises:
        LolaSimError: the scenario has no step up.
    """
    robot = describe_robot()
    walk = plan_walk(load_scenario(scenario), method)
    up = {s.index for s in _window(_steps(walk), 1.0)[2]}
    config = KNEE_IK_VARIANTS["null space"] if ik_config is None else ik_config
    ik, names = WholeBodyIK(robot, config), robot.joint_names
    best, below, total, pelvis, yaw, hip, dz, converged = None, 0, 0, 0.0, 0.0, 0.0, 0.0, True
    for pattern in walk.patterns:
        step = pattern.steps[0]
        if step.index not in up:
            continue
        ev = evaluate_pattern(pattern, robot, step.t_start, step.t_end, dt=dt, ik=ik)
        d = pattern.torso_height.diagnostics
        converged &= ev.converged
        pelvis = max(pelvis, float(np.abs(ev.joint_angles[:, names.index("pelvis_roll")]).max()))
        yaw = max(yaw, float(np.abs(ev.joint_angles[:, names.index("pelvis_yaw")]).max()))
        for side in SIDES:
            q3 = ev.joint_angles[:, names.index(f"{side}_knee")]
            diff = np.interp(ev.times, d["t"], d["q_2d"][f"{side}_knee"]) - q3
            hip = max(hip, float(np.abs(ev.joint_angles[:, names.index(f"{side}_hip_roll")]).max()))
            below, total = below + int((diff < 0.0).sum()), total + diff.size
            k = int(np.argmax(np.abs(diff)))
            if best is None or abs(diff[k]) > best[2]:
                best = (f"{side}_knee", float(ev.times[k]), abs(float(diff[k])), float(diff[k]))
        z3 = np.array([ik.kinematics.torso_point(q)[2] for q in ev.configurations])
        dz = max(dz, float(np.abs(z3 - np.asarray(pattern.torso_height.z_b(ev.times))).max()))
    return KneeModelGap(*best, below / total, pelvis, yaw, hip, dz, bool(converged))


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
    steps = _steps(walks["on"])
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
            cost[label], outcome[label] = result.joint_velocity_cost, result.outcome
    others = [label for label in FAST_WALK_VARIANTS if label != "on"]
    ratio = {label: cost["on"] / cost[label] for label in others} if cost else {}
    planned_ratio = {label: planned["on"] / planned[label] for label in others}
    return FastWalkCost(cost, outcome, ratio, planned, planned_ratio, r2, amp, mean, (t0, t1))


@dataclass(frozen=True)
class DtExpDifference:
    """Finding (d): z_b of "on" planned with dt_exp = 12 ms against 1.5 ms (planner only)."""

    max_abs_difference: float
    """max |z_b(12 ms) - z_b(1.5 ms)| over the executed parts of all cycles [m]."""
    t: float
    rms_difference: float
    torso_time: dict
    """{dt [s]: (median, max) torso optimization time per cycle [s]}."""


def dt_exp_difference(
    scenario: str = "podium", dts: tuple[float, float] = (0.012, 0.0015)
) -> DtExpDifference:
    """Finding (d): how much the 2-D model's integration step changes the planned torso height.

    Raises:
        PlanningError: a walk could not be planned to its end.
    """
    sc = load_scenario(scenario)
    walks = [plan_walk(sc, "on", {"dt": dt}) for dt in dts]
    for dt, w in zip(dts, walks, strict=True):
        if w.failure is not None:
            raise PlanningError(f"findings, {scenario}, dt_exp {dt} s: {w.failure}")
    (ta, za), (tb, zb) = (w.executed(lambda p, t: np.asarray(p.torso_point(t))[..., 2]) for w in walks)
    if ta.shape != tb.shape or np.abs(ta - tb).max() > 1e-9:
        raise PlanningError(f"findings, {scenario}: the two dt_exp walks ended at different times")
    diff = za - zb
    k = int(np.argmax(np.abs(diff)))
    times = {
        dt: (float(np.median(w.torso_time)), float(np.max(w.torso_time)))
        for dt, w in zip(dts, walks, strict=True)
    }
    return DtExpDifference(float(abs(diff[k])), float(ta[k]), float(np.sqrt(np.mean(diff**2))), times)


def torso_budget(scenarios: Sequence[str], method: str = "on") -> dict[str, dict[str, float]]:
    """Issue 3: the torso-height stage per planning cycle (planner only, n_steps = 2), every cycle.

    Returns:
        {scenario: {"median", "max": the whole strategy [s]; "optimizer_median", "optimizer_max": SLSQP
        alone [s] ("on" only, else NaN); "cycles"; "capped": cycles stopped by the time cap}}.
    """
    out = {}
    for name in scenarios:
        walk = plan_walk(load_scenario(name), method)
        stage = np.array(walk.torso_time)
        d = [p.torso_height.diagnostics for p in walk.patterns]
        opt = np.array([x.get("optimize_time", np.nan) for x in d], dtype=float)
        out[name] = {
            "median": float(np.median(stage)),
            "max": float(stage.max()),
            "optimizer_median": float(np.median(opt)),
            "optimizer_max": float(np.max(opt)),
            "cycles": float(stage.size),
            "capped": float(sum(x.get("status") in ("maxtime_reached", "max_time") for x in d)),
        }
    return out


def _deg(x: float) -> str:
    return f"{np.degrees(x):.1f}"


def markdown(
    ankle: dict | None,
    knee: dict[str, KneeModelGap],
    fast: FastWalkCost,
    dt_exp: DtExpDifference,
    budget: dict,
) -> str:
    """The findings as Markdown tables (closed-loop rows are left out when ``ankle`` is ``None``)."""
    rows = ["| finding | paper | measured |", "|---|---|---|"]
    if ankle is not None:
        for m, a in ankle.items():
            leg = "back" if a.back_leg else "front"
            rows.append(
                f"| (a) platform_12_5, step down, `{m}` ({a.outcome}) | off reaches the back ankle limit, on "
                f"keeps a margin | {a.joint} ({leg} leg) at t = {a.t:.2f} s: {_deg(a.hardware_margin)} deg "
                f"to the hardware limit, {_deg(a.software_margin)} deg to the software limit; "
                f"{a.time_at_limit:.2f} s within 1 deg of the limit, {a.time_beyond_software:.2f} s beyond "
                "the software limit |"
            )
    for label, gap in knee.items():
        rows.append(
            f"| (b) platform_12_5, stepping up, knee 2-D vs 3-D ({label} IK) | > 15 deg, 2-D conservative "
            f"toward the lower limit | max abs = {_deg(gap.max_abs_difference)} deg ({gap.joint}, t = "
            f"{gap.t:.2f} s, q_2d - q_3d = {_deg(gap.difference)} deg); q_2d < q_3d in "
            f"{100 * gap.share_2d_below:.0f} % of the samples; 3-D IK: pelvis roll <= "
            f"{_deg(gap.pelvis_roll_max)} deg, pelvis yaw <= {_deg(gap.pelvis_yaw_max)} deg, hip roll <= "
            f"{_deg(gap.hip_roll_max)} deg, torso point within {1e3 * gap.torso_height_error_max:.1f} mm "
            f"of z_b; IK converged: {gap.converged} |"
        )
    for label in fast.planned_ratio:
        closed = (
            f"closed loop: on {fast.cost['on']:.1f} / {label} {fast.cost[label]:.1f} rad^2/s = "
            f"{fast.ratio[label]:.3f} ({fast.outcome['on']}, {fast.outcome[label]}); "
            if fast.cost
            else ""
        )
        rows.append(
            f"| (c) fast_walk, joint-velocity cost on / {label} | on lower | {closed}planned 3-D IK over the "
            f"steady steps {fast.window[0]:.2f}-{fast.window[1]:.2f} s: on {fast.planned_cost['on']:.1f} / "
            f"{label} {fast.planned_cost[label]:.1f} = {fast.planned_ratio[label]:.3f}; mean z_b on "
            f"{fast.mean_height['on']:.3f} m, {label} {fast.mean_height[label]:.3f} m |"
        )
    cosine = ", ".join(
        f"{label} {fast.cosine_r2[label]:.3f} ({1e3 * fast.cosine_amplitude[label]:.1f} mm)"
        for label in fast.cosine_r2
    )
    rows.append(f"| (c) fast_walk, z_b like a cosine | strongly resembles | R^2 (amplitude): {cosine} |")
    times = "; ".join(
        f"{1e3 * dt:g} ms: torso stage median {1e3 * a:.1f} / max {1e3 * b:.1f} ms"
        for dt, (a, b) in dt_exp.torso_time.items()
    )
    rows.append(
        f"| (d) podium, dt_exp 12 ms vs 1.5 ms | only slightly different | max abs(z_b difference) "
        f"{1e3 * dt_exp.max_abs_difference:.1f} mm at t = {dt_exp.t:.2f} s, rms "
        f"{1e3 * dt_exp.rms_difference:.1f} mm; {times} |"
    )
    rows += [
        "",
        "| scenario | torso stage median / max [ms] | optimizer median / max [ms] | cycles | capped |",
    ]
    rows.append("|---|---|---|---|---|")
    for name, b in budget.items():
        rows.append(
            f"| {name} | {1e3 * b['median']:.1f} / {1e3 * b['max']:.1f} | {1e3 * b['optimizer_median']:.1f}"
            f" / {1e3 * b['optimizer_max']:.1f} | {b['cycles']:.0f} | {b['capped']:.0f} |"
        )
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m lola_sim.findings [--no-closed-loop] [--out FILE.md]``: measure and print the findings
    (Markdown); with ``--out`` also write them as a report (``make docs`` copies it into the README)."""
    parser = argparse.ArgumentParser(prog="python -m lola_sim.findings", description=__doc__.splitlines()[0])
    parser.add_argument("--no-closed-loop", action="store_true", help="planner-only findings (seconds)")
    parser.add_argument("--out", metavar="FILE.md", type=Path, help="also write the report to this file")
    args = parser.parse_args(argv)
    closed = not args.no_closed_loop
    text = markdown(
        ankle_step_down() if closed else None,
        {label: knee_model_gap(ik_config=config) for label, config in KNEE_IK_VARIANTS.items()},
        fast_walk_cost(closed_loop=closed),
        dt_exp_difference(),
        torso_budget(shipped_names()),
    )
    sys.stdout.write(text + "\n")
    if args.out is not None:
        command = "python -m lola_sim.findings" + (" --no-closed-loop" if not closed else "")
        header = (
            "# lola-sim findings\n\n"
            f"- date: {datetime.now(UTC).isoformat(timespec='seconds')}\n"
            f"- command: `{command} --out {args.out}`\n"
            "- What each finding measures: the docstrings of lola_sim/findings.py; the discussion: "
            'docs/DESIGN_NOTES.md, "What the paper\'s findings look like here".\n\n'
        )
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(header + text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

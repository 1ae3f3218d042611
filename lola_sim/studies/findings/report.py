"""The findings report: each finding as a Markdown row, printed or written by python -m
lola_sim.studies.findings."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from datetime import UTC, datetime

import numpy as np

from lola_sim.arguments import output_file
from lola_sim.output_paths import check_output_file
from lola_sim.studies.findings.ankle import ankle_step_down
from lola_sim.studies.findings.fast_walk import FastWalkCost, fast_walk_cost
from lola_sim.studies.findings.knee import KNEE_IK_VARIANTS, KneeModelGap, LegLengths, knee_model_gap
from lola_sim.studies.findings.optimizer import DtExpDifference, dt_exp_difference, torso_budget
from lola_sim.world.scenario import shipped_names


def _deg(x: float) -> str:
    return f"{np.degrees(x):.1f}"


def _legs(legs: LegLengths) -> str:
    """Where the worst sample's knee gap comes from, and what the paper's gap would need (one sentence)."""
    mm = 1e3
    roll = (
        f"a pelvis roll of {_deg(legs.pelvis_roll_for_paper_gap)} deg (limit {_deg(legs.pelvis_roll_limit)})"
        if np.isfinite(legs.pelvis_roll_for_paper_gap)
        else "more than any pelvis roll gives"
    )

    def below(x: float, what: str) -> str:  # a signed distance as "N mm lower/higher"
        return f"{mm * abs(x):.1f} mm {'lower' if x >= 0.0 else 'higher'} {what}"

    return (
        f"There, hip-ankle distance 2-D {mm * legs.h_2d:.1f} mm, 3-D {mm * legs.h_3d:.1f} mm: the 3-D hip "
        f"{below(legs.hip_drop_3d - legs.hip_drop_2d, 'under the torso point than in 2-D')}, the torso point "
        f"{below(legs.torso_point_below_plan, 'than z_b')}, {mm * legs.lateral:.1f} mm lateral offset; "
        f"15 deg would need h {mm * legs.needed_for_paper_gap:.1f} mm shorter than in 2-D, {roll}"
    )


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
            f"of z_b; IK converged: {gap.converged}. {_legs(gap.legs)} |"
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


def main(argv: Sequence[str] | None = None, prog: str = "python -m lola_sim.studies.findings") -> int:
    """``lola-sim findings [--no-closed-loop] [--out FILE.md]``: measure and print the
    findings (Markdown); with ``--out`` also write them as a report (``make docs`` copies it into the
    README)."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("--no-closed-loop", action="store_true", help="planner-only findings (seconds)")
    parser.add_argument(
        "--out", metavar="FILE.md", type=output_file, help="also write the report to this file"
    )
    args = parser.parse_args(argv)
    check_output_file("--out", args.out)  # before the minutes of measuring, not after them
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
        command = prog + (" --no-closed-loop" if not closed else "")
        header = (
            "# lola-sim findings\n\n"
            f"- date: {datetime.now(UTC).isoformat(timespec='seconds')}\n"
            f"- command: `{command} --out {args.out}`\n"
            "- What each finding measures: the docstrings of lola_sim/studies/findings/; the discussion: "
            'docs/DESIGN_NOTES.md, "What the paper\'s findings look like here".\n\n'
        )
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(header + text + "\n")
    return 0

"""The bench's Markdown results table (``results.md``): one row per scenario x method run, from JSON rows."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

from lola_sim.result import RunResult, fall_text
from planners.robots import DEFAULT_ROBOT, leg_joint_names

#: Column headers of the results table, in order (units in brackets).
COLUMNS = (
    "scenario",
    "robot",
    "method",
    "outcome",
    "fall time [s]",
    "min leg joint-limit margin [deg] (joint)",
    "time at a limit [s] (joint)",
    "joint-velocity cost [rad^2/s]",
    "CoM error rms / max [mm]",
    "ZMP error rms / p99 / max [mm]",
    "planning median / max [ms]",
    "torso opt. median / max [ms]",
    "real-time factor",
)
NA = "n/a"


def _finite(*values: object) -> bool:
    return all(isinstance(v, int | float) and math.isfinite(v) for v in values)


def _pair(d: dict, keys: tuple[str, ...], scale: float, fmt: str) -> str:
    """``d``'s values at ``keys`` scaled, joined by " / "; n/a unless all are finite numbers."""
    values = [d.get(k) if isinstance(d, dict) else None for k in keys]
    if not _finite(*values):
        return NA
    return " / ".join(f"{scale * cast(float, v):{fmt}}" for v in values)


def _margin(result: RunResult) -> str:
    # the legs only: the arms stand 7 deg from their shoulder-roll limit in every run and would hide them
    legs = leg_joint_names(robot_of(result))
    margins = {k: v for k, v in result.joint_limit_margin.items() if k in legs and _finite(v)}
    if not margins:
        return NA
    joint = min(margins, key=lambda k: margins[k])
    return f"{math.degrees(margins[joint]):.1f} ({joint})"


def robot_of(result: RunResult) -> str:
    """The robot of a run (``config.robot``; results written before robots had names are Lola's)."""
    return str(result.config.get("robot", DEFAULT_ROBOT))


def _at_limit(result: RunResult) -> str:
    times = {k: v for k, v in result.time_at_limit.items() if _finite(v)}
    if not times:
        return NA
    total = sum(times.values())
    joint = max(times, key=lambda k: times[k])
    return f"{total:.3f}" + (f" ({joint})" if total > 0.0 else "")


def table_row(result: RunResult) -> tuple[str, ...]:
    """The cells of one run's row, in :data:`COLUMNS` order."""
    fall = f"{result.fall_time:.2f}" if result.fall_time is not None else "-"
    cost = f"{result.joint_velocity_cost:.1f}" if _finite(result.joint_velocity_cost) else NA
    rtf = f"{result.real_time_factor:.1f}" if _finite(result.real_time_factor) else NA
    return (
        result.scenario,
        robot_of(result),
        result.method,
        result.outcome,
        fall,
        _margin(result),
        _at_limit(result),
        cost,
        _pair(result.com_tracking_error, ("rms", "max"), 1e3, ".1f"),
        _pair(result.zmp_tracking_error, ("rms", "p99", "max"), 1e3, ".1f"),
        _pair(result.planning_time, ("median", "max"), 1e3, ".1f"),
        _pair(result.torso_optimization_time, ("median", "max"), 1e3, ".2f"),
        rtf,
    )


def results_markdown(
    results: Sequence[RunResult],
    *,
    command: str,
    date: str,
    runs_line: str,
    figures_md: str | None = None,
    sensor_noise: str = "ideal",
) -> str:
    """The whole ``results.md``: heading, the command line and date, the table, the failures, versions.

    Args:
        results: the runs, in table order.
        command: the exact command line that made them.
        date: when (ISO 8601).
        runs_line: the runs' line: how many, where they ran and their wall-clock time (or where from).
        figures_md: relative link to the figures' index, if there is one.
        sensor_noise: the sensor noise of the runs, as the report should name it.
    """
    lines = [
        "# lola-sim bench results",
        "",
        f"- date: {date}",
        f"- command: `{command}`",
        f"- runs: {runs_line}",
        f"- sensor noise: {sensor_noise}",
    ]
    bounded = [r for r in results if r.wall_clock_bounded]
    if bounded:
        capped = sum(r.capped_cycles for r in bounded)
        lines.append(
            f"- real-time mode (`--real-time`) in {len(bounded)} of {len(results)} run(s): the torso-height "
            f"search also stopped at its wall-clock cap, {capped} planning cycle(s) capped; these numbers "
            "depend on the machine's load"
        )
    if figures_md:
        lines.append(f"- figures: [{figures_md}]({figures_md})")
    lines += ["", "| " + " | ".join(COLUMNS) + " |", "|" + " --- |" * len(COLUMNS)]
    lines += ["| " + " | ".join(c.replace("|", "/") for c in table_row(r)) + " |" for r in results]
    methods = list(dict.fromkeys(r.method for r in results))
    robots = list(dict.fromkeys(robot_of(r) for r in results))
    for robot in robots:
        rows = [r for r in results if robot_of(r) == robot]
        counts = [
            f"{m} {sum(r.completed for r in rows if r.method == m)}/{sum(r.method == m for r in rows)}"
            for m in methods
            if any(r.method == m for r in rows)
        ]
        per = "" if robots == [DEFAULT_ROBOT] else f" ({robot})"
        lines += ["", f"Completed per method{per}: " + ", ".join(counts) + "."]
    failed = [r for r in results if not r.completed]
    if failed:
        lines += ["", "## Runs that did not complete", ""]
        for r in failed:
            first = r.message.strip().splitlines()[-1] if r.message.strip() else "(no message)"
            robot = "" if robot_of(r) == DEFAULT_ROBOT else f" ({robot_of(r)})"
            signs = (
                f"; first signs: {fall_text(r.extra['fall'])}"
                if isinstance(r.extra.get("fall"), dict)
                else ""
            )
            lines.append(f"- {r.scenario} x {r.method}{robot}: {r.outcome}: {first}{signs}")
    if results:
        versions = ", ".join(f"{k} {v}" for k, v in results[0].versions.items() if v is not None)
        lines += ["", f"Versions: {versions}."]
    lines += [
        "",
        "Margins are the legs' smallest distance to their hardware limits (negative: beyond; every joint's "
        "is in the run's JSON); time at a limit sums all joints within 1 deg "
        "of a hardware limit, the joint named is the one with the most. The joint-velocity cost integrates "
        "q_dot^T q_dot of all joints of the full 3-D model over the run.",
    ]
    return "\n".join(lines) + "\n"

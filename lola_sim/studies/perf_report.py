"""``perf.md``: the numbers of ``lola-sim perf`` as Markdown tables, each next to its DESIGN.md budget."""

from __future__ import annotations

import math
from datetime import datetime
from typing import cast

MIB = 1024.0 * 1024.0


def _factors(run: dict) -> str:
    """The real-time factors of all long runs, in run order (a single run: its own)."""
    factors = run.get("real_time_factor_runs") or [run["real_time_factor"]]
    return ", ".join(f"{f:.2f} x" if _finite(f) else "n/a" for f in factors)


def _ms(d: dict | None, keys: tuple[str, ...] = ("median", "max"), fmt: str = ".2f") -> str:
    if not isinstance(d, dict):
        return "n/a"
    values = [d.get(k) for k in keys]
    if any(not isinstance(v, int | float) or not math.isfinite(v) for v in values):
        return "n/a"
    return " / ".join(f"{1e3 * cast(float, v):{fmt}}" for v in values)


def _tick(d: dict | None) -> str:
    """Controller tick times: median / p99 / max when the run kept the 99th percentile [ms]."""
    keys = ("median", "p99", "max") if isinstance(d, dict) and "p99" in d else ("median", "max")
    return _ms(d, keys, fmt=".3f")


def _sections(sections: dict | None) -> str:
    """The median of each tick section [us], ``name value`` in the run's order."""
    if not sections:
        return "n/a"
    return ", ".join(
        f"{name} {1e6 * s['median']:.1f}" for name, s in sections.items() if _finite(s.get("median"))
    )


def _verdict(ok: bool) -> str:
    return "within" if ok else "**over**"


def _finite(v: object) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)


def _process_lines(data: dict) -> list[str]:
    """The whole-process table (``lola-sim perf``'s first measurement), or nothing when it was not run."""
    processes = data.get("processes") or {}
    rows = processes.get("rows") or []
    if not rows:
        return []
    b = data["budgets"]
    load = data.get("load_average")
    lines = [
        f"## Whole processes, timed from outside ({rows[0]['repeats']} run(s) each, median (min-max))",
        "",
        "Everything a user waits for: the interpreter, the imports, the compiled tick loaded (built ahead of "
        "time; `tick aot`, else Numba's JIT from its cache: `tick jit`), "
        "the scene, the walk, the files. The loop-only real-time factor is the result JSON's (the walk "
        "alone)."
        + (f" Load average at the start: {load[0]:.1f} on {data['cpu_count']} CPU(s)." if load else ""),
        "",
        "| command | wall [s] | CPU [s] | peak memory [MiB] | real-time factor, whole process / loop only "
        "| budget |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row in rows:
        wall, cpu, rss = row["wall"], row["cpu"], row["peak_rss"]
        factor, budget = "", ""
        if "sim_time" in row:
            factor = (
                f"{row['real_time_factor']:.1f} x / {row['loop_real_time_factor']:.1f} x "
                f"({row['sim_time']:.1f} s simulated, {row['outcome']}"
                + (f", tick {row['tick_build']})" if row.get("tick_build") else ")")
            )
            if "--record" not in row["command"]:
                mib = b["run_peak_memory_max"] / MIB
                ok = wall["median"] < b["run_wall_max"] and rss["median"] < b["run_peak_memory_max"]
                budget = f"< {b['run_wall_max']:g} s, < {mib:.0f} MiB: {_verdict(ok)}"
        elif row["name"] in ("--help", "scenarios") or row["name"].startswith("argument error"):
            budget = f"< {b['start_up_wall_max']:g} s: {_verdict(wall['median'] < b['start_up_wall_max'])}"
        lines.append(
            f"| `{row['command']}` | {wall['median']:.2f} ({wall['min']:.2f}-{wall['max']:.2f}) "
            f"| {cpu['median']:.2f} | {rss['median'] / MIB:.0f} | {factor} | {budget} |"
        )
    return [*lines, ""]


def perf_markdown(data: dict) -> str:
    """The report of :func:`lola_sim.studies.perf.run_perf`'s data (see ``perf.json`` for every number)."""
    b = data["budgets"]
    t_med, t_max = 1e3 * b["torso_optimization_median"], 1e3 * b["torso_optimization_max"]
    torso_budget = f"median < {t_med:g} ms, max < {t_max:g} ms"
    cycle_budget = f"median < {1e3 * b['planning_cycle_median']:g} ms"
    on_budget = b.get("planning_cycle_median_on")
    lines = [
        "# lola-sim perf",
        "",
        f"- date: {datetime.now().astimezone().isoformat(timespec='seconds')}",
        f"- command: `{data['command']}`",
        f"- machine: {data['cpu_count']} CPU(s); Python {data['versions'].get('python')}, "
        f"mujoco {data['versions'].get('mujoco')}, pin {data['versions'].get('pin')}",
        "- Numbers are wall-clock times on this machine, reported, never asserted.",
        "",
        *_process_lines(data),
        f"## Planning cycle, planner only ({data['planner']['scenario']}, "
        f"{data['planner']['repeats']} walk(s) per row)",
        "",
        f"Budgets (two-step horizon): torso optimization {torso_budget}; planning cycle {cycle_budget}"
        + (f"; with `on` (issue 14) median < {1e3 * on_budget:g} ms." if on_budget else "."),
        "",
        "| method | n_steps | planning cycle median / max [ms] | torso-height strategy median / max [ms] "
        "| cycles | budget (n_steps = 2) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row in data["planner"]["rows"]:
        verdict = ""
        if row["n_steps"] == 2:
            t, c = row["torso_optimization"], row["planning_cycle"]
            torso_ok = t["median"] < b["torso_optimization_median"] and t["max"] < b["torso_optimization_max"]
            verdict = (
                f"torso {_verdict(torso_ok)}, cycle {_verdict(c['median'] < b['planning_cycle_median'])}"
            )
            if row["method"] == "on" and on_budget:
                verdict += f"; < {1e3 * on_budget:g} ms: {_verdict(c['median'] < on_budget)}"
        failed = f" ({len(row['failures'])} stopped early)" if row["failures"] else ""
        lines.append(
            f"| {row['method']} | {row['n_steps']} | {_ms(row['planning_cycle'], fmt='.1f')} | "
            f"{_ms(row['torso_optimization'])} | {row['planning_cycle']['n']}{failed} | {verdict} |"
        )
    run = data["long_run"]
    rtf = run["real_time_factor"]
    rss, rss0 = run["rss_peak"] / MIB, run["rss_after_imports"] / MIB
    per_minute = run["recording_bytes_per_sim_minute"]
    lines += [
        "",
        f"## Long closed-loop run with recording ({run['scenario']}, {run['method']}, {run['outcome']})",
        "",
        f"Outcome: {run['outcome']}: {run['message']}",
        "",
        "| quantity | value | budget |",
        "| --- | --- | --- |",
        f"| simulated / wall-clock time | {run['sim_time']:.1f} s / {run['wall_time']:.1f} s | |",
        f"| real-time factor (median run; every run: {_factors(run)}) | {rtf:.2f} x | "
        f">= {b['real_time_factor_min']:g} x: "
        f"{_verdict(_finite(rtf) and rtf >= b['real_time_factor_min'])} |",
        f"| controller tick (sensors, estimator, controller; no MuJoCo step) median / (p99 /) max [ms] | "
        f"{_tick(run['controller_tick_time'])} | |",
        f"| tick sections, median [us] | {_sections(run.get('tick_sections'))} | |",
    ]
    reference = run.get("python_tick")
    if reference:
        r_rtf = reference["real_time_factor"]
        r_tick = _tick(reference["controller_tick_time"])
        lines += [
            f"| the same walk with the Python tick (the reference implementation; {reference['outcome']}): "
            f"real-time factor | {f'{r_rtf:.2f} x' if _finite(r_rtf) else 'n/a'} | |",
            f"| Python tick: controller tick median / (p99 /) max [ms] | {r_tick} | |",
            f"| Python tick: sections, median [us] | {_sections(reference.get('tick_sections'))} | |",
        ]
    lines += [
        f"| planning cycle median / max [ms] | {_ms(run['planning_cycle'], fmt='.1f')} | {cycle_budget} |",
        f"| torso-height strategy median / max [ms] | {_ms(run['torso_optimization'])} | {torso_budget} |",
        f"| peak resident memory (ru_maxrss) | {rss:.0f} MiB ({rss0:.0f} MiB after imports, run "
        f"+{rss - rss0:.0f} MiB) | |",
        f"| recording size | {run['recording_bytes'] / MIB:.1f} MiB, "
        + (f"{per_minute / MIB:.1f} MiB per simulated minute" if per_minute else "n/a")
        + " | |",
    ]
    if "bench" in data:
        lines += [
            "",
            f"## Bench runs ({data['bench']['folder']})",
            "",
            "| scenario | method | outcome | planning median / max [ms] | torso opt. median / max [ms] "
            "| controller tick median / (p99 /) max [ms] | real-time factor |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in data["bench"]["rows"]:
            rtf = f"{r['real_time_factor']:.1f}" if _finite(r["real_time_factor"]) else "n/a"
            lines.append(
                f"| {r['scenario']} | {r['method']} | {r['outcome']} | {_ms(r['planning_cycle'], fmt='.1f')} "
                f"| {_ms(r['torso_optimization'])} | {_tick(r['controller_tick_time'])} | {rtf} |"
            )
    return "\n".join(lines) + "\n"

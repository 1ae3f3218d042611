"""The speed map: which steady step lengths and step times each torso-height method walks without falling."""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from lola_sim.arguments import add_study_options, bounded, check_study_options, output_dir
from lola_sim.defaults import DEFAULT_METHODS
from lola_sim.output_paths import check_output_dir, write_text
from lola_sim.result import RunResult
from lola_sim.studies.bench import write_report
from lola_sim.studies.runner import Shard, Task, make_backend, run_study
from lola_sim.studies.sweep import walk_kind, walk_point
from lola_sim.world.scenario import MAX_LENGTH, MAX_REPEAT, STEP_TIME_RANGE, load_scenario, planned_steps
from planners.errors import ConfigError, LolaSimError, ScenarioError, WriteError
from planners.robot import describe_robot
from planners.torso import available_strategies

DEFAULT_LENGTHS = (0.35, 0.40, 0.45, 0.50, 0.55)
"""Steady step lengths L of the default map [m] (the legs reach 0.572 m: the loader refuses 0.6)."""
DEFAULT_STEP_TIMES = (0.6, 0.7, 0.8)
"""Steady step times T of the default map [s]."""
DEFAULT_OUT = Path("out/speed_map")
FIRST_STEP = (0.15, 0.8)
"""The first step from rest, as in ``fast_walk``: length [m], step time [s]."""
RAMP_GAIN = 0.1
"""Length added per ramp step [m] (``fast_walk``: 0.15, 0.25, 0.35, 0.45, then 0.5)."""
RAMP_TIME_RATE = 0.05
"""Smallest change of the step time per ramp step toward T [s] (larger when the ramp is too short)."""
SLOW_DOWN = ((0.35, None), (0.2, 0.75))
"""The steps after the steady ones, as in ``fast_walk``: length [m] (at most L), step time [s] (None: T)."""
COLORS = {"walked": "tab:green", "fell": "tab:red", "rejected": "lightgray", "other": "tab:orange"}


def _num(value: float) -> str:
    """``value`` with two decimals, or all its digits when two would merge it with a neighbour."""
    text = f"{value:.2f}"
    return text if float(text) == value else repr(value)


@dataclass(frozen=True)
class SpeedCell:
    """One cell: a flat walk from rest to ``steady_steps`` steps of ``length`` at ``step_time``, a stop."""

    length: float
    """Steady step length L [m] (the swing foot's advance past the stance foot)."""
    step_time: float
    """Steady step time T [s], mid double support to mid double support."""
    steady_steps: int = 6
    """Steps of L at T between the ramp and the slow-down."""

    @property
    def name(self) -> str:
        return f"speed_L{_num(self.length)}_T{_num(self.step_time)}"

    @property
    def speed(self) -> float:
        """Steady walking speed L / T [m/s]."""
        return self.length / self.step_time

    def commands(self) -> tuple[tuple[str, float, float], ...]:
        """(phase, length [m], step time [s]) of every commanded step; phases ``ramp``, ``steady``,
        ``slow-down`` (the planner adds the closing step)."""
        L, T, (l0, t0) = self.length, self.step_time, FIRST_STEP
        n = max(0, math.ceil((L - l0 - 1e-9) / RAMP_GAIN) - 1)  # ramp steps after the first, shorter than L
        rate = max(RAMP_TIME_RATE, abs(T - t0) / max(n, 1))  # T reached at the last ramp step at the latest
        steps = [
            ("ramp", l0 + k * RAMP_GAIN, t0 + max(-rate * k, min(rate * k, T - t0))) for k in range(n + 1)
        ]
        steps += [("steady", L, T)] * self.steady_steps + [("slow-down", x, t or T) for x, t in SLOW_DOWN]
        return tuple((phase, round(min(x, L), 6), round(t, 6)) for phase, x, t in steps)

    def toml(self) -> str:
        """The scenario file (``scenarios/README.md`` format), consecutive equal steps as one ``repeat``."""
        description = (
            f"Speed map: accelerate to {self.steady_steps} steps of {_num(self.length)} m at "
            f"{_num(self.step_time)} s ({self.speed:.2f} m/s), then slow down and stop"
        )
        lines = [f'description = "{description}"', "", "[walk]", 'first_swing = "left"']
        for (phase, length, t), group in itertools.groupby(self.commands()):
            repeat = len(list(group))
            lines += ["", f"[[walk.steps]]  # {phase}", *([f"repeat = {repeat}"] if repeat > 1 else [])]
            lines += [f"length = {length!r}", f"step_time = {t!r}"]
        return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class CellScenario:
    """A cell's scenario as written to its file and checked by the scenario loader."""

    cell: SpeedCell
    path: Path
    phases: tuple[tuple[str, float], ...]
    """(phase, end time [s]) of every planned step, closing step (``stop``, settling included) last."""
    rejected: str | None = None
    """Why the loader refused the file (e.g. a step beyond the legs' reach); such a cell is not run."""

    def phase_at(self, t: float) -> str:
        """The phase of the walk at simulated time ``t`` [s]."""
        return next((phase for phase, t_end in self.phases if t < t_end), "stop")


def write_scenarios(cells: Sequence[SpeedCell], folder: Path) -> list[CellScenario]:
    """Write every cell's TOML to ``folder/<name>.toml`` and load it (every field and foothold checked).

    Raises:
        ConfigError: two cells with the same name.
    """
    names = [c.name for c in cells]
    if len(set(names)) != len(names):
        raise ConfigError("speed map", "cells", f"repeated cells in {names}", "each (L, T) once")
    folder.mkdir(parents=True, exist_ok=True)
    robot, out = describe_robot(), []
    for cell in cells:
        path = folder / f"{cell.name}.toml"
        write_text(path, cell.toml())
        try:
            steps = planned_steps(load_scenario(path, robot), robot)
        except ScenarioError as exc:  # physically out of reach: a result of the map, not a bad input
            out.append(CellScenario(cell, path, (), f"{exc.field}: {exc.problem}"))
            continue
        phases = [phase for phase, _, _ in cell.commands()] + ["stop"]
        out.append(CellScenario(cell, path, tuple((p, s.t_end) for p, s in zip(phases, steps, strict=True))))
    return out


@dataclass(frozen=True)
class SpeedMap:
    """The cells of a map and their runs: ``rows`` maps (cell name, method) to a run (rejected: none)."""

    scenarios: tuple[CellScenario, ...]
    methods: tuple[str, ...]
    rows: Mapping[tuple[str, str], RunResult]

    def kind(self, scenario: CellScenario, method: str) -> str:
        """``walked``, ``fell``, ``rejected`` or ``other`` (error, plan failed, interrupted, not run)."""
        row = self.rows.get((scenario.cell.name, method))
        if scenario.rejected is not None or row is None:
            return "rejected" if scenario.rejected is not None else "other"
        return "walked" if row.completed else "fell" if row.outcome == "fell" else "other"

    def text(self, scenario: CellScenario, method: str) -> str:
        """``walked``, ``fell at X.X s (phase)``, ``rejected``, or the outcome (``error``, ...)."""
        kind, row = self.kind(scenario, method), self.rows.get((scenario.cell.name, method))
        if row is None or kind in ("walked", "rejected"):
            return "not run" if kind == "other" else kind
        if kind == "fell" and row.fall_time is not None:
            return f"fell at {row.fall_time:.1f} s ({scenario.phase_at(row.fall_time)})"
        return row.outcome.replace("_", " ")

    def summary(self, method: str) -> str:
        """How many cells ``method`` walked, and its fastest one."""
        walked = [s.cell for s in self.scenarios if self.kind(s, method) == "walked"]
        best = max(walked, key=lambda c: c.speed, default=None)
        fastest = f"{best.speed:.2f} m/s ({best.name})" if best else "-"
        return f"{method}: walked {len(walked)}/{len(self.scenarios)}, fastest {fastest}"


def speed_map_markdown(speed_map: SpeedMap, *, command: str, date: str, wall_time: float) -> str:
    """The whole ``speed_map.md``: header, the table (a column per method), the fastest speeds, rejections."""
    steady = "/".join(map(str, sorted({s.cell.steady_steps for s in speed_map.scenarios})))
    methods = speed_map.methods
    lines = [
        "# lola-sim speed map",
        "",
        f"- date: {date}",
        f"- command: `{command}`",
        f"- runs: {len(speed_map.rows)} (JSON in runs/, table in results.md), "
        + (f"wall time {wall_time:.0f} s" if math.isfinite(wall_time) else "merged from several folders"),
        "- each cell: a closed-loop MuJoCo walk on flat ground from rest: 0.15 m at 0.8 s, then 0.1 m longer "
        f"per step with the step time moving toward T (at most L), steady steps of L at T: {steady}, "
        "then min(0.35 m, L) at T and min(0.2 m, L) at 0.75 s, the closing step and 1 s standing (the files "
        "are in scenarios/); speed L/T is the steady walking speed",
        "- walked: the run completed; fell at X.X s (phase): simulated time of the fall and the phase of the "
        "walk it fell in (ramp, steady, slow-down, stop); error / plan failed / interrupted: see the run's "
        "JSON; rejected: the scenario loader refused the steps (not run, reasons below)",
        "",
        "| L [m] | T [s] | speed L/T [m/s] | " + " | ".join(methods) + " |",
        "|" + " --- |" * (3 + len(methods)),
    ]
    for s in speed_map.scenarios:
        head = [_num(s.cell.length), _num(s.cell.step_time), f"{s.cell.speed:.2f}"]
        lines.append("| " + " | ".join(head + [speed_map.text(s, m) for m in methods]) + " |")
    lines += ["", "Per method:", ""] + [f"- {speed_map.summary(m)}" for m in methods]
    lines += ["", "![speed map: walked or fell, per method and cell](speed_map.png)"]
    rejected = [s for s in speed_map.scenarios if s.rejected is not None]
    if rejected:
        lines += ["", "## Rejected cells", ""] + [f"- {s.cell.name}: {s.rejected}" for s in rejected]
    return "\n".join(lines) + "\n"


def speed_map_figure(speed_map: SpeedMap, path: Path) -> Path:
    """One panel per method: step length x step time, each cell coloured by outcome, its speed printed."""
    import matplotlib

    matplotlib.use("Agg")  # headless: files only
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    lengths = sorted({s.cell.length for s in speed_map.scenarios})
    times = sorted({s.cell.step_time for s in speed_map.scenarios})
    n = len(speed_map.methods)
    size = (max(6.5, 1.2 + 0.8 * len(lengths) * n), 1.8 + 0.6 * len(times))
    fig, axes = plt.subplots(1, n, figsize=size, squeeze=False, sharey=True)
    for ax, method in zip(axes[0], speed_map.methods, strict=True):
        for s in speed_map.scenarios:
            kind, row = speed_map.kind(s, method), speed_map.rows.get((s.cell.name, method))
            x, y = lengths.index(s.cell.length), times.index(s.cell.step_time)
            ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor=COLORS[kind], edgecolor="white"))
            note = ""
            if kind == "fell" and row is not None and row.fall_time is not None:
                note = f"\nfell {row.fall_time:.1f} s"
            ax.text(x, y, f"{s.cell.speed:.2f} m/s{note}", ha="center", va="center", fontsize=7)
        ax.set(xlim=(-0.5, len(lengths) - 0.5), ylim=(-0.5, len(times) - 0.5), xlabel="step length L [m]")
        ax.set_xticks(range(len(lengths)), [_num(v) for v in lengths])
        ax.set_yticks(range(len(times)), [_num(v) for v in times])
        ax.set_title(speed_map.summary(method).split(",")[0], fontsize=9)
    axes[0][0].set_ylabel("step time T [s]")
    fig.suptitle("Speed map: closed-loop walks from rest to steps of L at T and back; speed L/T per cell")
    handles = [Patch(color=c, label={"other": "error / plan failed"}.get(k, k)) for k, c in COLORS.items()]
    fig.legend(handles=handles, loc="lower center", ncol=len(COLORS), fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 0.95))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _title(task: Task) -> str:
    return f"{task.point['scenario']} x {task.point['method']}"


#: The kind of a speed-map folder: its runs' rows in ``runs/`` (RunResult JSON, no recordings).
KIND = dataclasses.replace(walk_kind("speed-map", "runs", title=_title), union_settings=("cells", "methods"))


def _rows(rows: Mapping[str, dict]) -> dict[tuple[str, str], RunResult]:
    results = (RunResult.from_dict(data, key) for key, data in rows.items())
    return {(r.scenario, r.method): r for r in results}


def _write(
    scenarios: Sequence[CellScenario],
    methods: Sequence[str],
    rows,
    out: Path,
    command: str,
    runs_line: str,
    wall_time: float,
) -> tuple[Path, Path]:
    """``results.md`` (the runs' table), ``speed_map.md`` and ``speed_map.png`` of the map's rows."""
    ordered = [rows[s.cell.name, m] for s in scenarios for m in methods if (s.cell.name, m) in rows]
    settings = {"figures": False, "sensor_noise": "ideal", "noise_seed": 0}
    write_report(out, ordered, settings, command=command, runs_line=runs_line)
    speed_map = SpeedMap(tuple(scenarios), tuple(methods), rows)
    date = datetime.now().astimezone().isoformat(timespec="seconds")
    md = out / "speed_map.md"
    write_text(md, speed_map_markdown(speed_map, command=command, date=date, wall_time=wall_time))
    return md, speed_map_figure(speed_map, out / "speed_map.png")


def run_speed_map(
    cells: Sequence[SpeedCell],
    methods: Sequence[str],
    out: Path,
    jobs: int | None,
    command: str,
    *,
    backend: str = "pool",
    address: str | None = None,
    shard: str | None = None,
    rerun: bool = False,
) -> tuple[Path, Path]:
    """Write the cells' scenarios, walk the feasible ones with every method (the study runner; JSON rows
    only; rows ``out`` holds from before are kept unless ``rerun``), then write ``speed_map.md`` and
    ``speed_map.png``; returns their paths."""
    t0 = time.perf_counter()
    scenarios = write_scenarios(cells, out / "scenarios")
    tasks = [
        Task(f"{s.cell.name}__{m}", walk_point(s.path, m))
        for s in scenarios
        if s.rejected is None
        for m in methods
    ]
    settings = {"cells": [[c.length, c.step_time, c.steady_steps] for c in cells], "methods": list(methods)}
    part = None if shard is None else Shard.parse(shard)
    study = run_study(
        KIND, tasks, out, settings=settings, backend=make_backend(backend, jobs, address), shard=part,
        command=command, rerun=rerun,
    )  # fmt: skip
    kept = f", {len(study.kept)} kept from an earlier run" if study.kept else ""
    runs_line = (
        f"{len(study.rows)}{kept}; {len(study.ran)} walked now on {study.workers} {backend} worker(s), "
        f"wall time {study.wall_time:.1f} s"
    )
    return _write(scenarios, methods, _rows(study.rows), out, command, runs_line, time.perf_counter() - t0)


def report_merged(out: Path, manifest: dict, rows: Mapping[str, dict], command: str, sources: str):
    """The map of a merged speed-map folder (:mod:`lola_sim.studies.merge`): the scenarios written again
    from the cells, the table and the figure from the joined rows."""
    cells = [SpeedCell(length, t, n) for length, t, n in manifest["settings"]["cells"]]
    scenarios = write_scenarios(cells, out / "scenarios")
    line = f"{len(rows)} of {len(manifest['tasks'])}, merged from {sources}"
    methods = manifest["settings"]["methods"]
    return list(_write(scenarios, methods, _rows(rows), out, command, line, math.nan))


def _parser(prog: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=__doc__)
    methods, (t_min, t_max) = available_strategies(), STEP_TIME_RANGE
    lists = (  # flag, metavar, convert, ok, allowed, default, what
        ("--lengths", "L", float, lambda v: 0.0 < v <= MAX_LENGTH, f"a number in (0, {MAX_LENGTH}] m",
         DEFAULT_LENGTHS, "steady step lengths [m]"),
        ("--step-times", "T", float, lambda v: t_min <= v <= t_max, f"a number in [{t_min}, {t_max}] s",
         DEFAULT_STEP_TIMES, "steady step times [s]"),
        ("--methods", "METHOD", str, lambda m: m in methods, f"one of {', '.join(methods)}",
         DEFAULT_METHODS, "torso-height methods"),
    )  # fmt: skip
    for flag, metavar, convert, ok, allowed, default, what in lists:
        text = f"{what}, each {allowed} (default: {' '.join(map(str, default))})"
        p.add_argument(flag, nargs="+", metavar=metavar, type=bounded(convert, ok, allowed),
                       default=list(default), help=text)  # fmt: skip
    steady = bounded(int, lambda n: 1 <= n <= MAX_REPEAT, f"an integer in 1 .. {MAX_REPEAT}")
    p.add_argument("--steady-steps", metavar="N", type=steady, default=6, help="steps of L at T (default: 6)")
    add_study_options(p, "on 2 CPUs 2 from 6 runs on, else 1; more CPUs: 1 per 4 runs; Ray: every CPU")
    p.add_argument(
        "--out", metavar="DIR", type=output_dir, default=DEFAULT_OUT, help=f"default: {DEFAULT_OUT}"
    )
    return p


def main(argv: Sequence[str] | None = None, prog: str = "python -m lola_sim.studies.speed_map") -> int:
    """``lola-sim speed-map``. Exit status: 0 the map ran (falls are results), 1 interrupted, 2 bad
    arguments or input."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser(prog)
    try:
        args = parser.parse_args(argv)
        check_study_options(parser, args)
    except SystemExit as exc:  # argparse exits 2 on bad arguments, 0 on --help
        return exc.code if isinstance(exc.code, int) else 2
    cells = [
        SpeedCell(length, t, args.steady_steps)
        for length in dict.fromkeys(args.lengths)
        for t in dict.fromkeys(args.step_times)
    ]
    command = shlex.join([*prog.split(), *argv])
    methods = list(dict.fromkeys(args.methods))
    try:
        check_output_dir("--out", args.out)  # a file there: one line, not a traceback from the first write
        md, png = run_speed_map(
            cells, methods, args.out, args.jobs, command, backend=args.backend, address=args.address,
            shard=args.shard, rerun=args.rerun,
        )  # fmt: skip
    except WriteError as exc:  # a full disk: exit 3, as the command line's own writes
        print(f"speed_map: error: {exc}", file=sys.stderr)
        return 3
    except LolaSimError as exc:
        print(f"speed_map: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("speed_map: interrupted", file=sys.stderr)
        return 1
    print(md.read_text(encoding="utf-8"))
    print(f"map: {md}, {png}  (scenarios, JSON rows and results.md in {args.out})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

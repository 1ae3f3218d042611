"""The push map: the largest push on the upper body each torso-height method survives, found by bisection."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import shlex
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from lola_sim.arguments import add_study_options, bounded, check_study_options, output_dir, positive_int
from lola_sim.defaults import DEFAULT_METHODS
from lola_sim.output_paths import check_output_dir, write_text
from lola_sim.simulation.runner import RunConfig, run
from lola_sim.studies.runner import Row, Shard, StudyKind, Task, make_backend, run_study
from lola_sim.studies.sweep import code_digest
from lola_sim.world.disturbance import DIRECTIONS, push
from lola_sim.world.scenario import load_scenario, scenario_from_text
from planners.errors import LolaSimError, WriteError
from planners.torso import available_strategies

DEFAULT_OUT = Path("out/push_map")


@dataclass(frozen=True)
class Trial:
    """One closed-loop run with a push of ``force``."""

    force: float
    """Push force [N]."""
    outcome: str
    """The run's outcome (``lola_sim.result.OUTCOMES``); survived: ``completed``."""
    fall_time: float | None = None
    """Simulated time of the fall [s], ``None`` when it did not fall."""

    @property
    def survived(self) -> bool:
        return self.outcome == "completed"

    def text(self) -> str:
        fall = f" at {self.fall_time:.2f} s" if self.fall_time is not None else ""
        return f"{self.force:.1f} N {self.outcome.replace('_', ' ')}{fall}"


@dataclass(frozen=True)
class Bracket:
    """The trials of one bisection, in the order they ran."""

    trials: tuple[Trial, ...]

    @property
    def survived(self) -> float | None:
        """The largest force survived [N]; ``None``: even the lowest force fell."""
        return max((t.force for t in self.trials if t.survived), default=None)

    @property
    def fell(self) -> float | None:
        """The smallest force not survived [N]; ``None``: even the highest force was survived."""
        return min((t.force for t in self.trials if not t.survived), default=None)

    def text(self, duration: float) -> str:
        """``survived F N (I N s), fell at F2 N``, ``falls unpushed`` or ``>= F N (I N s)``; the impulse
        I = F x ``duration`` [s]; a non-fall failure says its outcome (``error at F2 N``)."""
        low, high = self.survived, self.fell
        if low is None:
            first = self.trials[0].outcome if self.trials else "not run"
            return "falls unpushed" if first == "fell" else f"{first.replace('_', ' ')} unpushed"
        if high is None:
            return f">= {low:.1f} N ({low * duration:.2f} N s)"
        how = next(t.outcome for t in self.trials if t.force == high).replace("_", " ")
        return f"survived {low:.1f} N ({low * duration:.2f} N s), {how} at {high:.1f} N"


def bisect_push(trial: Callable[[float], Trial], high: float, trials: int, low: float = 0.0) -> Bracket:
    """Try ``low`` [N] (stop if it falls), then ``high`` [N] (stop if it is survived), then halve the
    bracket [survived, fell] ``trials`` times: its width ends at (high - low) / 2**trials."""
    done = [trial(low)]
    if done[0].survived:
        done.append(trial(high))
    if len(done) == 2 and not done[1].survived:
        for _ in range(trials):
            done.append(trial(0.5 * (low + high)))
            low, high = (done[-1].force, high) if done[-1].survived else (low, done[-1].force)
    return Bracket(tuple(done))


@dataclass(frozen=True)
class PushSettings:
    """The push and the search that every cell of a map shares (plain, picklable data)."""

    scenario: str
    """A shipped scenario name or a scenario file."""
    at: float
    """Push start [s]."""
    duration: float
    """Push length [s]."""
    high: float
    """The highest force tried [N]."""
    trials: int
    """Halvings after the checks at 0 N and ``high``."""
    max_sim_time: float | None = None
    """Where each trial stops [s]; ``None``: at the scenario's end (closing step and settling included). A
    run cut here counts as ``completed`` (``simulation.run``), so a cut must leave time for the fall. On
    flat_walk, push at 3.0 s for 0.1 s: 400 N fells every method 0.9-1.5 s after the push's end, a force
    just above the largest survived up to 6.7 s after it (nishiwaki forward 212.5 N: at 9.77 s of 11.32 s);
    cut at at + duration + 3 s, 11 of the 16 default cells read 12.5-62.5 N higher than with whole runs."""


@dataclass(frozen=True)
class PushCell:
    """A method x direction cell: its bracket, or why its bisection raised."""

    method: str
    direction: str
    bracket: Bracket
    wall_time: float = math.nan
    """Wall-clock time of the bisection [s]."""
    error: str | None = None

    def text(self, duration: float) -> str:
        return f"error: {self.error}" if self.error else self.bracket.text(duration)


def bisect_cell(settings: PushSettings, method: str, direction: str, scenario=None) -> PushCell:
    """The whole bisection of one (method, direction) (``scenario``: the loaded one, else by name)."""
    t0, s = time.perf_counter(), settings
    scenario = scenario or load_scenario(settings.scenario)

    def trial(force: float) -> Trial:
        hook = push(force, direction, s.at, s.duration)  # on the upper body, world frame
        r = run(RunConfig(scenario, method, max_sim_time=s.max_sim_time, on_tick=hook))
        return Trial(force, r.outcome, r.fall_time)

    return PushCell(method, direction, bisect_push(trial, s.high, s.trials), time.perf_counter() - t0)


def cell_point(settings: PushSettings, method: str, direction: str) -> dict:
    """A bisection's point for the study runner: settings, cell, the scenario file's text, the code."""
    scenario = load_scenario(settings.scenario)
    text = scenario.path.read_text(encoding="utf-8-sig")
    return {**dataclasses.asdict(settings), "scenario_path": str(scenario.path), "scenario_toml": text,
            "method": method, "direction": direction, "code": code_digest()}  # fmt: skip


def bisect_task(point: Mapping) -> Row:
    """Worker: the bisection of a point (:func:`cell_point`) as a row."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    fields = {f.name for f in dataclasses.fields(PushSettings)}
    settings = PushSettings(**{k: v for k, v in point.items() if k in fields})
    scenario = scenario_from_text(point["scenario_toml"], point["scenario_path"])
    return Row(cell_data(bisect_cell(settings, point["method"], point["direction"], scenario)))


def cell_data(cell: PushCell) -> dict:
    """A cell as a row's JSON (its trials as ``[force N, outcome, fall time s or null]``)."""
    trials = [[t.force, t.outcome, t.fall_time] for t in cell.bracket.trials]
    wall = cell.wall_time if math.isfinite(cell.wall_time) else None
    return {"method": cell.method, "direction": cell.direction, "trials": trials, "wall_time": wall,
            "error": cell.error}  # fmt: skip


def cell_of(data: Mapping) -> PushCell:
    """The cell of a row's JSON (:func:`cell_data`)."""
    bracket = Bracket(tuple(Trial(f, outcome, fall) for f, outcome, fall in data["trials"]))
    wall = math.nan if data.get("wall_time") is None else data["wall_time"]
    return PushCell(data["method"], data["direction"], bracket, wall, data.get("error"))


def _final(data: Mapping) -> bool:
    """A bisection that Ctrl-C cut short runs again on resume."""
    return not data.get("error") and all(outcome != "interrupted" for _, outcome, _ in data["trials"])


def _failed(task: Task, message: str) -> Row:
    p = task.point
    return Row(cell_data(PushCell(p["method"], p["direction"], Bracket(()), error=message)))


#: The kind of a push-map folder: one row per bisection, ``cells/<method>__<direction>.json``.
KIND = StudyKind(
    name="push-map",
    work=bisect_task,
    rows_dir="cells",
    final=_final,
    failed=_failed,
    label=lambda data: cell_of(data).text(0.1).split(" (")[0],
    title=lambda task: f"{task.point['method']} x {task.point['direction']}",
    union_settings=("methods", "directions"),
)


def _grid(cells: Sequence[PushCell]) -> tuple[list[str], list[str], dict[tuple[str, str], PushCell]]:
    """The methods and directions of ``cells`` in their order, and the cells by (method, direction)."""
    methods, directions = dict.fromkeys(c.method for c in cells), dict.fromkeys(c.direction for c in cells)
    return list(methods), list(directions), {(c.method, c.direction): c for c in cells}


def push_map_markdown(
    cells: Sequence[PushCell], settings: PushSettings, *, command: str, date: str, wall_time: float
) -> str:
    """The whole ``push_map.md``: header, what a cell means, the table (rows method, columns direction) and
    every cell's trials."""
    methods, directions, by = _grid(cells)
    runs, task, d = sum(len(c.bracket.trials) for c in cells), settings, settings.duration
    stop = "to the scenario's end" if task.max_sim_time is None else f"stopped at t = {task.max_sim_time:g} s"
    lines = [
        "# lola-sim push map",
        "",
        f"- date: {date}",
        f"- command: `{command}`",
        f"- scenario {task.scenario}: a force on the upper body along a world axis (forward +x, left +y) "
        f"from t = {task.at} s for {d} s (`lola_sim.world.disturbance.push`); the controller sees only its "
        "sensors",
        f"- {len(cells)} bisections, {runs} closed-loop runs, each {stop} (a run not fallen by then counts "
        f"as survived); wall time {wall_time:.0f} s",
        f"- a cell: 0 N is tried first (`falls unpushed`: the walk fell without a push), then {task.high} N "
        f"(`>= {task.high} N`: survived that too), then {task.trials} halvings of the bracket; `survived F N "
        f"(I N s), fell at F2 N`: the largest force survived, its impulse F x {d} s, and the smallest force "
        f"that fell (F2 - F = {task.high / 2**task.trials:g} N); survived = the run completed",
        "",
        "| method | " + " | ".join(directions) + " |",
        "|" + " --- |" * (1 + len(directions)),
    ]
    for m in methods:
        texts = [by[m, x].text(d) if (m, x) in by else "not run" for x in directions]
        lines.append(f"| {m} | " + " | ".join(texts) + " |")
    lines += ["", "![push map: largest push survived per method and direction](push_map.png)", ""]
    lines += ["## Trials per cell", "", "In the order they ran (fall times are simulated times).", ""]
    for c in cells:
        trials = "; ".join(t.text() for t in c.bracket.trials) or c.error
        lines.append(f"- {c.method} x {c.direction} ({c.wall_time:.0f} s): {trials}")
    return "\n".join(lines) + "\n"


def push_map_figure(cells: Sequence[PushCell], settings: PushSettings, path: Path) -> Path:
    """Grouped bars: per direction one bar per method up to the largest force survived, the error bar up
    to the smallest force that fell; ``≥`` above a bar: it survived ``high``; ``falls unpushed``: 0 N."""
    import matplotlib

    matplotlib.use("Agg")  # headless: files only
    import matplotlib.pyplot as plt

    (methods, directions, by), task, d = _grid(cells), settings, settings.duration
    width = 0.8 / len(methods)
    fig, ax = plt.subplots(figsize=(max(6.5, 1.2 + 0.5 * len(methods) * len(directions)), 4.2))
    for k, m in enumerate(methods):
        xs = [i + (k - (len(methods) - 1) / 2) * width for i in range(len(directions))]
        brackets = [by[m, x].bracket if (m, x) in by else Bracket(()) for x in directions]
        low = [b.survived or 0.0 for b in brackets]
        up = [
            b.fell - b.survived if b.survived is not None and b.fell is not None else math.nan
            for b in brackets
        ]
        ax.bar(xs, low, width, yerr=[[0.0] * len(xs), up], capsize=3, label=m)
        for x, b, h in zip(xs, brackets, low, strict=True):
            mark = "falls\nunpushed" if b.survived is None else "≥" if b.fell is None else ""
            ax.text(x, h + 0.01 * task.high, mark, ha="center", va="bottom", fontsize=7)
    ax.set_xticks(range(len(directions)), directions)
    ax.set_xlabel("push direction (world frame)")
    ax.set(ylabel="largest push survived [N]", ylim=(0, 1.1 * task.high))

    def impulse(force: Any) -> Any:  # force [N] (arrays from matplotlib) -> impulse [N s] of a d-second push
        return force * d

    def force(impulse: Any) -> Any:
        return impulse / d

    ax.secondary_yaxis("right", functions=(impulse, force)).set_ylabel("impulse [N s]")
    ax.set_title(f"Push map: {task.scenario}, push on the upper body at t = {task.at} s for {d} s\nbar: "
                 "largest force survived, error bar: up to the smallest that fell", fontsize=9)  # fmt: skip
    ax.legend(title="torso height", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _write(cells: Sequence[PushCell], settings: PushSettings, out: Path, command: str, wall: float):
    date = datetime.now().astimezone().isoformat(timespec="seconds")
    out.mkdir(parents=True, exist_ok=True)
    md = out / "push_map.md"
    write_text(md, push_map_markdown(cells, settings, command=command, date=date, wall_time=wall))
    return md, push_map_figure(cells, settings, out / "push_map.png")


def run_push_map(
    settings: PushSettings,
    cells: Sequence[tuple[str, str]],
    out: Path,
    jobs: int | None,
    command: str,
    *,
    backend: str = "pool",
    address: str | None = None,
    shard: str | None = None,
    rerun: bool = False,
) -> tuple[Path, Path]:
    """Bisect every (method, direction) of ``cells`` as one task of the study runner (a bisection's trials
    run in order in one worker; bisections ``out/cells/`` holds from before are kept unless ``rerun``),
    then write ``push_map.md`` and ``push_map.png``; returns their paths."""
    t0 = time.perf_counter()
    tasks = [Task(f"{m}__{x}", cell_point(settings, m, x)) for m, x in cells]
    grid = {**dataclasses.asdict(settings), "methods": list(dict.fromkeys(m for m, _ in cells)),
            "directions": list(dict.fromkeys(x for _, x in cells))}  # fmt: skip
    study = run_study(
        KIND, tasks, out, settings=grid, backend=make_backend(backend, jobs or os.cpu_count(), address),
        shard=None if shard is None else Shard.parse(shard), command=command, rerun=rerun,
    )  # fmt: skip
    done = [cell_of(data) for data in study.rows.values()]
    return _write(done, settings, out, command, time.perf_counter() - t0)


def report_merged(out: Path, manifest: dict, rows: Mapping[str, dict], command: str, sources: str):
    """The map of a merged push-map folder (:mod:`lola_sim.studies.merge`)."""
    grid = manifest["settings"]
    settings = PushSettings(**{f.name: grid[f.name] for f in dataclasses.fields(PushSettings)})
    by = {(c.method, c.direction): c for c in map(cell_of, rows.values())}
    order = [by[m, x] for m in grid["methods"] for x in grid["directions"] if (m, x) in by]
    return list(_write(order, settings, out, command, math.nan))


def _parser(prog: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=__doc__)
    methods, directions = available_strategies(), sorted(DIRECTIONS)
    method = bounded(str, lambda m: m in methods, f"one of {', '.join(methods)}")
    direction = bounded(str, lambda x: x in DIRECTIONS, f"one of {', '.join(directions)}")
    at = bounded(float, lambda v: 0.0 <= v < math.inf, "a number >= 0 s")
    seconds = bounded(float, lambda v: 0.0 < v < math.inf, "a positive number of seconds")
    newtons = bounded(float, lambda v: 0.0 < v < math.inf, "a positive number of newtons")
    p.add_argument("--scenario", default="flat_walk", help="a shipped scenario or a .toml file (flat_walk)")
    p.add_argument("--methods", nargs="+", metavar="METHOD", type=method, default=list(DEFAULT_METHODS),
                   help=f"torso-height methods (default: {' '.join(DEFAULT_METHODS)})")  # fmt: skip
    p.add_argument("--directions", nargs="+", metavar="DIRECTION", type=direction, default=list(DIRECTIONS),
                   help=f"push directions, world frame (default: {' '.join(DIRECTIONS)})")  # fmt: skip
    p.add_argument("--at", metavar="SECONDS", type=at, default=3.0, help="push start [s] (default: 3.0)")
    p.add_argument("--duration", metavar="SECONDS", type=seconds, default=0.1, help="push length [s] (0.1)")
    p.add_argument("--high", metavar="NEWTONS", type=newtons, default=400.0, help="highest force [N] (400)")
    p.add_argument("--trials", metavar="N", type=positive_int, default=5, help="halvings (default: 5)")
    p.add_argument("--max-sim-time", metavar="SECONDS", type=seconds,
                   help="where each trial stops [s] (default: the scenario's end)")  # fmt: skip
    add_study_options(p, "CPU count; Ray: every CPU")
    p.add_argument(
        "--out", metavar="DIR", type=output_dir, default=DEFAULT_OUT, help=f"default: {DEFAULT_OUT}"
    )
    return p


def main(argv: Sequence[str] | None = None, prog: str = "python -m lola_sim.studies.push_map") -> int:
    """``lola-sim push-map``. Exit status: 0 the map ran (falls are results), 1 interrupted, 2 bad
    arguments or input."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser(prog)
    try:
        args = parser.parse_args(argv)
        check_study_options(parser, args)
        end = args.at + args.duration
        if args.max_sim_time is not None and args.max_sim_time <= end:
            parser.error(f"argument --max-sim-time: expected a time after the push's end {end:g} s")
        load_scenario(args.scenario)  # a bad name or file stops here, before any worker starts
    except SystemExit as exc:  # argparse exits 2 on bad arguments, 0 on --help
        return exc.code if isinstance(exc.code, int) else 2
    except LolaSimError as exc:
        print(f"push_map: error: argument --scenario: {exc}", file=sys.stderr)
        return 2
    settings = PushSettings(args.scenario, args.at, args.duration, args.high, args.trials, args.max_sim_time)
    cells = [(m, x) for m in dict.fromkeys(args.methods) for x in dict.fromkeys(args.directions)]
    command = shlex.join([*prog.split(), *argv])
    try:
        check_output_dir("--out", args.out)  # a file there: one line, not a traceback from the first write
        md, png = run_push_map(
            settings, cells, args.out, args.jobs, command, backend=args.backend, address=args.address,
            shard=args.shard, rerun=args.rerun,
        )  # fmt: skip
    except WriteError as exc:  # a full disk: exit 3, as the command line's own writes
        print(f"push_map: error: {exc}", file=sys.stderr)
        return 3
    except LolaSimError as exc:
        print(f"push_map: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("push_map: interrupted", file=sys.stderr)
        return 1
    print(md.read_text(encoding="utf-8"))
    print(f"map: {md}, {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

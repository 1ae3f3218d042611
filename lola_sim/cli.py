"""The ``lola-sim`` command line: scenarios, run, demo, bench, figures, perf, render, view.

Exit status: 0 the run (every bench run) completed; 1 the robot fell, the plan failed or the run was
interrupted (the result file and the recording are still written); 2 bad input (arguments, scenario file,
method name) or no display for ``view``, with the message on stderr and no traceback.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from planners.errors import ConfigError, LolaSimError, UnknownMethod
from planners.torso import available_strategies

from .scenario import list_scenarios, load_scenario
from .sensors import NOISE_LEVELS, SensorNoise

EXIT_COMPLETED = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2

#: Where ``lola-sim demo`` writes by default (the Makefile's ``make demo``).
DEMO_DIR = Path("out/demo")
DEMO_SCENARIO = "flat_walk"


@dataclass(frozen=True)
class RunCommand:
    """What ``lola-sim run`` was asked to do (the parsed command line)."""

    scenario: str
    """A shipped scenario name or the path of a scenario file."""
    torso_height: str = "constant"
    """Torso-height method, a name from ``planners.torso.available_strategies()``."""
    record: Path | None = None
    """Rerun recording (.rrd) to write; ``None``: no recording."""
    json: Path | None = None
    """Result JSON to write; ``None``: ``out/runs/<scenario>-<method>.json``."""
    max_steps: int | None = None
    """Walk only the first N commanded steps; ``None``: all."""
    n_steps: int = 2
    """Planning horizon [steps]."""
    max_sim_time: float | None = None
    """Stop at this simulated time [s]; ``None``: when the walk is over."""
    torso_options: tuple[tuple[str, object], ...] = ()
    """Options of the torso-height method as (field, value) pairs (``--torso-option w_floor=1e4``)."""
    sensor_noise: str = "ideal"
    """``ideal`` or ``moderate`` (``lola_sim.sensors.SensorNoise.moderate``)."""
    noise_seed: int = 0
    """Seed of the sensor noise."""


def run(command: RunCommand, out: TextIO | None = None) -> int:
    """Load the scenario, walk it in closed loop, write the result JSON and print the summary.

    Returns:
        :data:`EXIT_COMPLETED` or :data:`EXIT_FAILED` (fell, plan failed, interrupted).

    Raises:
        UnknownScenario: no such scenario.
        ScenarioError: the scenario file is broken.
        UnknownMethod: no such torso-height method.
        ConfigError: a torso option given twice, or not a field of the method (with its allowed values).
        LolaSimError: any other bad configuration (from ``RunConfig``) or an unbuildable scene.
    """
    out = sys.stdout if out is None else out
    keys = [key for key, _ in command.torso_options]
    twice = sorted({key for key in keys if keys.count(key) > 1})
    if twice:
        raise ConfigError("--torso-option", ", ".join(twice), "given more than once", "each option once")
    scenario = load_scenario(command.scenario)
    methods = available_strategies()
    if command.torso_height not in methods:
        raise UnknownMethod(command.torso_height, methods)
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless: dm_control picks its backend on import
    from . import simulation

    config = simulation.RunConfig(
        scenario=scenario,
        torso_height=command.torso_height,
        n_steps=command.n_steps,
        record_path=command.record,
        max_steps=command.max_steps,
        max_sim_time=command.max_sim_time,
        torso_options=dict(command.torso_options),
        sensor_noise=SensorNoise.named(command.sensor_noise, command.noise_seed),
    )
    result = simulation.run(config)
    json_path = command.json or Path("out/runs") / f"{scenario.name}-{command.torso_height}.json"
    result.to_json(json_path)
    print(result.summary(), file=out)
    print(f"\nresult: {json_path}", file=out)
    if command.record is not None:
        print(f"recording: {command.record}  (view with: rerun {command.record})", file=out)
    return EXIT_COMPLETED if result.completed else EXIT_FAILED


def demo(out_dir: Path = DEMO_DIR, out: TextIO | None = None) -> int:
    """``flat_walk`` with the ``constant`` method, recording and JSON into ``out_dir``."""
    out_dir = Path(out_dir)
    command = RunCommand(DEMO_SCENARIO, record=out_dir / "run.rrd", json=out_dir / "result.json")
    return run(command, out)


def print_scenarios(out: TextIO | None = None) -> int:
    """List the shipped scenarios with their descriptions (a Markdown table)."""
    out = sys.stdout if out is None else out
    print("| scenario | steps | terrain | description |", file=out)
    print("| --- | --- | --- | --- |", file=out)
    for s in list_scenarios():
        terrain = ", ".join(f"{b.name} {100 * b.height:g} cm" for b in s.terrain.boxes) or "flat"
        print(f"| {s.name} | {len(s.steps)} | {terrain} | {s.description} |", file=out)
    return EXIT_COMPLETED


def bench(args: argparse.Namespace, command: str) -> int:
    """``lola-sim bench``: the matrix, then the table's path; 1 when any run did not complete."""
    from .bench import BenchConfig, run_bench

    config = BenchConfig(
        scenarios=tuple(args.scenarios or ()),
        methods=tuple(args.methods),
        out=args.out,
        jobs=args.jobs,
        max_steps=args.max_steps,
        n_steps=args.n_steps,
        figures=not args.no_figures,
        sensor_noise=args.sensor_noise,
        noise_seed=args.noise_seed,
        command=command,
    )
    result = run_bench(config)
    print(result.results_md.read_text(encoding="utf-8"))
    print(f"results: {result.results_md}  (JSON rows and recordings in {config.out / 'runs'})")
    print(f"bench wall time: {result.wall_time:.1f} s")
    return EXIT_COMPLETED if all(r.completed for r in result.rows) else EXIT_FAILED


def figures(args: argparse.Namespace) -> int:
    """``lola-sim figures DIR``: redraw the figures of an existing bench folder."""
    from .figures import make_figures

    if not (args.dir / "runs").is_dir():
        raise LolaSimError(f"{args.dir}: not a bench folder (no runs/ inside); make one with lola-sim bench")
    paths = make_figures(args.dir, dt_exp=False if args.no_dt_exp else None)
    print(paths[-1].read_text(encoding="utf-8"))
    print(f"figures: {paths[-1].parent}")
    return EXIT_COMPLETED


def perf(args: argparse.Namespace, command: str) -> int:
    """``lola-sim perf``: speed and memory into ``DIR/perf.md`` and ``perf.json``."""
    from .perf import PerfConfig, run_perf

    config = PerfConfig(
        out=args.out,
        scenario=args.scenario,
        long_run_time=args.long_run_time,
        long_run_method=args.long_run_method,
        long_run_repeats=args.long_run_repeats,
        bench=args.bench,
    )
    result = run_perf(config, command=command)
    print(result.markdown.read_text(encoding="utf-8"))
    print(f"perf: {result.markdown}, {result.json}")
    return EXIT_COMPLETED


def render(args: argparse.Namespace) -> int:
    """``lola-sim render SCENARIO``: a GIF or PNG strip of the walk; 1 when the run did not complete."""
    from .render import RenderConfig, render_run

    scenario = load_scenario(args.scenario)
    _check_method(args.method)
    out = args.out or Path("out/render") / f"{scenario.name}.png"
    config = RenderConfig(
        out=out,
        method=args.method,
        fps=args.fps,
        width=args.width,
        height=args.height,
        strip_frames=args.frames,
        max_steps=args.max_steps,
        shadows=not args.fast,
    )
    rendered = render_run(scenario, config, recording_path=args.recording)
    print(
        f"{rendered.path}: {rendered.size[0]} x {rendered.size[1]} px, {rendered.frames} frame(s); "
        f"run: {rendered.outcome}"
    )
    return EXIT_FAILED if rendered.outcome not in ("completed", "replayed") else EXIT_COMPLETED


def view(args: argparse.Namespace) -> int:
    """``lola-sim view SCENARIO``: the interactive viewer (exit 2 without a display)."""
    from .viewer import view as open_viewer

    scenario = load_scenario(args.scenario)
    _check_method(args.method)
    outcome = open_viewer(scenario, args.method, args.max_steps, speed=args.speed)
    return EXIT_COMPLETED if outcome == "completed" else EXIT_FAILED


def _check_method(method: str) -> None:
    if method not in available_strategies():
        raise UnknownMethod(method, available_strategies())


def _bounded(
    convert: Callable[[str], float], ok: Callable[[float], bool], allowed: str
) -> Callable[[str], float]:
    """An argparse ``type``: ``convert`` the text, and reject what is not ``ok`` ("expected <allowed>")."""

    def parse(text: str) -> float:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {allowed}, got '{text}'") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"expected {allowed}, got {value}")
        return value

    return parse


_positive_int = _bounded(int, lambda v: v >= 1, "a positive integer")
_seed = _bounded(int, lambda v: v >= 0, "an integer >= 0")
_positive_float = _bounded(float, lambda v: v > 0.0, "a positive number")


def _torso_option(text: str) -> tuple[str, str]:
    """``KEY=VALUE`` of ``--torso-option``; the method's config parses the value (planners.torso.base)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE (e.g. w_floor=1e4), got '{text}'")
    return key.strip(), value.strip()


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lola-sim",
        description="MuJoCo testbed for a Lola-like biped: torso-height strategies walked in closed loop.",
        epilog="Exit status: 0 completed, 1 fell / plan failed / interrupted, 2 bad input.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sub.add_parser("scenarios", help="list the shipped scenarios")
    p = sub.add_parser("run", help="walk one scenario in closed loop and write the result JSON")
    p.add_argument("scenario", metavar="SCENARIO", help="a shipped scenario name or a scenario .toml file")
    p.add_argument("--torso-height", metavar="METHOD", default="constant",
                   help="torso-height method (default: constant; see planners.torso)")  # fmt: skip
    p.add_argument("--record", metavar="FILE.rrd", type=Path, help="write a Rerun recording")
    p.add_argument("--json", metavar="FILE.json", type=Path,
                   help="result file (default: out/runs/<scenario>-<method>.json)")  # fmt: skip
    p.add_argument("--steps", metavar="N", type=_positive_int, dest="max_steps",
                   help="walk only the first N commanded steps")  # fmt: skip
    p.add_argument("--n-steps", metavar="N", type=_positive_int, default=2,
                   help="planning horizon in steps (default: 2)")  # fmt: skip
    p.add_argument("--max-sim-time", metavar="SECONDS", type=_positive_float,
                   help="stop at this simulated time")  # fmt: skip
    p.add_argument("--sensor-noise", choices=NOISE_LEVELS, default="ideal",
                   help="noise on the simulated sensors (default: ideal)")  # fmt: skip
    p.add_argument("--noise-seed", metavar="N", type=_seed, default=0, help="seed of the sensor noise (0)")
    p.add_argument("--torso-option", metavar="KEY=VALUE", type=_torso_option, action="append", default=[],
                   dest="torso_options",
                   help="a torso-height method option, repeatable (e.g. w_floor=1e4)")  # fmt: skip
    d = sub.add_parser("demo", help=f"run {DEMO_SCENARIO} with recording and JSON into a folder")
    d.add_argument("--out", metavar="DIR", type=Path, default=DEMO_DIR, help=f"default: {DEMO_DIR}")
    _bench_parsers(sub)
    return parser


def _bench_parsers(sub: argparse._SubParsersAction) -> None:
    from .bench import DEFAULT_METHODS

    b = sub.add_parser("bench", help="run the scenario x method matrix headless: table, JSON rows, figures")
    b.add_argument("--scenarios", nargs="+", metavar="SCENARIO", help="default: every shipped scenario")
    b.add_argument(
        "--methods",
        nargs="+",
        metavar="METHOD",
        default=list(DEFAULT_METHODS),
        help=f"default: {' '.join(DEFAULT_METHODS)}",
    )
    b.add_argument("--out", metavar="DIR", type=Path, default=Path("out/bench"), help="default: out/bench")
    b.add_argument("--jobs", metavar="N", type=_positive_int, help="worker processes (default: CPU count)")
    b.add_argument(
        "--steps",
        metavar="N",
        type=_positive_int,
        dest="max_steps",
        help="walk only the first N commanded steps of each scenario",
    )
    b.add_argument(
        "--n-steps", metavar="N", type=_positive_int, default=2, help="planning horizon (default: 2)"
    )
    b.add_argument("--no-figures", action="store_true", help="skip the figures")
    b.add_argument("--sensor-noise", choices=NOISE_LEVELS, default="ideal",
                   help="noise on the simulated sensors of every run (default: ideal)")  # fmt: skip
    b.add_argument("--noise-seed", metavar="N", type=_seed, default=0, help="seed of the sensor noise (0)")
    f = sub.add_parser("figures", help="redraw the paper's figures from a bench folder")
    f.add_argument("dir", metavar="DIR", type=Path, help="a lola-sim bench output folder")
    f.add_argument("--no-dt-exp", action="store_true", help="skip the planner-only dt_exp figure (fig. 15)")
    p = sub.add_parser("perf", help="speed and memory numbers against the budgets (perf.md, perf.json)")
    p.add_argument("--out", metavar="DIR", type=Path, default=Path("out/perf"), help="default: out/perf")
    p.add_argument(
        "--scenario", default="platform_12_5", help="planner-only timings (default: platform_12_5)"
    )
    p.add_argument(
        "--long-run-time",
        metavar="SECONDS",
        type=_positive_float,
        default=60.0,
        help="simulated time of the long recorded run (default: 60)",
    )
    p.add_argument("--long-run-method", metavar="METHOD", default="constant",
                   help="torso-height method of the long run (default: constant)")  # fmt: skip
    p.add_argument("--long-run-repeats", metavar="N", type=_positive_int, default=3,
                   help="long runs in a row; the report gives the median (default: 3)")  # fmt: skip
    p.add_argument("--bench", metavar="DIR", type=Path, help="also summarize the timings of a bench folder")
    r = sub.add_parser("render", help="pictures of a walk, headless: animated GIF or PNG strip")
    r.add_argument("scenario", metavar="SCENARIO", help="a shipped scenario name or a scenario .toml file")
    r.add_argument(
        "--out", metavar="FILE", type=Path, help="FILE.gif or FILE.png (default: out/render/<scenario>.png)"
    )
    r.add_argument("--method", default="on", help="torso-height method (default: on)")
    r.add_argument("--steps", metavar="N", type=_positive_int, dest="max_steps", help="first N steps only")
    r.add_argument("--fps", type=_positive_float, default=10.0, help="GIF frames per simulated second (10)")
    r.add_argument("--width", type=_positive_int, default=480, help="frame width [px] (480)")
    r.add_argument("--height", type=_positive_int, default=400, help="frame height [px] (400)")
    r.add_argument("--frames", type=_positive_int, default=4, help="frames in a PNG strip (4)")
    r.add_argument("--fast", action="store_true", help="no shadows or reflections (about 5x faster)")
    r.add_argument(
        "--recording",
        metavar="FILE.rrd",
        type=Path,
        help="replay this recording of the scenario instead of running it",
    )
    v = sub.add_parser("view", help="walk a scenario in the interactive MuJoCo viewer (needs a display)")
    v.add_argument("scenario", metavar="SCENARIO", help="a shipped scenario name or a scenario .toml file")
    v.add_argument("--method", default="on", help="torso-height method (default: on)")
    v.add_argument("--steps", metavar="N", type=_positive_int, dest="max_steps", help="first N steps only")
    v.add_argument("--speed", type=_positive_float, default=1.0, help="times real time (default: 1)")


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the command line and run the command; returns the exit status (see the module docstring)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command_line = shlex.join(["lola-sim", *argv])
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on bad arguments, 0 on --help
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    if args.command != "view":  # headless unless the caller chose; the viewer needs the default (glfw)
        os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        if args.command == "scenarios":
            return print_scenarios()
        if args.command == "demo":
            return demo(args.out)
        if args.command in _COMMANDS:
            return _COMMANDS[args.command](args, command_line)
        command = RunCommand(
            scenario=args.scenario,
            torso_height=args.torso_height,
            record=args.record,
            json=args.json,
            max_steps=args.max_steps,
            n_steps=args.n_steps,
            max_sim_time=args.max_sim_time,
            torso_options=tuple(args.torso_options),
            sensor_noise=args.sensor_noise,
            noise_seed=args.noise_seed,
        )
        return run(command)
    except LolaSimError as exc:
        print(f"lola-sim: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # bench, perf, render: what finished is written
        print("lola-sim: interrupted", file=sys.stderr)
        return EXIT_FAILED


_COMMANDS = {
    "bench": bench,
    "figures": lambda args, _: figures(args),
    "perf": perf,
    "render": lambda args, _: render(args),
    "view": lambda args, _: view(args),
}


if __name__ == "__main__":
    sys.exit(main())

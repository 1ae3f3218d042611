"""The ``lola-sim`` command line: scenarios, run, demo, bench, speed-map, push-map, merge, findings,
zmp-check, figures, perf, render, view.

Exit status: 0 the run (every bench run) completed; 1 the robot fell, the plan failed, the simulation
failed (outcome ``error``) or the run was interrupted (the result file and the recording are still
written); 2 bad input (arguments, scenario file, method name, an output path that cannot be written, checked
before the walk) or no display for ``view``; 3 a file could not be written after the walk (a full disk: the
result JSON is still written where it can be); 130 interrupted before the walk started (nothing written).
Every failure is one line on stderr, never a traceback. SIGINT, SIGTERM and SIGHUP are handled alike
(:mod:`lola_sim.simulation.interrupts`).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TextIO, cast

import lola_sim.gl_backend as gl_backend
from lola_sim.arguments import check_study_options
from lola_sim.cli.args import DEMO_DIR, DEMO_SCENARIO, STUDY_COMMANDS, build_parser
from lola_sim.defaults import DEFAULT_METHOD
from lola_sim.output_paths import check_distinct, check_output_dir, check_output_file
from planners.errors import (
    ConfigError,
    LolaSimError,
    OutputPathError,
    ReadError,
    ScenarioError,
    UnknownMethod,
    WriteError,
)
from planners.robots import DEFAULT_ROBOT

if TYPE_CHECKING:
    from lola_sim.result import RunResult

# Only what --help and argument errors need is imported here: each command imports its own modules
# (scenarios: the scenario loader and Pinocchio; run: MuJoCo, the planner, the Numba tick; Rerun only to
# record), so that the command line answers at once (README "Command line", DESIGN_NOTES "Fast start").

EXIT_COMPLETED = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_WRITE_FAILED = 3
EXIT_INTERRUPTED_AT_START = 130


@dataclass(frozen=True)
class RunCommand:
    """What ``lola-sim run`` was asked to do (the parsed command line)."""

    scenario: str
    """A shipped scenario name or the path of a scenario file."""
    method: str = DEFAULT_METHOD
    """Torso-height method, a name from ``planners.torso.available_strategies()`` (default: the paper's)."""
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
    """``ideal`` or ``moderate`` (``lola_sim.control.sensors.SensorNoise.moderate``)."""
    noise_seed: int = 0
    """Seed of the sensor noise."""
    tick: str = "compiled"
    """The 1 kHz tick's implementation (``RunConfig.tick``): ``compiled`` or ``python``."""
    real_time: bool = False
    """Real-time mode (``RunConfig.real_time``): the torso-height search also stops at its wall-clock cap."""
    robot: str = DEFAULT_ROBOT
    """The robot (``RunConfig.robot``); the default result file of another robot than Lola ends in
    ``-<robot>.json``."""


def run(command: RunCommand, out: TextIO | None = None) -> int:
    """Load the scenario, walk it in closed loop, write the result JSON and print the summary.

    The output paths are checked before the walk (``--json`` and ``--record`` writable and distinct); the
    result JSON is written even when the recording cannot be (a full disk), and a signal while the files
    are written waits until they are whole.

    Returns:
        :data:`EXIT_COMPLETED`, :data:`EXIT_FAILED` (fell, plan failed, error, interrupted) or
        :data:`EXIT_WRITE_FAILED` (a file could not be written; the reason on stderr).

    Raises:
        OutputPathError: ``--json`` or ``--record`` cannot be written, or they name one file.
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
    from lola_sim.control.sensors import SensorNoise
    from lola_sim.world.scenario import load_scenario
    from planners.robots import describe
    from planners.torso import available_strategies

    robot = command.robot
    scenario = load_scenario(command.scenario, robot=describe(robot))
    methods = available_strategies()
    if command.method not in methods:
        raise UnknownMethod(command.method, methods)
    suffix = "" if robot == DEFAULT_ROBOT else f"-{robot}"
    json_path = command.json or Path("out/runs") / f"{scenario.name}-{command.method}{suffix}.json"
    check_output_file("--json", json_path)
    check_output_file("--record", command.record)
    check_distinct({"--json": json_path, "--record": command.record})
    import lola_sim.simulation.interrupts as interrupts
    import lola_sim.simulation.runner as simulation

    config = simulation.RunConfig(
        scenario=scenario,
        torso_height=command.method,
        n_steps=command.n_steps,
        record_path=command.record,
        max_steps=command.max_steps,
        max_sim_time=command.max_sim_time,
        torso_options=dict(command.torso_options),
        sensor_noise=SensorNoise.named(command.sensor_noise, command.noise_seed),
        tick=command.tick,
        real_time=command.real_time,
        robot=robot,
    )
    failures: list[WriteError] = []
    try:
        result = simulation.run(config)
    except WriteError as exc:  # the recording could not be written: the result still can
        if exc.result is None:
            raise
        result, failures = cast("RunResult", exc.result), [exc]  # a WriteError of a run holds its result
    with interrupts.shielded():  # the walk is over: whatever comes now, the files and the summary get out
        try:
            result.to_json(json_path)
        except WriteError as exc:
            failures.append(exc)
        print(result.summary(), file=out)
        if all(f.path != str(json_path) for f in failures):
            print(f"\nresult: {json_path}", file=out)
        if command.record is not None and all(f.path != str(command.record) for f in failures):
            print(f"recording: {command.record}  (view with: {rerun_hint(command.record)})", file=out)
        for failure in failures:
            print(f"lola-sim: error: {failure}", file=sys.stderr)
    if failures:
        return EXIT_WRITE_FAILED
    return EXIT_COMPLETED if result.completed else EXIT_FAILED


def rerun_hint(recording: Path) -> str:
    """The command that opens ``recording``: the ``rerun`` viewer next to this Python (``.venv/bin/rerun``,
    installed by ``rerun-sdk``; often not on PATH), relative to the working folder when it is inside it."""
    exe = Path(sys.executable).parent / "rerun"
    if not exe.exists():
        return shlex.join(["rerun", str(recording)])
    try:
        exe = exe.relative_to(Path.cwd())
    except ValueError:
        pass
    return shlex.join([str(exe), str(recording)])


def demo(out_dir: Path = DEMO_DIR, out: TextIO | None = None, method: str = DEFAULT_METHOD) -> int:
    """``flat_walk`` with ``method`` (default: the paper's), recording and JSON into ``out_dir``."""
    out_dir = check_output_dir("--out", out_dir)
    command = RunCommand(DEMO_SCENARIO, method, record=out_dir / "run.rrd", json=out_dir / "result.json")
    return run(command, out)


def print_scenarios(out: TextIO | None = None, robot: str = DEFAULT_ROBOT) -> int:
    """List the shipped scenarios with their descriptions (a Markdown table), as ``robot`` walks them (its
    own versions of ``scenarios/<robot>/`` where it has them)."""
    from lola_sim.world.scenario import list_scenarios, load_scenario, shipped_names

    out = sys.stdout if out is None else out
    print("| scenario | steps | terrain | description |", file=out)
    print("| --- | --- | --- | --- |", file=out)

    def row(s) -> str:
        terrain = ", ".join(f"{b.name} {100 * b.height:g} cm" for b in s.terrain.boxes) or "flat"
        return f"| {s.name} | {len(s.steps)} | {terrain} | {s.description} |"

    if robot == DEFAULT_ROBOT:  # the shipped swings are tested; planning them needs SciPy
        rows = [row(s) for s in list_scenarios(check_swings=False)]
    else:
        from planners.robots import describe

        description, rows = describe(robot), []
        for name in shipped_names():
            try:
                rows.append(row(load_scenario(name, description, check_swings=False)))
            except ScenarioError as exc:  # a shipped scenario this robot cannot walk: say so in its row
                reason = str(exc).split("infeasible step: ")[-1].split(" (allowed")[0]
                rows.append(f"| {name} | - | - | not walkable by {robot}: {reason} |")
    for line in rows:
        print(line, file=out)
    return EXIT_COMPLETED


def bench(args: argparse.Namespace, command: str) -> int:
    """``lola-sim bench``: the matrix, then the table's path; 1 when any run did not complete."""
    from lola_sim.studies.bench import BenchConfig, run_bench

    check_output_dir("--out", args.out)  # before the first run, not after the matrix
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
        real_time=args.real_time,
        command=command,
        backend=args.backend,
        address=args.address,
        shard=args.shard,
        rerun=args.rerun,
        robots=tuple(args.robots),
    )
    result = run_bench(config, progress=sys.stderr)  # the stream of now (a default binds the one of import)
    print(result.results_md.read_text(encoding="utf-8"))
    print(f"results: {result.results_md}  (JSON rows and recordings in {config.out / 'runs'})")
    print(f"bench wall time: {result.wall_time:.1f} s")
    return EXIT_COMPLETED if all(r.completed for r in result.rows) else EXIT_FAILED


def merge(args: argparse.Namespace, command: str) -> int:
    """``lola-sim merge DIR ... --out DIR``: one study folder and its report from several; 1 when some task
    has no finished row in any of them."""
    from lola_sim.studies.merge import merge_studies

    check_output_dir("--out", args.out)
    merged, paths = merge_studies(args.folders, args.out, command=command)
    for path in paths:
        if path.suffix == ".md":
            print(path.read_text(encoding="utf-8"))
    came = ", ".join(f"{sum(p == f for p in merged.sources.values())} from {f}" for f in args.folders)
    print(f"merged {len(merged.rows)} of {len(merged.manifest['tasks'])} rows ({came}) -> {args.out}")
    if merged.missing:
        print(f"lola-sim merge: no finished row in any folder: {', '.join(merged.missing)}", file=sys.stderr)
    return EXIT_FAILED if merged.missing else EXIT_COMPLETED


def study_command(name: str, argv: Sequence[str]) -> int:
    """``lola-sim speed-map|push-map|findings|zmp-check|variations ...``: the study module's own ``main`` (its
    options, its outputs), named ``lola-sim NAME`` in its help and in the command lines its reports record."""
    import importlib

    module = {"speed-map": "speed_map", "push-map": "push_map", "findings": "findings.report",
              "zmp-check": "zmp_check", "variations": "variations"}[name]  # fmt: skip
    return importlib.import_module(f"lola_sim.studies.{module}").main(list(argv), prog=f"lola-sim {name}")


def figures(args: argparse.Namespace) -> int:
    """``lola-sim figures DIR``: redraw the figures of an existing bench folder."""
    from lola_sim.studies.figures import make_figures

    if not (args.dir / "runs").is_dir():
        raise ReadError(str(args.dir), "not a bench folder (no runs/ inside); make one with lola-sim bench")
    check_output_dir("DIR/figures", args.dir / "figures")  # where they go: a file there is bad input
    paths = make_figures(args.dir, dt_exp=False if args.no_dt_exp else None, progress=sys.stderr)
    print(paths[-1].read_text(encoding="utf-8"))
    print(f"figures: {paths[-1].parent}")
    return EXIT_COMPLETED


def perf(args: argparse.Namespace, command: str) -> int:
    """``lola-sim perf``: speed and memory into ``DIR/perf.md`` and ``perf.json``."""
    from lola_sim.studies.perf import PerfConfig, run_perf
    from lola_sim.world.scenario import load_scenario

    check_output_dir("--out", args.out)
    # Before any timing: a bad --scenario came out as a timed subprocess's missing result file.
    load_scenario(args.scenario, check_swings=False)
    if args.bench is not None and not (Path(args.bench) / "runs").is_dir():
        raise OutputPathError("--bench", str(args.bench), "not a bench folder (no runs/ inside)")
    config = PerfConfig(
        out=args.out,
        scenario=args.scenario,
        long_run_time=args.long_run_time,
        long_run_method=args.method,
        methods=tuple(args.methods),
        long_run_repeats=args.long_run_repeats,
        bench=args.bench,
        process_repeats=args.process_repeats,
    )
    result = run_perf(config, progress=sys.stderr, command=command)
    assert result.markdown is not None  # run_perf writes it
    print(result.markdown.read_text(encoding="utf-8"))
    print(f"perf: {result.markdown}, {result.json}")
    return EXIT_COMPLETED


def render(args: argparse.Namespace) -> int:
    """``lola-sim render SCENARIO``: a GIF or PNG strip of the walk; 1 when the run did not complete."""
    from lola_sim.display.render import RenderConfig, render_run
    from lola_sim.world.scenario import load_scenario
    from planners.robots import describe

    scenario = load_scenario(args.scenario, robot=describe(args.robot))
    _check_method(args.method)
    suffix = "" if args.robot == DEFAULT_ROBOT else f"-{args.robot}"
    out = check_output_file("--out", args.out or Path("out/render") / f"{scenario.name}{suffix}.png")
    config = RenderConfig(
        out=out,
        method=args.method,
        fps=args.fps,
        width=args.width,
        height=args.height,
        strip_frames=args.frames,
        max_steps=args.max_steps,
        shadows=not args.fast,
        robot=args.robot,
    )
    rendered = render_run(scenario, config, recording_path=args.recording)
    print(
        f"{rendered.path}: {rendered.size[0]} x {rendered.size[1]} px, {rendered.frames} frame(s); "
        f"run: {rendered.outcome}"
    )
    return EXIT_FAILED if rendered.outcome not in ("completed", "replayed") else EXIT_COMPLETED


def view(args: argparse.Namespace) -> int:
    """``lola-sim view SCENARIO``: the interactive viewer (exit 2 without a display)."""
    from lola_sim.display.viewer import view as open_viewer
    from lola_sim.world.scenario import load_scenario
    from planners.robots import describe

    scenario = load_scenario(args.scenario, robot=describe(args.robot))
    _check_method(args.method)
    outcome = open_viewer(scenario, args.method, args.max_steps, speed=args.speed, robot=args.robot)
    return EXIT_COMPLETED if outcome == "completed" else EXIT_FAILED


def _check_method(method: str) -> None:
    from planners.torso import available_strategies

    if method not in available_strategies():
        raise UnknownMethod(method, available_strategies())


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the command line and run the command; returns the exit status (see the module docstring).

    ``argv`` ``None`` (the ``lola-sim`` program): the process's signals are handled too (SIGTERM as Ctrl-C,
    :func:`lola_sim.simulation.interrupts.install`; ignored once the exit status is decided; the console
    script's :func:`lola_sim.cli.main` installs the handler before this module imports); a list (tests,
    callers in Python) leaves the caller's signal handlers alone."""
    import lola_sim.simulation.interrupts as interrupts

    program = argv is None  # the process's own command line: its signals are ours to handle
    if program:
        interrupts.install()  # SIGTERM as Ctrl-C; a second one while files are written waits
    # Rerun's Rust side logs its file writer's errors itself (several lines on a full disk); lola-sim reports
    # them once, as a WriteError naming the file. Read when rerun is first imported, so set it first.
    os.environ.setdefault("RUST_LOG", "off")
    try:
        interrupts.end_start_up()  # a signal while the program imported (lola_sim.cli.main) stops it here
        return _main(argv)
    except (KeyboardInterrupt, ImportError) as exc:  # before the walk started (a run catches its own)
        # A signal inside a C extension's module init (mujoco, numpy) comes out as its ImportError.
        interruption = interrupts.interruption_in(exc)
        if interruption is None:
            raise
        why = interruption.args[0] if interruption.args else "SIGINT"
        print(f"lola-sim: interrupted ({why}) before the walk started; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED_AT_START
    finally:
        if program:
            interrupts.hold()  # the exit status is decided: later signals are ignored


def _main(argv: Sequence[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        os.getcwd()
    except FileNotFoundError:  # relative paths, Python's imports and the bench's workers need it
        print("lola-sim: error: the working folder no longer exists (deleted after the shell entered it); "
              "cd into an existing folder and run the command again", file=sys.stderr)  # fmt: skip
        return EXIT_BAD_INPUT
    command_line = shlex.join(["lola-sim", *argv])
    if argv and argv[0] in STUDY_COMMANDS:
        os.environ.setdefault("MUJOCO_GL", "egl")
        try:
            gl_backend.check_value()
            return study_command(argv[0], argv[1:])
        except SystemExit as exc:  # their argparse: 2 on bad arguments, 0 on --help
            return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
        except LolaSimError as exc:
            print(f"lola-sim {argv[0]}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except OSError as exc:  # a file or folder the study could not write, unchecked before (as run's)
            print(f"lola-sim {argv[0]}: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
            return EXIT_WRITE_FAILED
        except KeyboardInterrupt as exc:  # a study writes as it goes (variations: file by file)
            why = exc.args[0] if exc.args else "SIGINT"
            print(f"lola-sim {argv[0]}: interrupted ({why}); what finished is written", file=sys.stderr)
            return EXIT_FAILED
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on bad arguments, 0 on --help
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    if hasattr(args, "backend"):
        try:
            check_study_options(parser, args)
        except SystemExit as exc:
            return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    try:
        gl_backend.check_value()
        gl_backend.for_command(args.command)
        if args.command == "scenarios":
            return print_scenarios(robot=args.robot)
        if args.command == "demo":
            return demo(args.out, method=args.method)
        if args.command in _COMMANDS:
            return _COMMANDS[args.command](args, command_line)
        command = RunCommand(
            scenario=args.scenario,
            method=args.method,
            record=args.record,
            json=args.json,
            max_steps=args.max_steps,
            n_steps=args.n_steps,
            max_sim_time=args.max_sim_time,
            torso_options=tuple(args.torso_options),
            sensor_noise=args.sensor_noise,
            noise_seed=args.noise_seed,
            tick=args.tick,
            real_time=args.real_time,
            robot=args.robot,
        )
        return run(command)
    except WriteError as exc:
        print(f"lola-sim: error: {exc}", file=sys.stderr)
        return EXIT_WRITE_FAILED
    except LolaSimError as exc:
        print(f"lola-sim: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # a file or folder the command reads or writes (a full disk, a permission)
        print(f"lola-sim: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_WRITE_FAILED
    except (KeyboardInterrupt, ImportError) as exc:
        # A signal inside a C extension's module init (perf, render import as they go) is an ImportError.
        import lola_sim.simulation.interrupts as interrupts

        if isinstance(exc, ImportError) and interrupts.interruption_in(exc) is None:
            raise
        if args.command in ("run", "demo"):  # the walk had not started: a run keeps its own interruption
            raise
        print("lola-sim: interrupted; what finished is written", file=sys.stderr)  # bench, perf, render
        return EXIT_FAILED


_COMMANDS = {
    "bench": bench,
    "merge": merge,
    "figures": lambda args, _: figures(args),
    "perf": perf,
    "render": lambda args, _: render(args),
    "view": lambda args, _: view(args),
}

"""The ``lola-sim`` argument parser: its subcommands, options, help texts and argument types."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lola_sim.arguments import (
    add_study_options,
    bounded,
    float_in,
    int_in,
    output_dir,
    output_file,
    positive_float,
    positive_int,
    seed,
)
from lola_sim.defaults import (
    DEFAULT_METHOD,
    DEFAULT_METHODS,
    MAX_SIM_TIME_RANGE,
    MAX_STEPS_RANGE,
    N_STEPS_RANGE,
    NOISE_LEVELS,
    RENDER_HEIGHT_RANGE,
    RENDER_MAX_FPS,
    RENDER_MAX_STRIP_FRAMES,
    RENDER_WIDTH_RANGE,
    SEED_RANGE,
    TICKS,
)
from planners.robots import DEFAULT_ROBOT, ROBOTS

#: Where ``lola-sim demo`` writes by default (the Makefile's ``make demo``).
DEMO_DIR = Path("out/demo")
DEMO_SCENARIO = "flat_walk"

# The option types of the run settings, with RunConfig's ranges (lola_sim.defaults).
steps_count = int_in(*MAX_STEPS_RANGE)
horizon = int_in(*N_STEPS_RANGE)
sim_time = float_in(*MAX_SIM_TIME_RANGE)
noise_seed = int_in(*SEED_RANGE)


def _torso_option(text: str) -> tuple[str, str]:
    """``KEY=VALUE`` of ``--torso-option``; the method's config parses the value (planners.torso.base)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE (e.g. w_floor=1e4), got '{text}'")
    return key.strip(), value.strip()


def package_version() -> str:
    """The installed lola-sim version (``pyproject.toml``); ``unknown`` in a tree that is not installed."""
    from lola_sim.versions import distribution_version

    return distribution_version("lola-sim") or "unknown"


class _DeprecatedAlias(argparse.Action):
    """An old option spelling: stores like its replacement and says once on stderr what to write instead."""

    def __init__(self, option_strings, dest, replacement: str, **kwargs):
        self.replacement = replacement
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"lola-sim: note: {option_string} is deprecated; use {self.replacement}", file=sys.stderr)
        setattr(namespace, self.dest, values)


def add_method(p: argparse.ArgumentParser, what: str = "torso-height method") -> None:
    """``--method METHOD`` (default: the paper's method) and the hidden old spelling ``--torso-height``."""
    shipped = ", ".join(DEFAULT_METHODS)
    p.add_argument("--method", metavar="METHOD", default=DEFAULT_METHOD,
                   help=f"{what}: {shipped} (default: {DEFAULT_METHOD}, the paper's)")  # fmt: skip
    p.add_argument("--torso-height", dest="method", metavar="METHOD", action=_DeprecatedAlias,
                   replacement="--method", help=argparse.SUPPRESS)  # fmt: skip


def add_robot(p: argparse.ArgumentParser) -> None:
    """``--robot NAME``: a registered robot (default: Lola)."""
    p.add_argument("--robot", choices=ROBOTS, default=DEFAULT_ROBOT,
                   help=f"the robot (default: {DEFAULT_ROBOT}; talos needs example-robot-data)")  # fmt: skip


def add_methods(p: argparse.ArgumentParser, default: tuple[str, ...] = DEFAULT_METHODS) -> None:
    """``--methods METHOD ...``: the methods of a matrix (bench, perf)."""
    p.add_argument("--methods", nargs="+", metavar="METHOD", default=list(default),
                   help=f"torso-height methods (default: {' '.join(default)})")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The ``lola-sim`` parser with every subcommand and its options."""
    parser = argparse.ArgumentParser(
        prog="lola-sim",
        description="MuJoCo testbed for a Lola-like biped: torso-height strategies walked in closed loop.",
        epilog="Exit status: 0 completed, 1 fell / plan failed / interrupted, 2 bad input.",
    )
    parser.add_argument("--version", action="version", version=f"lola-sim {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    add_robot(sub.add_parser("scenarios", help="list the shipped scenarios"))
    p = sub.add_parser("run", help="walk one scenario in closed loop and write the result JSON")
    p.add_argument("scenario", metavar="SCENARIO", help="a shipped scenario name or a scenario .toml file")
    add_method(p)
    add_robot(p)
    p.add_argument("--record", metavar="FILE.rrd", type=output_file, help="write a Rerun recording")
    p.add_argument("--json", metavar="FILE.json", type=output_file,
                   help="result file (default: out/runs/<scenario>-<method>.json)")  # fmt: skip
    p.add_argument("--steps", metavar="N", type=steps_count, dest="max_steps",
                   help="walk only the first N commanded steps")  # fmt: skip
    p.add_argument("--n-steps", metavar="N", type=horizon, default=2,
                   help="planning horizon in steps (default: 2)")  # fmt: skip
    p.add_argument("--max-sim-time", metavar="SECONDS", type=sim_time,
                   help="stop at this simulated time")  # fmt: skip
    p.add_argument("--sensor-noise", choices=NOISE_LEVELS, default="ideal",
                   help="noise on the simulated sensors (default: ideal)")  # fmt: skip
    p.add_argument("--noise-seed", metavar="N", type=noise_seed, default=0, help="sensor noise seed (0)")
    p.add_argument("--tick", choices=TICKS, default="compiled",
                   help="the 1 kHz tick: compiled (Numba; default) or python (the reference)")  # fmt: skip
    p.add_argument("--real-time", action="store_true",
                   help="real-time mode: the torso-height search also stops at its wall-clock cap "
                        "(on: 400 ms, the paper's); results then depend on machine load")  # fmt: skip
    p.add_argument("--torso-option", metavar="KEY=VALUE", type=_torso_option, action="append", default=[],
                   dest="torso_options",
                   help="a torso-height method option, repeatable (e.g. w_floor=1e4)")  # fmt: skip
    d = sub.add_parser("demo", help=f"run {DEMO_SCENARIO} with recording and JSON into a folder")
    d.add_argument("--out", metavar="DIR", type=output_dir, default=DEMO_DIR, help=f"default: {DEMO_DIR}")
    add_method(d)
    _bench_parsers(sub)
    return parser


#: Study commands whose options their own modules parse (``lola-sim speed-map ...`` is ``python -m
#: lola_sim.studies.speed_map ...``): name -> help line. Their modules load only when the command runs.
STUDY_COMMANDS = {
    "speed-map": "which steady step lengths and times each method walks: table, figure (speed_map.md, .png)",
    "push-map": "the largest push each method survives per direction, bisected: table, figure",
    "findings": "measure the paper's findings (ankle, knee, fast walk, dt_exp, budget): a Markdown report",
    "zmp-check": "the three-mass ZMP against multibody inverse dynamics on a planned walk",
    "variations": "write staircase, overhang and platform scenario files not tuned on (to bench)",
}


def _bench_parsers(sub: argparse._SubParsersAction) -> None:
    b = sub.add_parser("bench", help="run the scenario x method matrix headless: table, JSON rows, figures")
    b.add_argument("--scenarios", nargs="+", metavar="SCENARIO", help="default: every shipped scenario")
    add_methods(b)
    b.add_argument(
        "--out", metavar="DIR", type=output_dir, default=Path("out/bench"), help="default: out/bench"
    )
    add_study_options(b, "on 2 CPUs 2 from 6 runs on, else 1; more CPUs: 1 per 4 runs; Ray: every CPU")
    b.add_argument(
        "--steps",
        metavar="N",
        type=steps_count,
        dest="max_steps",
        help="walk only the first N commanded steps of each scenario",
    )
    b.add_argument("--n-steps", metavar="N", type=horizon, default=2, help="planning horizon (default: 2)")
    b.add_argument("--robots", nargs="+", choices=ROBOTS, default=[DEFAULT_ROBOT], metavar="ROBOT",
                   help=f"robots: {', '.join(ROBOTS)} (default: {DEFAULT_ROBOT})")  # fmt: skip
    b.add_argument("--no-figures", action="store_true", help="skip the figures")
    b.add_argument("--sensor-noise", choices=NOISE_LEVELS, default="ideal",
                   help="noise on the simulated sensors of every run (default: ideal)")  # fmt: skip
    b.add_argument("--noise-seed", metavar="N", type=noise_seed, default=0, help="sensor noise seed (0)")
    b.add_argument("--real-time", action="store_true",
                   help="real-time mode for every run (as run --real-time): the rows then say "
                        "wall_clock_bounded and depend on machine load")  # fmt: skip
    for name, what in STUDY_COMMANDS.items():  # their own parsers (lola-sim NAME --help), read when run
        sub.add_parser(name, help=what, add_help=False)
    m = sub.add_parser("merge", help="join study folders (shards of several machines) into one: rows, report")
    m.add_argument("folders", nargs="+", metavar="DIR", type=Path, help="study folders of one kind")
    m.add_argument("--out", metavar="DIR", type=output_dir, required=True, help="the merged folder")
    f = sub.add_parser("figures", help="redraw the paper's figures from a bench folder")
    f.add_argument("dir", metavar="DIR", type=Path, help="a lola-sim bench output folder")
    f.add_argument("--no-dt-exp", action="store_true", help="skip the planner-only dt_exp figure (fig. 15)")
    p = sub.add_parser("perf", help="speed and memory numbers against the budgets (perf.md, perf.json)")
    p.add_argument(
        "--out", metavar="DIR", type=output_dir, default=Path("out/perf"), help="default: out/perf"
    )
    p.add_argument(
        "--scenario", default="platform_12_5", help="planner-only timings (default: platform_12_5)"
    )
    p.add_argument(
        "--long-run-time",
        metavar="SECONDS",
        type=positive_float,
        default=60.0,
        help="simulated time of the long recorded run (default: 60)",
    )
    add_methods(p)
    p.add_argument("--method", metavar="METHOD", default=DEFAULT_METHOD,
                   help=f"method of the long and the timed runs (default: {DEFAULT_METHOD})")  # fmt: skip
    p.add_argument("--long-run-method", dest="method", metavar="METHOD", action=_DeprecatedAlias,
                   replacement="--method", help=argparse.SUPPRESS)  # fmt: skip
    p.add_argument("--long-run-repeats", metavar="N", type=positive_int, default=3,
                   help="long runs in a row; the report gives the median (default: 3)")  # fmt: skip
    p.add_argument("--bench", metavar="DIR", type=Path, help="also summarize the timings of a bench folder")
    p.add_argument("--process-repeats", metavar="N", type=seed, default=3,
                   help="runs of each timed whole process (--help, run, ...); 0: none (3)")  # fmt: skip
    r = sub.add_parser("render", help="pictures of a walk, headless: animated GIF or PNG strip")
    r.add_argument("scenario", metavar="SCENARIO", help="a shipped scenario name or a scenario .toml file")
    r.add_argument(
        "--out",
        metavar="FILE",
        type=output_file,
        help="FILE.gif or FILE.png (default: out/render/<scenario>.png)",
    )
    add_method(r)
    add_robot(r)
    r.add_argument("--steps", metavar="N", type=steps_count, dest="max_steps", help="first N steps only")
    fps = bounded(float, lambda v: 0.0 < v <= RENDER_MAX_FPS, f"a number in (0, {RENDER_MAX_FPS:g}]")
    r.add_argument("--fps", type=fps, default=10.0, help="GIF frames per simulated second (10)")
    r.add_argument("--width", type=int_in(*RENDER_WIDTH_RANGE), default=480, help="frame width [px] (480)")
    r.add_argument("--height", type=int_in(*RENDER_HEIGHT_RANGE), default=400, help="frame height [px] (400)")
    r.add_argument("--frames", type=int_in(1, RENDER_MAX_STRIP_FRAMES), default=4,
                   help="frames in a PNG strip (4)")  # fmt: skip
    r.add_argument("--fast", action="store_true", help="no shadows or reflections (about 5x faster)")
    r.add_argument(
        "--recording",
        metavar="FILE.rrd",
        type=Path,
        help="replay this recording of the scenario instead of running it",
    )
    v = sub.add_parser("view", help="walk a scenario in the interactive MuJoCo viewer (needs a display)")
    v.add_argument("scenario", metavar="SCENARIO", help="a shipped scenario name or a scenario .toml file")
    add_method(v)
    add_robot(v)
    v.add_argument("--steps", metavar="N", type=steps_count, dest="max_steps", help="first N steps only")
    v.add_argument("--speed", type=positive_float, default=1.0, help="times real time (default: 1)")

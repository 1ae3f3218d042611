"""The ``lola-sim`` command line: list scenarios, run one (result JSON, optional recording), the demo.

Exit status: 0 the run completed; 1 the robot fell, the plan failed or the run was interrupted (the result
file and the recording are still written); 2 bad input (arguments, scenario file, method name), with the
message on stderr and no traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from planners.errors import LolaSimError, UnknownMethod
from planners.torso import available_strategies

from .scenario import list_scenarios, load_scenario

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


def run(command: RunCommand, out: TextIO | None = None) -> int:
    """Load the scenario, walk it in closed loop, write the result JSON and print the summary.

    Returns:
        :data:`EXIT_COMPLETED` or :data:`EXIT_FAILED` (fell, plan failed, interrupted).

    Raises:
        UnknownScenario: no such scenario.
        ScenarioError: the scenario file is broken.
        UnknownMethod: no such torso-height method.
        LolaSimError: any other bad configuration (from ``RunConfig``) or an unbuildable scene.
    """
    out = sys.stdout if out is None else out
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


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got '{text}'") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got '{text}'") from None
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {value}")
    return value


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
    d = sub.add_parser("demo", help=f"run {DEMO_SCENARIO} with recording and JSON into a folder")
    d.add_argument("--out", metavar="DIR", type=Path, default=DEMO_DIR, help=f"default: {DEMO_DIR}")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the command line and run the command; returns the exit status (see the module docstring)."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on bad arguments, 0 on --help
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    try:
        if args.command == "scenarios":
            return print_scenarios()
        if args.command == "demo":
            return demo(args.out)
        command = RunCommand(
            scenario=args.scenario,
            torso_height=args.torso_height,
            record=args.record,
            json=args.json,
            max_steps=args.max_steps,
            n_steps=args.n_steps,
            max_sim_time=args.max_sim_time,
        )
        return run(command)
    except LolaSimError as exc:
        print(f"lola-sim: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())

"""Terrain variations not tuned on: staircase, overhang and platform scenario files written into a folder.

The tool behind the variation tables of docs/DESIGN_NOTES.md ("Stairs: the knee trap, the hop, the CoP region
on the toe" and after): ``lola-sim variations --out DIR`` (or ``python -m lola_sim.studies.variations``)
writes the files, ``lola-sim bench --scenarios DIR/*.toml --methods on off --no-figures`` walks them.

Sets (every file is loaded with :func:`lola_sim.world.scenario.load_scenario` before it is written, so a file
the loader refuses is an error here):

- ``stairs`` (48): rise 0.10 / 0.12 / 0.15 / 0.18 m x 3 or 5 treads x 0.28 / 0.31 / 0.34 m treads x 0.8 /
  1.0 s steps. Written as ``stairs_15``: ``n`` treads up, the n-th the top landing two treads long, one step
  per tread, one across the top, ``n`` down, two 0.3 m steps on the ground. Treads of at least the sole
  plus the loader's two margins (0.30 m) carry the sole centred; shorter ones get ``overhang = 0.02`` and
  keep the margin (2 cm) at the riser, the heel at the nosing going up and the toe at it going down.
- ``overhang`` (8): 3 treads of 0.10 / 0.15 m x 0.8 / 1.0 s steps, the sole reaching over each nosing
  (the heel going up, the toe going down) by 2 cm on 0.28 m treads (``overhang = 0.04``) or by 4 cm on
  0.30 m treads (``overhang = 0.05``).
- ``platforms`` (12): rise 0.18 / 0.20 m x the step up and the step down 0.35 / 0.40 m x 0.8 / 0.9 / 1.0 s,
  written as ``platform_20`` (which is the 0.20 m / 0.35 m / 0.8 s file): every sole 0.10 m (sole point)
  past the edge it crossed.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from lola_sim.world.scenario import EDGE_MARGIN, scenario_from_text
from planners.errors import ScenarioError
from planners.robot import RobotDescription, describe_robot

APPROACH = (0.15, 0.3, 0.3, 0.3)
"""Steps on the ground before the terrain [m] (as the shipped stairs and platforms): foothold 1.05 m."""
STAIRS_START = 1.32
"""x of the first riser [m] (as ``stairs_15`` and ``stairs_18``)."""
CLOSING = (0.3, 0.3)
"""Steps on the ground after the terrain [m]."""
STAIR_RISES = (0.10, 0.12, 0.15, 0.18)
STAIR_TREADS = (3, 5)
STAIR_RUNS = (0.28, 0.31, 0.34)
STAIR_STEP_TIMES = (0.8, 1.0)
SHORT_TREAD_OVERHANG = 0.02
"""``overhang`` [m] of treads shorter than the sole plus two margins: the margin at the nosing falls to 0."""
OVERHANG_RISES = (0.10, 0.15)
OVERHANG_STEP_TIMES = (0.8, 1.0)
OVERHANG_CASES = ((0.28, 0.02, 0.04), (0.30, 0.04, 0.05))
"""(tread [m], how far the sole reaches over the nosing [m], the tread's ``overhang`` [m])."""
PLATFORM_RISES = (0.18, 0.20)
PLATFORM_STEPS = (0.35, 0.40)
PLATFORM_STEP_TIMES = (0.8, 0.9, 1.0)
PLATFORM_ALONG = (0.3, 0.3, 0.3)
"""Steps along the platform after the step up [m] (as ``platform_20``)."""
PLATFORM_PAST_EDGE = 0.10
"""Sole point past the edge it crossed [m] (``platform_20``: the heel 4 cm past it)."""
SETS = ("stairs", "overhang", "platforms")


@dataclass(frozen=True)
class Variation:
    """One generated scenario file: its name (the file's stem) and its TOML text."""

    name: str
    text: str


def _steps(lengths: Sequence[float]) -> list[str]:
    """``[[walk.steps]]`` entries for ``lengths`` [m], equal neighbours joined into one ``repeat``."""
    lines: list[str] = []
    for length, group in itertools.groupby(round(v, 4) for v in lengths):
        repeat = len(list(group))
        lines += ["", "[[walk.steps]]", *([f"repeat = {repeat}"] if repeat > 1 else [])]
        lines.append(f"length = {length:.4f}")
    return lines


def _walk(step_time: float, lengths: Sequence[float]) -> list[str]:
    return ["", "[walk]", 'first_swing = "left"', f"step_time = {step_time}", *_steps(lengths)]


def staircase_text(
    rise: float,
    treads: int,
    run: float,
    step_time: float,
    *,
    hang: float | None = None,
    overhang: float | None = None,
    robot: RobotDescription | None = None,
) -> str:
    """A staircase of ``treads`` treads of ``rise`` [m] and ``run`` [m] up (the last the top landing, two
    treads long) and down again, one step per tread, ``step_time`` [s] per step.

    ``hang`` [m]: how far the sole reaches over each nosing (the heel going up, the toe going down);
    ``None``: the sole centred on a tread of at least sole + 2 margins, else the margin kept at the riser.
    ``overhang`` [m]: the tread's field (``None``: 0, or :data:`SHORT_TREAD_OVERHANG` for a short tread).
    """
    robot = robot or describe_robot()
    heel, toe = robot.heel_length, robot.toe_axis_x + robot.toe_length
    sole = heel + toe
    if hang is None:
        centred = run >= sole + 2.0 * EDGE_MARGIN - 1e-9
        if overhang is None:
            overhang = 0.0 if centred else SHORT_TREAD_OVERHANG
        # sole point past the riser / nosing it crossed, going up / down
        up = 0.5 * (run - sole) + heel if centred else run - EDGE_MARGIN - toe
        down = up if centred else EDGE_MARGIN + heel
    else:
        overhang = hang if overhang is None else overhang
        up = heel - hang
        down = run + hang - toe
    top = 2.0 * run
    first = STAIRS_START + up - sum(APPROACH)
    # up: onto treads 1 .. n-1 and onto the top; across the top; down: the first from the top's far
    # foothold (up + run past the top's start) to ``down`` past its far edge, then one tread each
    lengths = [*APPROACH, first, *[run] * (treads - 1), run, top - up - run + down, *[run] * (treads - 1)]
    lengths += CLOSING
    text = [
        f'description = "Variation: {treads} x {100 * rise:g} cm stairs, {run:g} m treads'
        f'{f", sole {100 * hang:g} cm over the nosings" if hang else ""}, {step_time:g} s steps"',
        "",
        "[[terrain.stairs]]",
        'name = "stairs"',
        f"start = {STAIRS_START}",
        f"n = {treads}",
        f"rise = {rise}",
        f"run = {run}",
        f"top = {top:.4f}",
        "down = true",
        *([f"overhang = {overhang}"] if overhang else []),
        *_walk(step_time, lengths),
    ]
    return "\n".join(text) + "\n"


def platform_text(rise: float, step: float, step_time: float) -> str:
    """A platform of ``rise`` [m], walked up with a ``step`` [m] step, along it, down with a ``step`` [m]
    step and on to a stop, ``step_time`` [s] per step; each sole point :data:`PLATFORM_PAST_EDGE` past the
    edge it crossed (0.20 / 0.35 / 0.8: ``scenarios/platform_20.toml``)."""
    start = sum(APPROACH) + step - PLATFORM_PAST_EDGE
    length = sum(PLATFORM_ALONG) + step
    lengths = [*APPROACH, step, *PLATFORM_ALONG, step, *PLATFORM_ALONG]
    text = [
        f'description = "Variation: {100 * rise:g} cm platform, {step:g} m steps up and down, '
        f'{step_time:g} s steps"',
        "",
        "[[terrain.platform]]",
        'name = "platform"',
        f"start = {start:.4f}",
        f"length = {length:.4f}",
        "width = 1.0",
        f"height = {rise}",
        *_walk(step_time, lengths),
    ]
    return "\n".join(text) + "\n"


def _mm(v: float) -> int:
    return round(1000 * v)


def variations(sets: Sequence[str] = SETS) -> Iterator[Variation]:
    """The variation files of ``sets`` (names from :data:`SETS`), in a fixed order."""
    unknown = sorted(set(sets) - set(SETS))
    if unknown:
        raise ValueError(f"unknown variation set(s) {', '.join(unknown)}: allowed {', '.join(SETS)}")
    if "stairs" in sets:
        for rise, n, run, t in itertools.product(STAIR_RISES, STAIR_TREADS, STAIR_RUNS, STAIR_STEP_TIMES):
            name = f"stairs_{n}x{_mm(rise)}mm_tread{_mm(run)}_{_mm(t)}ms"
            yield Variation(name, staircase_text(rise, n, run, t))
    if "overhang" in sets:
        for rise, t, (run, hang, overhang) in itertools.product(
            OVERHANG_RISES, OVERHANG_STEP_TIMES, OVERHANG_CASES
        ):
            name = f"overhang_3x{_mm(rise)}mm_tread{_mm(run)}_hang{_mm(hang)}_{_mm(t)}ms"
            yield Variation(name, staircase_text(rise, 3, run, t, hang=hang, overhang=overhang))
    if "platforms" in sets:
        for rise, step, t in itertools.product(PLATFORM_RISES, PLATFORM_STEPS, PLATFORM_STEP_TIMES):
            name = f"platform_{_mm(rise)}mm_step{_mm(step)}_{_mm(t)}ms"
            yield Variation(name, platform_text(rise, step, t))


def write_variations(out: Path, sets: Sequence[str] = SETS) -> list[Path]:
    """Write the files of ``sets`` into ``out`` (created), each checked by the scenario loader first.

    Raises:
        ScenarioError: the loader refuses a generated file (names the file and the field).
    """
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for v in variations(sets):
        path = out / f"{v.name}.toml"
        scenario_from_text(v.text, path)  # refused here, not mid-bench
        path.write_text(v.text)
        paths.append(path)
    return paths


def main(argv: Sequence[str] | None = None, prog: str = "python -m lola_sim.studies.variations") -> int:
    """``lola-sim variations --out DIR [--sets stairs overhang platforms]``: write the files, list them."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("--out", metavar="DIR", type=Path, default=Path("out/variations"),
                        help="folder for the .toml files (default: out/variations)")  # fmt: skip
    parser.add_argument("--sets", nargs="+", choices=SETS, default=list(SETS), metavar="SET",
                        help=f"which sets: {', '.join(SETS)} (default: all)")  # fmt: skip
    args = parser.parse_args(argv)
    try:
        paths = write_variations(args.out, args.sets)
    except ScenarioError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    print(f"{len(paths)} scenario files in {args.out}; walk them with")
    print(f"  lola-sim bench --scenarios {args.out}/*.toml --methods on off --no-figures")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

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

Sets added in session 9 (docs/DESIGN_NOTES.md "Terrain swept wider (session 9)"), same layouts, written only
when named in ``--sets`` (or ``--sets all``):

- ``step_times`` (9): 3 treads of 0.10 / 0.15 / 0.18 m x 0.31 m x 0.7 / 0.9 / 1.2 s steps.
- ``rises`` (20): 0.05 / 0.08 / 0.13 / 0.16 / 0.20 m x 3 or 5 treads x 0.31 m x 0.8 / 1.0 s steps.
- ``long`` (18): 8 treads of 0.10 / 0.12 m and 6 of 0.15 m on 0.31 m (the format capped a staircase at 1 m
  then: 8 x 0.15 m was refused), up and down (``stairs_{n}x...``) or up only, ending on a 1.2 m top landing
  (``stairs_up_{n}x...``), at 0.8 s; 3 treads of 0.10 / 0.15 / 0.18 m on 0.40 and 0.45 m treads (sole
  centred, 0.40 / 0.45 m steps) x 0.8 / 1.0 s.
- ``high_steps`` (16): one step of 0.05 / 0.10 / 0.15 / 0.20 m x 0.8 / 1.0 s, up onto a 3 m platform and three
  steps on it, ending there (``step_up_...``), or down from a platform the robot starts on (``walk.start``
  on it) and four steps on the floor (``step_down_...``); each sole 0.10 m past the edge, as ``platform_20``.
- ``building`` (28, session 9, "Stairs as built"): 3 or 5 treads of 0.10 / 0.15 / 0.175 m on 0.26 and
  0.27 m treads (``overhang = 0.02``, the toe 2 cm from the riser) x 0.8 / 1.0 s, up and down; one storey,
  16 x 0.175 m = 2.8 m on 0.28 m treads, up only onto a landing (``stairs_up_...``) or down only from the top
  landing the walk starts on (``stairs_down_...``) x 0.8 / 1.0 s.
- ``stones`` (24): a row of 6 stones 0.32 m long (0.44 m wide), one per step of 0.32 m + the gap, at
  heights 5/10/15/15/10/5, 10 x 6, 15/0/15/0/15/0 and 0/10/5/15/0/10 cm (0: no stone, the floor between
  two boxes) x gaps 0.02 / 0.05 / 0.08 m x 0.8 / 1.0 s; each sole centred on its stone (3 cm from its ends).
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from lola_sim.arguments import output_dir
from lola_sim.output_paths import check_output_dir, write_text
from lola_sim.world.scenario import EDGE_MARGIN, MAX_OVERHANG, scenario_from_text, shortest_tread
from planners.errors import LolaSimError, WriteError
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
"""The least ``overhang`` [m] of a tread shorter than the sole plus two margins (0.30 m); a tread shorter than
the sole plus one margin (0.28 m) gets what its sole reaches over the nosing (0.26 m: 0.02 m)."""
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
STEP_TIME_RISES = (0.10, 0.15, 0.18)
STEP_TIME_RUN = 0.31
STEP_TIMES = (0.7, 0.9, 1.2)
"""Step times [s] of the ``step_times`` set (3 treads of 0.31 m)."""
RISES = (0.05, 0.08, 0.13, 0.16, 0.20)
RISE_RUN = 0.31
LONG_STAIRS = ((8, 0.10), (8, 0.12), (6, 0.15))
"""(treads, rise [m]) of the ``long`` set's 0.31 m staircases, written when the format capped n x rise at 1 m
(8 x 0.15 m refused, so 8 x 0.12 and 6 x 0.15 m); the ``building`` set's storey is 2.8 m."""
LONG_STEP_TIME = 0.8
UP_ONLY_TOP = 1.2
"""Top landing of an up-only staircase [m]: the last tread's step plus :data:`CLOSING` and the sole fit."""
LONG_RUNS = (0.40, 0.45)
"""Treads [m] of the ``long`` set's 3-tread staircases (one step per tread); the short ones are the
``building`` set's."""
RUN_EXTREME_RISES = (0.10, 0.15, 0.18)
HIGH_STEP_RISES = (0.05, 0.10, 0.15, 0.20)
HIGH_STEP = 0.35
"""The step up or down of the ``high_steps`` set [m] (as ``platform_20``)."""
HIGH_STEP_TIMES = (0.8, 1.0)
HIGH_STEP_TOP = 3.0
"""Length of the platform stepped up onto [m] (no way down)."""
HIGH_STEP_BEHIND = 1.0
"""How far the platform stepped down from reaches behind the start x = 0 [m]."""
STONE_LENGTH = 0.32
"""Stone extent along x [m] (``stepping_stones``): the sole 0.26 m and 3 cm at each end."""
STONE_WIDTH = 0.44
STONE_HEIGHTS = (
    (0.05, 0.10, 0.15, 0.15, 0.10, 0.05),
    (0.10,) * 6,
    (0.15, 0.0, 0.15, 0.0, 0.15, 0.0),
    (0.0, 0.10, 0.05, 0.15, 0.0, 0.10),
)
"""Heights of the 6 stones of a row [m]; 0: no stone (the sole on the floor between two stones)."""
STONE_GAPS = (0.02, 0.05, 0.08)
STONE_STEP_TIMES = (0.8, 1.0)
STONE_FIRST = 0.2
"""The first step onto the floor before the first stone [m] (``stepping_stones``)."""
STONE_AFTER = 2
"""Steps on the floor after the last stone."""
BUILDING_RISES = (0.10, 0.15, 0.175)
BUILDING_RUNS = (0.26, 0.27)
"""Short treads of the ``building`` set [m] (DIN 18065 allows main stairs from 0.26 m): the toe 2 cm from the
riser, the heel over the nosing by 2 / 1 cm going up, the toe going down (``overhang = 0.02``)."""
STOREY = (16, 0.175, 0.28)
"""(risers, rise [m], tread [m]) of the ``building`` set's storey: 2.8 m."""
SETS = ("stairs", "overhang", "platforms", "step_times", "rises", "long", "high_steps", "stones", "building")
DEFAULT_SETS = ("stairs", "overhang", "platforms")
"""The sets ``lola-sim variations`` writes without ``--sets`` (the 68 files of the tables before session 9);
``--sets all``: every set."""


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


def short_tread_overhang(run: float, robot: RobotDescription) -> float:
    """``overhang`` [m] of a ``run`` [m] tread shorter than the sole plus two margins whose sole keeps the
    margin at the riser: what the sole then reaches over the nosing (to the millimetre, up), at least
    :data:`SHORT_TREAD_OVERHANG`."""
    reach = robot.heel_length + robot.toe_axis_x + robot.toe_length + EDGE_MARGIN - run
    overhang = max(SHORT_TREAD_OVERHANG, math.ceil(round(1000.0 * reach, 6)) / 1000.0)
    if overhang > MAX_OVERHANG + 1e-9:
        shortest = shortest_tread(MAX_OVERHANG, robot)
        raise ValueError(f"a {run} m tread is shorter than the robot can stand on ({shortest:.2f} m)")
    return overhang


def staircase_text(
    rise: float,
    treads: int,
    run: float,
    step_time: float,
    *,
    hang: float | None = None,
    overhang: float | None = None,
    descend: bool = True,
    robot: RobotDescription | None = None,
) -> str:
    """A staircase of ``treads`` treads of ``rise`` [m] and ``run`` [m] up (the last the top landing, two
    treads long) and down again, one step per tread, ``step_time`` [s] per step.

    ``hang`` [m]: how far the sole reaches over each nosing (the heel going up, the toe going down);
    ``None``: the sole centred on a tread of at least sole + 2 margins, else the margin kept at the riser.
    ``overhang`` [m]: the tread's field (``None``: 0, or :func:`short_tread_overhang` for a short tread).
    ``descend=False``: up only, onto a top landing :data:`UP_ONLY_TOP` long, the :data:`CLOSING` steps on it.
    """
    robot = robot or describe_robot()
    heel, toe = robot.heel_length, robot.toe_axis_x + robot.toe_length
    sole = heel + toe
    if hang is None:
        centred = run >= sole + 2.0 * EDGE_MARGIN - 1e-9
        if overhang is None:
            overhang = 0.0 if centred else short_tread_overhang(run, robot)
        # sole point past the riser / nosing it crossed, going up / down
        up = 0.5 * (run - sole) + heel if centred else run - EDGE_MARGIN - toe
        down = up if centred else EDGE_MARGIN + heel
    else:
        overhang = hang if overhang is None else overhang
        up = heel - hang
        down = run + hang - toe
    top = 2.0 * run if descend else UP_ONLY_TOP
    first = STAIRS_START + up - sum(APPROACH)
    # up: onto treads 1 .. n-1 and onto the top; across the top; down: the first from the top's far
    # foothold (up + run past the top's start) to ``down`` past its far edge, then one tread each
    lengths = [*APPROACH, first, *[run] * (treads - 1)]
    if descend:
        lengths += [run, top - up - run + down, *[run] * (treads - 1)]
    lengths += CLOSING
    text = [
        f'description = "Variation: {treads} x {100 * rise:g} cm stairs{"" if descend else " up only"}, '
        f"{run:g} m treads"
        f'{f", sole {100 * hang:g} cm over the nosings" if hang else ""}, {step_time:g} s steps"',
        "",
        "[[terrain.stairs]]",
        'name = "stairs"',
        f"start = {STAIRS_START}",
        f"n = {treads}",
        f"rise = {rise}",
        f"run = {run}",
        f"top = {top:.4f}",
        *(["down = true"] if descend else []),
        *([f"overhang = {overhang}"] if overhang else []),
        *_walk(step_time, lengths),
    ]
    return "\n".join(text) + "\n"


def descent_text(rise: float, treads: int, run: float, step_time: float) -> str:
    """Down a staircase of ``treads`` risers of ``rise`` [m] and ``run`` [m] from its top landing, where the
    walk starts (``walk.start`` x = 0 on it, :data:`HIGH_STEP_BEHIND` behind it): the :data:`APPROACH`
    steps on the landing, one step per tread down to the floor, the :data:`CLOSING` steps on it. A
    ``down = true`` staircase whose way up lies behind the landing; its first nosing at
    :data:`STAIRS_START`, each sole placed as :func:`staircase_text` places it going down."""
    robot = describe_robot()
    heel, toe = robot.heel_length, robot.toe_axis_x + robot.toe_length
    sole = heel + toe
    centred = run >= sole + 2.0 * EDGE_MARGIN - 1e-9
    overhang = 0.0 if centred else short_tread_overhang(run, robot)
    down = 0.5 * (run - sole) + heel if centred else EDGE_MARGIN + heel  # sole point past the nosing
    top = STAIRS_START + HIGH_STEP_BEHIND
    lengths = [*APPROACH, STAIRS_START + down - sum(APPROACH), *[run] * (treads - 1), *CLOSING]
    text = [
        f'description = "Variation: {treads} x {100 * rise:g} cm stairs down only, from the top landing, '
        f'{run:g} m treads, {step_time:g} s steps"',
        "",
        "[[terrain.stairs]]",
        'name = "stairs"',
        f"start = {-HIGH_STEP_BEHIND - (treads - 1) * run:.4f}",
        f"n = {treads}",
        f"rise = {rise}",
        f"run = {run}",
        f"top = {top:.4f}",
        "down = true",
        *([f"overhang = {overhang}"] if overhang else []),
        *_walk(step_time, lengths),
    ]
    return "\n".join(text) + "\n"


def _platform(start: float, length: float, rise: float) -> list[str]:
    """The ``[[terrain.platform]]`` entry of a platform from x = ``start`` [m], ``length`` [m] long, 1 m wide,
    ``rise`` [m] high."""
    return [
        "[[terrain.platform]]",
        'name = "platform"',
        f"start = {start:.4f}",
        f"length = {length:.4f}",
        "width = 1.0",
        f"height = {rise}",
    ]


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
        *_platform(start, length, rise),
        *_walk(step_time, lengths),
    ]
    return "\n".join(text) + "\n"


def high_step_text(rise: float, step_time: float, *, up: bool) -> str:
    """One step of ``rise`` [m] and :data:`HIGH_STEP` [m], ``step_time`` [s] per step: up (``up``) onto a
    platform :data:`HIGH_STEP_TOP` long and three steps on it, ending there; or down from a platform the
    walk starts on (``walk.start`` x = 0 on it, :data:`HIGH_STEP_BEHIND` behind) and four steps on the floor.
    The sole point of the step :data:`PLATFORM_PAST_EDGE` past the edge (as ``platform_20``)."""
    edge = sum(APPROACH) + HIGH_STEP - PLATFORM_PAST_EDGE
    after: tuple[float, ...]
    if up:
        start, length, after = edge, HIGH_STEP_TOP, PLATFORM_ALONG
        what = f"{100 * rise:g} cm step up onto a platform, ending on it"
    else:
        start, length, after = -HIGH_STEP_BEHIND, edge + HIGH_STEP_BEHIND, (*PLATFORM_ALONG, 0.3)
        what = f"{100 * rise:g} cm step down from a platform the walk starts on"
    text = [
        f'description = "Variation: {what}, {HIGH_STEP:g} m step, {step_time:g} s steps"',
        "",
        *_platform(start, length, rise),
        *_walk(step_time, [*APPROACH, HIGH_STEP, *after]),
    ]
    return "\n".join(text) + "\n"


def stones_text(heights: Sequence[float], gap: float, step_time: float) -> str:
    """A row of stones :data:`STONE_LENGTH` long at ``heights`` [m] (0: no stone), ``gap`` [m] apart, one
    per step of :data:`STONE_LENGTH` + ``gap``, ``step_time`` [s] per step, each sole centred on its stone
    (the first step :data:`STONE_FIRST` on the floor, :data:`STONE_AFTER` steps on the floor after)."""
    step = STONE_LENGTH + gap
    robot = describe_robot()
    heel, toe = robot.heel_length, robot.toe_axis_x + robot.toe_length
    inside = 0.5 * (STONE_LENGTH - heel - toe)  # the sole's distance to either end of its stone
    first = STONE_FIRST + step - heel - inside  # near end of stone 1
    text = [
        f'description = "Variation: stones at {"/".join(f"{100 * h:g}" for h in heights)} cm, '
        f'{100 * gap:g} cm gaps, {step:g} m steps, {step_time:g} s steps"',
    ]
    for i, h in enumerate(heights):
        if h > 0.0:
            centre = first + i * step + 0.5 * STONE_LENGTH
            text += [
                "",
                "[[terrain.box]]",
                f'name = "s{i + 1}"',
                f"center = [{centre:.4f}, 0.0]",
                f"size = [{STONE_LENGTH}, {STONE_WIDTH}]",
                f"height = {h}",
            ]
    text += _walk(step_time, [STONE_FIRST, *[step] * (len(heights) + STONE_AFTER)])
    return "\n".join(text) + "\n"


def _mm(v: float) -> int:
    return round(1000 * v)


def variations(sets: Sequence[str] = DEFAULT_SETS) -> Iterator[Variation]:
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
    if "step_times" in sets:
        for rise, t in itertools.product(STEP_TIME_RISES, STEP_TIMES):
            name = f"stairs_3x{_mm(rise)}mm_tread{_mm(STEP_TIME_RUN)}_{_mm(t)}ms"
            yield Variation(name, staircase_text(rise, 3, STEP_TIME_RUN, t))
    if "rises" in sets:
        for rise, n, t in itertools.product(RISES, STAIR_TREADS, STAIR_STEP_TIMES):
            name = f"stairs_{n}x{_mm(rise)}mm_tread{_mm(RISE_RUN)}_{_mm(t)}ms"
            yield Variation(name, staircase_text(rise, n, RISE_RUN, t))
    if "long" in sets:
        for (n, rise), descend in itertools.product(LONG_STAIRS, (True, False)):
            t = LONG_STEP_TIME
            name = f"stairs{'' if descend else '_up'}_{n}x{_mm(rise)}mm_tread{_mm(RISE_RUN)}_{_mm(t)}ms"
            yield Variation(name, staircase_text(rise, n, RISE_RUN, t, descend=descend))
        for run, rise, t in itertools.product(LONG_RUNS, RUN_EXTREME_RISES, STAIR_STEP_TIMES):
            name = f"stairs_3x{_mm(rise)}mm_tread{_mm(run)}_{_mm(t)}ms"
            yield Variation(name, staircase_text(rise, 3, run, t))
    if "high_steps" in sets:
        for up, rise, t in itertools.product((True, False), HIGH_STEP_RISES, HIGH_STEP_TIMES):
            name = f"step_{'up' if up else 'down'}_{_mm(rise)}mm_step{_mm(HIGH_STEP)}_{_mm(t)}ms"
            yield Variation(name, high_step_text(rise, t, up=up))
    if "building" in sets:
        for rise, n, run, t in itertools.product(
            BUILDING_RISES, STAIR_TREADS, BUILDING_RUNS, STAIR_STEP_TIMES
        ):
            name = f"stairs_{n}x{_mm(rise)}mm_tread{_mm(run)}_{_mm(t)}ms"
            yield Variation(name, staircase_text(rise, n, run, t))
        n, rise, run = STOREY
        for way, t in itertools.product(("up", "down"), STAIR_STEP_TIMES):
            name = f"stairs_{way}_{n}x{_mm(rise)}mm_tread{_mm(run)}_{_mm(t)}ms"
            text = (
                staircase_text(rise, n, run, t, descend=False)
                if way == "up"
                else descent_text(rise, n, run, t)
            )
            yield Variation(name, text)
    if "stones" in sets:
        for heights, gap, t in itertools.product(STONE_HEIGHTS, STONE_GAPS, STONE_STEP_TIMES):
            cm = "-".join(f"{round(100 * h)}" for h in heights)
            name = f"stones_{cm}cm_gap{_mm(gap)}mm_{_mm(t)}ms"
            yield Variation(name, stones_text(heights, gap, t))


def write_variations(out: Path, sets: Sequence[str] = DEFAULT_SETS) -> list[Path]:
    """Write the files of ``sets`` into ``out`` (created), each checked by the scenario loader first.

    Raises:
        ScenarioError: the loader refuses a generated file (names the file and the field).
    """
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for v in variations(sets):
        path = out / f"{v.name}.toml"
        scenario_from_text(v.text, path)  # refused here, not mid-bench
        write_text(path, v.text)
        paths.append(path)
    return paths


def main(argv: Sequence[str] | None = None, prog: str = "python -m lola_sim.studies.variations") -> int:
    """``lola-sim variations --out DIR [--sets SET ... | all]``: write the files, list them."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("--out", metavar="DIR", type=output_dir, default=Path("out/variations"),
                        help="folder for the .toml files (default: out/variations)")  # fmt: skip
    sets_help = f"which sets: {', '.join(SETS)}, or all (default: {' '.join(DEFAULT_SETS)})"
    parser.add_argument("--sets", nargs="+", choices=[*SETS, "all"], default=list(DEFAULT_SETS),
                        metavar="SET", help=sets_help)  # fmt: skip
    args = parser.parse_args(argv)
    sets = SETS if "all" in args.sets else args.sets
    try:
        check_output_dir("--out", args.out)  # a file there: one line and exit 2, before any file is written
        paths = write_variations(args.out, sets)
    except WriteError as exc:  # a full disk: exit 3, as the command line's own writes
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 3
    except LolaSimError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    print(f"{len(paths)} scenario files in {args.out}; walk them with")
    print(f"  lola-sim bench --scenarios {args.out}/*.toml --methods on off --no-figures")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

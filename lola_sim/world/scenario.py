"""Scenario files (TOML in ``scenarios/``): terrain plus walking commands, parsed into a validated Scenario.

The format is documented field by field in ``scenarios/README.md``. Angles are degrees in the file and
radians in :class:`Scenario`; every other quantity is SI in both. Footholds never carry a height in the
file: the planner takes it from the terrain under the foot.

After parsing, the loader judges the footholds and swings the robot would walk (:func:`check_footholds`,
at the end of this module), so that a file is refused when it loads, never mid-walk.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from lola_sim.world.toml_table import REQUIRED, Table
from planners.errors import InfeasibleStep, ScenarioError, UnknownScenario
from planners.pattern import FootPose, Step, StepCommand
from planners.robot import SIDES, RobotDescription, describe_robot
from planners.steps import plan_steps, sole_points
from planners.terrain import Terrain, TerrainBox

#: The shipped scenario files.
SCENARIO_DIR = Path(__file__).resolve().parents[2] / "scenarios"

# Allowed ranges (closed intervals) of the walking commands.
STEP_TIME_RANGE = (0.4, 1.5)
"""Step time T_step [s], mid double support to mid double support."""
DOUBLE_SUPPORT_RANGE = (0.05, 0.5)
"""Share of the step time in double support [-]."""
MAX_LENGTH = 0.6
"""|length| [m]; the reach check (:func:`check_footholds`) is usually the tighter bound."""
MAX_LATERAL = 0.3
"""|lateral| [m]."""
MAX_TURN_DEG = 30.0
"""|turn| per step [deg]."""
CLEARANCE_RANGE = (0.02, 0.2)
"""Swing-foot clearance [m]."""
STEP_WIDTH_RANGE = (0.16, 0.4)
"""Nominal distance between the two sole points [m] (the sole is 0.14 m wide)."""
SETTLE_TIME_RANGE = (0.0, 10.0)
"""Standing time after the last step [s]."""
MAX_REPEAT = 100
MAX_TOTAL_STEPS = 1000
"""Commanded steps of a whole walk, repeats and groups expanded: a run keeps every 1 ms tick, and 1000 steps
of 0.8 s (802 s simulated) took 2.0 GB and 47 s; ``repeat = 100`` of a group of 100 steps (10000) would have
taken about 20 GB (docs/DESIGN_NOTES.md, "Inputs fuzzed (session 9)")."""
MAX_BOX_HEIGHT = 1.0
"""Height of a terrain box or platform, and of one riser of a staircase [m]."""
MAX_STAIRS_HEIGHT = 4.0
"""Height of a whole staircase, ``n`` x ``rise`` [m]: 20 treads (the most ``n`` allows) of 0.2 m (the most one
step may climb: the planner's 0.23 L_max), so a storey of 16-17 risers of 17-18 cm fits. Nothing above the
scenario loader assumes a lower terrain: the scene's boxes, the fall check (the upper body over the terrain
under it), the swing planner (its apex 0.3 m above the stance foot) and the cameras (they follow the upper
body) all measure from the terrain under the robot (docs/DESIGN_NOTES.md, "Stairs as built")."""
MAX_OVERHANG = 0.06
"""Largest ``overhang`` of stair treads [m]: Lola's heel length, so that the sole point (going up) and the toe
axis (going down, 0.13 m ahead of it on a 0.20 m toe) stay above the tread."""
MAX_TERRAIN_EXTENT = 100.0
"""|x|, |y| and sizes of terrain and start pose [m]."""
STEP_KEYS = ("length", "lateral", "turn", "step_time", "double_support", "clearance", "repeat")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: terrain plus the commanded steps (SI units, radians)."""

    name: str
    """The file's stem, e.g. ``flat_walk``."""
    path: Path
    description: str
    terrain: Terrain
    steps: tuple[StepCommand, ...]
    """The commanded steps, groups and repeats expanded, in walking order."""
    first_swing: str
    """``"left"`` or ``"right"``: the foot that swings in the first step."""
    step_width: float
    """Nominal lateral distance between the two sole points [m]."""
    start: tuple[float, float, float]
    """x, y [m] and yaw [rad] of the feet midpoint at t = 0."""
    settle_time: float
    """Standing time after the last step before the run ends [s]."""
    step_sources: tuple[str, ...] = ()
    """For each entry of :attr:`steps`, the field in the file it came from (for error messages)."""

    def swing_side(self, index: int) -> str:
        """The swing foot of step ``index`` (sides alternate, starting with :attr:`first_swing`)."""
        other = "right" if self.first_swing == "left" else "left"
        return self.first_swing if index % 2 == 0 else other


def _step_defaults() -> dict[str, float]:
    """Defaults of step time, double-support share and clearance: those of :class:`StepCommand`."""
    fields = {f.name: cast(float, f.default) for f in dataclasses.fields(StepCommand)}  # each has a default
    return {
        "step_time": fields["duration"],
        "double_support": fields["double_support_share"],
        "clearance": fields["clearance"],
    }


def _timing(t: Table, inherited: dict[str, float]) -> dict[str, float]:
    """Step time, double-support share and clearance of ``t``, falling back to ``inherited``."""
    return {
        "step_time": t.number("step_time", inherited["step_time"], lo=STEP_TIME_RANGE[0],
                              hi=STEP_TIME_RANGE[1], unit="s"),
        "double_support": t.number("double_support", inherited["double_support"],
                                   lo=DOUBLE_SUPPORT_RANGE[0], hi=DOUBLE_SUPPORT_RANGE[1]),
        "clearance": t.number("clearance", inherited["clearance"], lo=CLEARANCE_RANGE[0],
                              hi=CLEARANCE_RANGE[1], unit="m"),
    }  # fmt: skip


def _step(t: Table, inherited: dict[str, float]) -> StepCommand:
    timing = _timing(t, inherited)
    step = StepCommand(
        length=t.number("length", REQUIRED, lo=-MAX_LENGTH, hi=MAX_LENGTH, unit="m"),
        lateral=t.number("lateral", 0.0, lo=-MAX_LATERAL, hi=MAX_LATERAL, unit="m"),
        turn=math.radians(t.number("turn", 0.0, lo=-MAX_TURN_DEG, hi=MAX_TURN_DEG, unit="deg")),
        duration=timing["step_time"],
        double_support_share=timing["double_support"],
        clearance=timing["clearance"],
    )
    return step


def _walk_entries(entries: list[Table], inherited: dict[str, float]) -> list[tuple[StepCommand, str]]:
    """Expand steps, ``repeat`` and groups (an entry with ``steps``) into (command, source field) pairs."""
    out: list[tuple[StepCommand, str]] = []
    for entry in entries:
        repeat = entry.integer("repeat", 1, lo=1, hi=MAX_REPEAT)
        if entry.has("steps"):
            timing = _timing(entry, inherited)
            members = entry.tables("steps", required=True)
            for member in members:
                if member.has("steps"):
                    raise member.error(
                        "steps", "groups cannot be nested", "a step table: " + ", ".join(STEP_KEYS)
                    )
            block = _walk_entries(members, timing)
        else:
            block = [(_step(entry, inherited), entry.path)]
        entry.close()
        for k in range(repeat):
            out += [
                (cmd, src if repeat == 1 else f"{src} (repeat {k + 1} of {repeat})") for cmd, src in block
            ]
    return out


def _box(t: Table) -> TerrainBox:
    box = TerrainBox(
        name=t.string("name"),
        center_xy=t.pair("center", lo=-MAX_TERRAIN_EXTENT, hi=MAX_TERRAIN_EXTENT, unit="m"),
        size_xy=t.pair("size", lo=0.0, hi=MAX_TERRAIN_EXTENT, unit="m", positive=True),
        height=t.number("height", lo=0.0, hi=MAX_BOX_HEIGHT, unit="m", positive=True),
    )
    t.close()
    return box


def _platform(t: Table) -> list[TerrainBox]:
    """A box whose near edge lies at x = ``start``, reaching ``length`` further along +x."""
    name = t.string("name")
    start = t.number("start", lo=-MAX_TERRAIN_EXTENT, hi=MAX_TERRAIN_EXTENT, unit="m")
    length = t.number("length", lo=0.0, hi=MAX_TERRAIN_EXTENT, unit="m", positive=True)
    width = t.number("width", 1.0, lo=0.0, hi=MAX_TERRAIN_EXTENT, unit="m", positive=True)
    y = t.number("y", 0.0, lo=-MAX_TERRAIN_EXTENT, hi=MAX_TERRAIN_EXTENT, unit="m")
    height = t.number("height", lo=0.0, hi=MAX_BOX_HEIGHT, unit="m", positive=True)
    t.close()
    return [TerrainBox(name, (start + length / 2.0, y), (length, width), height)]


def shortest_tread(overhang: float, robot: RobotDescription) -> float:
    """The shortest tread [m] a sole stands on with ``overhang`` [m]: the foothold check's rule
    (:func:`_edge_problem`). The sole keeps :data:`EDGE_MARGIN` at the riser; with an ``overhang`` it may
    reach that far over the nosing, without one it keeps the margin there too."""
    sole = robot.heel_length + robot.toe_axis_x + robot.toe_length
    return sole + EDGE_MARGIN - overhang if overhang > 0.0 else sole + 2.0 * EDGE_MARGIN


def _mm_up(value: float) -> float:
    """``value`` [m] rounded up to the millimetre (a hint's number the check accepts)."""
    return math.ceil(round(value * 1000.0, 6)) / 1000.0


def _check_tread(t: Table, key: str, length: float, overhang: float, robot: RobotDescription) -> None:
    """A tread must hold the sole with :data:`EDGE_MARGIN` at its riser; the sole may reach over the nosing by
    ``overhang``, without one it keeps the margin there too (:func:`shortest_tread`)."""
    shortest = shortest_tread(overhang, robot)
    if length >= shortest - 1e-9:
        return
    sole = robot.heel_length + robot.toe_axis_x + robot.toe_length
    nosing = (
        f"less the {overhang} m it may reach over the nosing (overhang)"
        if overhang > 0.0
        else f"and {EDGE_MARGIN} m at the nosing (no overhang)"
    )
    needed = _mm_up(sole + EDGE_MARGIN - length)  # the overhang that makes ``length`` enough
    if needed <= 0.0:
        fix = "; or any 'overhang' > 0 m (the sole may then reach over the nosing by it)"
    elif needed <= MAX_OVERHANG:
        fix = f"; or overhang >= {needed:.3f} m (the sole reaching over the nosing by it)"
    else:
        fix = ""
    raise t.error(
        key,
        f"a tread of {length} m is shorter than the robot can stand on: the {sole:.2f} m sole plus "
        f"{EDGE_MARGIN} m at the riser {nosing} need {shortest:.3f} m",
        f"{key} >= {_mm_up(shortest):.3f} m with overhang = {overhang} m{fix}; 'overhang' is at most "
        f"{MAX_OVERHANG} m (treads from {shortest_tread(MAX_OVERHANG, robot):.2f} m)",
    )


def _stairs(t: Table, robot: RobotDescription) -> list[TerrainBox]:
    """``n`` treads rising ``rise`` each ``run`` along +x from x = ``start``; the top is ``top`` long.

    With ``down = true`` the stairs descend again after the top, mirrored (a podium). A sole standing on a
    tread may reach ``overhang`` past its nosing (the edge above the lower neighbour, behind the heel going
    up, ahead of the toe going down); a tread shorter than the sole plus the margins is refused here, naming
    ``run`` (or ``top``) and the shortest tread the robot can use.
    """
    name = t.string("name")
    start = t.number("start", lo=-MAX_TERRAIN_EXTENT, hi=MAX_TERRAIN_EXTENT, unit="m")
    n = t.integer("n", lo=1, hi=20)
    rise = t.number("rise", lo=0.0, hi=MAX_BOX_HEIGHT, unit="m", positive=True)
    if n * rise > MAX_STAIRS_HEIGHT + 1e-9:
        raise t.error(
            "rise",
            f"{n} risers of {rise:g} m make a staircase {n * rise:.4g} m high",
            f"a number in (0, {MAX_STAIRS_HEIGHT / n:.4g}] m with n = {n}: a staircase at most "
            f"{MAX_STAIRS_HEIGHT:g} m high (20 risers of 0.2 m)",
        )
    run = t.number("run", lo=0.0, hi=5.0, unit="m", positive=True)
    top = t.number("top", run, lo=0.0, hi=MAX_TERRAIN_EXTENT, unit="m", positive=True)
    width = t.number("width", 1.0, lo=0.0, hi=MAX_TERRAIN_EXTENT, unit="m", positive=True)
    y = t.number("y", 0.0, lo=-MAX_TERRAIN_EXTENT, hi=MAX_TERRAIN_EXTENT, unit="m")
    down = t.boolean("down", False)
    overhang = t.number("overhang", 0.0, lo=0.0, hi=MAX_OVERHANG, unit="m")
    _check_tread(t, "run", run, overhang, robot)
    _check_tread(t, "top", top, overhang, robot)
    t.close()
    lengths = [run] * (n - 1) + [top] + ([run] * (n - 1) if down else [])
    heights = [rise * (i + 1) for i in range(n)] + (
        [rise * (n - 1 - i) for i in range(n - 1)] if down else []
    )
    names = [f"{name}_{i + 1}" for i in range(n)] + (
        [f"{name}_down_{i + 1}" for i in range(n - 1)] if down else []
    )
    boxes, x = [], start
    for box_name, length, height in zip(names, lengths, heights, strict=True):
        boxes.append(TerrainBox(box_name, (x + length / 2.0, y), (length, width), height, overhang))
        x += length
    return boxes


def _terrain(t: Table, robot: RobotDescription) -> Terrain:
    boxes: list[tuple[TerrainBox, Table]] = []
    stairs = functools.partial(_stairs, robot=robot)
    for kind, build in (("box", lambda b: [_box(b)]), ("platform", _platform), ("stairs", stairs)):
        for entry in t.tables(kind):
            boxes += [(box, entry) for box in build(entry)]
    t.close()
    seen: set[str] = set()
    for box, entry in boxes:
        if box.name in seen:
            raise entry.error("name", f"terrain box name {box.name!r} is used twice", "unique names")
        seen.add(box.name)
    return Terrain(tuple(box for box, _ in boxes))


def _parse(path: Path, data: dict, robot: RobotDescription, check_swings: bool = True) -> Scenario:
    top = Table(str(path), "", data)
    description = top.string("description")
    terrain = _terrain(top.table("terrain"), robot)
    walk = top.table("walk", required=True)
    hip_spacing = float(robot.hip_offset["left"][1] - robot.hip_offset["right"][1])
    start = walk.table("start")
    start_pose = (
        start.number("x", 0.0, lo=-MAX_TERRAIN_EXTENT, hi=MAX_TERRAIN_EXTENT, unit="m"),
        start.number("y", 0.0, lo=-MAX_TERRAIN_EXTENT, hi=MAX_TERRAIN_EXTENT, unit="m"),
        math.radians(start.number("yaw", 0.0, lo=-180.0, hi=180.0, unit="deg")),
    )
    start.close()
    first_swing = walk.string("first_swing", "left", choices=("left", "right"))
    step_width = walk.number(
        "step_width", hip_spacing, lo=STEP_WIDTH_RANGE[0], hi=STEP_WIDTH_RANGE[1], unit="m"
    )
    settle = walk.number("settle_time", 1.0, lo=SETTLE_TIME_RANGE[0], hi=SETTLE_TIME_RANGE[1], unit="s")
    timing = _timing(walk, _step_defaults())
    steps = _walk_entries(walk.tables("steps", required=True), timing)
    if len(steps) > MAX_TOTAL_STEPS:
        raise walk.error(
            "steps",
            f"{len(steps)} steps once repeats and groups are expanded",
            f"at most {MAX_TOTAL_STEPS} steps in all (a run keeps every 1 ms tick: 1000 steps of 0.8 s "
            "took 2 GB); split the walk into several files",
        )
    walk.close()
    top.close()
    scenario = Scenario(
        name=path.stem,
        path=path,
        description=description,
        terrain=terrain,
        steps=tuple(cmd for cmd, _ in steps),
        first_swing=first_swing,
        step_width=step_width,
        start=start_pose,
        settle_time=settle,
        step_sources=tuple(src for _, src in steps),
    )
    check_footholds(scenario, robot, swings=check_swings)
    return scenario


def shipped_names() -> tuple[str, ...]:
    """Names of the scenario files in ``scenarios/``, sorted."""
    return tuple(sorted(p.stem for p in SCENARIO_DIR.glob("*.toml")))


def load_scenario(
    name_or_path: str | Path, robot: RobotDescription | None = None, *, check_swings: bool = True
) -> Scenario:
    """Load and validate a shipped scenario by name (``flat_walk``) or any scenario file by path.

    A shipped name loads ``scenarios/<robot>/<name>.toml`` when the robot has its own version of the scenario
    there (footholds placed for its feet: Talos' sole reaches 0.10 m behind its sole point, Lola's 0.06 m),
    else ``scenarios/<name>.toml``.

    Args:
        name_or_path: a shipped name, or a path (a ``Path``, or a string ending in ``.toml`` or holding a
            ``/``).
        robot: the robot whose reach the footholds are checked against (default: ``describe_robot()``).
        check_swings: also plan every swing and refuse one that cannot clear the terrain (default); off
            only for listings of files that are known to be good.

    Raises:
        UnknownScenario: no such shipped scenario or file; the message lists the shipped ones.
        ScenarioError: the file is not valid TOML or breaks the format (names the file and the field), a
            folder, or not readable.
    """
    text = str(name_or_path)
    is_path = isinstance(name_or_path, Path) or text.endswith(".toml") or "/" in text
    path = Path(name_or_path) if is_path else SCENARIO_DIR / f"{text}.toml"
    own = None if is_path or robot is None else SCENARIO_DIR / robot.name / f"{text}.toml"
    try:
        if own is not None and own.is_file():
            path = own
        if path.is_dir():
            raise ScenarioError(str(path), "(file)", "is a folder", "a scenario .toml file or a shipped name")
        kind = "file" if path.is_file() else "other" if path.exists() else None
    except OSError as exc:  # a name too long for the file system, a loop of links
        if not is_path:  # no shipped scenario has such a name
            raise UnknownScenario(text, shipped_names()) from None
        problem = f"cannot be used as a file name: {exc.strerror or exc}"
        raise ScenarioError(text, "(file)", problem, "a scenario .toml file or a shipped name") from None
    if kind is None:
        raise UnknownScenario(text, shipped_names())
    if kind == "other":  # a device, a pipe or a socket: reading one may never end
        raise ScenarioError(str(path), "(file)", "is not a regular file (a device, pipe or socket)",
                            "a scenario .toml file or a shipped name")  # fmt: skip
    try:  # utf-8-sig: a byte-order mark some editors write is not part of the TOML
        source = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise ScenarioError(str(path), "(file)", f"cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(str(path), "(encoding)", str(exc), "UTF-8 text") from None
    return scenario_from_text(source, path, robot, check_swings=check_swings)


def scenario_from_text(
    text: str, path: str | Path, robot: RobotDescription | None = None, *, check_swings: bool = True
) -> Scenario:
    """A scenario file's TOML ``text``, validated as :func:`load_scenario` does the file at ``path`` (its
    name and the messages' file; the file need not exist: a study's worker on another machine gets the
    text).

    Raises:
        ScenarioError: the text is not valid TOML or breaks the format (names ``path`` and the field).
    """
    path = Path(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), "(syntax)", str(exc), "TOML 1.0") from None
    return _parse(path, data, robot if robot is not None else describe_robot(), check_swings)


def list_scenarios(check_swings: bool = True) -> tuple[Scenario, ...]:
    """All shipped scenarios, loaded and validated, sorted by name (``check_swings``: as in
    :func:`load_scenario`).

    Raises:
        ScenarioError: a shipped file is broken (never skipped silently).
    """
    return tuple(load_scenario(name, check_swings=check_swings) for name in shipped_names())


# ---- Feasibility at load time.
#
# Feasibility of a scenario's footholds and swings at load time: the planner's own checks plus a margin.
#
# The footholds are those of :func:`planners.steps.plan_steps` (stage 1 of the planning cycle, the same code
# the run uses), so a file is judged by the convention the robot walks by. On top of the planner's checks
# (reach, height change, width, feet crossing, hip-yaw range, soles straddling an edge) every sole, grown by
# :data:`EDGE_MARGIN` on each side, must lie on one terrain level, which leaves room for tracking errors.
# Every swing is then planned as the run plans it (:func:`planners.swing.plan_swing`), so a swing foot that
# cannot clear a box is refused when the file loads, never found first mid-walk.


EDGE_MARGIN = 0.02
"""The sole, grown by this much on every side, must lie on one terrain level [m]."""

EDGE_TOLERANCE = 1e-6
"""A margin met to within this counts as met [m]: a sole grown by :data:`EDGE_MARGIN` on a tread exactly that
much longer than the sole (0.30 m for the 0.26 m sole) ends on the tread's edges, which the neighbour boxes
share, and floating-point rounding put it over them (the tread check of ``_check_tread`` lets it pass)."""

#: Which file field an :class:`InfeasibleStep` points at, by the name of its first value.
_FIELD_OF_VALUE = {
    "length": "length",
    "turn": "turn",
    "lateral_distance": "lateral",
    "width": "lateral",
    "duration": "step_time",
    "share": "double_support",
    "clearance": "clearance",
}


def initial_feet(scenario: Scenario) -> dict[str, FootPose]:
    """Both sole points at t = 0: ``step_width`` apart about the start pose, on the terrain."""
    x0, y0, yaw0 = scenario.start
    left = np.array([-np.sin(yaw0), np.cos(yaw0)])
    feet = {}
    for side, sign in zip(SIDES, (1.0, -1.0), strict=True):
        xy = np.array([x0, y0]) + sign * 0.5 * scenario.step_width * left
        z = float(scenario.terrain.height_at(xy[0], xy[1]))
        feet[side] = FootPose(position=np.array([xy[0], xy[1], z]), yaw=yaw0)
    return feet


def sole_outline(robot: RobotDescription, foot: FootPose, grow: float = 0.0) -> np.ndarray:
    """Points (n, 2) covering the sole of ``foot`` (heel edge to toe tip) grown by ``grow`` [m], world."""
    local = sole_points(robot, n_x=15, n_y=5, inflate=grow)
    c, s = np.cos(foot.yaw), np.sin(foot.yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(foot.position[:2])


def _edge_problem(robot: RobotDescription, terrain: Terrain, side: str, foot: FootPose) -> str | None:
    """What is wrong with a foothold near an edge, or ``None``.

    The sole grown by :data:`EDGE_MARGIN` must lie on one level; on a box with an ``overhang`` (a stair
    tread) it may instead reach over lower terrain by up to that overhang plus the margin, never towards
    higher terrain (a riser)."""
    points = sole_outline(robot, foot, EDGE_MARGIN - EDGE_TOLERANCE)
    z = terrain.height_at(points[:, 0], points[:, 1])
    if float(z.max() - z.min()) <= 1e-9:
        return None
    footing = terrain.footing(sole_outline(robot, foot))
    box = footing.box
    if box is not None and box.overhang > 0.0 and float(z.max()) <= footing.height + 1e-9:
        low = z < footing.height - 1e-9
        reach = float(box.distance_outside(points[low, 0], points[low, 1]).max())
        if reach <= box.overhang + EDGE_MARGIN + 1e-9:
            return None
    edges = [b.name for b in terrain.boxes if len(set(b.contains(points[:, 0], points[:, 1]))) > 1]
    x, y = foot.position[:2]
    reach_over = (
        f"; it may reach over the nosing of {box.name!r} by at most {box.overhang} m (its overhang)"
        if box is not None and box.overhang > 0.0
        else ""
    )
    return (
        f"the {side} sole at x={x:.3f}, y={y:.3f} m lies within {EDGE_MARGIN} m of the edge of terrain box "
        f"{', '.join(repr(e) for e in edges)} (heights {z.min():.3f} .. {z.max():.3f} m around it)"
        + reach_over
    )


def _source(scenario: Scenario, index: int) -> tuple[str, str]:
    """(field, where) of step ``index``: its entry in the file and a readable description."""
    if index >= len(scenario.steps):
        last = scenario.step_sources[-1].partition(" ")[0] if scenario.step_sources else "walk.steps"
        return last, f"the closing step (step {index}, added after the last command)"
    source = scenario.step_sources[index] if scenario.step_sources else f"walk.steps[{index}]"
    entry, _, note = source.partition(" ")
    where = f"step {index} ({scenario.swing_side(index)} foot)" + (f", {note.strip('()')}" if note else "")
    return entry, where


def planned_steps(scenario: Scenario, robot: RobotDescription) -> tuple[Step, ...]:
    """The scenario's steps as the planner's stage 1 makes them (closing step included).

    Raises:
        ScenarioError: a foothold the planner rejects (:class:`InfeasibleStep`), naming the step's field.
    """
    try:
        return plan_steps(
            scenario.steps,
            scenario.terrain,
            robot,
            initial_feet(scenario),
            scenario.first_swing,
            scenario.step_width,
            settle_time=scenario.settle_time,
        )
    except InfeasibleStep as exc:
        entry, where = _source(scenario, exc.step)
        first = next(iter(exc.values), "")
        field = f"{entry}.{_FIELD_OF_VALUE[first]}" if first in _FIELD_OF_VALUE else entry
        if exc.reason.startswith("the initial"):
            field, where = "walk.start", "the initial stance"
        limits = [f"{k} = {v:.4g}" for k, v in exc.values.items() if k.startswith(("max_", "min_"))]
        allowed = ", ".join(limits) if limits else "a foothold the legs reach, flat on one terrain level"
        if robot.name != "lola":  # the shipped scenarios are Lola's: say whose legs and soles
            allowed += f"; for the robot {robot.name}, whose legs and soles differ from Lola's"
        values = ", ".join(f"{k}={v:.4g}" for k, v in exc.values.items())
        problem = f"{where}: infeasible step: {exc.reason} ({values}) at t={exc.t:.2f} s"
        raise ScenarioError(str(scenario.path), field, problem, allowed) from exc


def check_footholds(scenario: Scenario, robot: RobotDescription, swings: bool = True) -> tuple[Step, ...]:
    """Check every foothold of ``scenario`` against the robot's reach and the terrain; return the steps.

    With ``swings`` (the default) every swing is planned too (:func:`check_swings`); a listing of the
    shipped files leaves that out, since it needs the swing planner's SciPy and the files are tested.

    Raises:
        ScenarioError: the planner rejects a step (out of reach, too high, too wide, feet crossing, on an
            edge), or a sole lies within :data:`EDGE_MARGIN` of a terrain edge; names the step's field.
    """
    file = str(scenario.path)
    allowed = (
        f"the whole sole (heel {robot.heel_length:.2f} m behind, toe tip "
        f"{robot.toe_axis_x + robot.toe_length:.2f} m ahead of the sole point) plus {EDGE_MARGIN} m "
        "on one terrain level"
    )
    for side, foot in initial_feet(scenario).items():
        problem = _edge_problem(robot, scenario.terrain, side, foot)
        if problem:
            raise ScenarioError(file, "walk.start", f"the initial stance: {problem}", allowed)
    steps = planned_steps(scenario, robot)
    for step in steps:
        problem = _edge_problem(robot, scenario.terrain, step.swing_side, step.target)
        if problem:
            entry, where = _source(scenario, step.index)
            raise ScenarioError(file, entry, f"{where}: {problem}", allowed)
    if swings:
        check_swings(scenario, robot, steps)
    return steps


def check_swings(scenario: Scenario, robot: RobotDescription, steps: tuple[Step, ...]) -> None:
    """Plan every step's swing as the run will (planners/swing.py, default shape) before walking.

    Raises:
        ScenarioError: a swing foot cannot clear a terrain box between or beside its footholds; names the
            step's field, the box, the height the swing would need and the highest it may reach.
    """
    from planners.swing import FootTrajectoryConfig, plan_swing  # SciPy: only where swings are planned

    config = FootTrajectoryConfig()
    for step in steps:
        try:
            plan_swing(step, robot, scenario.terrain, config)
        except InfeasibleStep as exc:
            entry, where = _source(scenario, step.index)
            v = exc.values
            problem = (
                f"{where}: {exc.reason} at t={exc.t:.2f} s: the swing would need its sole at "
                f"z={v['apex_needed']:.3f} m over the {v['box_height']:.3f} m high box"
            )
            allowed = (
                f"swing apex at most z={v['max_apex']:.3f} m ({config.max_swing_height} m above the stance "
                f"foot): lower the box, move it out of the {robot.foot_width:.2f} m corridor the sole sweeps "
                "(plus 0.01 m), or place the footholds so that the swing passes beside it"
            )
            raise ScenarioError(str(scenario.path), entry, problem, allowed) from exc

"""Scenario files: the shipped ones load and keep their promises; bad files fail naming file and field."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from lola_sim.world.scenario import (
    EDGE_MARGIN,
    SCENARIO_DIR,
    Scenario,
    initial_feet,
    list_scenarios,
    load_scenario,
    planned_steps,
    shipped_names,
    sole_outline,
)
from planners.errors import ScenarioError, UnknownScenario

SHIPPED = (
    "fast_walk", "flat_walk", "platform_10", "platform_12_5", "platform_20", "podium", "side_step", "stairs",
    "stairs_15", "stairs_18", "step_up_7_5", "stepping_stones", "turn",
)  # fmt: skip

MINIMAL = """
description = "test"
[walk]
[[walk.steps]]
length = 0.3
"""


def write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def footholds(scenario: Scenario, robot) -> list[tuple[str, np.ndarray, float]]:
    """(side, sole point, yaw) of the initial feet, then of every landing foot (closing step included)."""
    feet = [(side, pose.position, pose.yaw) for side, pose in initial_feet(scenario).items()]
    return feet + [(s.swing_side, s.target.position, s.target.yaw) for s in planned_steps(scenario, robot)]


def test_every_shipped_scenario_loads_with_a_description_and_steps():
    scenarios = list_scenarios()
    assert tuple(s.name for s in scenarios) == SHIPPED
    for s in scenarios:
        assert isinstance(s, Scenario) and s.description and len(s.steps) >= 5
        assert s.path.parent == SCENARIO_DIR
        assert len(s.step_sources) == len(s.steps)


def test_flat_walk_has_ten_steps_of_0_3_m_at_0_8_s():
    s = load_scenario("flat_walk")
    cruise = [c for c in s.steps if c.length == pytest.approx(0.3)]
    assert len(cruise) >= 10
    assert all(c.duration == pytest.approx(0.8) for c in cruise)
    assert s.terrain.boxes == ()


def test_turn_scenario_turns_at_least_45_degrees_in_radians(robot):
    s = load_scenario("turn")
    total = sum(c.turn for c in s.steps)
    assert math.degrees(total) >= 45.0
    assert max(abs(c.turn) for c in s.steps) == pytest.approx(math.radians(7.0))
    assert footholds(s, robot)[-1][2] == pytest.approx(total)


def test_side_step_moves_each_foot_left_without_advancing(robot):
    s = load_scenario("side_step")
    feet = footholds(s, robot)
    assert len(feet) == 2 + 6 and all(c.length == 0.0 for c in s.steps)
    for before, after in zip(feet[:-2], feet[2:], strict=True):  # same foot, consecutive footholds
        assert after[0] == before[0]
        assert after[1][1] - before[1][1] == pytest.approx(0.1)
        assert after[1][0] == pytest.approx(before[1][0])


def test_fast_walk_keeps_0_5_m_at_0_7_s_for_at_least_six_steps():
    s = load_scenario("fast_walk")
    fast = [c.length == pytest.approx(0.5) and c.duration == pytest.approx(0.7) for c in s.steps]
    runs = [len(m) for m in re.findall(r"1+", "".join("1" if f else "0" for f in fast))]
    assert max(runs) >= 6
    assert s.steps[0].length < 0.5  # accelerates from rest


@pytest.mark.parametrize(
    ("name", "heights"),
    [
        ("step_up_7_5", {0.0, 0.075}),
        ("platform_10", {0.0, 0.10}),
        ("platform_12_5", {0.0, 0.125}),
        ("podium", {0.0, 0.1, 0.2}),
        ("stairs", {0.0, 0.08, 0.16, 0.24, 0.32}),
        ("stairs_15", {0.0, 0.15, 0.3, 0.45}),
        ("stairs_18", {0.0, 0.18, 0.36, 0.54, 0.72, 0.9}),
        ("platform_20", {0.0, 0.2}),
    ],
)
def test_terrain_scenarios_put_footholds_on_every_level_and_never_on_an_edge(name, heights, robot):
    s = load_scenario(name)
    steps = planned_steps(s, robot)
    assert {round(float(st.target.position[2]), 4) for st in steps} | {0.0} == heights
    for st in steps:
        lo, hi = s.terrain.height_range_under(sole_outline(robot, st.target, EDGE_MARGIN))
        assert lo == pytest.approx(hi) == pytest.approx(st.target.position[2])


def test_platform_scenarios_walk_up_and_come_down_again(robot):
    for name in ("platform_10", "platform_12_5", "platform_20", "podium", "stairs_15", "stairs_18"):
        z = [float(f[1][2]) for f in footholds(load_scenario(name), robot)]
        assert max(z) > 0.0 and z[0] == z[-1] == 0.0, name


def test_readme_example_loads(tmp_path):
    readme = (SCENARIO_DIR / "README.md").read_text()
    example = re.search(r"```toml\n(.*?)```", readme, re.S)
    assert example is not None
    s = load_scenario(write(tmp_path, example.group(1)))
    assert s.terrain.boxes[0].height == pytest.approx(0.10)
    assert len(s.steps) == 1 + 3 + 1 + 4
    assert s.steps[4].duration == pytest.approx(1.0)


def test_readme_lists_every_shipped_scenario():
    readme = (SCENARIO_DIR / "README.md").read_text()
    for name in shipped_names():
        assert f"| `{name}` |" in readme


def test_defaults_come_from_step_command_and_the_robot(tmp_path, robot):
    s = load_scenario(write(tmp_path, MINIMAL))
    (step,) = s.steps
    assert (step.duration, step.double_support_share, step.clearance) == (0.8, 0.2, 0.06)
    assert s.step_width == pytest.approx(robot.hip_offset["left"][1] - robot.hip_offset["right"][1])
    assert s.first_swing == "left" and s.start == (0.0, 0.0, 0.0) and s.settle_time == 1.0


def test_groups_repeat_and_inherit_timing(tmp_path):
    text = (
        MINIMAL
        + """
[[walk.steps]]
repeat = 2
step_time = 1.0
steps = [{ length = 0.2 }, { length = 0.1, step_time = 0.6, turn = -10 }]
"""
    )
    s = load_scenario(write(tmp_path, text))
    assert [c.length for c in s.steps] == [0.3, 0.2, 0.1, 0.2, 0.1]
    assert [c.duration for c in s.steps] == [0.8, 1.0, 0.6, 1.0, 0.6]
    assert s.steps[2].turn == pytest.approx(math.radians(-10.0))
    assert s.step_sources[3] == "walk.steps[1].steps[0] (repeat 2 of 2)"


def test_stairs_with_down_make_a_mirrored_podium(tmp_path):
    text = """
description = "stairs"
[[terrain.stairs]]
name = "s"
start = 1.0
n = 3
rise = 0.05
run = 0.4
top = 1.0
down = true
[walk]
[[walk.steps]]
length = 0.3
"""
    boxes = load_scenario(write(tmp_path, text)).terrain.boxes
    assert [b.name for b in boxes] == ["s_1", "s_2", "s_3", "s_down_1", "s_down_2"]
    np.testing.assert_allclose([b.height for b in boxes], [0.05, 0.10, 0.15, 0.10, 0.05])
    np.testing.assert_allclose([b.size_xy[0] for b in boxes], [0.4, 0.4, 1.0, 0.4, 0.4])
    np.testing.assert_allclose([b.center_xy[0] for b in boxes], [1.2, 1.6, 2.3, 3.0, 3.4])


def test_stairs_without_down_end_on_their_top_tread(tmp_path):
    text = """
description = "stairs"
[[terrain.stairs]]
name = "s"
start = 1.0
n = 2
rise = 0.1
run = 0.35
top = 1.0
[walk]
[[walk.steps]]
length = 0.3
"""
    boxes = load_scenario(write(tmp_path, text)).terrain.boxes
    assert [b.name for b in boxes] == ["s_1", "s_2"]
    np.testing.assert_allclose([b.height for b in boxes], [0.1, 0.2])
    np.testing.assert_allclose([b.size_xy[0] for b in boxes], [0.35, 1.0])


BAD_FILES = [
    # (case, text appended to or replacing MINIMAL, field, message part)
    ("missing field", MINIMAL + "[[walk.steps]]\nlateral = 0.1\n", "walk.steps[1].length", "missing field"),
    ("wrong type", MINIMAL + '[[walk.steps]]\nlength = "far"\n', "walk.steps[1].length", "expected a number"),
    ("unknown key", MINIMAL.replace("length", "lenght"), "walk.steps[0].length", "found 'lenght'"),
    ("unknown top key", "colour = 1\n" + MINIMAL, "colour", "unknown key"),
    (
        "typo in walk",
        MINIMAL.replace("[walk]", "[walk]\nstep_tme = 0.7"),
        "walk.step_tme",
        "did you mean 'step_time'",
    ),
    ("step time", MINIMAL + "step_time = 1.6\n", "walk.steps[0].step_time", "out of range"),
    ("double support", MINIMAL + "double_support = 0.6\n", "walk.steps[0].double_support", "out of range"),
    ("length", MINIMAL.replace("0.3", "0.7"), "walk.steps[0].length", "out of range"),
    ("lateral", MINIMAL + "lateral = 0.31\n", "walk.steps[0].lateral", "out of range"),
    ("turn", MINIMAL + "turn = 31\n", "walk.steps[0].turn", "31 deg is out of range"),
    ("clearance", MINIMAL + "clearance = 0.01\n", "walk.steps[0].clearance", "out of range"),
    ("not finite", MINIMAL + "clearance = nan\n", "walk.steps[0].clearance", "not finite"),
    ("bool is no number", MINIMAL + "turn = true\n", "walk.steps[0].turn", "expected a number"),
    (
        "side",
        MINIMAL.replace("[walk]", '[walk]\nfirst_swing = "up"'),
        "walk.first_swing",
        "'up' is not allowed",
    ),
    ("no steps", 'description = "x"\n[walk]\nsteps = []\n', "walk.steps", "is empty"),
    ("no walk", 'description = "x"\n', "walk", "missing field"),
    ("no description", MINIMAL.replace('description = "test"', ""), "description", "missing field"),
    ("syntax", MINIMAL + "length = = 3\n", "(syntax)", "line"),
    ("reach", MINIMAL.replace("0.3", "0.59"), "walk.steps[0].length", "longer than the legs reach"),
    (
        "crossing",
        MINIMAL + "lateral = -0.05\n",
        "walk.steps[0].lateral",
        "would cross the stance foot",
    ),
    ("too wide", MINIMAL + "lateral = 0.3\n", "walk.steps[0].lateral", "wider than the legs reach"),
    (
        "near an edge",
        MINIMAL + '[[terrain.platform]]\nname = "p"\nstart = 0.23\nlength = 1\nheight = 0.1\n',
        "walk.steps[0]",
        "within 0.02 m of the edge of terrain box 'p'",
    ),
    (
        "closing step on an edge",
        MINIMAL + '[[terrain.box]]\nname = "p"\ncenter = [0.5, -0.09]\nsize = [0.2, 0.16]\nheight = 0.1\n',
        "walk.steps[0]",
        "the closing step",
    ),
    (
        "nested group",
        MINIMAL + "[[walk.steps]]\nsteps = [{ steps = [{ length = 0.1 }] }]\n",
        "walk.steps[1].steps[0].steps",
        "cannot be nested",
    ),
    (
        "pair",
        MINIMAL + '[[terrain.box]]\nname = "b"\ncenter = [1.0]\nsize = [1, 1]\nheight = 0.1\n',
        "terrain.box[0].center",
        "array of two numbers",
    ),
    (
        "pair element",
        MINIMAL + '[[terrain.box]]\nname = "b"\ncenter = [1.0, 2.0]\nsize = [1, 0]\nheight = 0.1\n',
        "terrain.box[0].size[1]",
        "out of range",
    ),
    (
        "duplicate box",
        MINIMAL
        + '[[terrain.box]]\nname = "b"\ncenter = [5, 0]\nsize = [1, 1]\nheight = 0.1\n'
        + '[[terrain.platform]]\nname = "b"\nstart = 7\nlength = 1\nheight = 0.1\n',
        "terrain.platform[0].name",
        "used twice",
    ),
    (
        "height out of reach",
        MINIMAL + '[[terrain.platform]]\nname = "p"\nstart = 0.23\nlength = 1\nheight = 0.25\n',
        "walk.steps[0]",
        "higher than the legs reach",
    ),
    (
        "edge",
        MINIMAL + '[[terrain.platform]]\nname = "p"\nstart = 0.4\nlength = 1\nheight = 0.1\n',
        "walk.steps[0]",
        "straddles a terrain edge",
    ),
    (
        "start on an edge",
        MINIMAL + '[[terrain.platform]]\nname = "p"\nstart = 0.1\nlength = 1\nheight = 0.1\n',
        "walk.start",
        "edge of terrain box 'p'",
    ),
]


@pytest.mark.parametrize(("case", "text", "field", "message"), BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_file_raises_scenario_error_naming_file_field_and_allowed(tmp_path, case, text, field, message):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert err.file == str(path)
    assert err.field == field
    assert message in str(err)
    assert str(path) in str(err) and f"'{field}'" in str(err)
    assert err.allowed  # every error says what is allowed


def test_reach_error_names_the_step_and_its_repeat(tmp_path):
    text = MINIMAL + "[[walk.steps]]\nrepeat = 3\nlength = 0.55\n[[walk.steps]]\nlength = 0.58\n"
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text))
    assert info.value.field == "walk.steps[2].length"
    assert "step 4 (left foot)" in str(info.value)


def test_unknown_name_lists_the_shipped_scenarios():
    with pytest.raises(UnknownScenario) as info:
        load_scenario("stairs_of_doom")
    assert info.value.available == sorted(SHIPPED)
    assert "flat_walk" in str(info.value) and "stairs_of_doom" in str(info.value)


def test_missing_file_path_is_an_unknown_scenario(tmp_path):
    with pytest.raises(UnknownScenario):
        load_scenario(tmp_path / "absent.toml")


STAIRS_28 = """
description = "three 15 cm stairs, 0.28 m treads"
[[terrain.stairs]]
name = "s"
start = 1.0
n = 3
rise = 0.15
run = 0.28
top = 0.6
down = true
{overhang}
[walk]
step_time = 1.0
[[walk.steps]]
length = 0.2
[[walk.steps]]
length = 0.3
[[walk.steps]]
length = 0.26
[[walk.steps]]
repeat = 3
length = {up}
[[walk.steps]]
repeat = 2
length = 0.33
[[walk.steps]]
repeat = 3
length = 0.28
"""


def test_tread_shorter_than_the_sole_and_margins_names_the_run_and_the_shortest_tread(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, STAIRS_28.format(overhang="", up=0.28)))
    err = info.value
    assert err.field == "terrain.stairs[0].run"
    assert "tread of 0.28 m" in err.problem and "0.300 m" in err.problem and "foothold" not in str(err)
    assert "run >= 0.300 m" in err.allowed and "any 'overhang' > 0 m" in err.allowed
    assert "'overhang' is at most 0.06 m (treads from 0.22 m)" in err.allowed


def test_overhang_lets_soles_reach_over_the_nosing_of_0_28_m_treads(tmp_path, robot):
    scenario = load_scenario(write(tmp_path, STAIRS_28.format(overhang="overhang = 0.04", up=0.28)))
    assert all(box.overhang == 0.04 for box in scenario.terrain.boxes)
    on_treads = [(x, z) for _, (x, _, z), _ in footholds(scenario, robot) if z > 0.0]
    np.testing.assert_allclose(on_treads, [(1.04, 0.15), (1.32, 0.3), (1.6, 0.45), (1.93, 0.45), (2.26, 0.3),
                                           (2.54, 0.15)], atol=1e-9)  # fmt: skip
    # 1 cm shorter steps up: the third heel 5 cm over its nosing, more than the overhang allows ...
    with pytest.raises(ScenarioError, match=r"straddles .*overhang=0.05, max_overhang=0.04"):
        load_scenario(write(tmp_path, STAIRS_28.format(overhang="overhang = 0.04", up=0.27)))
    # ... and a toe 1.5 cm from the next riser, which no overhang excuses.
    near_riser = STAIRS_28.format(overhang="overhang = 0.04", up=0.28).split("[[walk.steps]]\nrepeat = 3")[0]
    with pytest.raises(ScenarioError, match=r"step 3 .*within 0.02 m of the edge.*may reach over the nosing"):
        load_scenario(write(tmp_path, near_riser + "[[walk.steps]]\nlength = 0.305\n"))


def test_a_swing_that_cannot_clear_a_box_is_refused_at_load_time_naming_the_box(tmp_path):
    text = (SCENARIO_DIR / "stepping_stones.toml").read_text().replace("height = 0.20", "height = 0.5")
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text))
    err = info.value
    assert err.field == "walk.steps[1]" and "step 4 (left foot), repeat 4 of 8" in err.problem
    assert "cannot clear terrain box 'post'" in err.problem and "z=0.560 m" in err.problem
    assert "at most z=0.400 m (0.3 m above the stance foot)" in err.allowed


STAIRS_30 = """
description = "three 15 cm stairs, 0.30 m treads: the sole plus the loader's two 2 cm margins"
[[terrain.stairs]]
name = "s"
start = 1.32
n = 3
rise = 0.15
run = 0.30
top = 0.60
down = true
[walk]
step_time = 0.9
[[walk.steps]]
length = 0.15
[[walk.steps]]
repeat = 3
length = 0.3
[[walk.steps]]
length = {first}
[[walk.steps]]
repeat = 6
length = 0.30
[[walk.steps]]
repeat = 2
length = 0.3
"""


def test_a_tread_as_long_as_the_sole_and_margins_holds_a_centred_sole(tmp_path, robot):
    # The sole grown by the 2 cm margins ends exactly on the tread's edges (shared with the neighbours):
    # within EDGE_TOLERANCE it counts as on the tread; 1 mm off centre it is not.
    scenario = load_scenario(write(tmp_path, STAIRS_30.format(first=0.35)))
    on_treads = [x for _, (x, _, z), _ in footholds(scenario, robot) if z > 0.0]
    np.testing.assert_allclose(on_treads, [1.40, 1.70, 2.00, 2.30, 2.60, 2.90], atol=1e-9)
    with pytest.raises(ScenarioError, match=r"walk.steps\[2\].*within 0.02 m of the edge"):
        load_scenario(write(tmp_path, STAIRS_30.format(first=0.351)))


def _short_stairs(run: float, hang: float, overhang: float, rise: float = 0.15) -> str:
    """3 treads of ``run`` up and down, the sole ``hang`` over each nosing, the tread's ``overhang``."""
    from lola_sim.studies.variations import staircase_text

    return staircase_text(rise, 3, run, 1.0, hang=hang, overhang=overhang)


@pytest.mark.parametrize("overhang", [0.02, 0.03, 0.04])
def test_a_0_26_m_tread_holds_the_sole_reaching_over_its_nosing_by_the_overhang(tmp_path, robot, overhang):
    """Treads of 0.26 m (DIN 18065's shortest for main stairs): the sole keeps 2 cm at the riser and reaches
    2 cm over the nosing, the heel going up, the toe going down; the loader used to refuse any tread under
    0.28 m, whatever the overhang."""
    scenario = load_scenario(write(tmp_path, _short_stairs(0.26, 0.02, overhang)))
    assert all(box.overhang == overhang for box in scenario.terrain.boxes)
    heel, toe = robot.heel_length, robot.toe_axis_x + robot.toe_length
    up = [x for _, (x, _, z), _ in footholds(scenario, robot)[6:9]]  # the steps onto treads 1, 2 and the top
    np.testing.assert_allclose(np.subtract(up, [1.32, 1.58, 1.84]), heel - 0.02, atol=1e-9)  # heel 2 cm over
    np.testing.assert_allclose(np.add(up, toe), [1.56, 1.82, 2.08], atol=1e-9)  # the toe 2 cm from the riser


def test_a_short_tread_is_refused_naming_the_shortest_tread_and_the_overhang_that_holds_it(tmp_path):
    """0.25 m without overhang: refused with the sole plus both margins (0.30 m) and the overhang the check
    accepts (0.03 m); exactly that loads, a millimetre less is refused naming 0.251 m."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, _short_stairs(0.25, 0.03, 0.0)))
    err = info.value
    assert err.field == "terrain.stairs[0].run"
    assert "a tread of 0.25 m" in err.problem and "need 0.300 m" in err.problem
    hint = re.search(r"overhang >= (\d\.\d+) m", err.allowed)
    assert "run >= 0.300 m" in err.allowed and hint and float(hint[1]) == pytest.approx(0.03)
    load_scenario(write(tmp_path, _short_stairs(0.25, 0.03, float(hint[1]))))  # the hint's number loads
    with pytest.raises(ScenarioError, match=r"run'.*0.029 m it may reach over the nosing.*need 0.251 m"):
        load_scenario(write(tmp_path, _short_stairs(0.25, 0.029, 0.029)))
    # The hint's "treads from 0.22 m" with the largest overhang: the heel (0.06 m) all over the nosing.
    load_scenario(write(tmp_path, _short_stairs(0.22, 0.06, 0.06, rise=0.10)))
    with pytest.raises(ScenarioError, match=r"tread of 0.219 m .*need 0.220 m"):
        load_scenario(write(tmp_path, _short_stairs(0.219, 0.06, 0.06, rise=0.10)))


HIGH_STAIRS = """
description = "a staircase beside the walk"
[[terrain.stairs]]
name = "s"
start = 5.0
n = {n}
rise = {rise}
run = 0.30
[walk]
[[walk.steps]]
length = 0.3
"""


@pytest.mark.parametrize(("n", "rise"), [(16, 0.175), (20, 0.2), (16, 0.25), (4, 1.0), (1, 1.0)])
def test_a_staircase_may_rise_a_whole_storey(tmp_path, n, rise):
    """Up to 4 m (20 treads of the 0.2 m a step may climb), each riser at most 1 m (a box's height)."""
    scenario = load_scenario(write(tmp_path, HIGH_STAIRS.format(n=n, rise=rise)))
    assert max(b.height for b in scenario.terrain.boxes) == pytest.approx(n * rise)


@pytest.mark.parametrize(
    ("n", "rise", "allowed"), [(20, 0.2001, "0.2]"), (16, 0.2501, "0.25]"), (2, 1.001, "1]")]
)
def test_a_staircase_higher_than_4_m_or_a_riser_over_1_m_is_refused(tmp_path, n, rise, allowed):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, HIGH_STAIRS.format(n=n, rise=rise)))
    assert info.value.field == "terrain.stairs[0].rise" and allowed in info.value.allowed
    assert n == 2 or f"{n} risers of {rise:g} m make a staircase" in info.value.problem

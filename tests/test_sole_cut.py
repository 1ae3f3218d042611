"""The controller's desired-CoP region cut where a sole overhangs a tread's nosing: the part of the sole on
the tread (planners.terrain.Terrain.sole_x_range), carried by the reference
(lola_sim.control.reference.sole_cuts) into both ticks' region (force_control.SoleRegion.x_range and
compiled.stabilizer._sole_wrench)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lola_sim.control.compiled.reference_arrays import ReferenceArrays
from lola_sim.control.compiled.stabilizer import _sole_wrench as compiled_sole_wrench, stabilizer_gains
from lola_sim.control.controller import ControllerConfig
from lola_sim.control.force_control import SolePlacement, SoleRegion, _sole_wrench
from lola_sim.control.reference import sample_pattern
from lola_sim.world.scenario import scenario_from_text
from planners.generator import PatternGenerator, PlannerConfig
from planners.robot import describe_robot
from planners.terrain import Terrain, TerrainBox

#: A tread 0.71-0.99 m with a 4 cm overhang.
TREAD = Terrain((TerrainBox("tread", (0.85, 0.0), (0.28, 1.0), 0.1, overhang=0.04),))


def _sole(robot):
    return -robot.heel_length, robot.toe_axis_x + robot.toe_length, 0.5 * robot.foot_width


def _polygon_x(robot, position, yaw):
    """The planner's cut (Terrain.cut of the sole's rectangle), as an x range along the heading."""
    back, front, w = _sole(robot)
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[back, -w], [front, -w], [front, w], [back, w]])
    corners = np.asarray(position[:2]) + local @ np.array([[c, s], [-s, c]])
    x = (TREAD.cut(corners, position[2]) - np.asarray(position[:2])) @ np.array([c, s])
    return x.min(), x.max()


def test_the_sole_range_is_the_planners_cut_of_the_sole(robot):
    back, front, w = _sole(robot)
    # Going up: the heel 2 cm over the nosing at 0.71 m; going down (heading -x): the toe 3 cm over it.
    up = np.array([0.75, 0.09, 0.1])
    assert TREAD.sole_x_range(up, 0.0, back, front, w) == pytest.approx((-0.04, np.inf))
    assert _polygon_x(robot, up, 0.0) == pytest.approx((-0.04, front))
    down = np.array([0.71 + 0.20 - 0.03, -0.09, 0.1])
    lo, hi = TREAD.sole_x_range(down, math.pi, back, front, w)
    assert (lo, hi) == pytest.approx((-np.inf, 0.17))
    assert _polygon_x(robot, down, math.pi) == pytest.approx((back, 0.17))
    # On one level nothing is cut, and on a box without an overhang neither.
    assert TREAD.sole_x_range(np.array([0.78, 0.0, 0.1]), 0.0, back, front, w) == (-np.inf, np.inf)
    flat = Terrain((TerrainBox("box", (0.85, 0.0), (0.28, 1.0), 0.1),))
    assert flat.sole_x_range(up, 0.0, back, front, w) == (-np.inf, np.inf)


def test_the_region_is_the_soles_part_on_the_tread_shrunk_by_the_margin(robot):
    margin = ControllerConfig().zmp_margin
    region = SoleRegion.of(robot, margin)
    assert region.x_range(0.0) == (region.x_min, region.x_max)
    assert region.x_range(0.0, -0.04, math.inf) == pytest.approx((-0.04 + margin, region.x_max))
    assert region.x_range(0.0, -math.inf, 0.10) == pytest.approx((region.x_min, 0.10 - margin))
    # Heel up on the toe segment: the cut applies to it too; nothing left: the middle of what the cut leaves.
    lo, hi = region.x_range(-0.3, -math.inf, 0.17)
    assert hi == pytest.approx(0.17 - margin) and lo < hi
    middle = 0.5 * (0.12 + margin + region.x_max)  # the cut leaves less than the margins
    assert region.x_range(0.0, 0.12, math.inf) == pytest.approx((middle, middle))


def test_both_ticks_clamp_the_cop_to_the_cut_region_alike(robot):
    config = ControllerConfig()
    region, gains = SoleRegion.of(robot, config.zmp_margin), stabilizer_gains(config, robot)
    rng = np.random.default_rng(3)
    for _ in range(400):
        yaw, toe = rng.uniform(-math.pi, math.pi), rng.choice([0.0, -0.01, -0.3])
        ox, oy, fz = rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.1), rng.uniform(10.0, 900.0)
        cut = (
            rng.choice([-math.inf, rng.uniform(-0.06, 0.1)]),
            rng.choice([math.inf, rng.uniform(0.0, 0.2)]),
        )
        sole = SolePlacement(0.0, 0.0, math.cos(yaw), math.sin(yaw), toe, *cut)
        py = _sole_wrench(sole, ox, oy, fz, region)
        nb = compiled_sole_wrench(math.cos(yaw), math.sin(yaw), ox, oy, fz, gains, toe, *cut)
        np.testing.assert_allclose(nb, py, rtol=0, atol=1e-12)
        hx = -py[1] / fz  # the CoP along the heading lies in the cut region
        x_lo, x_hi = region.x_range(toe, *cut)
        assert x_lo - 1e-12 <= hx <= x_hi + 1e-12


OVERHANG = """
description = "onto a 10 cm tread whose nosing the heel overhangs by 4 cm"
[[terrain.stairs]]
name = "stairs"
start = 0.71
n = 1
rise = 0.10
run = 0.30
top = 0.60
overhang = 0.04
[walk]
first_swing = "left"
[[walk.steps]]
length = 0.15
[[walk.steps]]
length = 0.3
[[walk.steps]]
length = 0.3
"""


def test_the_reference_carries_each_footholds_cut(robot):
    scenario = scenario_from_text(OVERHANG, "overhang.toml")
    feet = {s: p for s, p in zip(("left", "right"), _standing(), strict=True)}
    generator = PatternGenerator(
        robot, scenario.terrain, scenario.steps, feet, "left", PlannerConfig(n_steps=2, step_width=0.18)
    )
    pattern = generator.first_pattern()
    while not any(st.index == 2 for st in pattern.steps):
        pattern = generator.next_pattern(pattern)
    ref = sample_pattern(pattern, pattern.t_start, terrain=scenario.terrain, robot=robot)
    step = next(st for st in pattern.steps if st.index == 2)  # the left foot onto the tread, heel 4 cm over
    t = ref.t0 + ref.dt * np.arange(len(ref))
    on_tread = t >= 0.5 * (step.t_liftoff + step.t_touchdown)
    np.testing.assert_allclose(
        ref.sole_x_cut["left"][on_tread], [[-0.04, np.inf]] * on_tread.sum(), atol=1e-9
    )
    assert np.isinf(ref.sole_x_cut["left"][~on_tread]).all() and np.isinf(ref.sole_x_cut["right"]).all()
    arrays = ReferenceArrays.of(ref)
    np.testing.assert_array_equal(arrays.sole_x_cut[0], ref.sole_x_cut["left"])
    # Without terrain nothing is cut (the tests' and tools' sampling of a pattern alone).
    assert not sample_pattern(pattern, pattern.t_start).sole_x_cut
    assert np.isinf(ReferenceArrays.of(sample_pattern(pattern, pattern.t_start)).sole_x_cut).all()


def _standing():
    from planners.pattern import FootPose

    return FootPose(np.array([0.0, 0.09, 0.0]), 0.0), FootPose(np.array([0.0, -0.09, 0.0]), 0.0)


@pytest.fixture(scope="module")
def robot():
    return describe_robot()

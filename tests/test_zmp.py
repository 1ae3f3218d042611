"""Tests of the reference ZMP and the contact moments (planners/zmp.py)."""

from __future__ import annotations

import numpy as np
import pytest
from footstep_walks import SCENARIOS, WIDTH, piece_jumps, standing_feet

from planners import zmp
from planners.errors import ConfigError
from planners.foot_trajectory import foot_trajectories
from planners.pattern import FootPose, StepCommand
from planners.steps import plan_steps
from planners.terrain import Terrain, TerrainBox
from planners.zmp import (
    ZmpConfig,
    contact_moments,
    convex_hull,
    polygon_margin,
    reference_zmp,
    support_polygon,
    transfer_point,
    zmp_support_height,
)

DT = 1e-3


@pytest.fixture(scope="module", params=sorted(SCENARIOS))
def walk(request, robot):
    terrain, commands = SCENARIOS[request.param]
    steps = plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH)
    feet = foot_trajectories(steps, robot, terrain)
    return steps, feet, reference_zmp(steps, feet, robot)


def test_zmp_stays_inside_the_support_polygon_sampled_at_1ms(walk, robot):
    steps, feet, zmp = walk
    t = np.arange(steps[0].t_start, steps[-1].t_end + 0.2, DT)
    p = zmp(t)
    margins = np.array(
        [polygon_margin(q, support_polygon(feet, robot, ti)) for q, ti in zip(p, t, strict=True)]
    )
    assert margins.size > 1000
    assert margins.min() >= 0.0, f"ZMP leaves the support polygon at t={t[np.argmin(margins)]:.3f} s"


def test_zmp_is_c2(walk):
    _, _, zmp = walk
    for nu in range(3):
        assert piece_jumps(zmp, nu).max() < 1e-9 * (1.0 + np.abs(zmp.c).max())
    assert zmp.x.size > 10


def test_zmp_starts_and_ends_at_the_feet_midpoint(walk):
    steps, _, zmp = walk
    start = 0.5 * sum(np.asarray(p.position[:2]) for p in steps[0].start.values())
    np.testing.assert_allclose(zmp(steps[0].t_start), start, atol=1e-12)
    last = steps[-1]
    end = 0.5 * (last.target.position[:2] + last.start[last.stance_side].position[:2])
    t_rest = np.linspace(last.t_end - last.settle_time, last.t_end + 1.0, 50)
    np.testing.assert_allclose(zmp(t_rest), np.broadcast_to(end, (50, 2)), atol=1e-12)
    np.testing.assert_allclose(zmp(t_rest, 1), 0.0, atol=1e-12)


def test_single_support_zmp_moves_from_behind_to_ahead_of_the_ankle(walk, robot):
    """... or onto the stance toe segment when the stance heel rises before touch-down (stepping down)."""
    steps, feet, zmp = walk
    config = ZmpConfig()
    for step in steps:
        stance = step.start[step.stance_side]
        u = np.array([np.cos(stance.yaw), np.sin(stance.yaw)])
        along = (zmp(np.array([step.t_liftoff, step.t_touchdown])) - stance.position[:2]) @ u
        early = [p for p in feet.swings if p.step == step.index + 1 and p.t_heel_off < step.t_touchdown]
        ahead = robot.toe_axis_x + config.toe_zmp if early else config.ahead_ankle
        np.testing.assert_allclose(along, [-config.behind_ankle, ahead], atol=1e-12)
    assert len(steps) > 3


def test_support_height_follows_the_stance_level(robot):
    terrain, commands = SCENARIOS["platform"]
    steps = plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH)
    feet = foot_trajectories(steps, robot, terrain)
    p_z = zmp_support_height(steps, feet, robot)
    for step in steps:
        mid = step.mid_single_support
        assert p_z(mid) == pytest.approx(step.start[step.stance_side].position[2], abs=1e-12)
    assert p_z(steps[-1].t_end) == pytest.approx(0.0, abs=1e-12)
    assert max(p_z(s.mid_single_support) for s in steps) == pytest.approx(0.125)


def test_a_horizon_window_reproduces_the_full_walk_zmp(robot):
    terrain, commands = SCENARIOS["flat"]
    steps = plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH)
    full = reference_zmp(steps, foot_trajectories(steps, robot, terrain), robot)
    window = steps[2:4]
    part = reference_zmp(window, foot_trajectories(window, robot, terrain), robot)
    t = np.arange(window[0].t_start, window[-1].t_end, DT)
    np.testing.assert_allclose(part(t), full(t), atol=1e-12)


def test_transfer_point_of_side_by_side_feet_is_their_midpoint(robot):
    feet = standing_feet()
    np.testing.assert_allclose(transfer_point(feet["left"], feet["right"], robot, ZmpConfig()), [0.0, 0.0])
    ahead = FootPose(np.array([0.4, -WIDTH / 2, 0.0]), 0.0)
    w = transfer_point(feet["left"], ahead, robot, ZmpConfig())
    assert 0.0 < w[0] < 0.4 and abs(w[1]) < WIDTH / 2


def test_contact_moments_sign_convention():
    f_z = 600.0
    np.testing.assert_allclose(contact_moments(np.array([0.1, 0.2]), f_z), [0.2 * f_z, -0.1 * f_z])
    # On a platform the horizontal force adds p x F terms: T = p x F with p = (x, y, p_z).
    rng = np.random.default_rng(0)
    p, f = rng.normal(size=3), rng.normal(size=3)
    expected = np.cross(p, f)[:2]
    np.testing.assert_allclose(
        contact_moments(p[:2], f[2], zmp_height=p[2], horizontal_force=f[:2]), expected
    )
    with pytest.raises(ConfigError, match="horizontal force"):
        contact_moments(p[:2], f[2], zmp_height=0.1)


def test_polygon_helpers():
    square = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [1, 0.5]]))
    assert len(square) == 4
    assert polygon_margin(np.array([0.5, 0.25]), square) == pytest.approx(0.25)
    assert polygon_margin(np.array([2.0, 0.5]), square) == pytest.approx(-1.0)


def test_bad_zmp_config_raises():
    with pytest.raises(ConfigError, match="shrink"):
        ZmpConfig(shrink=0.0)


def test_in_place_walk_zmp_inside_polygon(robot):
    steps = plan_steps([StepCommand(0.0)] * 3, Terrain(), robot, standing_feet(), "left", WIDTH)
    feet = foot_trajectories(steps, robot, Terrain())
    zmp = reference_zmp(steps, feet, robot)
    t = np.arange(0.0, steps[-1].t_end, 5 * DT)
    assert min(polygon_margin(zmp(ti), support_polygon(feet, robot, ti)) for ti in t) > 0.0


def test_transfer_point_is_a_function_of_the_feet_poses(robot):
    """Cached by (x, y, yaw) of both feet: equal poses give equal W, a changed pose a new one."""
    trail, lead = FootPose(np.array([0.0, 0.09, 0.0]), 0.0), FootPose(np.array([0.3, -0.09, 0.1]), 0.05)
    w = transfer_point(trail, lead, robot, ZmpConfig())
    w[:] = 99.0  # the caller's copy
    again = transfer_point(FootPose(trail.position.copy(), 0.0), lead, robot, ZmpConfig())
    assert np.all(np.abs(again) < 1.0)
    moved = transfer_point(trail, FootPose(np.array([0.35, -0.09, 0.1]), 0.05), robot, ZmpConfig())
    assert moved[0] > again[0]


def test_cached_points_on_a_foot_equal_a_fresh_computation(robot):
    """The single-support waypoints on a foot (zmp._on_foot) are cached by value for both windows of a step:
    the cached point equals a fresh computation, on the floor and on a tread whose nosing cuts the sole, and
    a caller's change to its copy does not reach the cache."""
    tread = Terrain((TerrainBox("tread", (1.14, 0.0), (0.28, 1.0), 0.15, 0.04),))
    for terrain, pose in (
        (Terrain(), FootPose(np.array([0.3, -0.09, 0.0]), 0.1)),
        (tread, FootPose(np.array([1.03, 0.09, 0.15]), 0.0)),  # heel over the nosing
    ):
        for along in (-0.02, 0.04, robot.toe_axis_x + 0.025):
            fresh = zmp._compute_on_foot(pose, along, robot, terrain, 0.03)
            cached = zmp._on_foot(pose, along, robot, terrain, 0.03)
            np.testing.assert_array_equal(cached, fresh)
            cached[:] = 99.0
            np.testing.assert_array_equal(zmp._on_foot(pose, along, robot, terrain, 0.03), fresh)
    # A cut sole moves the point: the cache tells the terrains apart.
    on_floor = zmp._on_foot(FootPose(np.array([1.03, 0.09, 0.15]), 0.0), -0.05, robot, Terrain(), 0.03)
    on_tread = zmp._on_foot(FootPose(np.array([1.03, 0.09, 0.15]), 0.0), -0.05, robot, tread, 0.03)
    assert on_tread[0] > on_floor[0] + 1e-3


def _tread_walk(robot):
    """Three 15 cm stairs with 0.28 m treads, soles 2 cm over each nosing going up (heel) and down (toe)."""
    treads = [
        (1.0, 0.28, 0.15),
        (1.28, 0.28, 0.30),
        (1.56, 0.6, 0.45),
        (2.16, 0.28, 0.30),
        (2.44, 0.28, 0.15),
    ]
    terrain = Terrain(
        tuple(TerrainBox(f"t{i}", (x + n / 2, 0.0), (n, 1.0), h, 0.04) for i, (x, n, h) in enumerate(treads))
    )
    lengths = [0.2, 0.3, 0.26, 0.28, 0.28, 0.28, 0.33, 0.33, 0.28, 0.28, 0.28]
    commands = [StepCommand(length, duration=1.0) for length in lengths]
    steps = plan_steps(commands, terrain, robot, standing_feet(), "left", WIDTH)
    return steps, foot_trajectories(steps, robot, terrain)


def test_support_polygon_is_the_part_of_an_overhanging_sole_on_its_tread(robot):
    steps, feet = _tread_walk(robot)
    up, down = steps[3], steps[7]  # right foot onto the first tread (heel over its nosing at x = 1.0) ...
    np.testing.assert_allclose(up.target.position, [1.04, -0.09, 0.15], atol=1e-12)
    np.testing.assert_allclose(down.target.position, [2.26, -0.09, 0.30], atol=1e-12)  # ... toe over 2.44
    half = 0.5 * robot.foot_width
    for step, x0, x1 in ((up, 1.0, 1.04 + 0.2), (down, 2.26 - 0.06, 2.44)):
        t = 0.5 * (steps[step.index + 1].t_liftoff + steps[step.index + 1].t_touchdown)  # right foot alone
        polygon = support_polygon(feet, robot, t)
        expected = convex_hull(
            np.array([[x0, -0.09 - half], [x1, -0.09 - half], [x1, -0.09 + half], [x0, -0.09 + half]])
        )
        assert len(polygon) == 4
        np.testing.assert_allclose(np.sort(polygon, axis=0), np.sort(expected, axis=0), atol=1e-9)
    # The whole sole over the tread where it does not overhang (second step on the floor).
    t = 0.5 * (steps[2].t_liftoff + steps[2].t_touchdown)
    assert np.ptp(support_polygon(feet, robot, t)[:, 0]) == pytest.approx(robot.heel_length + 0.2)


def test_zmp_stays_on_the_treads_of_overhanging_soles(robot):
    steps, feet = _tread_walk(robot)
    zmp = reference_zmp(steps, feet, robot)
    t = np.arange(steps[0].t_start, steps[-1].t_end, 5 * DT)
    margins = [polygon_margin(zmp(ti), support_polygon(feet, robot, ti)) for ti in t]
    assert min(margins) > 0.0
    # No heel strike onto a heel over a nosing: the foot stepping up lands flat.
    assert feet.swings[3].heel_strike_pitch == 0.0 and feet.swings[1].heel_strike_pitch > 0.0


def test_unique_rows_are_numpys_unique_rows():
    """convex_hull merges equal points as np.unique(axis=0) does, without numpy.ma: same rows, same order."""
    from planners.zmp import _unique_rows

    rng = np.random.default_rng(0)
    for _ in range(500):
        n = int(rng.integers(0, 30))
        points = np.round(rng.normal(size=(n, 2)) * 0.1, int(rng.integers(1, 4)))  # coarse: many repeats
        points = np.concatenate([points, points[: n // 2]])
        assert np.array_equal(_unique_rows(points), np.unique(points, axis=0))

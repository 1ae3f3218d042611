"""Tests of the foot and toe trajectories (planners/foot_trajectory.py, planners/swing.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from footstep_walks import SCENARIOS, WIDTH, piece_jumps, standing_feet

from planners.errors import ConfigError, InfeasibleStep
from planners.foot_trajectory import (
    FootTrajectoryConfig,
    _compute_swing_parts,
    contact_soles,
    foot_trajectories,
    swing_parts,
)
from planners.frames import rot_y, rot_z
from planners.pattern import FootPose, StepCommand
from planners.robot import SIDES
from planners.steps import plan_steps, sole_points
from planners.swing import plan_swing, sole_points_world, swing_motion
from planners.terrain import Terrain, TerrainBox

DT = 1e-3


@pytest.fixture(scope="module", params=sorted(SCENARIOS))
def walk(request, robot):
    terrain, commands = SCENARIOS[request.param]
    steps = plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH)
    return request.param, terrain, steps, foot_trajectories(steps, robot, terrain)


def test_all_foot_curves_are_c2_at_every_knot(walk):
    _, _, _, feet = walk
    checked = 0
    for name in ("position", "yaw", "pitch", "toe_angle"):
        for side in SIDES:
            curve = getattr(feet, name)[side]
            scale = 1.0 + np.abs(curve.c).max()
            for nu in range(3):
                jumps = piece_jumps(curve, nu)
                assert jumps.max() < 1e-9 * scale, (name, side, nu, jumps.max())
                checked += jumps.size
    assert checked > 100


def test_feet_rest_at_liftoff_and_touchdown(walk):
    _, _, _, feet = walk
    for plan in feet.swings:
        for t in (plan.t_liftoff, plan.t_touchdown):
            for nu in (1, 2):
                np.testing.assert_allclose(feet.position[plan.side](t, nu), 0.0, atol=1e-9)
                np.testing.assert_allclose(feet.pitch[plan.side](t, nu), 0.0, atol=1e-9)
    assert feet.swings


def _landing_end(feet, step) -> float:
    """When the stance foot of ``step`` is flat: a toe-first landing of the step before rolls on past its
    end (planners/swing.py)."""
    before = [p for p in feet.swings if p.step == step.index - 1 and p.side == step.stance_side]
    return max([step.t_start, *(p.t_flat for p in before)])


def _heel_off_start(feet, step) -> float:
    """When the stance foot of ``step`` starts its own heel-off: stepping down, before ``step`` ends."""
    after = [p for p in feet.swings if p.step == step.index + 1 and p.side == step.stance_side]
    return min([step.t_end, *(p.t_heel_off for p in after)])


def test_stance_feet_do_not_move(walk):
    _, _, steps, feet = walk
    for step in steps:
        t = np.arange(_landing_end(feet, step), _heel_off_start(feet, step), DT)
        assert t.size > 0.5 * (step.t_end - step.t_start) / DT
        side = step.stance_side
        np.testing.assert_allclose(
            feet.position[side](t), np.broadcast_to(step.start[side].position, (t.size, 3)), atol=1e-12
        )
        np.testing.assert_allclose(feet.pitch[side](t), 0.0, atol=1e-12)
        assert np.all(feet.contact[side](t) == 1.0)


def test_swing_foot_reaches_its_target_flat_at_step_end(walk):
    _, _, steps, feet = walk
    for step, plan in zip(steps, feet.swings, strict=True):
        side, t_flat = step.swing_side, max(step.t_end, plan.t_flat)
        np.testing.assert_allclose(feet.position[side](t_flat), step.target.position, atol=1e-12)
        assert feet.yaw[side](t_flat) == pytest.approx(step.target.yaw, abs=1e-12)
        assert feet.pitch[side](t_flat) == pytest.approx(0.0, abs=1e-12)
        assert feet.toe_angle[side](t_flat) == pytest.approx(0.0, abs=1e-12)
        if plan.t_flat > step.t_end:  # a toe-first landing: flat before the next step's lift-off
            assert plan.toe_strike_pitch > 0.0
            assert plan.t_flat < step.t_end + (step.t_end - step.t_touchdown) + 1e-9
        t = np.arange(step.t_liftoff + DT, step.t_touchdown - DT / 2, DT)
        assert np.all(feet.contact[side](t) == 0.0)


def _toe_axis_world(feet, side, t, robot):
    pos, yaw, pitch = feet.position[side](t), feet.yaw[side](t), feet.pitch[side](t)
    offset = np.array(
        [rot_z(y) @ rot_y(p) @ [robot.toe_axis_x, 0.0, 0.0] for y, p in zip(yaw, pitch, strict=True)]
    )
    return pos + offset


def test_toe_stays_flat_and_fixed_during_heel_off(walk, robot):
    _, _, _, feet = walk
    rolled = [p for p in feet.swings if p.heel_off_pitch > 0.0]
    for plan in rolled:
        t = np.arange(plan.t_heel_off, plan.t_liftoff + DT / 2, DT)
        axis = _toe_axis_world(feet, plan.side, t, robot)
        np.testing.assert_allclose(axis, np.broadcast_to(plan.toe_axis, axis.shape), atol=1e-8)
        np.testing.assert_allclose(feet.toe_angle[plan.side](t), -feet.pitch[plan.side](t), atol=1e-12)
        assert np.all(feet.contact[plan.side](t[:-1]) == 1.0)
    assert rolled or walk[0] == "turn"


def test_heel_edge_stays_fixed_during_the_roll(walk, robot):
    _, _, _, feet = walk
    rolled = [p for p in feet.swings if p.heel_strike_pitch > 0.0]
    for plan in rolled:
        t = np.arange(plan.t_touchdown, plan.t_flat + DT / 2, DT)
        pos, yaw, pitch = (getattr(feet, n)[plan.side](t) for n in ("position", "yaw", "pitch"))
        heel = pos + np.array(
            [rot_z(y) @ rot_y(p) @ [-robot.heel_length, 0, 0] for y, p in zip(yaw, pitch, strict=True)]
        )
        np.testing.assert_allclose(heel, np.broadcast_to(plan.heel_edge, heel.shape), atol=1e-8)
        assert pitch[0] == pytest.approx(-plan.heel_strike_pitch) and pitch[-1] == pytest.approx(
            0.0, abs=1e-12
        )
    assert rolled


def test_steps_down_land_toe_first_and_roll_about_the_fixed_toe_axis(walk, robot):
    """Stepping down (planners/swing.py): touch-down on the toe segment, flat on the lower level, heel up;
    the foot rolls about its toe axis to flat, the heel reaching the ground after the step boundary."""
    name, _, steps, feet = walk
    down = [(s, p) for s, p in zip(steps, feet.swings, strict=True) if s.height_change < -0.05]
    for step, plan in down:
        assert plan.toe_strike_pitch > np.deg2rad(5.0) and plan.heel_strike_pitch == 0.0
        t = np.arange(plan.t_touchdown, plan.t_flat + DT / 2, DT)
        axis = _toe_axis_world(feet, plan.side, t, robot)
        np.testing.assert_allclose(axis, np.broadcast_to(plan.toe_strike_axis, axis.shape), atol=1e-8)
        assert plan.toe_strike_axis[2] == pytest.approx(step.target.position[2])
        np.testing.assert_allclose(feet.toe_angle[plan.side](t), -feet.pitch[plan.side](t), atol=1e-12)
        assert feet.pitch[plan.side](plan.t_touchdown) == pytest.approx(plan.toe_strike_pitch)
        assert np.all(feet.contact[plan.side](t) == 1.0) and plan.t_flat > step.t_end
    assert down or name != "platform"


def test_heel_off_scales_with_step_length(robot):
    terrain = Terrain()
    long = plan_steps([StepCommand(0.45)] * 3, terrain, robot, standing_feet(), "right", WIDTH)
    swings = foot_trajectories(long, robot, terrain).swings
    assert swings[0].heel_off_pitch == 0.0  # first step from standing: the swing foot does not trail
    for plan in swings[1:]:
        assert np.deg2rad(15.0) <= plan.heel_off_pitch <= np.deg2rad(25.0)
    for plan in swings[:-1]:
        assert np.deg2rad(5.0) <= plan.heel_strike_pitch <= np.deg2rad(10.0)
    assert swings[-1].heel_strike_pitch == 0.0  # closing step: length 0
    short = plan_steps([StepCommand(0.2)] * 3, terrain, robot, standing_feet(), "right", WIDTH)
    assert 0.0 < foot_trajectories(short, robot, terrain).swings[2].heel_off_pitch < swings[2].heel_off_pitch
    in_place = plan_steps([StepCommand(0.0)] * 3, terrain, robot, standing_feet(), "right", WIDTH)
    assert all(
        p.heel_off_pitch == 0.0 and p.heel_strike_pitch == 0.0
        for p in foot_trajectories(in_place, robot, terrain).swings
    )


def _sole_rectangle_world(feet, side, t, robot, n_x=27, n_y=7):
    """Dense grid (n, n_x * n_y, 3) over the real sole (foot and toe part) in world, via rotation matrices."""
    x = np.linspace(-robot.heel_length, robot.toe_axis_x + robot.toe_length, n_x)
    y = np.linspace(-robot.foot_width / 2, robot.foot_width / 2, n_y)
    gx, gy = (g.ravel() for g in np.meshgrid(x, y, indexing="ij"))
    pos, yaw, pitch, toe = (getattr(feet, n)[side](t) for n in ("position", "yaw", "pitch", "toe_angle"))
    rot = np.array([rot_z(ya) @ rot_y(ph) for ya, ph in zip(yaw, pitch, strict=True)])
    rot_toe = rot @ np.array([rot_y(th) for th in toe])
    foot_local = np.stack([gx, gy, 0 * gx], axis=-1)
    toe_local = np.stack([gx - robot.toe_axis_x, gy, 0 * gx], axis=-1)
    axis = pos + rot[:, :, 0] * robot.toe_axis_x
    on_foot = pos[:, None] + np.einsum("nij,kj->nki", rot, foot_local)
    on_toe = axis[:, None] + np.einsum("nij,kj->nki", rot_toe, toe_local)
    return np.where((gx <= robot.toe_axis_x)[None, :, None], on_foot, on_toe)


def test_whole_sole_clears_the_terrain_during_every_swing(walk, robot):
    _, terrain, steps, feet = walk
    for step, plan in zip(steps, feet.swings, strict=True):
        t = np.arange(plan.t_heel_off, plan.t_flat, DT)
        pts = _sole_rectangle_world(feet, plan.side, t, robot)
        gap = pts[..., 2] - terrain.height_at(pts[..., 0], pts[..., 1])
        assert gap.min() >= -1e-6, (step.index, t[np.argmin(gap.min(axis=1))], gap.min())
        highest = max(step.start[plan.side].position[2], step.target.position[2])
        apex = feet.position[plan.side](np.arange(plan.t_liftoff, plan.t_touchdown, DT))[:, 2].max()
        assert apex >= highest + step.clearance - 1e-9
    assert len(feet.swings) == len(steps)


def test_stepping_up_lifts_before_moving_and_down_moves_before_lowering(robot):
    terrain, commands = SCENARIOS["platform"]
    steps = plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH)
    feet = foot_trajectories(steps, robot, terrain)
    up = next(p for s, p in zip(steps, feet.swings, strict=True) if s.height_change > 0)
    down = next(p for s, p in zip(steps, feet.swings, strict=True) if s.height_change < 0)
    assert up.t_liftoff < up.t_move < up.t_apex < up.t_arrive  # rises before and while it moves forward
    assert down.t_apex - down.t_liftoff > down.t_touchdown - down.t_lower
    assert down.t_touchdown - down.t_arrive > 0.0
    # Stepping up the toe stays down (heel-off pitch) until the foot moves, then turns to the heel strike.
    pitch = feet.pitch[up.side]
    t_lift = np.linspace(up.t_liftoff, up.t_move, 5)
    np.testing.assert_allclose(np.asarray(pitch(t_lift)).ravel(), up.heel_off_pitch, atol=1e-9)
    at_touchdown = float(np.asarray(pitch(up.t_touchdown)).ravel()[0])
    assert at_touchdown == pytest.approx(-up.heel_strike_pitch, abs=1e-9)
    assert up.heel_off_pitch > 0.0


def test_contact_soles_shrink_to_toe_and_heel(robot):
    terrain, commands = SCENARIOS["flat"]
    steps = plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH)
    feet = foot_trajectories(steps, robot, terrain)
    plan = feet.swings[2]
    heel_off = contact_soles(feet, robot, 0.5 * (plan.t_heel_off + plan.t_liftoff))[plan.side]
    np.testing.assert_allclose(np.ptp(heel_off[:, 0]), robot.toe_length, atol=1e-12)
    assert plan.side not in contact_soles(feet, robot, 0.5 * (plan.t_liftoff + plan.t_touchdown))
    strike = contact_soles(feet, robot, 0.5 * (plan.t_touchdown + plan.t_flat))[plan.side]
    np.testing.assert_allclose(strike[:, :2].mean(axis=0), plan.heel_edge[:2], atol=1e-12)
    flat = contact_soles(feet, robot, steps[0].t_start)
    assert set(flat) == set(SIDES) and all(len(v) == 4 for v in flat.values())


def test_obstacle_right_before_the_toe_is_infeasible(robot):
    # A tall post 3 mm before the target's toe tip: no time to get over it and down beside it.
    post = TerrainBox("post", (0.3 + 0.2 + 0.003 + 0.025, -0.09), (0.05, 0.05), 0.5)
    terrain = Terrain((post,))
    steps = plan_steps([StepCommand(0.3)], terrain, robot, standing_feet(), "right", WIDTH)
    with pytest.raises(InfeasibleStep, match="cannot clear terrain box 'post'") as info:
        foot_trajectories(steps, robot, terrain)
    assert info.value.step == 0 and steps[0].t_liftoff <= info.value.t <= steps[0].t_touchdown
    assert info.value.values["apex_needed"] == pytest.approx(0.56) and info.value.values["box_height"] == 0.5


@pytest.mark.parametrize("field", ["heel_off_duration", "roll_duration", "lift_share", "heel_off_pitch"])
def test_bad_config_raises_config_error(field):
    with pytest.raises(ConfigError, match=field):
        FootTrajectoryConfig(**{field: -0.1})


def test_a_horizon_window_reproduces_the_full_walk(robot):
    terrain, commands = SCENARIOS["platform"]
    steps = plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH)
    full = foot_trajectories(steps, robot, terrain)
    for k in range(1, len(steps) - 1):  # every window, those right after a toe-first landing included
        window = steps[k : k + 2]
        part = foot_trajectories(window, robot, terrain, previous=full.swings[k - 1])
        # Up to the step after the window, whose early heel-off (stepping down) the window cannot know.
        t_known = min([window[-1].t_end, *(p.t_heel_off for p in full.swings if p.step == k + 2)])
        _assert_same_feet(part, full, np.arange(window[0].t_start, t_known, DT))
    assert any(p.toe_strike_pitch > 0.0 for p in full.swings)


def _assert_same_feet(part, full, t):
    for name in ("position", "yaw", "pitch", "toe_angle", "contact"):
        for side in SIDES:
            for nu in (0, 1, 2):
                np.testing.assert_allclose(
                    getattr(part, name)[side](t, nu), getattr(full, name)[side](t, nu), atol=1e-9
                )


def test_given_swing_plans_give_the_trajectories_planned_here(walk, robot):
    """The generator plans each step's swing once and hands it to every window that holds the step."""
    _, terrain, steps, _ = walk
    window = steps[1:3]
    config = FootTrajectoryConfig()
    given = foot_trajectories(
        window, robot, terrain, swings=[plan_swing(s, robot, terrain, config) for s in window]
    )
    planned = foot_trajectories(window, robot, terrain)
    t = np.linspace(window[0].t_start, window[-1].t_end, 301)
    for side in SIDES:
        for name in ("position", "yaw", "pitch", "toe_angle", "contact"):
            np.testing.assert_array_equal(getattr(given, name)[side](t), getattr(planned, name)[side](t))
    with pytest.raises(ConfigError, match="swing plans"):
        foot_trajectories(window, robot, terrain, swings=given.swings[:1])


def test_cached_swing_parts_equal_a_fresh_computation(walk, robot):
    """Each step's sampled heel-off, swing and roll (foot_trajectory.swing_parts) are cached by the plan's
    identity for every window that holds the step; the cache must give what a fresh computation gives."""
    feet = walk[3]
    for plan in feet.swings:
        cached = swing_parts(plan, robot, 0.01)
        assert swing_parts(plan, robot, 0.01) is cached
        fresh = _compute_swing_parts(plan, robot, 0.01)
        assert len(cached) == len(fresh)
        for (t_c, m_c), (t_f, m_f) in zip(cached, fresh, strict=True):
            np.testing.assert_array_equal(t_c, t_f)
            np.testing.assert_array_equal(m_c, m_f)
            assert not (t_c.flags.writeable or m_c.flags.writeable)  # shared by the windows
        t_swing, columns = cached[-2]  # the swing proper: lift-off to touch-down
        position, *angles = swing_motion(plan, t_swing)
        np.testing.assert_array_equal(columns[..., :3], position)
        np.testing.assert_array_equal(columns[..., 3:], np.stack(angles, axis=-1))
        # Another spacing, or an equal plan that is another object, is not served from the entry.
        assert swing_parts(plan, robot, 0.02) is not cached
        assert swing_parts(replace(plan), robot, 0.01) is not cached


def _stone_walk(robot, extra=()):
    """One 0.32 m stone per 0.35 m step at 5, 15, 10, 10, 15, 5 cm (the mix that failed mid-walk)."""
    heights = (0.05, 0.15, 0.10, 0.10, 0.15, 0.05)
    stones = tuple(
        TerrainBox(f"s{i}", (0.57 + 0.35 * i, 0.0), (0.32, 0.44), h) for i, h in enumerate(heights)
    )
    terrain = Terrain(stones + tuple(extra))
    commands = [StepCommand(0.15, duration=0.8)] + [StepCommand(0.35, duration=0.8)] * 7
    return terrain, plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH)


def test_swing_clears_a_box_between_the_footholds_by_the_margin(robot):
    terrain, steps = _stone_walk(robot)
    config = FootTrajectoryConfig()
    feet = foot_trajectories(steps, robot, terrain, config)
    grid, checked = sole_points(robot), []
    for step, plan in zip(steps, feet.swings, strict=True):
        higher = max(step.start[step.swing_side].position[2], step.target.position[2])
        t = np.linspace(plan.t_move, plan.t_arrive, 200)[1:-1]
        pts = sole_points_world(*(np.asarray(v)[0] for v in swing_motion(plan, t)), robot, grid)
        for box in terrain.boxes:
            if box.height <= higher:
                continue
            near = box.distance_outside(pts[..., 0], pts[..., 1]) <= config.edge_margin
            assert np.all(pts[..., 2][near] >= box.height + config.edge_margin - 1e-7), (step.index, box.name)
            checked += [(step.index, box.name)] if np.any(near) else []
    assert (3, "s1") in checked and (6, "s4") in checked  # 5 -> 10 cm over 15 cm, and 15 -> 5 cm over it


def test_a_taller_stone_inside_the_swept_corridor_raises_the_swing_and_one_beside_it_does_not(robot):
    # The left foot (y = 0.09, sole 0.02 .. 0.16) swings from a 10 cm to a 15 cm stone past the right foot's.
    inside = TerrainBox("post", (1.55, 0.215), (0.1, 0.1), 0.25)  # inner side at y = 0.165
    outside = TerrainBox("post", (1.55, 0.245), (0.1, 0.1), 0.25)  # inner side at y = 0.195
    plans = {}
    for name, post in (("inside", inside), ("outside", outside)):
        terrain, steps = _stone_walk(robot, (post,))
        plans[name] = foot_trajectories(steps, robot, terrain).swings[5]
    assert plans["inside"].side == "left"
    assert plans["inside"].apex_height == pytest.approx(0.25 + 0.06)
    assert plans["outside"].apex_height == pytest.approx(0.15 + 0.06)


def _peak_accelerations(plan) -> tuple[float, float, float]:
    """Peak horizontal, rising and lowering accelerations [m/s^2] of a swing's quintics, from its plan."""
    k = 10.0 / np.sqrt(3.0)
    p_lo, p_td = np.asarray(plan.liftoff_position), np.asarray(plan.touchdown_position)
    return (
        k * np.linalg.norm(p_td[:2] - p_lo[:2]) / (plan.t_arrive - plan.t_move) ** 2,
        k * (plan.apex_height - p_lo[2]) / (plan.t_apex - plan.t_liftoff) ** 2,
        k * (plan.apex_height - p_td[2]) / (plan.t_touchdown - plan.t_lower) ** 2,
    )


def test_a_swing_over_a_high_stone_holds_its_apex_rather_than_rush_across(robot):
    """Floor to floor over a 15 cm stone (0.32 m, 2 cm gaps, 0.34 m steps at 0.8 s, the variation
    stones_15-0-15-0-15-0cm_gap20mm_800ms, step 4): the narrowest nominal window clears it but asks 59 m/s^2
    of the foot (in closed loop it overshot 12 cm onto the next stone and the stance foot spun); a hold at
    the apex with a wider window asks at most max_swing_acceleration and clears it too."""
    stones = tuple(TerrainBox(f"s{i}", (0.61 + 0.68 * i, 0.0), (0.32, 0.44), 0.15) for i in range(3))
    terrain = Terrain(stones)
    commands = [StepCommand(0.2, duration=0.8)] + [StepCommand(0.34, duration=0.8)] * 8
    steps = plan_steps(commands, terrain, robot, standing_feet(), "left", WIDTH)
    step = steps[4]
    assert step.start[step.swing_side].position[2] == step.target.position[2] == 0.0  # floor to floor
    gentle = plan_swing(step, robot, terrain, FootTrajectoryConfig())
    rushed = plan_swing(step, robot, terrain, FootTrajectoryConfig(max_swing_acceleration=1e9))
    assert max(_peak_accelerations(rushed)) > 55.0  # the pick before the limit: the narrow window
    assert max(_peak_accelerations(gentle)) <= FootTrajectoryConfig().max_swing_acceleration
    assert gentle.min_clearance >= 0.0 and gentle.apex_height == pytest.approx(rushed.apex_height)
    assert gentle.t_arrive - gentle.t_move > 1.4 * (rushed.t_arrive - rushed.t_move)
    # A swing without a box in the way is as before (the nominal window is within the limit).
    flat = plan_steps([StepCommand(0.3)] * 3, Terrain(()), robot, standing_feet(), "left", WIDTH)
    shape = ("apex_height", "t_apex", "t_lower", "t_move", "t_arrive")
    for s in flat:
        a = plan_swing(s, robot, Terrain(()), FootTrajectoryConfig())
        b = plan_swing(s, robot, Terrain(()), FootTrajectoryConfig(max_swing_acceleration=1e9))
        assert [getattr(a, f) for f in shape] == [getattr(b, f) for f in shape]


def test_feet_standing_a_little_above_the_floor_keep_their_heel_off_and_heel_strike(robot):
    # stand_at puts the soles of the `stand` keyframe a few tenths of a mm above the floor: still supported.
    terrain = Terrain()
    commands = [StepCommand(0.3)] * 3
    raised = {s: FootPose(p.position + np.array([0.0, 0.0, 1e-3]), p.yaw) for s, p in standing_feet().items()}
    flat = foot_trajectories(
        plan_steps(commands, terrain, robot, standing_feet(), "right", WIDTH), robot, terrain
    )
    high = foot_trajectories(plan_steps(commands, terrain, robot, raised, "right", WIDTH), robot, terrain)
    for a, b in zip(flat.swings, high.swings, strict=True):
        assert (
            b.heel_off_pitch == pytest.approx(a.heel_off_pitch) and b.heel_strike_pitch == a.heel_strike_pitch
        )
    assert high.swings[1].heel_off_pitch > 0.0


def _platform_down(robot, height: float):
    """Down from a platform of ``height`` [m] (edge at x = 0.6 m) with 0.40 m steps, as the platform
    variations (lola_sim.studies.variations): (steps, foot trajectories)."""
    terrain = Terrain((TerrainBox("platform", (-0.05, 0.0), (1.3, 1.0), height),))
    feet = {
        s: FootPose(np.array([0.0, y, height]), 0.0)
        for s, y in zip(SIDES, (WIDTH / 2, -WIDTH / 2), strict=True)
    }
    commands = [StepCommand(0.3), StepCommand(0.4), StepCommand(0.4), StepCommand(0.3)]
    steps = plan_steps(commands, terrain, robot, feet, "left", WIDTH)
    return steps, foot_trajectories(steps, robot, terrain)


def test_deep_drop_heel_off_starts_earlier_and_pitches_faster(robot):
    config = FootTrajectoryConfig()
    for height, share in ((0.18, 1.0), (0.2, 0.6)):
        steps, feet = _platform_down(robot, height)
        # Step 1: the right foot steps down; step 2: the left one, its trailing foot, leaves the platform.
        assert [round(float(s.target.position[2]), 3) for s in steps[:3]] == [height, 0.0, 0.0]
        trailing = next(p for p in feet.swings if p.step == 2)
        step = steps[2]
        early = config.early_heel_off if height < 0.19 else config.deep_early_heel_off_share * step.duration
        assert trailing.t_heel_off == pytest.approx(step.t_start - early)
        t_up = trailing.t_liftoff if trailing.t_heel_up is None else trailing.t_heel_up
        assert t_up == pytest.approx(trailing.t_heel_off + share * (trailing.t_liftoff - trailing.t_heel_off))
        t = np.linspace(t_up, trailing.t_liftoff, 5)
        np.testing.assert_allclose(feet.pitch[trailing.side](t), trailing.heel_off_pitch, atol=1e-5)  # knots
        assert trailing.heel_off_pitch > np.deg2rad(15.0)
        # At the leading foot's touch-down the trailing heel is up by more with the deep setting.
        lead = next(p for p in feet.swings if p.step == 1)
        pitch_td = float(feet.pitch[trailing.side](lead.t_touchdown))
        assert (pitch_td > np.deg2rad(5.0)) == (height == 0.2), np.rad2deg(pitch_td)

"""The planning cycle: generated CoM motion against its reference ZMP, support polygon, C2 joins, no drift."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.interpolate import PPoly

from planners.errors import ConfigError, PlanningError
from planners.foot_trajectory import foot_trajectories
from planners.generator import PatternGenerator, PlannerConfig, stand_torso_height
from planners.pattern import FootPose, Pattern, StepCommand
from planners.pattern_tables import sample_grid
from planners.terrain import Terrain, TerrainBox
from planners.three_mass import ThreeMassModel
from planners.zmp import contact_moments, polygon_margin, reference_zmp, support_polygon, zmp_support_height

FEET = {
    "left": FootPose(np.array([0.0, 0.09, 0.0]), 0.0),
    "right": FootPose(np.array([0.0, -0.09, 0.0]), 0.0),
}
FLAT_WALK = [StepCommand(0.15)] + [StepCommand(0.3)] * 10
PLATFORM = Terrain((TerrainBox("platform", (1.30 + 0.625, 0.0), (1.25, 1.0), 0.10),))
PLATFORM_WALK = [StepCommand(0.15)] + [StepCommand(0.3)] * 3 + [StepCommand(0.35)] + [StepCommand(0.3)] * 3
FAST_WALK = (
    [StepCommand(0.15, duration=0.8), StepCommand(0.25, duration=0.75)]
    + [StepCommand(x, duration=0.7) for x in (0.35, 0.45, 0.5, 0.5, 0.5, 0.5, 0.35)]
    + [StepCommand(0.2, duration=0.75), StepCommand(0.0, duration=0.8)]
)


def _walk(generator: PatternGenerator) -> list[Pattern]:
    patterns = [generator.first_pattern()]
    while np.isfinite(patterns[-1].t_replan):
        patterns.append(generator.next_pattern(patterns[-1]))
    return patterns


@pytest.fixture(scope="module")
def flat(robot) -> tuple[PatternGenerator, list[Pattern]]:
    generator = PatternGenerator(
        robot, Terrain(), FLAT_WALK, FEET, "left", PlannerConfig(torso_height="constant")
    )
    return generator, _walk(generator)


@pytest.fixture(scope="module")
def platform(robot) -> tuple[PatternGenerator, list[Pattern]]:
    generator = PatternGenerator(
        robot, PLATFORM, PLATFORM_WALK, FEET, "left", PlannerConfig(torso_height="constant")
    )
    return generator, _walk(generator)


@pytest.fixture(scope="module")
def fast(robot) -> tuple[PatternGenerator, list[Pattern]]:
    """The paper's fast walk: up to 0.5 m steps at 0.7 s (a long first horizon, many swing kinks)."""
    generator = PatternGenerator(
        robot, Terrain(), FAST_WALK, FEET, "left", PlannerConfig(torso_height="constant")
    )
    return generator, _walk(generator)


def _executed(pattern: Pattern, dt: float = 0.002) -> np.ndarray:
    """Sample times [s] of the part of a pattern that is executed (to the next replanning, or the end)."""
    return np.arange(pattern.t_start, min(pattern.t_replan, pattern.t_end), dt)


def _recomputed_zmp(
    pattern: Pattern, robot, terrain: Terrain, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(ZMP of the pattern's r_b and feet by the three-mass equations, reference ZMP), rebuilt anew."""
    feet = foot_trajectories(pattern.steps, robot, terrain)
    model = ThreeMassModel.from_feet(
        robot, pattern.foot_position, pattern.foot_yaw, zmp_support_height(pattern.steps, feet, robot)
    )
    return model.zmp(pattern.torso_point, t), reference_zmp(pattern.steps, feet, robot)(t)


@pytest.mark.parametrize("case", ["flat", "platform", "fast"])
def test_generated_zmp_equals_reference_at_collocation_points_and_closely_between(robot, case, request):
    generator, patterns = request.getfixturevalue(case)
    assert len(patterns) == len(generator.steps)
    for pattern in patterns[1:]:  # the first starts from rest: see test_first_pattern_...
        t_col = np.asarray(pattern.diagnostics["t_collocation"])
        zmp, reference = _recomputed_zmp(pattern, robot, generator.terrain, t_col)
        np.testing.assert_allclose(zmp - reference, pattern.diagnostics["zmp_residual"], atol=1e-9)
        assert np.max(np.abs(zmp - reference)) < 0.005, pattern.steps[0].index
        t = _executed(pattern)
        zmp, reference = _recomputed_zmp(pattern, robot, generator.terrain, t)
        assert np.max(np.abs(zmp - reference)) < 0.008, pattern.steps[0].index


@pytest.mark.parametrize("case", ["flat", "platform", "fast"])
def test_generated_zmp_stays_inside_the_support_polygon(robot, case, request):
    generator, patterns = request.getfixturevalue(case)
    checked = 0
    for pattern in patterns:
        feet = foot_trajectories(pattern.steps, robot, generator.terrain)
        t = _executed(pattern, 0.01)
        zmp = np.asarray(pattern.zmp(t))
        margins = [polygon_margin(p, support_polygon(feet, robot, ti)) for ti, p in zip(t, zmp, strict=True)]
        assert min(margins) > 0.005, (pattern.steps[0].index, t[int(np.argmin(margins))])
        checked += t.size
    assert checked > 500


def test_first_pattern_starts_at_rest_in_stand_and_bends_the_zmp_only_to_start(robot, flat):
    generator, patterns = flat
    first = patterns[0]
    state = first.state_at(0.0)
    assert state.position[2] == pytest.approx(stand_torso_height(robot), abs=1e-12)
    np.testing.assert_allclose(state.velocity, 0.0, atol=1e-12)
    np.testing.assert_allclose(state.acceleration, 0.0, atol=1e-12)
    # At rest the superposed CoM stands over the reference ZMP (the feet midpoint).
    np.testing.assert_allclose(first.com(0.0)[:2], [0.0, 0.0], atol=1e-9)
    # Starting to walk needs the ZMP to swing out first; the deviation decays within the first step.
    t = _executed(first)
    zmp, reference = _recomputed_zmp(first, robot, generator.terrain, t)
    deviation = np.linalg.norm(zmp - reference, axis=1)
    assert deviation.max() < 0.08
    assert deviation[t > first.steps[0].t_touchdown].max() < 0.01


@pytest.mark.parametrize("case", ["flat", "platform"])
def test_consecutive_patterns_join_c2_at_the_replanning_instant(case, request):
    _, patterns = request.getfixturevalue(case)
    for before, after in itertools.pairwise(patterns):
        assert after.t_start == before.t_replan
        old, new = before.state_at(before.t_replan), after.state_at(after.t_start)
        np.testing.assert_allclose(new.position, old.position, rtol=0, atol=1e-9)
        np.testing.assert_allclose(new.velocity, old.velocity, rtol=0, atol=1e-9)
        np.testing.assert_allclose(new.acceleration, old.acceleration, rtol=0, atol=1e-9)
        for nu in range(3):
            np.testing.assert_allclose(
                after.com(after.t_start, nu), before.com(before.t_replan, nu), atol=1e-9
            )
    assert len(patterns) > 5


@pytest.mark.parametrize("case", ["flat", "fast"])
def test_com_stays_bounded_over_every_horizon(case, request):
    _, patterns = request.getfixturevalue(case)
    for pattern in patterns:
        t = np.linspace(pattern.t_start, pattern.t_end, 400)
        feet = np.stack([pattern.foot_position[s](t) for s in ("left", "right")])
        com = pattern.com(t)
        assert np.all(com[:, 0] > feet[..., 0].min() - 0.05) and np.all(com[:, 0] < feet[..., 0].max() + 0.05)
        assert np.all(np.abs(com[:, 1]) < 0.08)
        assert np.all(np.abs(pattern.com(t, 1)) < 1.2)


def test_long_walk_replans_every_step_without_drift_and_ends_at_rest(robot, flat):
    generator, patterns = flat
    assert [p.steps[0].index for p in patterns] == list(range(len(generator.steps)))
    assert len(patterns) == 12 and np.isinf(patterns[-1].t_replan)
    steady = [p.state_at(p.t_start) for p in patterns[4:10]]
    # Every steady step starts at the same CoM velocity and lateral offset: no drift from cycle to cycle.
    np.testing.assert_allclose([s.velocity[0] for s in steady], steady[0].velocity[0], atol=1e-3)
    np.testing.assert_allclose([abs(s.position[1]) for s in steady], abs(steady[0].position[1]), atol=1e-3)
    advance = np.diff([s.position[0] for s in steady])
    np.testing.assert_allclose(advance, 0.3, atol=1e-3)
    last = patterns[-1]
    for t in (generator.t_final, generator.t_final + 5.0):
        np.testing.assert_allclose(last.com(t)[:2], generator.final_feet_midpoint(), atol=1e-6)
        np.testing.assert_allclose(last.com(t, 1), 0.0, atol=1e-9)
    assert generator.final_feet_midpoint()[0] == pytest.approx(0.15 + 10 * 0.3, abs=1e-9)
    with pytest.raises(PlanningError, match="last one"):
        generator.next_pattern(last)


def test_contact_moments_are_the_zmp_moments_of_the_motion_and_the_tables_match_the_model(robot, platform):
    """Three-mass contact moments against planners.zmp.contact_moments (T = p x F), on a change of level;
    the pattern's CoM, ZMP and moments (tables for the 1 kHz loop) against the model between samples."""
    generator, patterns = platform
    pattern = patterns[5]  # onto the platform
    feet = foot_trajectories(pattern.steps, robot, generator.terrain)
    model = ThreeMassModel.from_feet(
        robot, pattern.foot_position, pattern.foot_yaw, zmp_support_height(pattern.steps, feet, robot)
    )
    t = np.linspace(pattern.t_start, pattern.t_end, 3001)
    zmp, force = model.zmp(pattern.torso_point, t), model.contact_forces(pattern.torso_point, t)
    moments = model.contact_moments(pattern.torso_point, t)
    np.testing.assert_allclose(
        moments, contact_moments(zmp, force[:, 2], model.support_height(t), force[:, :2]), atol=1e-9
    )
    assert np.ptp(model.support_height(t)) > 0.04  # the check covered a change of level
    np.testing.assert_allclose(pattern.com(t), model.com(pattern.torso_point, t), atol=1e-9)
    np.testing.assert_allclose(pattern.com(t, 2), model.com(pattern.torso_point, t, 2), atol=1e-6)
    np.testing.assert_allclose(pattern.zmp(t), zmp, atol=1e-5)
    np.testing.assert_allclose(pattern.contact_moments(t), moments, atol=1e-2)


def test_timings_cover_every_stage(flat):
    _, patterns = flat
    for pattern in patterns:
        assert {"steps", "feet", "zmp", "estimate", "torso_height", "com", "total"} <= set(pattern.timings)
        assert pattern.timings["total"] >= sum(v for k, v in pattern.timings.items() if k != "total") - 1e-9


def test_bad_config_raises_config_error():
    with pytest.raises(ConfigError, match="n_steps"):
        PlannerConfig(n_steps=0)
    with pytest.raises(ConfigError, match="nominal_height"):
        PlannerConfig(nominal_height=-1.0)


def test_missing_foot_raises_planning_error(robot):
    with pytest.raises(PlanningError, match="right"):
        PatternGenerator(
            robot,
            Terrain(),
            FLAT_WALK,
            {"left": FEET["left"]},
            "left",
            PlannerConfig(torso_height="constant"),
        )


def test_table_grid_fills_every_interval_as_linspace_does():
    """sample_grid's all-at-once fill is np.linspace(a, b, m + 1)[1:] per interval, bit for bit."""
    knots = np.array([0.3, 0.30001, 0.41, 0.9, 0.905, 1.7])
    inputs = [PPoly(np.zeros((1, knots.size - 1)), knots)]
    grid = sample_grid(inputs, 0.2, 1.8, 0.005)
    edges = np.r_[0.2, knots, 1.8]
    pieces = [np.linspace(a, b, int(np.ceil((b - a) / 0.005)) + 1)[1:] for a, b in itertools.pairwise(edges)]
    np.testing.assert_array_equal(grid, np.concatenate([edges[:1], *pieces]))


def test_table_grid_takes_knots_one_rounding_apart_as_one_sample():
    """Knots of one event from different inputs differ by an ulp; a table piece that short made the CoM
    velocity table read about 1 m/s off at a 1 ms sample (flat_walk, pattern 2, t = 3.84 s)."""
    a = PPoly(np.zeros((1, 3)), [0.0, 2.4, 3.2, 4.0])
    b = PPoly(np.zeros((1, 3)), [0.0, np.nextafter(2.4, 3.0), 3.2, np.nextafter(4.0, 3.0)])
    grid = sample_grid([a, b], 0.0, 4.0, 0.1)
    assert np.diff(grid).min() > 0.05 and grid[-1] == 4.0 and 2.4 in grid
    assert not np.any((grid > 2.4) & (grid < 2.4 + 1e-9))


def test_com_velocity_table_has_no_spike_at_the_controller_samples(flat):
    _, patterns = flat
    for pattern in patterns:
        t = pattern.t_start + 0.001 * np.arange(int((pattern.t_end - pattern.t_start) / 0.001))
        jumps = np.abs(np.diff(pattern.com(t, 1), axis=0)).max()
        assert jumps < 0.02, (
            f"pattern from t={pattern.t_start:.3f} s: CoM velocity jumps {jumps:.3f} m/s in 1 ms"
        )

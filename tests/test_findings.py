"""lola_sim.studies.findings: structure and signs of the measured paper findings (closed-loop part: slow)."""

from __future__ import annotations

import numpy as np
import pytest

from lola_sim.studies.findings import ankle, fast_walk, knee as knee_gap, optimizer, report
from planners.errors import LolaSimError
from planners.kinematics import RobotKinematics
from planners.robot import describe_robot
from planners.torso.model2d import Model2D


@pytest.fixture(scope="module")
def knee() -> knee_gap.KneeModelGap:
    return knee_gap.knee_model_gap()


@pytest.fixture(scope="module")
def fast() -> fast_walk.FastWalkCost:
    return fast_walk.fast_walk_cost(closed_loop=False)


@pytest.fixture(scope="module")
def dt_exp() -> optimizer.DtExpDifference:
    return optimizer.dt_exp_difference()


@pytest.fixture(scope="module")
def budget() -> dict:
    return optimizer.torso_budget(["step_up_7_5", "side_step"])


def test_cosine_fit_gives_one_for_a_cosine_and_zero_for_noise():
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 2.8, 300)
    z = 1.1 + 0.02 * np.cos(2.0 * np.pi * t / 0.7 + 0.4)
    r2, amplitude = fast_walk.cosine_fit(t, z, 0.7)
    assert r2 == pytest.approx(1.0, abs=1e-12) and amplitude == pytest.approx(0.02, rel=1e-9)
    r2_noisy, _ = fast_walk.cosine_fit(t, z + 0.02 * rng.standard_normal(t.size), 0.7)
    assert 0.0 < r2_noisy < 0.9
    r2_noise, _ = fast_walk.cosine_fit(t, rng.standard_normal(t.size), 0.7)
    assert r2_noise < 0.05


def test_knee_gap_is_measured_while_stepping_up_with_its_sign(knee):
    assert knee.joint in ("left_knee", "right_knee")
    assert knee.max_abs_difference == pytest.approx(abs(knee.difference)) and knee.max_abs_difference > 0.0
    assert 3.9 < knee.t < 5.6  # platform_12_5 steps up between 3.92 s and 5.52 s
    assert 0.0 <= knee.share_2d_below <= 1.0
    assert knee.pelvis_roll_max >= 0.0 and knee.hip_roll_max >= 0.0 and knee.torso_height_error_max >= 0.0
    assert knee.converged


def test_the_null_space_ik_moves_the_pelvis_and_widens_the_knee_gap_over_the_posture_held_ik(knee):
    held = knee_gap.knee_model_gap(ik_config=knee_gap.KNEE_IK_VARIANTS["posture held"])
    assert held.converged and max(held.pelvis_roll_max, held.pelvis_yaw_max) < 1e-6  # the posture task
    assert max(knee.pelvis_roll_max, knee.pelvis_yaw_max) > np.deg2rad(1.0)
    assert knee.max_abs_difference > held.max_abs_difference


def test_the_knee_gap_is_a_gap_in_hip_ankle_distance_with_the_straighter_2d_leg_longer(knee):
    legs = knee.legs
    assert 0.5 < legs.h_3d < legs.h_2d < 0.9  # the 2-D knee is the straighter one here (difference < 0)
    assert knee.difference < 0.0
    assert legs.hip_drop_3d > legs.hip_drop_2d > 0.0  # pelvis roll lowers the 3-D hip: part of the gap
    assert legs.lateral < 0.1 and abs(legs.torso_point_below_plan) <= knee.torso_height_error_max + 1e-12
    assert legs.needed_for_paper_gap > legs.h_2d - legs.h_3d > 0.0  # the paper's 15 deg needs more
    roll = legs.pelvis_roll_for_paper_gap  # NaN: no pelvis roll at all lowers the hip that far
    assert not np.isfinite(roll) or abs(roll) > abs(legs.pelvis_roll_limit)  # ...than the pelvis can roll


def test_the_3d_knee_follows_the_hip_ankle_distance_by_the_2d_law_of_cosines():
    """The assumption behind LegLengths: in 3-D too the knee is a function of |hip - ankle| alone."""
    robot = describe_robot()
    kinematics, model2d = RobotKinematics(robot), Model2D(robot)
    rng = np.random.default_rng(3)
    angles = np.zeros(len(robot.joint_names))
    for side in ("left", "right"):
        for joint, (lo, hi) in {"hip_yaw": (-0.3, 0.3), "hip_roll": (-0.2, 0.2), "hip_pitch": (-0.8, 0.3),
                                "knee": (0.1, 1.5), "ankle_roll": (-0.2, 0.2), "ankle_pitch": (-0.5, 0.4),
                                "toe": (-0.3, 0.3)}.items():  # fmt: skip
            angles[robot.joint_index(f"{side}_{joint}")] = rng.uniform(lo, hi)
    angles[robot.joint_index("pelvis_roll")], angles[robot.joint_index("pelvis_yaw")] = 0.1, -0.2
    q = kinematics.configuration(np.array([0.0, 0.0, 1.0]), np.eye(3), angles)
    for side in ("left", "right"):
        sole = kinematics.sole_pose(q, side)
        ankle_centre = sole.translation + sole.rotation @ np.array([0.0, 0.0, robot.ankle_height])
        h = np.linalg.norm(kinematics.hip_position(q, side) - ankle_centre)
        knee = angles[robot.joint_index(f"{side}_knee")]
        l1, l2 = model2d.l1, model2d.l2
        assert h == pytest.approx(np.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * np.cos(knee)), abs=1e-9)


def test_pelvis_roll_lowering_grows_with_the_drop_and_says_when_no_roll_reaches():
    robot = describe_robot()
    kinematics = RobotKinematics(robot)
    zero, _ = knee_gap._pelvis_roll_lowering(robot, kinematics, "right", 0.0)
    small, _ = knee_gap._pelvis_roll_lowering(robot, kinematics, "right", 0.01)
    large, limit = knee_gap._pelvis_roll_lowering(robot, kinematics, "right", 0.03)
    left, left_limit = knee_gap._pelvis_roll_lowering(robot, kinematics, "left", 0.03)
    assert zero == pytest.approx(0.0, abs=1e-12) and 0.0 < small < large and left == pytest.approx(-large)
    assert limit == robot.hardware_limits.upper[robot.joint_index("pelvis_roll")]
    assert left_limit == robot.hardware_limits.lower[robot.joint_index("pelvis_roll")]
    assert np.isnan(knee_gap._pelvis_roll_lowering(robot, kinematics, "right", 1.0)[0])


def test_fast_walk_cost_and_cosine_come_from_the_steady_steps(fast):
    t0, t1 = fast.window
    assert 0.0 < t0 < t1
    labels = set(fast_walk.FAST_WALK_VARIANTS)
    assert set(fast.planned_cost) == labels and all(c > 0.0 for c in fast.planned_cost.values())
    assert set(fast.planned_ratio) == labels - {"on"}
    for label, ratio in fast.planned_ratio.items():
        assert ratio == pytest.approx(fast.planned_cost["on"] / fast.planned_cost[label])
    for label in labels:
        assert 0.0 <= fast.cosine_r2[label] <= 1.0 and fast.cosine_amplitude[label] >= 0.0
    # the paper's former method sinks without the floor (module docstring of planners/torso/off.py)
    assert fast.mean_height["off"] < fast.mean_height["off+floor"] - 0.01, fast.mean_height
    assert fast.cost == {} and fast.ratio == {}  # no closed loop asked for


def test_dt_exp_difference_is_a_bounded_height_difference(dt_exp):
    assert dt_exp.max_abs_difference >= dt_exp.rms_difference >= 0.0
    assert dt_exp.max_abs_difference < 0.1 and dt_exp.t > 0.0
    assert set(dt_exp.torso_time) == {0.012, 0.0015}
    assert all(0.0 < median <= peak for median, peak in dt_exp.torso_time.values())


def test_torso_budget_reports_every_cycle_of_each_scenario(budget):
    assert set(budget) == {"step_up_7_5", "side_step"}
    for row in budget.values():
        assert 0.0 < row["median"] <= row["max"] and row["cycles"] >= 5
        assert 0.0 < row["optimizer_median"] <= row["optimizer_max"] <= row["max"]
        assert 0 <= row["capped"] <= row["cycles"]


def test_a_walk_without_a_step_up_has_no_knee_finding():
    with pytest.raises(LolaSimError, match="no step goes up"):
        knee_gap.knee_model_gap("flat_walk")


def test_main_prints_one_markdown_row_per_finding(monkeypatch, capsys, knee, fast, dt_exp, budget):
    monkeypatch.setattr(report, "knee_model_gap", lambda ik_config: knee)
    monkeypatch.setattr(report, "fast_walk_cost", lambda closed_loop: fast)
    monkeypatch.setattr(report, "dt_exp_difference", lambda: dt_exp)
    monkeypatch.setattr(report, "torso_budget", lambda names: budget)
    assert report.main(["--no-closed-loop"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert sum(line.startswith("| (b) ") for line in lines) == len(knee_gap.KNEE_IK_VARIANTS) == 2
    for tag in ("| (c) fast_walk, z_b", "| (d) "):
        assert sum(line.startswith(tag) for line in lines) == 1, tag
    assert sum(line.startswith("| (c) fast_walk, joint") for line in lines) == len(fast.planned_ratio) == 2
    assert not any(line.startswith("| (a) ") for line in lines)
    assert sum(line.startswith(("| step_up_7_5 ", "| side_step ")) for line in lines) == 2


@pytest.mark.slow
def test_ankle_margins_while_stepping_down_are_measured_for_both_methods():
    rows = ankle.ankle_step_down()
    assert set(rows) == {"on", "off"}
    for method, row in rows.items():
        assert row.method == method and row.outcome == "completed"
        assert row.joint in ("left_ankle_pitch", "right_ankle_pitch") and isinstance(row.back_leg, bool)
        assert 7.12 <= row.t <= 8.72  # platform_12_5 steps down between 7.12 s and 8.72 s
        assert row.hardware_margin > row.software_margin  # the software range lies inside the hardware one
        assert row.time_at_limit >= 0.0 and row.time_beyond_software >= 0.0

"""WholeBodyIK: reaching reachable targets, warm-started 1 kHz tracking, joint limits, pattern targets."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from scipy.interpolate import PPoly

from planners.errors import ConfigError, IKNotConverged, NumericalError
from planners.frames import rot_y, rot_z
from planners.ik import WholeBodyIK
from planners.ik_config import IKConfig
from planners.ik_targets import IKTargets, targets_from_pattern
from planners.pattern import Pattern, TorsoHeightPlan
from planners.robot import SIDES


@pytest.fixture(scope="module")
def ik(robot) -> WholeBodyIK:
    return WholeBodyIK(robot)


def _targets_of(ik: WholeBodyIK, q: np.ndarray, with_posture: bool = True) -> IKTargets:
    """The targets that configuration ``q`` reaches exactly (forward kinematics)."""
    kin, robot = ik.kinematics, ik.robot
    soles = {s: kin.sole_pose(q, s) for s in SIDES}
    angles = kin.joint_angles(q)
    return IKTargets(
        com=kin.com(q),
        torso_rotation=kin.upper_body_rotation(q),
        foot_position={s: soles[s].translation.copy() for s in SIDES},
        foot_rotation={s: soles[s].rotation.copy() for s in SIDES},
        toe_angle={s: float(angles[robot.joint_index(f"{s}_toe")]) for s in SIDES},
        posture=angles if with_posture else None,
    )


def _near_stand(ik: WholeBodyIK, rng: np.random.Generator, scale: float) -> np.ndarray:
    kin = ik.kinematics
    q = pin.integrate(kin.model, ik.robot.stand_configuration, rng.normal(size=kin.nv) * scale)
    lim = ik.robot.hardware_limits
    return kin.with_joint_angles(q, np.clip(kin.joint_angles(q), lim.lower + 0.05, lim.upper - 0.05))


def test_reaches_random_reachable_targets_within_20_iterations(ik):
    rng = np.random.default_rng(0)
    iterations = []
    for _ in range(30):
        target_q = _near_stand(ik, rng, scale=0.15)
        result = ik.solve(
            _targets_of(ik, target_q), ik.robot.stand_configuration, max_iterations=20, tolerance=1e-6
        )
        assert result.converged and result.residual < 1e-6
        assert result.worst_task == ""
        iterations.append(result.iterations)
    assert len(iterations) == 30 and max(iterations) < 20


def test_solution_reproduces_the_generating_configuration(ik):
    rng = np.random.default_rng(1)
    target_q = _near_stand(ik, rng, scale=0.1)
    result = ik.solve(
        _targets_of(ik, target_q), ik.robot.stand_configuration, max_iterations=20, tolerance=1e-10
    )
    # 20 tasks + 10 posture joints determine all 30 DoF: the solution is the generating configuration.
    np.testing.assert_allclose(pin.difference(ik.kinematics.model, target_q, result.q), 0.0, atol=1e-8)


def test_without_posture_the_pelvis_stays_at_zero_yaw_and_roll(ik, robot):
    rng = np.random.default_rng(2)
    targets = _targets_of(ik, _near_stand(ik, rng, scale=0.05), with_posture=False)
    result = ik.solve(targets, robot.stand_configuration, max_iterations=20, tolerance=1e-9)
    angles = ik.kinematics.joint_angles(result.q)
    assert result.converged
    for name in ("pelvis_yaw", "pelvis_roll"):
        assert abs(angles[robot.joint_index(name)]) < 1e-9


def test_warm_started_one_iteration_per_tick_tracks_a_smooth_trajectory(ik, robot):
    # A reachable target path: forward kinematics of a smooth joint and base motion (about 1 rad/s).
    kin = ik.kinematics
    rng = np.random.default_rng(3)
    direction = rng.normal(size=kin.nv)
    direction *= 0.15 / np.abs(direction).max()
    q_path = [
        pin.integrate(kin.model, robot.stand_configuration, np.sin(2.0 * np.pi * t) * direction)
        for t in np.arange(0.0, 0.5, 1e-3)
    ]
    q = q_path[0]
    errors = []
    for q_target in q_path[1:]:
        result = ik.solve(_targets_of(ik, q_target), q, max_iterations=1, tolerance=0.0)
        errors.append(result.residual)
        q = result.q
    assert len(errors) == 499
    assert max(errors) < 1e-4


def _track(ik: WholeBodyIK, targets: IKTargets, q: np.ndarray, t: float = 0.0):
    return ik.track(
        q,
        targets.com,
        targets.torso_rotation,
        targets.foot_position,
        targets.foot_rotation,
        targets.toe_angle,
        t=t,
    )


def test_track_takes_the_step_of_one_solve_iteration_and_linearizes_its_residual(ik, robot):
    # Along the smooth path of the test above: track's q is solve's q; its residual is solve's re-evaluated
    # residual up to the second-order terms of a 1 ms step.
    kin = ik.kinematics
    rng = np.random.default_rng(5)
    direction = rng.normal(size=kin.nv)
    direction *= 0.15 / np.abs(direction).max()
    q = robot.stand_configuration
    ratios = []
    for t in np.arange(1e-3, 0.2, 1e-3):
        q_target = pin.integrate(kin.model, robot.stand_configuration, np.sin(2.0 * np.pi * t) * direction)
        targets = _targets_of(ik, q_target, with_posture=False)
        step = _track(ik, targets, q)
        result = ik.solve(targets, q, max_iterations=1, tolerance=0.0)
        np.testing.assert_array_equal(step.q, result.q)
        peak = float(np.abs(pin.difference(kin.model, q, step.q)).max())
        ratios.append(abs(step.residual - result.residual) / peak**2)
        q = step.q
    assert len(ratios) == 199
    assert max(ratios) < 2.0  # |residual difference| <= 2 |dv|^2 (steps of about 1e-3)


def test_track_residual_reports_what_a_joint_limit_leaves(ik, robot):
    # The left foot turned by 1 rad: hip yaw stops at its limit, the residual stays near 1 rad minus what
    # the hip and pelvis give, and agrees with the re-evaluated one within the linearization.
    targets = _targets_of(ik, robot.stand_configuration, with_posture=False)
    turned = IKTargets(**{**targets.__dict__, "foot_rotation": {**targets.foot_rotation, "left": rot_z(1.0)}})
    q = robot.stand_configuration
    for _ in range(30):
        step = _track(ik, turned, q)
        q = step.q
    angles = ik.kinematics.joint_angles(q)
    hip_yaw = robot.joint_index("left_hip_yaw")
    assert angles[hip_yaw] == pytest.approx(robot.hardware_limits.upper[hip_yaw], abs=1e-12)
    exact = ik.solve(turned, q, max_iterations=0, tolerance=0.0).residual
    assert step.residual > 1e-2
    assert step.residual == pytest.approx(exact, rel=0.05)


def test_track_raises_on_a_non_finite_target(ik, robot):
    targets = _targets_of(ik, robot.stand_configuration, with_posture=False)
    with pytest.raises(NumericalError, match=r"t=0\.250 s give a non-finite"):
        ik.track(
            robot.stand_configuration,
            np.array([np.nan, 0.0, 1.0]),
            targets.torso_rotation,
            targets.foot_position,
            targets.foot_rotation,
            targets.toe_angle,
            t=0.25,
        )


@pytest.mark.parametrize("turn", [1.0, -1.0])
def test_result_stays_within_hardware_limits_and_reports_non_convergence(ik, robot, turn):
    # The left foot turned by 1 rad either way: more than hip yaw and pelvis yaw can give together.
    kin = ik.kinematics
    lim = robot.hardware_limits
    targets = _targets_of(ik, robot.stand_configuration)
    turned = IKTargets(
        **{**targets.__dict__, "foot_rotation": {**targets.foot_rotation, "left": rot_z(turn)}}
    )
    result = ik.solve(turned, robot.stand_configuration, max_iterations=30, tolerance=1e-6)
    angles = kin.joint_angles(result.q)
    assert np.all(angles >= lim.lower) and np.all(angles <= lim.upper)
    hip_yaw = robot.joint_index("left_hip_yaw")
    limit = lim.upper[hip_yaw] if turn > 0 else lim.lower[hip_yaw]
    assert angles[hip_yaw] == pytest.approx(limit, abs=1e-12)
    assert not result.converged and result.residual > 1e-2
    assert result.worst_task == "left_foot"


def test_solve_or_raise_raises_ik_not_converged_with_time_and_residual(ik, robot):
    far = IKTargets(
        com=np.array([0.0, 0.0, 2.0]),  # 1 m above the stand CoM: legs cannot reach
        torso_rotation=np.eye(3),
        foot_position={s: ik.kinematics.sole_pose(robot.stand_configuration, s).translation for s in SIDES},
        foot_rotation={s: np.eye(3) for s in SIDES},
        toe_angle={s: 0.0 for s in SIDES},
    )
    with pytest.raises(IKNotConverged) as info:
        ik.solve_or_raise(far, robot.stand_configuration, max_iterations=10, tolerance=1e-6, t=1.25)
    assert info.value.t == 1.25 and info.value.iterations == 10 and info.value.residual > 0.1


def test_solve_trajectory_returns_configurations_and_raises_at_the_failing_sample(ik, robot):
    rng = np.random.default_rng(4)
    qs = [_near_stand(ik, rng, scale=0.02) for _ in range(3)]
    seq = [_targets_of(ik, q) for q in qs]
    out = ik.solve_trajectory(seq, robot.stand_configuration)
    assert out.shape == (3, ik.kinematics.nq)
    for q_solved, q_true in zip(out, qs, strict=True):
        np.testing.assert_allclose(pin.difference(ik.kinematics.model, q_true, q_solved), 0.0, atol=1e-5)
    bad = IKTargets(**{**seq[1].__dict__, "com": seq[1].com + np.array([0.0, 0.0, 1.0])})
    with pytest.raises(IKNotConverged) as info:
        ik.solve_trajectory([seq[0], bad, seq[2]], robot.stand_configuration, times=[0.5, 0.6, 0.7])
    assert info.value.t == pytest.approx(0.6)


def test_initial_guess_puts_the_com_on_target(ik, robot):
    targets = _targets_of(ik, robot.stand_configuration, with_posture=False)
    moved = IKTargets(
        **{**targets.__dict__, "com": targets.com + np.array([3.0, -1.0, 0.0]), "torso_rotation": rot_z(1.0)}
    )
    q0 = ik.initial_guess(moved)
    np.testing.assert_allclose(ik.kinematics.com(q0), moved.com, atol=1e-12)
    np.testing.assert_allclose(ik.kinematics.upper_body_rotation(q0), rot_z(1.0), atol=1e-12)


def test_non_finite_target_and_bad_shapes_raise_value_error(ik, robot):
    targets = _targets_of(ik, robot.stand_configuration)
    nan = IKTargets(**{**targets.__dict__, "com": np.array([np.nan, 0.0, 1.0])})
    with pytest.raises(NumericalError, match="non-finite"):
        ik.solve(nan, robot.stand_configuration, max_iterations=3, tolerance=1e-6)
    with pytest.raises(ConfigError, match="shape"):
        ik.solve(targets, robot.stand_configuration[:-1], max_iterations=3, tolerance=1e-6)
    with pytest.raises(ConfigError, match="com"):
        IKTargets(**{**targets.__dict__, "com": np.zeros(2)})
    with pytest.raises(ConfigError, match="IKConfig: 'posture_weight': got 0"):
        IKConfig(posture_weight=0.0)


def _const(value, t0: float, t1: float) -> PPoly:
    v = np.asarray(value, dtype=float)
    return PPoly(v.reshape(1, 1, *v.shape), [t0, t1])


def _line(start, end, t0: float, t1: float) -> PPoly:
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    return PPoly(np.stack([(end - start) / (t1 - t0), start])[:, None, ...], [t0, t1])


def test_targets_from_pattern_samples_feet_toes_com_and_torso_heading(robot):
    t0, t1 = 0.0, 1.0
    pattern = Pattern(
        steps=(),
        t_start=t0,
        t_end=t1,
        t_replan=t1,
        foot_position={
            "left": _line([0, 0.09, 0], [0.4, 0.09, 0.1], t0, t1),
            "right": _const([0, -0.09, 0], t0, t1),
        },
        foot_yaw={"left": _line(0.0, 0.4, t0, t1), "right": _const(-0.1, t0, t1)},
        foot_pitch={"left": _line(0.0, 0.3, t0, t1), "right": _const(0.0, t0, t1)},
        toe_angle={"left": _line(0.0, -0.3, t0, t1), "right": _const(0.0, t0, t1)},
        torso_point=_const([0, 0, 1.0], t0, t1),
        com=_line([0, 0, 0.95], [0.2, 0.0, 0.95], t0, t1),
        torso_yaw=_line(0.0, 0.2, t0, t1),
        zmp=_const([0, 0], t0, t1),
        contact_moments=_const([0, 0], t0, t1),
        torso_height=TorsoHeightPlan("constant", _const(1.0, t0, t1)),
        contact={s: _const(1.0, t0, t1) for s in SIDES},
    )
    targets = targets_from_pattern(pattern, 0.5, robot)
    np.testing.assert_allclose(targets.foot_position["left"], [0.2, 0.09, 0.05])
    np.testing.assert_allclose(targets.foot_rotation["left"], rot_z(0.2) @ rot_y(0.15), atol=1e-15)
    np.testing.assert_allclose(targets.foot_rotation["right"], rot_z(-0.1), atol=1e-15)
    assert targets.toe_angle["left"] == pytest.approx(-0.15)
    np.testing.assert_allclose(targets.com, [0.1, 0.0, 0.95])
    np.testing.assert_allclose(targets.torso_rotation, rot_z(0.1), atol=1e-15)
    assert targets.posture is None


@pytest.fixture(scope="module")
def null_space_ik(robot) -> WholeBodyIK:
    return WholeBodyIK(robot, IKConfig(null_space=True))


def _secondary_cost(ik: WholeBodyIK, q: np.ndarray) -> float:
    """IKConfig.null_space's secondary cost, written out from its docstring (stand posture as reference)."""
    robot, c = ik.robot, ik.config
    angles, stand = ik.kinematics.joint_angles(q), ik.kinematics.joint_angles(robot.stand_configuration)
    lim, cost = robot.hardware_limits, 0.0
    for i, name in enumerate(robot.joint_names):
        if name.endswith("_toe"):
            continue
        if any(name.startswith(f"{s}_") for s in SIDES) and not name.split("_", 1)[1].startswith(
            ("shoulder", "elbow")
        ):  # a leg joint: limit avoidance
            mid, span = 0.5 * (lim.lower[i] + lim.upper[i]), lim.upper[i] - lim.lower[i]
            cost += c.limit_avoidance_weight * ((angles[i] - mid) / span) ** 2
        else:
            weight = c.pelvis_weight if name.startswith("pelvis") else c.posture_weight
            cost += weight * (angles[i] - stand[i]) ** 2
    return cost


def test_null_space_ik_meets_the_tasks_and_lowers_the_secondary_cost_below_the_square_ik(ik, null_space_ik):
    rng = np.random.default_rng(7)
    lowered = 0
    for _ in range(5):
        targets = _targets_of(ik, _near_stand(ik, rng, scale=0.1), with_posture=False)
        start = ik.robot.stand_configuration
        square = ik.solve(targets, start, max_iterations=30, tolerance=1e-9)
        free = null_space_ik.solve(targets, start, max_iterations=30, tolerance=1e-9)
        assert square.converged and free.converged and free.residual < 1e-9
        # the square solution meets the same tasks, so the constrained minimum cannot cost more
        assert _secondary_cost(null_space_ik, free.q) <= _secondary_cost(null_space_ik, square.q) + 1e-12
        lowered += _secondary_cost(null_space_ik, free.q) < 0.99 * _secondary_cost(null_space_ik, square.q)
        angles = null_space_ik.kinematics.joint_angles(free.q)
        pelvis = angles[[ik.robot.joint_index("pelvis_yaw"), ik.robot.joint_index("pelvis_roll")]]
        assert np.abs(pelvis).max() > 1e-4  # the pelvis takes part
    assert lowered >= 4


def test_null_space_ik_reaches_the_same_optimum_from_two_warm_starts(ik, null_space_ik):
    rng = np.random.default_rng(8)
    target_q = _near_stand(ik, rng, scale=0.1)
    targets = _targets_of(ik, target_q, with_posture=False)
    a = null_space_ik.solve(targets, ik.robot.stand_configuration, max_iterations=40, tolerance=1e-10)
    b = null_space_ik.solve(targets, target_q, max_iterations=40, tolerance=1e-10)
    assert a.converged and b.converged
    assert np.abs(a.q - b.q).max() < 1e-7


def test_null_space_track_converges_to_the_solution_of_solve(ik, null_space_ik):
    rng = np.random.default_rng(9)
    targets = _targets_of(ik, _near_stand(ik, rng, scale=0.05), with_posture=False)
    solved = null_space_ik.solve(targets, ik.robot.stand_configuration, max_iterations=40, tolerance=1e-10)
    q = ik.robot.stand_configuration
    for _ in range(30):
        step = null_space_ik.track(
            q, targets.com, targets.torso_rotation, targets.foot_position, targets.foot_rotation,
            targets.toe_angle,
        )  # fmt: skip
        q = step.q
    assert solved.converged and np.abs(q - solved.q).max() < 1e-8


@pytest.mark.parametrize("name", ["pelvis_weight", "limit_avoidance_weight"])
def test_null_space_weights_must_be_positive(name):
    with pytest.raises(ConfigError, match=name):
        IKConfig(null_space=True, **{name: 0.0})


def _task_values(ik: WholeBodyIK, q: np.ndarray) -> np.ndarray:
    """The 20 task quantities at q from the public kinematics: CoM, upper-body and sole orientations as
    rotation vectors (log3), sole positions, toe angles."""
    kin, robot = ik.kinematics, ik.robot
    parts = [kin.com(q), pin.log3(kin.upper_body_rotation(q))]
    for s in SIDES:
        sole = kin.sole_pose(q, s)
        parts += [sole.translation, pin.log3(sole.rotation)]
    angles = kin.joint_angles(q)
    parts.append([angles[robot.joint_index(f"{s}_toe")] for s in SIDES])
    return np.concatenate([np.ravel(p) for p in parts])


def _projected_gradient(ik: WholeBodyIK, cost_ik: WholeBodyIK, q: np.ndarray, h: float = 1e-6):
    """By finite differences at q: (number of null-space directions of the tasks, largest component of the
    secondary cost's gradient along them, largest gradient component)."""
    model = ik.kinematics.model
    steps = [pin.integrate(model, q, h * e) for e in np.eye(model.nv)]
    tasks, cost = _task_values(ik, q), _secondary_cost(cost_ik, q)
    jacobian = np.column_stack([(_task_values(ik, qi) - tasks) / h for qi in steps])
    gradient = np.array([(_secondary_cost(cost_ik, qi) - cost) / h for qi in steps])
    null = scipy.linalg.null_space(jacobian, rcond=1e-6)
    return null.shape[1], float(np.abs(null.T @ gradient).max()), float(np.abs(gradient).max())


def test_null_space_solution_is_a_constrained_minimum_of_the_secondary_cost(ik, null_space_ik):
    """First-order optimality by finite differences only: at the solution the secondary cost's gradient has
    no component along the null space of the task Jacobian; at the square IK's solution it has."""
    rng = np.random.default_rng(11)
    targets = _targets_of(ik, _near_stand(ik, rng, scale=0.1), with_posture=False)
    start = ik.robot.stand_configuration
    free = null_space_ik.solve(targets, start, max_iterations=50, tolerance=1e-11).q
    directions, along, largest = _projected_gradient(ik, null_space_ik, free)
    assert directions == ik.kinematics.model.nv - 20  # the pelvis, arm and head directions
    assert along < 1e-4 * largest
    held = ik.solve(targets, start, max_iterations=50, tolerance=1e-11).q  # the pelvis at its posture
    _, along_held, largest_held = _projected_gradient(ik, null_space_ik, held)
    assert along_held > 1e-2 * largest_held


def _knee_trap(ik: WholeBodyIK, robot, compiled=None) -> tuple[float, float]:
    """Left knee angle [rad] and residual after 300 warm-started track steps toward a reachable bent-knee
    target, started from the same configuration with that knee hyperextended to its hardware limit
    (the way a leg stretched past its reach for a moment leaves the IK)."""
    kin = ik.kinematics
    knee = robot.joint_index("left_knee")
    angles = kin.joint_angles(robot.stand_configuration)
    target = _targets_of(ik, robot.stand_configuration, with_posture=False)
    angles[knee] = robot.hardware_limits.lower[knee]
    q = kin.with_joint_angles(robot.stand_configuration, angles)
    for _ in range(300):
        if compiled is None:
            step = _track(ik, target, q)
            q, residual = step.q, step.residual
        else:
            q, residual = compiled(q, target)
    return float(kin.joint_angles(q)[knee]), float(residual)


def test_a_hyperextended_knee_stays_trapped_at_its_hardware_limit(ik, robot):
    # Near the stretched leg its length falls on both sides of 0: from the hyperextended side the IK
    # shortens the leg by hyperextending further, against the clamp, and never comes back.
    knee_angle, residual = _knee_trap(ik, robot)
    assert knee_angle == pytest.approx(robot.hardware_limits.lower[robot.joint_index("left_knee")])
    assert residual > 1e-2


def test_the_knee_floor_brings_a_stretched_knee_back_to_the_bent_target(robot):
    config = IKConfig(foot_position_weight=100.0, foot_rotation_weight=100.0, min_knee_flexion=0.035)
    ik = WholeBodyIK(robot, config)
    knee_angle, residual = _knee_trap(ik, robot)
    stand_knee = ik.kinematics.joint_angles(robot.stand_configuration)[robot.joint_index("left_knee")]
    assert stand_knee > 0.3 and knee_angle == pytest.approx(stand_knee, abs=1e-6) and residual < 1e-6
    lower, _ = config.clamp_limits(
        robot.joint_names, robot.hardware_limits.lower, robot.hardware_limits.upper
    )
    knees = [robot.joint_index(f"{s}_knee") for s in SIDES]
    assert lower[knees].tolist() == [0.035, 0.035]
    others = np.setdiff1d(np.arange(len(lower)), knees)
    np.testing.assert_array_equal(lower[others], robot.hardware_limits.lower[others])


@pytest.mark.parametrize("value", [-0.1, 0.6, "0.1"])
def test_min_knee_flexion_must_be_a_small_angle(value):
    with pytest.raises(ConfigError, match="min_knee_flexion"):
        IKConfig(min_knee_flexion=value)


def _reference_solve(
    ik: WholeBodyIK, targets: IKTargets, q: np.ndarray, max_iterations: int, tolerance: float
):
    """WholeBodyIK.solve's loop at c0dc300 (``_errors`` then ``GaussNewtonStep.take``), before session 8 bound
    its arguments once: (q, residual, iterations)."""
    posture = (
        ik._tasks.stand_posture if targets.posture is None else targets.posture[ik._tasks.posture_joints]
    )
    it, moved = 0, np.inf
    while True:
        residual = ik._errors(q, targets, posture, jacobians=it < max_iterations)
        settled = not ik._null_space or moved <= tolerance
        if (residual <= tolerance and settled) or it >= max_iterations:
            break
        q_new = ik._stepper.take(q, 0.0)
        if ik._null_space:
            moved = float(np.max(np.abs(q_new - q)))
        q, it = q_new, it + 1
    return q, residual, it


@pytest.mark.parametrize("null_space", [False, True])
def test_solve_loop_equals_errors_and_steps_to_the_bit(robot, null_space):
    """The loop with its arguments bound once (session 8) against the loop of _errors and take it replaced:
    converged, stopped by the budget, with and without a posture, in both modes."""
    solver = WholeBodyIK(robot, IKConfig(null_space=null_space))
    rng = np.random.default_rng(5)
    for k in range(12):
        targets = _targets_of(solver, _near_stand(solver, rng, scale=0.12), with_posture=k % 2 == 0)
        for budget, tolerance in ((20, 1e-6), (2, 1e-9), (0, 1e-6)):
            result = solver.solve(
                targets, robot.stand_configuration, max_iterations=budget, tolerance=tolerance
            )
            q, residual, it = _reference_solve(solver, targets, robot.stand_configuration, budget, tolerance)
            assert np.array_equal(result.q, q) and result.residual == residual and result.iterations == it


def test_reuse_of_the_last_kinematics_gives_the_numbers_of_a_fresh_evaluation(robot):
    """solve(reuse=True) from the q the solver just returned, with only the CoM target changed (the off
    candidates, session 8), against a twin solving without reuse: the same q, residual and iterations, one
    evaluation fewer; a changed target object, a copy of q, initial_guess or track in between: a full
    evaluation."""
    solver = WholeBodyIK(robot)
    twin = solver.twin()
    assert twin.kinematics.model is solver.kinematics.model
    assert twin.kinematics.data is not solver.kinematics.data
    evaluations = []
    update = solver._tasks.update
    solver._tasks.update = lambda *a: evaluations.append(1) or update(*a)  # counts the evaluations
    rng = np.random.default_rng(8)
    base = _targets_of(solver, _near_stand(solver, rng, scale=0.1), with_posture=False)

    def both(targets, q_init, budget=8, reused=True):
        evaluations.clear()
        result = solver.solve(targets, q_init, max_iterations=budget, tolerance=1e-7, reuse=True)
        fresh = twin.solve(targets, q_init, max_iterations=budget, tolerance=1e-7)
        assert np.array_equal(result.q, fresh.q) and result.residual == fresh.residual
        assert result.iterations == fresh.iterations and result.worst_task == fresh.worst_task
        assert len(evaluations) == result.iterations + (0 if reused else 1)
        return result

    first = both(base, robot.stand_configuration, budget=30, reused=False)
    assert first.converged and first.iterations < 30  # its last evaluation computed the Jacobians
    q = first.q
    for k in range(8):
        moved = base.with_com(base.com + 0.004 * rng.normal(size=3))
        # k = 5 stops at its budget: its last evaluation had no Jacobians, so k = 6 evaluates again
        q = both(moved, q, budget=1 if k == 5 else 8, reused=k != 6).q
    other_feet = {s: base.foot_position[s].copy() for s in SIDES}  # equal values, another object
    other = IKTargets(base.com, base.torso_rotation, other_feet, base.foot_rotation, base.toe_angle)
    q = both(other, q, reused=False).q
    q = both(other.with_com(base.com), q).q  # the same objects again
    q = both(base, q.copy(), reused=False).q
    q = both(base, q).q
    solver.initial_guess(base)  # moves the kinematics to another q
    q = both(base.with_com(base.com + 0.01), q, reused=False).q
    _track(solver, base, q)
    after_track = both(base, q, reused=False)
    assert after_track.converged
    assert both(base, after_track.q, budget=0).iterations == 0  # reused; no Jacobians: none to reuse next
    assert solver._last is None

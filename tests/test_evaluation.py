"""Pattern evaluation on the full model and the multibody ZMP, checked against direct computations."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.interpolate import PPoly

from planners.errors import ConfigError
from planners.evaluation import (
    EvaluationConfig,
    evaluate_pattern,
    joint_limit_penalty,
    sample_weights,
    time_at_limit,
)
from planners.ik import WholeBodyIK
from planners.ik_targets import targets_from_pattern
from planners.kinematics import RobotKinematics
from planners.multibody import multibody_zmp
from planners.pattern import Pattern, TorsoHeightPlan
from planners.robot import SIDES, JointLimits

G = 9.81


@pytest.fixture(scope="module")
def kin(robot) -> RobotKinematics:
    return RobotKinematics(robot)


@pytest.fixture(scope="module")
def ik(robot) -> WholeBodyIK:
    return WholeBodyIK(robot)


def _const(value, t0: float, t1: float) -> PPoly:
    v = np.asarray(value, dtype=float)
    return PPoly(v.reshape(1, 1, *v.shape), [t0, t1])


def _quintic(start, end, t0: float, t1: float) -> PPoly:
    """Rest-to-rest blend: zero velocity and acceleration at both ends."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    d, T = end - start, t1 - t0
    coefficients = np.stack([6 * d / T**5, -15 * d / T**4, 10 * d / T**3, 0 * d, 0 * d, start])
    return PPoly(coefficients[:, None, :], [t0, t1])


def _sideways_shift_pattern(kin: RobotKinematics, shift: float, t1: float = 1.0) -> Pattern:
    """Standing on both feet (stand keyframe) while the CoM shifts ``shift`` [m] to the left."""
    q = kin.robot.stand_configuration
    com0, t0 = kin.com(q), 0.0
    com = _quintic(com0, com0 + np.array([0.0, shift, 0.0]), t0, t1)
    return Pattern(
        steps=(),
        t_start=t0,
        t_end=t1,
        t_replan=t1,
        foot_position={s: _const(kin.sole_pose(q, s).translation, t0, t1) for s in SIDES},
        foot_yaw={s: _const(0.0, t0, t1) for s in SIDES},
        foot_pitch={s: _const(0.0, t0, t1) for s in SIDES},
        toe_angle={s: _const(0.0, t0, t1) for s in SIDES},
        torso_point=com,
        com=com,
        torso_yaw=_const(0.0, t0, t1),
        zmp=_quintic(com0[:2], com0[:2] + np.array([0.0, shift]), t0, t1),
        contact_moments=_const([0.0, 0.0], t0, t1),
        torso_height=TorsoHeightPlan("constant", _const(com0[2], t0, t1)),
        contact={s: _const(1.0, t0, t1) for s in SIDES},
    )


# ---------------------------------------------------------------------- multibody ZMP
def test_zmp_of_a_static_pose_is_the_com_ground_projection(kin, robot):
    rng = np.random.default_rng(0)
    q = pin.integrate(kin.model, robot.stand_configuration, rng.normal(size=kin.nv) * 0.2)
    zmp = multibody_zmp(np.arange(5) * 0.01, np.tile(q, (5, 1)), robot, support_height=0.3, kinematics=kin)
    np.testing.assert_allclose(zmp, np.tile(kin.com(q)[:2], (5, 1)), atol=1e-9)


def test_zmp_of_a_constant_acceleration_translation_matches_the_point_mass_formula(kin, robot):
    times = np.linspace(0.0, 0.2, 21)
    acceleration = np.array([1.5, -0.8, 0.6])
    velocity = np.array([0.3, 0.1, 0.0])
    q = np.tile(robot.stand_configuration, (len(times), 1))
    q[:, kin.base_q_index : kin.base_q_index + 3] += (
        velocity * times[:, None] + acceleration * times[:, None] ** 2 / 2
    )
    height = 0.05
    zmp = multibody_zmp(times, q, robot, support_height=height, kinematics=kin)
    com = np.array([kin.com(qk) for qk in q])
    # A rigid translation has no angular momentum: ZMP = c - (c_z - h) a / (g + a_z).
    expected = com[:, :2] - (com[:, 2:3] - height) * acceleration[:2] / (G + acceleration[2])
    np.testing.assert_allclose(zmp, expected, atol=1e-8)


def test_zmp_of_a_joint_motion_matches_centroidal_dynamics(kin, robot):
    """A smooth motion of every joint and of the base position, with v and a known in closed form."""
    rng = np.random.default_rng(1)
    amplitude = rng.normal(size=kin.nv) * 0.1
    base = kin.base_v_index
    amplitude[base : base + 3] *= 0.2  # a few cm of base translation, so that f_z stays well above 0
    amplitude[base + 3 : base + 6] = 0.0  # no base rotation: v and a below are then exact
    omega = 2.0 * np.pi * 1.5
    times = np.arange(0.0, 0.4, 1e-3)

    def state(t):
        dq = amplitude * np.sin(omega * t)
        return (
            pin.integrate(kin.model, robot.stand_configuration, dq),
            amplitude * omega * np.cos(omega * t),
            -amplitude * omega**2 * np.sin(omega * t),
        )

    q = np.array([state(t)[0] for t in times])
    zmp = multibody_zmp(times, q, robot, kinematics=kin)
    data = kin.model.createData()
    mass = kin.total_mass
    checked = 0
    for k in range(0, len(times), 37):
        qk, vk, ak = state(times[k])
        dh = pin.computeCentroidalMomentumTimeVariation(kin.model, data, qk, vk, ak)
        c = data.com[0]
        force = dh.linear + mass * np.array([0.0, 0.0, G])  # ground force = M (c_dd - g)
        moment = np.cross(c, force) + dh.angular  # about the world origin
        expected = np.array([-moment[1], moment[0]]) / force[2]
        np.testing.assert_allclose(zmp[k], expected, atol=1e-5)  # O(h^2) finite differences, h = 1 ms
        checked += 1
    assert checked >= 10
    assert np.ptp(zmp[:, 0]) > 0.01  # the motion moves the ZMP: the comparison is not trivial


def test_zmp_rejects_mismatched_shapes(kin, robot):
    with pytest.raises(ConfigError, match="shape"):
        multibody_zmp(np.arange(4) * 0.01, np.tile(robot.stand_configuration, (3, 1)), robot, kinematics=kin)


# ---------------------------------------------------------------------- per-joint measures
def test_time_at_limit_of_a_ramp_into_the_limit():
    limits = JointLimits(lower=np.array([-1.0]), upper=np.array([1.0]))
    times = np.linspace(0.0, 1.0, 1001)
    angles = (0.95 + 0.1 * times)[:, None]  # reaches 1 deg (0.01745 rad) from the limit at t = 0.3255 s
    expected = 1.0 - (1.0 - np.deg2rad(1.0) - 0.95) / 0.1
    assert time_at_limit(times, angles, limits)[0] == pytest.approx(expected, abs=2e-3)


def test_joint_limit_penalty_is_zero_outside_the_band_and_one_at_the_limit():
    limits = JointLimits(lower=np.array([-1.0, -1.0]), upper=np.array([1.0, 1.0]))
    band = 0.1
    angles = np.array([[0.0, 0.85], [1.0, 0.0], [-0.95, 0.0]])
    np.testing.assert_allclose(joint_limit_penalty(angles, limits, band), [0.0, 1.0, 0.25])


def test_sample_weights_integrate_exactly_over_the_interval():
    times = np.array([0.0, 0.1, 0.3, 0.35])
    assert sample_weights(times).sum() == pytest.approx(0.35)


# ---------------------------------------------------------------------- evaluate_pattern
def test_evaluation_of_a_sideways_shift_agrees_with_independent_ik_per_sample(kin, ik, robot):
    pattern = _sideways_shift_pattern(kin, shift=0.06)
    ev = evaluate_pattern(pattern, robot, 0.0, 1.0, dt=0.02, ik=ik)
    assert ev.converged and ev.ik_residual_max <= 1e-6
    assert len(ev.times) == 51 and ev.joint_angles.shape == (51, 24)
    # Cold, independent solves at every sample give the same joint angles and hence the same margins.
    angles = []
    for t in ev.times:
        targets = targets_from_pattern(pattern, t, robot)
        result = ik.solve(targets, ik.initial_guess(targets), max_iterations=30, tolerance=1e-9)
        angles.append(ik.kinematics.joint_angles(result.q))
    angles = np.array(angles)
    np.testing.assert_allclose(ev.joint_angles, angles, atol=1e-5)
    hw = robot.hardware_limits.margin(angles).min(axis=0)
    sw = robot.software_limits.margin(angles).min(axis=0)
    np.testing.assert_allclose(ev.hardware_margin, hw, atol=1e-5)
    np.testing.assert_allclose(ev.software_margin, sw, atol=1e-5)
    assert ev.nearest_hardware_joint == robot.joint_names[int(np.argmin(hw))]
    assert ev.margin_by_joint("software")["left_hip_roll"] == pytest.approx(
        sw[robot.joint_index("left_hip_roll")]
    )
    # The shift moves the hip and ankle rolls: they must show motion and a velocity cost.
    roll = robot.joint_index("left_hip_roll")
    assert np.ptp(ev.joint_angles[:, roll]) > 0.02
    direct_cost = np.trapezoid(np.sum(np.gradient(angles, ev.times, axis=0) ** 2, axis=1), ev.times)
    assert ev.joint_velocity_cost == pytest.approx(direct_cost, rel=0.05)


def test_evaluation_cost_is_the_weighted_sum_of_eq_7_terms(kin, ik, robot):
    pattern = _sideways_shift_pattern(kin, shift=0.04)
    config = EvaluationConfig(w_velocity=2.0, w_joint_limit=3.0, w_z_max=5.0)
    ev = evaluate_pattern(pattern, robot, 0.0, 1.0, dt=0.05, ik=ik, config=config)
    assert ev.cost_terms["velocity"] == pytest.approx(2.0 * ev.joint_velocity_cost)
    assert ev.cost == pytest.approx(sum(ev.cost_terms.values()))
    assert ev.cost_terms["residual"] < 1e-3  # reachable: H_zm ~ 0


def test_evaluation_multibody_zmp_follows_the_cart_table_estimate_for_a_slow_shift(kin, ik, robot):
    pattern = _sideways_shift_pattern(kin, shift=0.06, t1=2.0)
    ev = evaluate_pattern(pattern, robot, 0.0, 2.0, dt=0.01, ik=ik)
    com = np.array([kin.com(q) for q in ev.configurations])
    cart_table = com[:, 1] - (com[:, 2] - ev.support_height) * pattern.com(ev.times, 2)[:, 1] / G
    assert np.abs(ev.zmp[:, 1] - cart_table).max() < 3e-3  # what remains is the legs' angular momentum
    assert np.abs(ev.zmp[:, 1] - com[:, 1]).max() > 5e-3  # the dynamic term itself is larger
    assert np.abs(ev.zmp[:, 0] - com[:, 0]).max() < 1e-3
    np.testing.assert_allclose(ev.support_height, 0.0, atol=1e-5)


def test_evaluation_of_an_unreachable_pattern_reports_its_residual_without_raising(kin, ik, robot):
    pattern = _sideways_shift_pattern(kin, shift=0.5)  # the CoM far outside the feet: legs cannot follow
    ev = evaluate_pattern(
        pattern, robot, 0.0, 1.0, dt=0.05, ik=ik, config=EvaluationConfig(ik_max_iterations=20)
    )
    assert not ev.converged and ev.ik_residual_max > 1e-3
    assert ev.cost_terms["residual"] > 1.0
    assert np.all(np.isnan(ev.zmp))


def test_evaluation_rejects_an_empty_interval(kin, ik, robot):
    with pytest.raises(ConfigError, match="t1 > t0"):
        evaluate_pattern(_sideways_shift_pattern(kin, 0.01), robot, 1.0, 1.0, ik=ik)


@pytest.mark.parametrize(
    ("field", "value"), [("joint_limit_band", 0.0), ("w_velocity", -1.0), ("ik_max_iterations", 0)]
)
def test_a_bad_evaluation_config_raises_config_error_naming_the_field(field, value):
    with pytest.raises(ConfigError, match=f"EvaluationConfig: '{field}'"):
        EvaluationConfig(**{field: value})

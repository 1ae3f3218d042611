"""lola_sim.control.compiled.ik_step against WholeBodyIK.track on closed-loop ticks and on perturbed
states."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
import pytest
from python_walk import PythonWalk

from lola_sim.control.compiled.ik_step import cholesky_solve, ik_arrays, ik_track, log3_error
from lola_sim.control.controller import ControllerConfig
from planners.errors import ConfigError, NumericalError
from planners.ik import WholeBodyIK
from planners.ik_config import IKConfig
from planners.robot import SIDES

#: flat_walk ticks: double support, the left foot lifts off at ~0.83 s and touches down at ~1.39 s.
TICKS = 1500
TOLERANCE = 1e-10


class _Call(NamedTuple):
    """One WholeBodyIK.track call: its arguments as arrays (SIDES first), its result, the contact flags."""

    q: np.ndarray
    com: np.ndarray
    torso_rotation: np.ndarray
    foot_position: np.ndarray
    foot_rotation: np.ndarray
    toe_angle: np.ndarray
    q_new: np.ndarray
    residual: float
    contact: tuple[bool, bool]


def _track_args(call: _Call) -> tuple:
    return call.q, call.com, call.torso_rotation, call.foot_position, call.foot_rotation, call.toe_angle


@pytest.fixture(scope="module")
def calls(robot) -> list[_Call]:
    """The IK calls of the Python closed loop over the first :data:`TICKS` ticks of flat_walk."""
    walk = PythonWalk(robot)
    loop = walk.loop
    track, out = loop.controller.ik.track, []

    def capture(q, com, torso_rotation, foot_position, foot_rotation, toe_angle, **kwargs):
        result = track(q, com, torso_rotation, foot_position, foot_rotation, toe_angle, **kwargs)
        out.append(
            _Call(
                np.array(q), np.array(com), np.array(torso_rotation),
                np.array([foot_position[s] for s in SIDES], dtype=float),
                np.array([foot_rotation[s] for s in SIDES], dtype=float),
                np.array([toe_angle[s] for s in SIDES], dtype=float),
                result.q.copy(), float(result.residual), (False, False),
            )
        )  # fmt: skip
        return result

    loop.controller.ik.track = capture
    for _ in range(TICKS):
        walk.tick()
        out[-1] = out[-1]._replace(contact=tuple(bool(loop.state.contact[s]) for s in SIDES))
    assert len(out) == TICKS
    return out


@pytest.fixture(scope="module")
def reference(robot) -> WholeBodyIK:
    return WholeBodyIK(robot, ControllerConfig().ik)


@pytest.fixture
def arrays(robot):
    return ik_arrays(robot, ControllerConfig().ik)


def _compiled(arrays, call_args) -> tuple[np.ndarray, float]:
    q_out = np.empty(len(call_args[0]))
    residual = ik_track(*arrays, *call_args, q_out)
    return q_out, residual


def _python(reference: WholeBodyIK, call_args) -> tuple[np.ndarray, float]:
    q, com, torso_rotation, foot_position, foot_rotation, toe_angle = call_args
    result = reference.track(
        q, com, torso_rotation,
        {s: foot_position[i] for i, s in enumerate(SIDES)},
        {s: foot_rotation[i] for i, s in enumerate(SIDES)},
        {s: float(toe_angle[i]) for i, s in enumerate(SIDES)},
    )  # fmt: skip
    return result.q, result.residual


def test_closed_loop_steps_equal_the_python_ik(calls, arrays):
    contacts = [c.contact for c in calls]
    assert (True, True) in contacts and (False, True) in contacts  # double and single support
    touch_down = [k for k in range(1, TICKS) if contacts[k][0] and not contacts[k - 1][0]]
    assert touch_down, "the left foot touches down within the compared ticks"
    worst_q = worst_residual = 0.0
    for call in calls:
        q_out, residual = _compiled(arrays, _track_args(call))
        worst_q = max(worst_q, np.abs(q_out - call.q_new).max())
        worst_residual = max(worst_residual, abs(residual - call.residual))
    assert worst_q <= TOLERANCE
    assert worst_residual <= TOLERANCE


def test_a_joint_clamped_at_its_limit_equals_the_python_ik(calls, arrays, reference, robot):
    """A toe target past the toe's upper limit: the step's toe angle is clamped."""
    call = calls[1000]
    toe = robot.joint_index(f"{SIDES[0]}_toe")
    upper = robot.hardware_limits.upper[toe]
    q = call.q.copy()
    q_toe = reference.kinematics.joint_q_index[toe]
    q[q_toe] = upper - 1e-4
    toe_angle = call.toe_angle.copy()
    toe_angle[0] = upper + 0.05
    args = (q, call.com, call.torso_rotation, call.foot_position, call.foot_rotation, toe_angle)
    q_out, residual = _compiled(arrays, args)
    q_ref, residual_ref = _python(reference, args)
    assert q_out[q_toe] == upper  # the clamp is active
    assert residual > 0.04  # the clamped toe leaves its task error
    assert np.abs(q_out - q_ref).max() <= TOLERANCE
    assert abs(residual - residual_ref) <= TOLERANCE


def test_a_step_scaled_to_max_step_equals_the_python_ik(calls, arrays, reference):
    """A CoM target 0.4 m away: the step is scaled down to IKConfig.max_step."""
    call = calls[300]
    com = call.com + np.array([0.4, -0.2, 0.0])
    args = (call.q, com, call.torso_rotation, call.foot_position, call.foot_rotation, call.toe_angle)
    q_out, residual = _compiled(arrays, args)
    q_ref, residual_ref = _python(reference, args)
    step = arrays.b  # the step taken (joints: the clamped angle changes)
    assert np.abs(step).max() == pytest.approx(ControllerConfig().ik.max_step, rel=1e-9)
    assert np.abs(q_out - q_ref).max() <= TOLERANCE
    assert abs(residual - residual_ref) <= TOLERANCE


def test_randomly_perturbed_states_equal_the_python_ik(calls, arrays, reference):
    rng = np.random.default_rng(0)
    worst = 0.0
    for k in range(0, TICKS, 100):
        call = calls[k]
        q = call.q.copy()
        q[7:] += rng.normal(scale=0.05, size=len(q) - 7)
        args = (q, *_track_args(call)[1:])
        (q_out, residual), (q_ref, residual_ref) = _compiled(arrays, args), _python(reference, args)
        worst = max(worst, np.abs(q_out - q_ref).max(), abs(residual - residual_ref))
    assert worst <= TOLERANCE


def test_a_non_finite_target_raises(calls, arrays):
    call = calls[0]
    com = np.array([np.nan, 0.0, 0.9])
    with pytest.raises(NumericalError, match="non-finite"):
        _compiled(arrays, (call.q, com, *_track_args(call)[2:]))


def test_unsupported_configurations_are_rejected(robot):
    with pytest.raises(ConfigError, match="null_space"):
        ik_arrays(robot, IKConfig(null_space=True))
    with pytest.raises(ConfigError, match="damping"):
        ik_arrays(robot, IKConfig(damping=0.0))


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 1e-3, 0.5, 3.0, np.pi - 1e-4, np.pi])
def test_log3_error_equals_pinocchio(angle):
    rng = np.random.default_rng(1)
    e = np.empty(3)
    for _ in range(20):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = pin.exp3(rng.normal(size=3))
        target = pin.exp3(angle * axis) @ R
        log3_error(target, R, e, 0)
        expected = pin.log3(target @ R.T)
        if angle > 3.0:  # at pi the sign of the axis is a convention: compare up to it
            expected = expected if np.dot(expected, e) >= 0.0 else -expected
        np.testing.assert_allclose(e, expected, rtol=0.0, atol=1e-11)


def test_cholesky_solve_equals_numpy():
    rng = np.random.default_rng(2)
    for n in (1, 3, 7, 30):
        J = rng.normal(size=(n, n))
        A = J.T @ J + 1e-6 * np.eye(n)
        b = rng.normal(size=n)
        x, A_work = b.copy(), A.copy()
        cholesky_solve(A_work, x)
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-9, atol=1e-12)
    with pytest.raises(NumericalError, match="positive definite"):
        cholesky_solve(-np.eye(3), np.ones(3))


def test_the_compiled_ik_clamps_the_knees_at_the_controllers_floor(arrays, reference, robot):
    # The controller's IKConfig raises the knees' lower clamp above their hardware limit (min_knee_flexion):
    # a step that asks for a straighter knee stops there in both IKs.
    floor = ControllerConfig().ik.min_knee_flexion
    knees = [robot.joint_index(f"{s}_knee") for s in SIDES]
    assert floor > 0.0 and np.all(arrays.lower[knees] == floor)
    kin = reference.kinematics
    q = robot.stand_configuration.copy()
    com = kin.com(q) + np.array([0.0, 0.0, 0.2])  # out of reach: both legs stretch
    soles = {s: kin.sole_pose(q, s) for s in SIDES}
    args = (
        q, com, kin.upper_body_rotation(q),
        np.array([soles[s].translation for s in SIDES]), np.array([soles[s].rotation for s in SIDES]),
        np.zeros(2),
    )  # fmt: skip
    for _ in range(200):
        q_c, _ = _compiled(arrays, args)
        q_p, _ = _python(reference, args)
        np.testing.assert_allclose(q_c, q_p, atol=TOLERANCE)
        args = (q_c, *args[1:])
    assert np.allclose(kin.joint_angles(q_c)[knees], floor, atol=1e-12)

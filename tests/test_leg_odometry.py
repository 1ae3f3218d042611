"""Leg odometry on hand-made feet: base from the anchored rolling point, roll-over, touch-down, coasting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lola_sim.control.leg_odometry import LegOdometry
from planners.errors import UsageError

HEEL_LENGTH, TOE_AXIS_X = 0.08, 0.15
"""Sole point to heel edge and to toe axis [m]."""
ON, OFF, DT = 60.0, 25.0, 0.001
"""Contact thresholds [N] and tick [s]."""
WORLD_SOLES = {"left": (0.0, 0.1, 0.0), "right": (0.0, -0.1, 0.0)}
"""Sole points [m] of the start pose, world."""
BASE0 = np.array([0.0, 0.0, 0.9])
"""Where those soles put the base [m] when the legs are WORLD_SOLES - BASE0."""


def _foot(sole, pitch=0.0):
    """(rolling points, sole) of a foot whose sole point is at ``sole`` relative to the base [m], pitched
    by ``pitch`` [rad] about the world y axis (positive: toe down, heel up)."""
    x_axis = np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
    p = np.asarray(sole, dtype=float)
    heel, toe = p - HEEL_LENGTH * x_axis, p + TOE_AXIS_X * x_axis
    return (tuple(heel.tolist()), tuple(toe.tolist())), tuple(p.tolist())


def _tick(odometry, legs, fz, velocity=(0.0, 0.0, 0.0), pitch=None):
    """One update with the sole points ``legs`` relative to the base [m] and vertical forces ``fz`` [N]."""
    pitch = pitch or {}
    feet = {s: _foot(legs[s], pitch.get(s, 0.0)) for s in legs}
    points, soles = {s: f[0] for s, f in feet.items()}, {s: f[1] for s, f in feet.items()}
    return np.array(odometry.update(points, soles, fz, velocity))


@pytest.fixture
def odometry():
    odometry = LegOdometry(HEEL_LENGTH, TOE_AXIS_X, ON, OFF, DT)
    odometry.reset({s: np.array(p) for s, p in WORLD_SOLES.items()})
    return odometry


def _legs(base=BASE0):
    return {s: np.array(p) - base for s, p in WORLD_SOLES.items()}


def test_update_before_reset_is_an_error():
    odometry = LegOdometry(HEEL_LENGTH, TOE_AXIS_X, ON, OFF, DT)
    assert odometry.needs_reset
    with pytest.raises(UsageError, match="before reset"):
        _tick(odometry, _legs(), {"left": 300.0, "right": 300.0})


def test_reset_feet_put_the_base_at_sole_minus_leg_and_stay_until_loaded(odometry):
    np.testing.assert_allclose(_tick(odometry, _legs(), {"left": 10.0, "right": 10.0}), BASE0, atol=1e-15)
    assert not odometry.needs_reset
    assert odometry.contact == {"left": True, "right": True}, "never loaded: the reset feet stay"
    _tick(odometry, _legs(), {"left": 300.0, "right": 300.0})
    _tick(odometry, _legs(), {"left": 300.0, "right": 10.0})
    assert odometry.contact == {"left": True, "right": False}


def test_base_from_one_foot_is_its_anchor_minus_the_leg_vector(odometry):
    _tick(odometry, _legs(), {"left": 300.0, "right": 300.0})
    _tick(odometry, _legs(), {"left": 590.0, "right": 10.0})  # the right foot lifts
    moved = BASE0 + np.array([0.05, -0.02, 0.01])
    legs = _legs(moved)
    legs["right"] = legs["right"] + np.array([0.1, 0.0, 0.05])  # swing leg: ignored
    np.testing.assert_allclose(_tick(odometry, legs, {"left": 600.0, "right": 0.0}), moved, atol=1e-14)


def test_heel_lift_rolls_the_anchor_to_the_toe_axis_past_the_hysteresis(odometry):
    _tick(odometry, _legs(), {"left": 300.0, "right": 300.0})
    _tick(odometry, _legs(), {"left": 590.0, "right": 10.0})
    toe_world = np.array(WORLD_SOLES["left"]) + np.array([TOE_AXIS_X, 0.0, 0.0])
    errors = []
    # The foot pivots about its toe axis, which stays at toe_world; the base moves with the leg. Heel over
    # toe by 1 mm (inside the 2 mm hysteresis), 3 mm (rolls over), then far more.
    for rise in (0.001, 0.003, 0.02, 0.06):
        pitch = math.asin(rise / (HEEL_LENGTH + TOE_AXIS_X))
        (_, toe), sole = _foot((0.0, 0.0, 0.0), pitch)
        base = BASE0 + np.array([0.02 * rise, 0.0, -rise])
        legs = {"left": toe_world - base - np.array(toe) + sole, "right": np.array([0.0, -0.1, -0.8])}
        errors.append(_tick(odometry, legs, {"left": 600.0, "right": 0.0}, pitch={"left": pitch}) - base)
    # Heel anchored: the estimate follows the rising heel (off by about the rise).
    assert 0.0009 < np.linalg.norm(errors[0]) < 0.0011
    # Rolled over at 3 mm: the toe axis is anchored where the heel put it, so the error stops growing.
    assert 0.0029 < np.linalg.norm(errors[1]) < 0.0031
    for later in errors[2:]:
        np.testing.assert_allclose(later, errors[1], atol=1e-14)


def test_touch_down_anchors_where_the_estimate_puts_the_foot(odometry):
    _tick(odometry, _legs(), {"left": 300.0, "right": 300.0})
    _tick(odometry, _legs(), {"left": 590.0, "right": 10.0})
    legs = _legs()
    legs["right"] = legs["right"] + np.array([0.3, 0.0, 0.0])  # lands 0.3 m ahead of where it left
    before = _tick(odometry, legs, {"left": 590.0, "right": 10.0})
    after = _tick(odometry, legs, {"left": 300.0, "right": 300.0})
    assert odometry.contact == {"left": True, "right": True}
    np.testing.assert_allclose(after, before, atol=1e-14)


def test_without_contact_the_base_coasts_with_the_given_velocity(odometry):
    _tick(odometry, _legs(), {"left": 300.0, "right": 300.0})
    start = _tick(odometry, _legs(), {"left": 300.0, "right": 300.0})
    velocity = (0.5, 0.0, -1.0)
    coasted = _tick(odometry, _legs(), {"left": 0.0, "right": 0.0}, velocity)
    assert odometry.contact == {"left": False, "right": False}
    np.testing.assert_allclose(coasted, start + DT * np.array(velocity), atol=1e-15)

"""The compiled stabilizer (lola_sim.control.compiled.stabilizer) against WalkingController on closed-loop
ticks."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import pytest
from python_walk import PythonWalk

from lola_sim.control.compiled.reference_arrays import ReferenceArrays, reference_index
from lola_sim.control.compiled.stabilizer import (
    StabilizerOutput,
    StabilizerState,
    stabilize_arrays,
    stabilizer_gains,
)
from lola_sim.control.controller import ControllerConfig
from lola_sim.control.estimator import EstimatedState
from lola_sim.control.force_control import HEEL_UP_BLEND
from lola_sim.control.reference import ReferenceSamples
from planners.robot import SIDES, describe_robot

#: Ticks of flat_walk compared: the left foot lifts off at ~0.83 s and touches down at ~1.39 s, the right
#: one lifts off at ~1.55 s and touches down at ~2.2 s (single support on either foot).
TICKS = 2300
TOLERANCE = 1e-9


class _Estimate(NamedTuple):
    """The estimate arrays the compiled stabilizer reads, from an EstimatedState."""

    tilt: np.ndarray
    tilt_rate: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    contact: np.ndarray
    foot_position: np.ndarray
    foot_force: np.ndarray
    foot_torque: np.ndarray

    @classmethod
    def of(cls, state: EstimatedState) -> _Estimate:
        def sides(d):
            return np.ascontiguousarray(np.stack([np.asarray(d[s], dtype=float) for s in SIDES]))

        return cls(
            np.array(state.tilt, dtype=float),
            np.array(state.tilt_rate, dtype=float),
            np.array(state.com, dtype=float),
            np.array(state.com_velocity, dtype=float),
            np.array([bool(state.contact[s]) for s in SIDES]),
            sides(state.foot_position),
            sides(state.foot_force),
            sides(state.foot_torque),
        )


def _walk(config: ControllerConfig, ticks: int = TICKS, scenario="flat_walk") -> dict[str, np.ndarray]:
    """Run the Python closed loop for ``ticks`` ticks of ``scenario``; each tick, run the compiled stabilizer
    on the same estimate and return the largest differences per quantity, and the contact history."""
    robot = describe_robot()
    walk = PythonWalk(robot, scenario, config=config)
    loop = walk.loop

    captured = {}
    track = loop.controller.ik.track

    def capture(q, com, torso_rotation, foot_position, foot_rotation, toe_angle, **kwargs):
        captured.update(
            com=com, foot_position=foot_position, foot_rotation=foot_rotation, toe_angle=toe_angle
        )
        return track(q, com, torso_rotation, foot_position, foot_rotation, toe_angle, **kwargs)

    loop.controller.ik.track = capture
    gains = stabilizer_gains(config, robot)
    state, out = StabilizerState.zeros(), StabilizerOutput.zeros()
    ref: ReferenceSamples | None = None
    worst: dict[str, float] = {}
    contacts, heel_up, cut = [], 0, 0
    for _ in range(ticks):
        walk.replan_if_due()
        if loop.controller.reference is not ref:
            ref = loop.controller.reference
            arrays = ReferenceArrays.of(ref)
        estimate = loop.state
        arrays_in = _Estimate.of(estimate)
        contacts.append(arrays_in.contact)
        k_now = ref.index(estimate.t)
        heel_up += sum(
            bool(arrays_in.contact[i]) and ref.toe_angle[s][k_now] < -HEEL_UP_BLEND
            for i, s in enumerate(SIDES)
        )
        cut += sum(
            bool(arrays_in.contact[i]) and np.isfinite(arrays.sole_x_cut[i, k_now]).any() for i in range(2)
        )
        k = stabilize_arrays(estimate.t, arrays_in, arrays, gains, state, out)
        loop.step()
        c, py = loop.controller, loop.output
        assert k == py.reference_index == ref.index(estimate.t)
        expected = {
            "com_target": captured["com"],
            "foot_position": np.stack([captured["foot_position"][s] for s in SIDES]),
            "foot_rotation": np.stack([captured["foot_rotation"][s] for s in SIDES]),
            "toe_angle": np.array([captured["toe_angle"][s] for s in SIDES]),
            "zmp_desired": py.zmp_desired,
            "zmp_reference": py.zmp_reference,
            "com_reference": py.com_reference,
            "rotation": np.array([c.admittance.rotation[s] for s in SIDES]),
            "height_difference": np.array([c.admittance.height_difference]),
            "offset": np.array([c.support.offset[s] for s in SIDES]),
            "shift": np.array(c.support.shift),
            "dc": np.array(c._dc),
            "wrench": np.array([c._wrench[s] for s in SIDES]),
        }
        got = {**out._asdict(), **state._asdict()}
        for name, value in expected.items():
            worst[name] = max(worst.get(name, 0.0), float(np.max(np.abs(got[name] - value))))
        np.testing.assert_array_equal(state.previous_contact, [c.support._contact[s] for s in SIDES])
    return {"worst": worst, "contacts": np.array(contacts), "state": state, "heel_up": heel_up, "cut": cut}


@pytest.fixture(scope="module")
def tracked():
    return _walk(ControllerConfig())


@pytest.fixture(scope="module")
def untracked():
    return _walk(dataclasses.replace(ControllerConfig(), track_footholds=False), ticks=1500)


def _assert_lift_off_and_touch_down(contacts: np.ndarray) -> None:
    changes = np.diff(contacts.astype(int), axis=0)
    assert (changes == -1).any(), "no lift-off in the compared ticks"
    assert (changes == 1).any(), "no touch-down in the compared ticks"
    assert contacts.all(axis=1).any() and (contacts.sum(axis=1) == 1).any()  # double and single support


def test_compared_ticks_cover_single_support_on_either_foot(tracked):
    contacts = tracked["contacts"]
    assert (contacts[:, 0] & ~contacts[:, 1]).any() and (~contacts[:, 0] & contacts[:, 1]).any()


def test_stabilizer_matches_the_controller_through_a_step(tracked):
    _assert_lift_off_and_touch_down(tracked["contacts"])
    print({k: f"{v:.1e}" for k, v in tracked["worst"].items()})
    assert max(tracked["worst"].values()) <= TOLERANCE, tracked["worst"]
    assert np.abs(tracked["state"].offset).max() > 1e-5  # the touch-down offsets were exercised
    assert np.abs(tracked["state"].rotation).max() > 1e-4  # and the admittance
    assert tracked["heel_up"] > 50  # and the toe-segment CoP region of a heel-up contact foot


def test_stabilizer_matches_the_controller_without_foothold_tracking(untracked):
    _assert_lift_off_and_touch_down(untracked["contacts"])
    print({k: f"{v:.1e}" for k, v in untracked["worst"].items()})
    assert max(untracked["worst"].values()) <= TOLERANCE, untracked["worst"]
    assert not untracked["state"].offset.any() and not untracked["state"].shift.any()


#: Two steps onto a tread with an overhang: the left heel reaches 2 cm over the nosing (sole point 0.75 m,
#: nosing 0.71 m), so its CoP region is cut while it stands there (the right foot swings past it).
OVERHANG_STEP = """
description = "two steps, then onto a 10 cm tread whose nosing the heel overhangs by 2 cm"
[[terrain.stairs]]
name = "stairs"
start = 0.71
n = 2
rise = 0.10
run = 0.28
top = 0.56
overhang = 0.04
[walk]
first_swing = "left"
[[walk.steps]]
length = 0.15
[[walk.steps]]
length = 0.3
[[walk.steps]]
length = 0.3
[[walk.steps]]
length = 0.28
"""


@pytest.fixture(scope="module")
def overhang(tmp_path_factory):
    path = tmp_path_factory.mktemp("overhang") / "overhang_step.toml"
    path.write_text(OVERHANG_STEP)
    return _walk(ControllerConfig(), ticks=3600, scenario=path)


def test_stabilizer_matches_the_controller_on_a_sole_cut_by_a_nosing(overhang):
    assert overhang["cut"] > 300, overhang["cut"]  # ticks of a contact foot whose region the nosing cuts
    for name, err in overhang["worst"].items():
        assert err < TOLERANCE, (name, err)


def test_reset_restores_the_initial_state():
    state = StabilizerState.zeros()
    for a in state:
        a[...] = 1 if a.dtype == bool else 0.5
    state.previous_contact[...] = False
    state.reset()
    fresh = StabilizerState.zeros()
    for a, b in zip(state, fresh, strict=True):
        np.testing.assert_array_equal(a, b)
    assert fresh.previous_contact.all() and not fresh.dc.any()


def test_reference_index_matches_reference_samples_at_rounding_edges():
    n, dt = 7, 0.001
    for t0 in (0.0, 1.2345, -0.5):
        z3 = np.zeros((n, 3))
        ref = ReferenceSamples(
            t0, dt, z3, z3, z3[:, :2], [1.0] * n, z3, np.zeros((n, 3, 3)), [1.0] * n, [0.0] * n
        )
        times = [t0 + (k + h) * dt for k in range(-3, n + 3) for h in (-0.5, 0.0, 0.5, 0.4999999, 0.5000001)]
        times += [t0 + dt * k * 0.5 for k in range(-4, 2 * n + 4)]  # exact halves: round half to even
        times += [t0 - 1e6, t0 + 1e6, -1e300, 1e300, np.nextafter(t0, -np.inf), t0]
        for t in times:
            assert reference_index(t, t0, dt, n) == ref.index(t), t

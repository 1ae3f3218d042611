"""RunLog: the rows it takes from a tick's log, the result numbers and section times it computes from them."""

from __future__ import annotations

import numpy as np
import pytest

from lola_sim.control.python_tick import ClosedLoop
from lola_sim.control.tick import TickLog
from lola_sim.simulation.run_metrics import RunLog
from planners.errors import ConfigError

SECTIONS = ClosedLoop.SECTIONS


def _tick_log(robot, rng, n: int) -> tuple[TickLog, dict[str, np.ndarray]]:
    joints = len(robot.joint_names)
    rows = {
        "q": rng.normal(size=(n, joints)),
        "q_dot": rng.normal(size=(n, joints)),
        "com": rng.normal(size=(n, 3)),
        "com_planned": rng.normal(size=(n, 3)),
        "zmp": rng.normal(size=(n, 3)),
        "zmp_planned": rng.normal(size=(n, 2)),
        "tick_time": rng.uniform(size=n),
        "ik_residual": rng.uniform(size=n),
        "sections": rng.uniform(size=(n, len(SECTIONS))),
    }
    log = TickLog(joints, SECTIONS)
    for k in range(n):
        row = log.next_row()
        for name, values in rows.items():
            getattr(log, name)[row] = values[k]
    return log, rows


def test_taken_rows_come_back_per_quantity_and_give_the_tracking_errors(robot):
    log, rows = _tick_log(robot, np.random.default_rng(0), 10)
    run_log = RunLog(robot, dt=0.001, sections=SECTIONS)
    run_log.take(log)
    assert len(run_log) == 10
    for name in ("q", "q_dot", "com", "com_planned", "zmp", "zmp_planned"):
        np.testing.assert_array_equal(np.array(getattr(run_log, name)), rows[name], err_msg=name)
    assert run_log.ik_residual[-1] == pytest.approx(rows["ik_residual"][-1])
    fields = run_log.result_fields()
    com_err = np.linalg.norm(rows["com"] - rows["com_planned"], axis=1)
    assert fields["com_tracking_error"]["max"] == pytest.approx(com_err.max())
    assert fields["com_tracking_error"]["rms"] == pytest.approx(np.sqrt(np.mean(com_err**2)))


def test_section_times_come_back_per_section(robot):
    log, rows = _tick_log(robot, np.random.default_rng(1), 4)
    run_log = RunLog(robot, dt=0.001, sections=SECTIONS)
    run_log.take(log)
    sections = run_log.sections
    assert list(sections) == list(SECTIONS)
    assert sections["ik"] == pytest.approx(rows["sections"][:, 1])
    assert run_log.section_stats()["fall_check"]["max"] == pytest.approx(rows["sections"][:, 5].max())


def test_a_second_take_replaces_the_first_and_bad_rows_are_refused(robot):
    rng = np.random.default_rng(2)
    long_log, _ = _tick_log(robot, rng, 50)
    short_log, rows = _tick_log(robot, rng, 5)
    run_log = RunLog(robot, dt=0.001, sections=SECTIONS)
    run_log.take(long_log)
    run_log.take(short_log)
    assert len(run_log) == 5 and run_log.tick_time == pytest.approx(rows["tick_time"])
    with pytest.raises(ConfigError, match="row counts"):
        run_log.set_rows(**{k: v for k, v in rows.items() if k != "sections"} | {"q": rows["q"][:-1]})
    with pytest.raises(ConfigError, match="set_sections"):
        run_log.set_sections(np.zeros((5, 2)))


def test_timing_stats_are_numpys_median_and_percentile():
    """_stats computes median and 99th percentile without np.median/np.percentile (which import numpy.ma):
    the same values, to the bit, on odd and even counts, ties and one value."""
    from lola_sim.simulation.run_metrics import _stats

    rng = np.random.default_rng(0)
    for _ in range(3000):
        values = rng.exponential(size=int(rng.integers(1, 300))) * 10.0 ** rng.integers(-6, 1)
        if rng.random() < 0.3:
            values = np.round(values, 6)  # ties
        stats = _stats(values.tolist())
        assert stats["median"] == float(np.median(values))
        assert stats["p99"] == float(np.percentile(values, 99.0))
        assert stats["max"] == float(np.max(values))


@pytest.fixture(scope="module")
def flat_steps(robot):
    from lola_sim.world.scenario import load_scenario, planned_steps

    return planned_steps(load_scenario("flat_walk"), robot)


def _standing_log(robot, n: int, dt: float) -> RunLog:
    """A run log of ``n`` ticks standing on the plan: joints mid-range, CoM on its plan."""
    mid = 0.5 * (robot.hardware_limits.lower + robot.hardware_limits.upper)
    zeros3, zeros2 = np.zeros((n, 3)), np.zeros((n, 2))
    log = RunLog(robot, dt=dt, sections=SECTIONS)
    log.set_rows(q=np.tile(mid, (n, 1)), q_dot=np.zeros((n, len(mid))), com=zeros3.copy(), com_planned=zeros3,
                 zmp=zeros3, zmp_planned=zeros2, tick_time=np.zeros(n), ik_residual=np.zeros(n))  # fmt: skip
    return log


def test_fall_signs_name_when_the_com_left_its_plan_for_good_and_the_joints_then_at_a_limit(
    robot, flat_steps
):
    dt, n = 0.001, 6000
    log = _standing_log(robot, n, dt)
    t = np.arange(n) * dt
    log.com[:, 0] = np.where(t >= 4.0, 0.05 * (t - 3.9), 0.0)  # 5 mm off at 4.0 s, 35 mm at 4.6 s, ...
    log.com[2000:2100, 0] = 0.04  # off at 2.0-2.1 s and back: not the onset
    knee = robot.joint_names.index(robot.leg_joint("left", "knee"))
    ankle = robot.joint_names.index(robot.leg_joint("right", "ankle_pitch"))
    log.q[5200:, knee] = robot.hardware_limits.upper[knee] - 0.001  # at its limit from 5.2 s
    log.q[3000:3100, ankle] = robot.hardware_limits.lower[ankle]  # at a limit long before: left out
    log.q[4300:, ankle] = robot.hardware_limits.lower[ankle] + 0.002  # from 4.3 s: within 0.5 s before
    fall = log.fall_signs(flat_steps, fall_time=5.999)
    off = fall["com_off_plan"]
    assert off["t"] == pytest.approx(4.5, abs=1.5e-3)  # 0.05 (t - 3.9) passes 0.03 at 4.5 s (to a tick)
    assert off["error"] > 0.03 and off["error_at_fall"] == pytest.approx(0.05 * (5.999 - 3.9))
    step = next(s for s in flat_steps if off["t"] < s.t_end)
    assert off["step"] == step.index and off["steps"] == len(flat_steps) and off["kind"] == "level"
    alone = step.t_liftoff <= off["t"] < step.t_touchdown
    assert off["phase"] == (f"single support on {step.stance_side}" if alone else "double support")
    names = [(sign["joint"], sign["t"]) for sign in fall["joints_at_limit"]]
    assert names == [
        (robot.joint_names[ankle], pytest.approx(4.3)),
        (robot.joint_names[knee], pytest.approx(5.2)),
    ]
    assert fall["at_fall"]["step"] == next(s for s in flat_steps if 5.999 < s.t_end).index


def test_fall_signs_of_a_run_that_never_left_its_plan_look_at_the_last_second(robot, flat_steps):
    log = _standing_log(robot, 3000, 0.001)
    knee = robot.joint_names.index(robot.leg_joint("right", "knee"))
    log.q[1500:1600, knee] = robot.hardware_limits.upper[knee]  # 1.5 s: more than 1 s before the fall
    log.q[2500:, knee] = robot.hardware_limits.upper[knee]
    fall = log.fall_signs(flat_steps, fall_time=2.999)
    assert fall["com_off_plan"] is None
    assert [(s["joint"], s["t"]) for s in fall["joints_at_limit"]] == [
        (robot.joint_names[knee], pytest.approx(2.5))
    ]

"""RunLog: the per-tick rows it keeps and the section times."""

from __future__ import annotations

import numpy as np
import pytest

from lola_sim.control.run_metrics import TICK_SECTIONS, RunLog


def test_rows_come_back_per_quantity_and_give_the_tracking_errors(robot):
    rng = np.random.default_rng(0)
    n = len(robot.joint_names)
    log = RunLog(robot, dt=0.001)
    ticks = [
        {
            "q": rng.normal(size=n),
            "q_dot": rng.normal(size=n),
            "com": rng.normal(size=3),
            "com_planned": rng.normal(size=3),
            "zmp": rng.normal(size=3),
            "zmp_planned": rng.normal(size=2),
        }
        for _ in range(10)
    ]
    for k, tick in enumerate(ticks):
        log.append(**tick, tick_time=1e-4 * k, ik_residual=1e-6 * k)
    assert len(log) == 10
    for name in ticks[0]:
        np.testing.assert_array_equal(np.array(getattr(log, name)), np.array([tick[name] for tick in ticks]))
    assert log.ik_residual[-1] == pytest.approx(9e-6)
    fields = log.result_fields()
    com_err = np.linalg.norm([t["com"] - t["com_planned"] for t in ticks], axis=1)
    assert fields["com_tracking_error"]["max"] == pytest.approx(com_err.max())


def test_section_times_come_back_per_section(robot):
    log = RunLog(robot, dt=0.001)
    for k in range(4):
        log.append_sections(*(k + i / 10 for i in range(len(TICK_SECTIONS))))
    sections = log.sections
    assert list(sections) == list(TICK_SECTIONS)
    assert sections["ik"] == pytest.approx([0.1, 1.1, 2.1, 3.1])
    assert log.section_stats()["fall_check"]["max"] == pytest.approx(3.5)
    with pytest.raises(ValueError):
        log.append_sections(0.0, 1.0)


def test_rows_and_sections_set_at_once_give_the_same_fields_as_appended_ones(robot):
    rng = np.random.default_rng(0)
    n, joints = 50, len(robot.joint_names)
    rows = {
        "q": rng.normal(size=(n, joints)),
        "q_dot": rng.normal(size=(n, joints)),
        "com": rng.normal(size=(n, 3)),
        "com_planned": rng.normal(size=(n, 3)),
        "zmp": rng.normal(size=(n, 3)),
        "zmp_planned": rng.normal(size=(n, 2)),
        "tick_time": rng.uniform(size=n),
        "ik_residual": rng.uniform(size=n),
    }
    appended, at_once = RunLog(robot, dt=0.001), RunLog(robot, dt=0.001)
    for k in range(n):
        appended.append(**{name: v[k] for name, v in rows.items()})
    at_once.set_rows(**rows)
    assert len(at_once) == n
    a, b = appended.result_fields(), at_once.result_fields()
    assert a == b
    at_once.set_sections(np.arange(n * len(TICK_SECTIONS)).reshape(n, -1) * 1.0)
    assert at_once.sections["ik"][:2] == [1.0, 1.0 + len(TICK_SECTIONS)]
    with pytest.raises(ValueError, match="row counts"):
        at_once.set_rows(**{**rows, "q": rows["q"][:-1]})
    with pytest.raises(ValueError, match="set_sections"):
        at_once.set_sections(np.zeros((n, 2)))

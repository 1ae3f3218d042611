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

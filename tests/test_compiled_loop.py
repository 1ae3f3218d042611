"""The compiled closed loop (lola_sim.control.compiled.loop) walks the Python loop's run: same ticks, same
numbers."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from lola_sim.control.compiled.loop import CompiledClosedLoop
from lola_sim.control.controller import ControllerConfig
from lola_sim.control.python_tick import FallDetection
from lola_sim.control.sensors import SensorNoise
from lola_sim.control.tick import INITIAL_ROWS, Tick, TickLog
from lola_sim.recording.reader import read_recording
from lola_sim.simulation.run_metrics import RunLog
from lola_sim.simulation.runner import RunConfig, _Run, run
from lola_sim.world.scenario import load_scenario
from lola_sim.world.scene import build_scene
from planners.errors import ConfigError, NumericalError
from planners.ik_config import IKConfig


@pytest.fixture(scope="module")
def flat_walk():
    return load_scenario("flat_walk")


def _logged(config: RunConfig) -> tuple[object, RunLog]:
    """A run of ``config`` and its per-tick log."""
    walk = _Run(config)
    result = walk.execute()
    return result, walk.log


@pytest.fixture(scope="module")
def both(flat_walk, tmp_path_factory):
    """Three steps of flat_walk walked by each tick implementation, each with a recording."""
    folder = tmp_path_factory.mktemp("compiled")
    path, path_py = folder / "compiled.rrd", folder / "python.rrd"
    compiled = _logged(RunConfig(flat_walk, max_steps=3, tick="compiled", record_path=path))
    python = _logged(RunConfig(flat_walk, max_steps=3, tick="python", record_path=path_py))
    return compiled, python, (path, path_py)


def test_the_compiled_run_is_the_python_run_to_rounding(both):
    (result, log), (result_py, log_py), _ = both
    assert result.outcome == result_py.outcome == "completed", result.message
    assert result.extra["ticks"] == result_py.extra["ticks"] == len(log) == len(log_py) > 4000
    # per tick: encoders, true CoM, measured ZMP and the IK residual agree to rounding; a control law that
    # differed (a sign, a gain, a sample index) would drift millimetres away within a step
    for name in ("q", "q_dot", "com", "com_planned", "zmp_planned", "ik_residual"):
        np.testing.assert_allclose(np.array(getattr(log, name)), np.array(getattr(log_py, name)), atol=1e-8,
                                   err_msg=name)  # fmt: skip
    zmp, zmp_py = np.array(log.zmp), np.array(log_py.zmp)
    np.testing.assert_array_equal(np.isnan(zmp), np.isnan(zmp_py))
    np.testing.assert_allclose(zmp[~np.isnan(zmp)], zmp_py[~np.isnan(zmp_py)], atol=1e-8)
    np.testing.assert_allclose(result.final_position, result_py.final_position, atol=1e-9)
    assert result.joint_velocity_cost == pytest.approx(result_py.joint_velocity_cost, rel=1e-9)


def test_the_compiled_run_reports_its_tick_sections_and_timings(both):
    (result, log), _, (path, _) = both
    sections = result.extra["tick_sections"]
    assert list(sections) == list(CompiledClosedLoop.SECTIONS)
    assert all(0.0 < s["median"] <= s["p99"] <= s["max"] for s in sections.values())
    assert 0.0 < result.controller_tick_time["median"] <= result.controller_tick_time["max"]
    # the tick time is control plus sensing, as in the Python loop
    per_tick = np.array(log.sections[CompiledClosedLoop.SECTIONS[0]]) + np.array(
        log.sections["sensing_estimation"]
    )
    np.testing.assert_allclose(np.array(log.tick_time), per_tick, rtol=1e-12)
    assert path.stat().st_size > 10_000


def test_the_compiled_recording_holds_the_python_recordings_samples(both):
    """The bulk path (every tick kept by compiled code, the recorder's rates applied at the end) records the
    same samples at the same times as the Python loop's sample-by-sample path."""
    _, _, (path, path_py) = both
    rec, rec_py = read_recording(path), read_recording(path_py)
    assert set(rec.scalars) == set(rec_py.scalars)
    for entity in ("joints/left_knee/measured", "joints/right_hip_pitch/planned", "torso_height/measured",
                   "torso_height/planned", "com/x/measured", "com/y/planned", "zmp/x/measured",
                   "forces/left/fz", "torques/right/ty"):  # fmt: skip
        (t, v), (t_py, v_py) = rec.series(entity), rec_py.series(entity)
        np.testing.assert_array_equal(t, t_py, err_msg=entity)
        assert len(t) > 500  # 200 Hz over the walk
        np.testing.assert_allclose(v, v_py, atol=1e-8, err_msg=entity)
    assert set(rec.transforms) == set(rec_py.transforms)
    for entity in rec.transforms:
        (t, p, q), (t_py, p_py, q_py) = rec.pose(entity), rec_py.pose(entity)
        np.testing.assert_array_equal(t, t_py, err_msg=entity)
        np.testing.assert_allclose(p, p_py, atol=1e-8, err_msg=entity)
        np.testing.assert_allclose(q, q_py, atol=1e-8, err_msg=entity)


def test_whole_compiled_ticks_keep_mujocos_time(flat_walk):
    """walk_ticks counts time as MuJoCo does (t += timestep): bit-equal to MjData.time after each chunk."""
    walk = _Run(RunConfig(flat_walk, max_sim_time=0.3))
    walk.execute()
    loop = walk.loop
    assert loop.time == 0.3 or abs(loop.time - 0.3) < 1e-12
    assert loop._t == loop.time  # the estimate's time after the last chunk is MuJoCo's


def test_noisy_sensors_give_the_python_runs_noise_and_run(flat_walk):
    """The compiled estimator draws the reader's noise in the reader's order: the same seed, the same run
    (tilt, wrench, encoder and gyro noise with a gyro bias)."""
    noise = dataclasses.replace(SensorNoise.moderate(seed=3), gyro_bias=(0.002, -0.001, 0.0005))
    cfg = RunConfig(flat_walk, max_steps=3, sensor_noise=noise)
    compiled, log = _logged(cfg)
    python, log_py = _logged(dataclasses.replace(cfg, tick="python"))
    assert compiled.outcome == python.outcome == "completed"
    assert len(log) == len(log_py) > 4000
    for name in ("q", "q_dot", "com", "ik_residual"):
        np.testing.assert_allclose(np.array(getattr(log, name)), np.array(getattr(log_py, name)), atol=1e-8,
                                   err_msg=name)  # fmt: skip
    np.testing.assert_allclose(compiled.final_position, python.final_position, atol=1e-9)


def test_a_fall_is_detected_at_the_same_tick_with_the_same_message(flat_walk):
    fall = FallDetection(min_upper_body_height=1.2)  # the robot stands at 1.03 m: fallen at once
    compiled = run(RunConfig(flat_walk, max_steps=1, fall=fall))
    python = run(RunConfig(flat_walk, max_steps=1, fall=fall, tick="python"))
    assert compiled.outcome == python.outcome == "fell"
    assert compiled.fall_time == python.fall_time == pytest.approx(0.001)
    assert compiled.message == python.message


def test_a_robot_geom_touching_the_ground_stops_the_compiled_ticks(flat_walk):
    """walk_ticks' quick check (the fall contact sensors) hands over to ClosedLoop.fallen, which names it."""
    walk = _Run(RunConfig(flat_walk, max_sim_time=0.1))
    walk.execute()  # reset and walking
    loop = walk.loop
    assert isinstance(loop, CompiledClosedLoop)
    loop.data.qpos[2] -= 0.8  # the robot into the floor
    mujoco.mj_forward(loop.model, loop.data)
    ran, why = loop.advance(50)
    assert ran == 1
    assert why is not None and "touched the ground" in why


def test_the_compiled_tick_refuses_what_it_does_not_implement(flat_walk):
    scene = build_scene(flat_walk.terrain)
    robot = _Run(RunConfig(flat_walk, max_steps=1)).robot
    with pytest.raises(ConfigError, match="ik_iterations"):
        CompiledClosedLoop(scene, robot, ControllerConfig(ik_iterations=2))
    with pytest.raises(ConfigError, match="null_space"):
        CompiledClosedLoop(scene, robot, ControllerConfig(ik=IKConfig(null_space=True)))


def test_on_tick_sees_every_tick_of_a_compiled_run(flat_walk):
    seen = []

    def hook(model, data):
        seen.append(float(data.time))
        return True

    result = run(RunConfig(flat_walk, max_sim_time=0.05, on_tick=hook))
    assert result.outcome == "completed"
    np.testing.assert_allclose(seen, 0.001 * np.arange(1, 51), atol=1e-12)


def test_the_tick_log_grows_and_keeps_its_rows():
    log = TickLog(n_joints=2, sections=CompiledClosedLoop.SECTIONS)
    assert log.capacity == 0  # nothing allocated before the first row
    log.next_row()
    start = log.capacity
    assert start == INITIAL_ROWS
    log.clear()
    for i in range(start + 3):
        row = log.next_row()
        log.q[row] = (i, -i)
        log.tick_time[row] = i
        log.sections[row] = i
    assert log.capacity == 2 * start and log.rows == start + 3
    np.testing.assert_array_equal(log.q[: log.rows, 0], np.arange(start + 3))
    run_log = RunLog(robot=None, dt=0.001, sections=CompiledClosedLoop.SECTIONS)
    run_log.take(log)
    assert len(run_log) == start + 3 and run_log.tick_time[-1] == start + 2
    assert run_log.sections["fall_check"][-1] == start + 2


def test_both_ticks_are_ticks_and_neither_is_the_other(flat_walk):
    """The two implementations of the Tick protocol share no class: the compiled one is built around a
    Python tick (reset, fall verdict), not derived from it."""
    from lola_sim.control.python_tick import ClosedLoop

    assert not issubclass(CompiledClosedLoop, ClosedLoop)
    names = {n for n in dir(Tick) if not n.startswith("_")} | set(Tick.__annotations__)
    for cls in (ClosedLoop, CompiledClosedLoop):
        missing = [
            n for n in sorted(names) if not hasattr(cls, n) and n not in ("scene", "robot", "model", "data")
        ]
        assert not missing, (cls.__name__, missing)
    assert ClosedLoop.SECTIONS != CompiledClosedLoop.SECTIONS


def test_a_non_finite_ik_error_mid_walk_raises_and_keeps_the_ticks_before(flat_walk):
    walk = _Run(RunConfig(flat_walk, max_sim_time=0.1))
    walk.execute()
    loop = walk.loop
    reference = loop.controller.reference
    k = reference.index(loop.time)
    loop.tick._control[1][3][k + 10] = np.nan  # the reference CoM ten samples ahead
    rows = loop.log.rows
    with pytest.raises(NumericalError, match="non-finite task error"):
        loop.advance(50)
    assert loop.log.rows - rows == 10  # the ticks before the bad sample are logged
    assert np.isfinite(loop.log.q[: loop.log.rows]).all()

"""Rerun recording: read the .rrd back and find every joint's angle and limits, the plan and the 3-D robot."""

from __future__ import annotations

import math
from collections import defaultdict

import mujoco
import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from lola_sim.recording.layout import VISUAL_GROUP, body_shapes, floor_extent
from lola_sim.recording.recorder import POSE_RATE, Recorder
from lola_sim.result import RunResult
from planners.errors import ConfigError
from planners.pattern import FootPose, Pattern, Step, TorsoHeightPlan
from planners.robot import SIDES
from planners.terrain import Terrain, TerrainBox

TERRAIN = Terrain((TerrainBox("platform", (2.0, 0.0), (1.0, 1.0), 0.1),))
STEP_TIME = 0.8


def constant(value) -> object:
    v = np.asarray(value, float)
    return lambda t, nu=0: np.broadcast_to(v if nu == 0 else 0.0 * v, np.shape(t) + v.shape).copy()


def fake_pattern(k: int) -> Pattern:
    """Planning cycle k of a walk with 0.3 m steps: two steps of horizon, z_min/z_max and 2-D knee angles."""
    t0 = k * STEP_TIME
    feet = {s: FootPose(np.array([0.3 * k, 0.09 * (1 if s == "left" else -1), 0.0]), 0.0) for s in SIDES}
    steps = tuple(
        Step(
            index=k + i,
            swing_side=SIDES[(k + i) % 2],
            start=feet,
            target=FootPose(
                np.array([0.3 * (k + i + 1), 0.09 * (1 if (k + i) % 2 == 0 else -1), 0.0]), 0.1 * i
            ),
            t_start=t0 + i * STEP_TIME,
            t_liftoff=t0 + i * STEP_TIME + 0.08,
            t_touchdown=t0 + (i + 1) * STEP_TIME - 0.08,
            t_end=t0 + (i + 1) * STEP_TIME,
            clearance=0.06,
        )
        for i in range(2)
    )
    t = np.arange(t0, t0 + 2 * STEP_TIME, 0.012)
    diagnostics = {
        "t": t,
        "z_min": 0.8 + 0.0 * t,
        "z_max": 0.95 + 0.01 * k + 0.0 * t,
        "q_2d": {"left_knee": 0.5 + 0.0 * t},
    }
    return Pattern(
        steps=steps,
        t_start=t0,
        t_end=t0 + 2 * STEP_TIME,
        t_replan=t0 + STEP_TIME,
        foot_position={s: constant(feet[s].position) for s in SIDES},
        foot_yaw={s: constant(0.0) for s in SIDES},
        foot_pitch={s: constant(0.0) for s in SIDES},
        toe_angle={s: constant(0.0) for s in SIDES},
        torso_point=constant([0.3 * k, 0.0, 0.9]),
        com=constant([0.3 * k, 0.0, 0.85]),
        torso_yaw=constant(0.0),
        zmp=constant([0.3 * k, 0.0]),
        contact_moments=constant([0.0, 0.0]),
        torso_height=TorsoHeightPlan("on", constant(0.9), diagnostics=diagnostics),
        contact={s: constant(1.0) for s in SIDES},
    )


def record(path, model, robot, duration: float, result: RunResult | None = None, **kwargs) -> Recorder:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    q0 = robot.stand_configuration[7:]
    recorder = Recorder(path, model, robot, TERRAIN, **kwargs)
    for i in range(round(duration * 1000)):
        t = i * 1e-3
        if i % int(STEP_TIME * 1000) == 0:
            recorder.log_plan(fake_pattern(i // int(STEP_TIME * 1000)))
        recorder.log_tick(
            t,
            q=q0 + 0.01 * np.sin(t),
            q_planned=q0,
            torso_height=0.9 + 0.01 * t,
            torso_height_planned=0.9,
            com=np.array([0.3 * t, 0.0, 0.85]),
            com_planned=np.array([0.3 * t, 0.0, 0.85]),
            zmp=np.zeros(2),
            zmp_planned=np.zeros(2),
            foot_wrench={s: rng.normal(size=6) for s in SIDES},
            xpos=data.xpos,
            xquat=data.xquat,
        )
    recorder.close(result)
    return recorder


def read_back(path) -> dict[str, list[tuple[bool, pa.RecordBatch]]]:
    """Every chunk of the file, as (static, record batch), by entity path (no leading slash)."""
    store = RrdReader(str(path)).stream().collect()
    out: dict[str, list] = defaultdict(list)
    for chunk in store.stream().to_chunks():
        out[chunk.entity_path.lstrip("/")].append((chunk.is_static, chunk.to_record_batch()))
    return out


def series(chunks, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time [s], values) of a scalar series, in time order."""
    t, v = [], []
    for static, batch in chunks[entity]:
        if static or "Scalars:scalars" not in batch.schema.names:
            continue
        t.append(batch.column("sim_time").cast(pa.int64()).to_numpy() * 1e-9)
        v.append(np.concatenate(batch.column("Scalars:scalars").to_pylist()))
    assert t, f"no scalars at {entity}"
    t, v = np.concatenate(t), np.concatenate(v)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, scene_model, robot):
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    result = RunResult(
        scenario="flat_walk",
        method="on",
        outcome="completed",
        message="walked",
        fall_time=None,
        sim_time=2.0,
        wall_time=0.2,
        real_time_factor=10.0,
        planning_time={},
        torso_optimization_time={},
        controller_tick_time={},
        joint_limit_margin={},
        time_at_limit={},
        joint_velocity_cost=0.0,
        com_tracking_error={},
        zmp_tracking_error={},
        final_position=[0.0, 0.0],
        planned_final_position=[0.0, 0.0],
        final_position_error=0.0,
        config={},
    )
    record(path, scene_model, robot, 2.0, result)
    return path, read_back(path)


def test_every_joint_angle_and_its_limits_are_in_the_file(recorded, robot):
    _, chunks = recorded
    checked = 0
    for j, joint in enumerate(robot.joint_names):
        t, measured = series(chunks, f"joints/{joint}/measured")
        assert len(t) == 2000 and t[0] == 0.0 and t[-1] == pytest.approx(1.999)
        np.testing.assert_allclose(measured, robot.stand_configuration[7 + j] + 0.01 * np.sin(t), atol=1e-12)
        _, planned = series(chunks, f"joints/{joint}/planned")
        np.testing.assert_allclose(planned, robot.stand_configuration[7 + j])
        for name, limits in (
            ("lower", robot.hardware_limits.lower),
            ("upper", robot.hardware_limits.upper),
            ("soft_lower", robot.software_limits.lower),
            ("soft_upper", robot.software_limits.upper),
        ):
            t_lim, values = series(chunks, f"joints/{joint}/{name}")
            np.testing.assert_allclose(values, limits[j])
            assert t_lim[0] == 0.0 and t_lim[-1] == pytest.approx(t[-1])
        checked += 1
    assert checked == len(robot.joint_names) == 24


def test_one_sim_time_timeline_only(recorded):
    _, chunks = recorded
    timelines = set()
    for entity_chunks in chunks.values():
        for _static, batch in entity_chunks:
            names = set(batch.schema.names) - {"rerun.controls.RowId"}
            timelines |= {n for n in names if ":" not in n}
    assert timelines == {"sim_time"}


def test_torso_height_against_the_2d_model_bounds_joins_the_executed_parts(recorded):
    _, chunks = recorded
    t, z_max = series(chunks, "torso_height/z_max")
    # Three cycles (t = 0, 0.8, 1.6), each kept up to its replanning time: one sample per time, no overlap.
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(z_max[t < 0.8], 0.95)
    np.testing.assert_allclose(z_max[(t >= 0.8) & (t < 1.6)], 0.96)
    assert series(chunks, "torso_height/z_min")[1] == pytest.approx(0.8)
    assert series(chunks, "torso_height/measured")[1][-1] == pytest.approx(0.9 + 0.01 * 1.999)
    assert series(chunks, "joints/left_knee/planned_2d")[1] == pytest.approx(0.5)


def test_com_zmp_and_forces_are_series(recorded):
    _, chunks = recorded
    for entity in ("com/x/measured", "com/z/planned", "zmp/y/planned", "forces/left/fz", "torques/right/tx"):
        assert len(series(chunks, entity)[0]) == 2000


def test_robot_bodies_have_shapes_and_decimated_poses(recorded, scene_model):
    _, chunks = recorded
    bodies = [scene_model.body(b).name for b in range(1, scene_model.nbody) if body_shapes(scene_model, b)]
    assert "left_foot" in bodies and "upper_body" in bodies
    for name in bodies:
        (_static, batch), *_ = [c for c in chunks[f"world/robot/{name}"] if not c[0]]
        assert (
            "Transform3D:translation" in batch.schema.names and "Transform3D:quaternion" in batch.schema.names
        )
        assert batch.num_rows == pytest.approx(2.0 * POSE_RATE, abs=1)
        shape_entities = [e for e in chunks if e.startswith(f"world/robot/{name}/")]
        assert shape_entities and all(chunks[e][0][0] for e in shape_entities)  # static, in the body frame
    assert "world/terrain/platform" in chunks and "world/floor" in chunks


def test_footstep_plan_and_planned_paths_per_cycle(recorded):
    _, chunks = recorded
    (batch,) = [b for static, b in chunks["world/footsteps"] if not static]
    assert batch.num_rows == 3  # one per planning cycle
    labels = batch.column("Boxes3D:labels").to_pylist()
    assert labels[0] == ["start", "start", "step 0", "step 1"]
    assert labels[-1][-2:] == ["step 2", "step 3"]
    assert "world/plan/com" in chunks and "world/plan/feet/left" in chunks


def test_result_table_and_blueprint_are_written(recorded):
    path, chunks = recorded
    (static, batch), *_ = chunks["result"]
    assert static and "| outcome | completed |" in batch.column("TextDocument:text").to_pylist()[0][0]
    assert [e.kind for e in RrdReader(str(path)).blueprints()] == ["blueprint"]


def test_close_is_idempotent_and_leaves_no_partial_file(tmp_path, scene_model, robot):
    path = tmp_path / "sub" / "run.rrd"
    recorder = record(path, scene_model, robot, 0.05)
    recorder.close()
    assert path.is_file() and not (tmp_path / "sub" / "run.rrd.partial").exists()
    assert len(series(read_back(path), "joints/left_knee/measured")[0]) == 50


def test_interrupted_run_closed_in_finally_still_leaves_a_readable_file(tmp_path, scene_model, robot):
    path = tmp_path / "interrupted.rrd"
    with pytest.raises(KeyboardInterrupt):
        recorder = Recorder(path, scene_model, robot, TERRAIN)
        try:
            recorder.log_plan(fake_pattern(0))
            raise KeyboardInterrupt
        finally:
            recorder.close()
    chunks = read_back(path)
    # No tick was logged: the limits still sit at t = 0 and the footsteps are there.
    assert series(chunks, "joints/right_knee/upper")[1] == pytest.approx(
        robot.hardware_limits.upper[robot.joint_index("right_knee")]
    )
    assert "world/footsteps" in chunks and "joints/right_knee/measured" in chunks  # styles at least


def test_scalar_rate_keeps_fewer_ticks(tmp_path, scene_model, robot):
    path = tmp_path / "decimated.rrd"
    record(path, scene_model, robot, 0.2, scalar_rate=100.0)
    t, _ = series(read_back(path), "joints/left_knee/measured")
    assert len(t) == 20 and np.diff(t) == pytest.approx(0.01)


def test_due_tells_which_ticks_a_decimated_recorder_keeps(tmp_path, scene_model, robot):
    data = mujoco.MjData(scene_model)
    q0 = robot.stand_configuration[7:]
    kept = []
    with Recorder(tmp_path / "due.rrd", scene_model, robot, TERRAIN, scalar_rate=200.0) as recorder:
        for i in range(100):
            t = i * 1e-3
            if not recorder.due(t):
                continue
            kept.append(i)
            recorder.log_tick(
                t,
                q=q0,
                q_planned=q0,
                torso_height=0.9,
                torso_height_planned=0.9,
                com=np.zeros(3),
                com_planned=np.zeros(3),
                zmp=np.zeros(2),
                zmp_planned=np.zeros(2),
                foot_wrench={s: np.zeros(6) for s in SIDES},
                xpos=data.xpos,
                xquat=data.xquat,
            )
    assert kept == list(range(0, 100, 5))  # 200 Hz; the 50 Hz poses fall on the same ticks


def test_wrong_joint_vector_length_is_an_error(tmp_path, scene_model, robot):
    with Recorder(tmp_path / "bad.rrd", scene_model, robot, TERRAIN) as recorder:
        with pytest.raises(ConfigError, match="24 joint angles"):
            recorder.log_tick(
                0.0,
                q=np.zeros(23),
                q_planned=np.zeros(24),
                torso_height=0.9,
                torso_height_planned=0.9,
                com=np.zeros(3),
                com_planned=np.zeros(3),
                zmp=np.zeros(2),
                zmp_planned=np.zeros(2),
                foot_wrench={s: np.zeros(6) for s in SIDES},
                xpos=np.zeros((scene_model.nbody, 3)),
                xquat=np.zeros((scene_model.nbody, 4)),
            )
    assert (tmp_path / "bad.rrd").is_file()


def test_capsules_are_centred_on_the_mujoco_geom(scene_model):
    checked = 0
    for body in range(1, scene_model.nbody):
        geoms = [
            g
            for g in range(scene_model.ngeom)
            if scene_model.geom_bodyid[g] == body
            and scene_model.geom_group[g] == VISUAL_GROUP
            and scene_model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
        ]
        if not geoms:
            continue
        capsules = body_shapes(scene_model, body)["capsules"]
        start = capsules.translations.as_arrow_array().flatten().to_numpy().reshape(-1, 3)
        lengths = capsules.lengths.as_arrow_array().to_numpy()
        for k, g in enumerate(geoms):
            mat = np.zeros(9)
            mujoco.mju_quat2Mat(mat, scene_model.geom_quat[g])
            end = start[k] + lengths[k] * mat.reshape(3, 3)[:, 2]
            np.testing.assert_allclose(0.5 * (start[k] + end), scene_model.geom_pos[g], atol=1e-6)
            assert lengths[k] == pytest.approx(2.0 * scene_model.geom_size[g][1])
            checked += 1
    assert checked >= 4


def test_recording_numbers_for_10_s_at_1_khz(tmp_path, scene_model, robot, record_property):
    """Not a timed assertion: measures the write time and the file size, for the report."""
    import time

    path = tmp_path / "ten_seconds.rrd"
    t0 = time.perf_counter()
    record(path, scene_model, robot, 10.0)
    wall = time.perf_counter() - t0
    size = path.stat().st_size
    record_property("rrd_10s_1khz_bytes", size)
    record_property("rrd_10s_1khz_seconds", wall)
    print(f"10 s at 1 kHz: {size / 1e6:.1f} MB, logged and written in {wall:.2f} s")
    assert size > 0 and math.isfinite(wall)


def test_com_points_of_a_log_ending_just_below_a_pose_sample_time(tmp_path):
    # A run that ends (a fall) 1e-10 s before a 50 Hz sample time put that sample one past the log's end.
    from lola_sim.recording.columns import _points

    t = np.r_[np.arange(0.0, 0.04, 0.001), 0.04 - 1e-10]
    rec = rr.RecordingStream("test")
    rec.save(tmp_path / "points.rrd")
    _points(rec, "world/com/measured", t, np.zeros((t.size, 3)), (1, 2, 3))
    rec.flush()


def test_the_floor_drawn_reaches_past_a_storey_of_stairs():
    """The origin's 10 m square, grown 2 m past every box: a 2.8 m storey's stairs end 6.7 m out."""
    lo, hi = floor_extent(Terrain())
    np.testing.assert_allclose([*lo, *hi], [-5.0, -5.0, 5.0, 5.0])
    landing = TerrainBox("landing", (6.12, 0.0), (1.2, 1.0), 2.8)
    lo, hi = floor_extent(Terrain((landing,)))
    np.testing.assert_allclose([*lo, *hi], [-5.0, -5.0, 8.72, 5.0])

"""The study runner: rows kept by digest (resume), shards, merge; a sweep's grid; pool and Ray give one row.

The unit tests run the runner's bookkeeping on an in-process backend (a test double for the process pool);
the slow tests walk real 2-step runs on the process pool and on a local Ray instance the test starts.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lola_sim.result import without_timings
from lola_sim.studies.runner import (
    MANIFEST,
    Finished,
    PoolBackend,
    Row,
    Shard,
    StudyError,
    StudyKind,
    Task,
    digest,
    make_backend,
    merge_folders,
    read_manifest,
    run_study,
    stored_row,
)
from lola_sim.studies.sweep import KIND as SWEEP, Grid, options_label, sweep
from lola_sim.world.scenario import load_scenario, scenario_from_text
from planners.errors import ConfigError, ReadError, UnknownMethod

ROOT = Path(__file__).resolve().parents[1]


def square(point):
    """The work of the unit tests' kind: the row depends only on the point."""
    files = {".txt": f"{point['x']}\n".encode()} if point.get("file") else {}
    return Row({"x": point["x"], "square": point["x"] ** 2, "final": point.get("final", True)}, files)


class InProcess:
    """A backend that runs the work here, in order, and counts the calls (isolates the bookkeeping)."""

    name = "in-process"

    def __init__(self, fail: tuple[str, ...] = ()):
        self.calls: list[str] = []
        self.fail = fail

    def workers(self, n_tasks: int) -> int:
        return 1

    def run(self, work, tasks):
        for task in tasks:
            self.calls.append(task.key)
            if task.key in self.fail:
                yield Finished(task, None, "worker failed: BrokenProcessPool: killed")
            else:
                yield Finished(task, work(dict(task.point)))


KIND = StudyKind(
    "squares",
    square,
    rows_dir="cells",
    suffixes=(".txt",),
    final=lambda d: d["final"],
    union_settings=("xs",),
)


def kind_of(name: str) -> StudyKind:
    return {"squares": KIND, "sweep": SWEEP}[name]


def tasks(*xs: int, file: bool = False) -> list[Task]:
    return [Task(f"x{x}", {"x": x, "file": file}) for x in xs]


def test_digest_is_of_the_point_alone_and_refuses_what_is_no_json():
    assert digest({"a": 1, "b": [0.1, "s"]}) == digest({"b": [0.1, "s"], "a": 1})
    assert digest({"a": 1}) != digest({"a": 1.5}) and len(digest({})) == 16
    with pytest.raises(ConfigError, match="not plain JSON"):
        Task("x", {"path": Path("a")})
    with pytest.raises(ConfigError, match="not plain JSON"):
        Task("x", {"v": float("nan")})
    for key in ("", "../x", "a/b", ".hidden", "a b"):
        with pytest.raises(ConfigError, match="'key'"):
            Task(key, {})


def test_shards_split_the_tasks_and_bad_shards_are_refused():
    all_tasks = tasks(*range(7))
    parts = [Shard.parse(f"{k}/3").select(all_tasks) for k in (1, 2, 3)]
    assert [[t.key for t in p] for p in parts] == [["x0", "x3", "x6"], ["x1", "x4"], ["x2", "x5"]]
    for text in ("0/2", "3/2", "1", "a/b", "1/0", "-1/2"):
        with pytest.raises(ConfigError, match="K/N"):
            Shard.parse(text)


def test_rows_are_written_with_their_task_noted_and_kept_on_the_next_run(tmp_path):
    backend = InProcess()
    first = run_study(KIND, tasks(1, 2, 3, file=True), tmp_path, backend=backend, progress=None)
    assert first.ran == ("x1", "x2", "x3") and first.kept == () and backend.calls == ["x1", "x2", "x3"]
    data = json.loads((tmp_path / "cells" / "x2.json").read_text())
    assert data["square"] == 4 and (tmp_path / "cells" / "x2.txt").read_text() == "2\n"
    assert data["study"] == {"key": "x2", "digest": tasks(2, file=True)[0].digest, "final": True,
                             "files": [".txt"]}  # fmt: skip
    mtimes = [p.stat().st_mtime_ns for p in sorted((tmp_path / "cells").iterdir())]
    again = InProcess()
    second = run_study(KIND, tasks(1, 2, 3, file=True), tmp_path, backend=again, progress=None)
    assert again.calls == [] and second.kept == ("x1", "x2", "x3") and second.rows == first.rows
    assert [p.stat().st_mtime_ns for p in sorted((tmp_path / "cells").iterdir())] == mtimes


def test_a_changed_point_a_missing_file_a_failed_worker_or_a_non_final_row_runs_again(tmp_path):
    run_study(KIND, tasks(1, 2, 3, 4, file=True), tmp_path, backend=InProcess(fail=("x4",)), progress=None)
    assert json.loads((tmp_path / "cells" / "x4.json").read_text())["study"]["final"] is False
    (tmp_path / "cells" / "x2.txt").unlink()
    changed = [Task("x1", {"x": 1, "file": True}), Task("x2", {"x": 2, "file": True}),
               Task("x3", {"x": -3, "file": True}), Task("x4", {"x": 4, "file": True}),
               Task("x5", {"x": 5, "final": False})]  # fmt: skip
    backend = InProcess()
    result = run_study(KIND, changed, tmp_path, backend=backend, progress=None)
    assert backend.calls == ["x2", "x3", "x4", "x5"] and result.kept == ("x1",)
    assert result.rows["x3"]["square"] == 9 and result.rows["x4"]["study"]["final"] is True
    again = InProcess()
    run_study(KIND, changed, tmp_path, backend=again, progress=None)
    assert again.calls == ["x5"]  # the row its kind does not call final


def test_a_row_without_its_file_now_loses_the_stale_file_of_before(tmp_path):
    run_study(KIND, tasks(1, file=True), tmp_path, backend=InProcess(), progress=None)
    run_study(KIND, tasks(1, file=False), tmp_path, backend=InProcess(), progress=None)
    assert sorted(p.name for p in (tmp_path / "cells").iterdir()) == ["x1.json"]


def test_keys_given_twice_and_a_folder_of_another_kind_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="keys given twice: x1"):
        run_study(KIND, [*tasks(1), Task("x1", {"x": 2})], tmp_path, backend=InProcess(), progress=None)
    run_study(KIND, tasks(1), tmp_path, backend=InProcess(), progress=None)
    other = StudyKind("cubes", square)
    with pytest.raises(StudyError, match="holds a squares study, not a cubes one"):
        run_study(other, tasks(1), tmp_path, backend=InProcess(), progress=None)


def test_shards_of_two_machines_merge_into_the_whole_study(tmp_path):
    grid = tasks(1, 2, 3, 4, 5, file=True)
    a, b, out = tmp_path / "a", tmp_path / "b", tmp_path / "merged"
    run_study(KIND, grid, a, shard=Shard(1, 2), settings={"xs": [1]}, backend=InProcess(), progress=None)
    part = run_study(KIND, grid, b, shard=Shard(2, 2), settings={"xs": [2]}, backend=InProcess(),
                     progress=None)  # fmt: skip
    assert part.ran == ("x2", "x4") and part.skipped == ("x1", "x3", "x5")
    assert read_manifest(b)["shard"] == "2/2" and len(read_manifest(b)["tasks"]) == 5
    merged = merge_folders(kind_of, [a, b], out)
    assert list(merged.rows) == ["x1", "x2", "x3", "x4", "x5"] and merged.missing == ()
    assert {k: p.name for k, p in merged.sources.items()} == {"x1": "a", "x2": "b", "x3": "a", "x4": "b",
                                                             "x5": "a"}  # fmt: skip
    assert merged.manifest["settings"] == {"xs": [1, 2]} and merged.manifest["shard"] is None
    assert (out / "cells" / "x4.txt").read_text() == "4\n"
    backend = InProcess()
    assert run_study(KIND, grid, out, backend=backend, progress=None).kept == tuple(merged.rows)
    assert backend.calls == []  # nothing left to run
    only_a = merge_folders(kind_of, [a], tmp_path / "half")
    assert only_a.missing == ("x2", "x4")


def test_merge_refuses_other_kinds_other_settings_other_points_and_plain_folders(tmp_path):
    a, b, c, d = (tmp_path / n for n in "abcd")
    run_study(KIND, tasks(1), a, settings={"n": 1}, backend=InProcess(), progress=None)
    run_study(KIND, tasks(2), b, settings={"n": 2}, backend=InProcess(), progress=None)
    run_study(KIND, [Task("x1", {"x": 7})], c, settings={"n": 1}, backend=InProcess(), progress=None)
    run_study(StudyKind("cubes", square), tasks(1), d, backend=InProcess(), progress=None)
    with pytest.raises(StudyError, match="setting 'n' is 2"):
        merge_folders(kind_of, [a, b], tmp_path / "out")
    with pytest.raises(StudyError, match="task x1 has another point"):
        merge_folders(kind_of, [a, c], tmp_path / "out")
    with pytest.raises(StudyError, match="only studies of one kind merge"):
        merge_folders(kind_of, [a, d], tmp_path / "out")
    with pytest.raises(ReadError, match=f"not a study folder \\(no {MANIFEST} inside\\)"):
        merge_folders(kind_of, [a, tmp_path], tmp_path / "out")


def test_backend_names_and_options_are_checked():
    assert isinstance(make_backend("pool", 2), PoolBackend) and make_backend("ray").name == "ray"
    with pytest.raises(ConfigError, match="'backend': got 'dask'"):
        make_backend("dask")
    with pytest.raises(ConfigError, match="with the pool backend"):
        make_backend("pool", address="10.0.0.1:6379")
    with pytest.raises(ConfigError, match="'jobs'"):
        PoolBackend(0)


def test_a_grid_is_every_combination_keyed_by_what_varies(tmp_path):
    grid = Grid(["flat_walk", "turn"], ["on", "off"], options=[{}, {"torso_options": {"w_floor": 1e4}}])
    keys = [t.key for t in grid.tasks()]
    assert keys[:4] == ["flat_walk__on__default", "flat_walk__on__w_floor=10000.0",
                        "flat_walk__off__default", "flat_walk__off__w_floor=10000.0"]  # fmt: skip
    assert len(keys) == 8 and len(set(keys)) == 8
    seeds = Grid(["flat_walk"], ["on"], options=[{"sensor_noise": "moderate"}], seeds=[0, 1, 0]).tasks()
    assert [t.key for t in seeds] == ["flat_walk__on__seed0", "flat_walk__on__seed1"]
    assert [t.point["noise_seed"] for t in seeds] == [0, 1] and seeds[0].digest != seeds[1].digest
    assert options_label({"torso_options": {"w": "a b"}}).startswith("o")  # not a file name: a digest


def test_a_point_carries_the_scenario_text_that_a_worker_parses_as_the_file(tmp_path):
    [task] = Grid(["platform_12_5"], ["constant"], options=[{"max_steps": 2}]).tasks()
    point = task.point
    assert point["scenario_toml"] == (ROOT / "scenarios" / "platform_12_5.toml").read_text()
    assert point["max_steps"] == 2 and point["record"] is False and point["n_steps"] == 2
    parsed, loaded = (
        scenario_from_text(point["scenario_toml"], point["scenario_path"]),
        load_scenario("platform_12_5"),
    )
    assert parsed == loaded


@pytest.mark.parametrize(
    ("grid", "error", "message"),
    [
        (Grid(["flat_walk"], ["upright"]), UnknownMethod, "upright"),
        (Grid(["flat_walk"], ["on"], options=[{"steps": 2}]), ConfigError, "unknown: steps"),
        (Grid(["flat_walk"], ["on"], options=[{"n_steps": 0}]), ConfigError, "n_steps"),
        (Grid(["flat_walk"], ["on"], options=[{"sensor_noise": "loud"}]), ConfigError, "ideal, moderate"),
        (
            Grid(["flat_walk"], ["on"], options=[{"torso_options": {"w_nothing": 1}}]),
            ConfigError,
            "w_nothing",
        ),
        (Grid(["flat_walk"], []), ConfigError, "one is empty"),
    ],
)
def test_a_bad_grid_fails_before_any_run_naming_what_is_wrong(grid, error, message, tmp_path):
    with pytest.raises(error, match=message):
        sweep(grid, out=tmp_path, progress=None)
    assert not (tmp_path / MANIFEST).exists()


# --- real runs: the process pool, a local Ray instance, an interrupted sweep ----------------------------

GRID = Grid(["flat_walk"], ["on", "constant"], options=[{"max_steps": 2}])


def comparable(folder: Path) -> dict[str, dict]:
    """The non-timing content of every row of a sweep folder, by key."""
    return {
        p.stem: without_timings(json.loads(p.read_text())) for p in sorted((folder / "rows").glob("*.json"))
    }


@pytest.mark.slow
def test_ray_rows_equal_pool_rows_and_the_shards_of_two_backends_merge(tmp_path):
    pytest.importorskip("ray")
    pool, ray_b, ray_full = tmp_path / "pool", tmp_path / "ray_half", tmp_path / "ray"
    on_pool = sweep(GRID, tmp_path / "pool", jobs=1, progress=None)
    assert [r.outcome for r in on_pool.rows] == [
        "completed",
        "completed",
    ] and on_pool.study.ran == on_pool.keys
    half = sweep(GRID, ray_b, backend="ray", jobs=2, shard="2/2", progress=None)
    assert half.study.ran == ("flat_walk__constant",) and half.study.skipped == ("flat_walk__on",)
    shutil.copytree(ray_b, ray_full)
    whole = sweep(GRID, ray_full, backend="ray", jobs=2, progress=None)  # resumes the shard on Ray
    assert whole.study.kept == ("flat_walk__constant",) and whole.study.ran == ("flat_walk__on",)
    assert comparable(ray_full) == comparable(pool)  # Ray's rows are the pool's, timings aside
    assert {r.extra["bench"]["worker_pid"] for r in whole.rows}.isdisjoint(
        {r.extra["bench"]["worker_pid"] for r in on_pool.rows}
    )
    first = sweep(GRID, tmp_path / "pool_half", jobs=1, shard="1/2", progress=None)
    assert first.study.ran == ("flat_walk__on",)
    merged = merge_folders(kind_of, [tmp_path / "pool_half", ray_b], tmp_path / "merged")
    assert merged.missing == () and comparable(tmp_path / "merged") == comparable(pool)
    resumed = sweep(GRID, tmp_path / "merged", progress=None)
    assert resumed.study.ran == () and resumed.study.kept == ("flat_walk__on", "flat_walk__constant")


SCRIPT = """
import signal
signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal (a background job ignores it)
from lola_sim.studies.sweep import Grid, sweep
grid = Grid(["flat_walk"], ["on", "off", "constant"], options=[{"max_steps": 2}])
sweep(grid, OUT, jobs=1)
"""


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_without_redoing_its_finished_rows(tmp_path):
    out = tmp_path / "sweep"
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    child = subprocess.Popen([sys.executable, "-c", SCRIPT.replace("OUT", repr(str(out)))], env=env,
                             stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
    first = out / "rows" / "flat_walk__on.json"
    deadline = time.monotonic() + 300
    while not first.is_file() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(child.pid, signal.SIGINT)  # Ctrl-C in a terminal: the sweep and its worker
    _, err = child.communicate(timeout=120)
    assert child.returncode != 0 and "KeyboardInterrupt" in err, err[-2000:]
    finished = sorted(p.stem for p in (out / "rows").glob("*.json") if stored_row(SWEEP, out, _task(p.stem)))
    assert "flat_walk__on" in finished and len(finished) < 3
    stamp = first.stat().st_mtime_ns
    resumed = sweep(Grid(["flat_walk"], ["on", "off", "constant"], options=[{"max_steps": 2}]), out, jobs=1,
                    progress=None)  # fmt: skip
    assert resumed.study.kept == tuple(finished) and set(resumed.study.ran) == {"flat_walk__off",
           "flat_walk__constant"} - set(finished)  # fmt: skip
    assert first.stat().st_mtime_ns == stamp and [r.outcome for r in resumed.rows] == ["completed"] * 3


def _task(key: str) -> Task:
    return next(t for t in Grid(["flat_walk"], ["on", "off", "constant"], options=[{"max_steps": 2}]).tasks()
                if t.key == key)  # fmt: skip
